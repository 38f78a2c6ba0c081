//! Library use with a Rust closure as the foliation.
//!
//! Run with `cargo run --example closure_foliation`.
//!
//! The sheets are the level sets of a Gaussian-smoothed step around a curved
//! shear-zone centre, written as a closure. `scalar_field!` turns the closure
//! into a field generic over the dual number type, so forward-mode AD gives
//! every derivative the frame and the divergence need.

use shearfree::ad::special::erfc;
use shearfree::kernel::check::run_check;
use shearfree::kernel::frame::ShearFreeFrame;
use shearfree::model::foliation::LevelSet;
use shearfree::model::geometry::Geometry;
use shearfree::model::stress::StressFields;
use shearfree::scalar_field;

fn main() {
    let (rs, width, height) = (1.0, 0.07, 0.6);
    // omega(r, z) = 0.5 erfc((r - Rc(z)) / W), Rc = Rs (1 - (z/Rs)^2).
    let omega = scalar_field!(
        [rs, width] | r,
        z | {
            let rc = (-(z / rs).powi(2) + 1.0) * rs;
            erfc((r - rc) / width) * 0.5
        }
    );
    let foliation = LevelSet(omega);

    let frame = ShearFreeFrame::at(Geometry::Axisymmetric, &foliation, 0.9, 0.3)
        .expect("the frame is defined at (0.9, 0.3)");
    println!("at r = 0.9, z = 0.3:");
    println!(
        "  theta = {:.6}, kappa1 = {:.6}, kappa3 = {:.6}",
        frame.theta, frame.kappa1, frame.kappa3
    );
    println!(
        "  connection[2][2][3] (paper indices) = cos(theta)/r = {:.6}",
        frame.connection[1][1][2]
    );

    // Hydrostatic pressure with constant friction, also as closures.
    let stress = StressFields {
        pp: scalar_field!([height], |_r, z| -z + height),
        p: scalar_field!([height], |_r, z| -z + height),
        tau: scalar_field!([height], |_r, z| (-z + height) * 0.4),
    };
    let points: Vec<[f64; 2]> = (0..5).map(|i| [0.8 + 0.05 * i as f64, 0.25]).collect();
    let report = run_check(Geometry::Axisymmetric, &foliation, &stress, &points, 1e-10).unwrap();
    println!(
        "eq. (18) vs moving frame vs Cartesian at {} points: max relative difference {:.1e}",
        report.summary.points, report.summary.max_rel_disagreement
    );
}
