//! Fuzz the expression parser and evaluator: any bytes, as a formula in (r, z)
//! with one parameter, parsed and evaluated with f64 and with second-order
//! duals. Nothing may panic, hang or overflow the stack.
#![no_main]
use libfuzzer_sys::fuzz_target;
use shearfree::expr::{Expr, Params};

fuzz_target!(|data: &[u8]| {
    let Ok(src) = std::str::from_utf8(data) else { return };
    let mut params = Params::new();
    params.insert("W".into(), 0.08);
    if let Ok(e) = Expr::parse(src, &["r", "z"], &params) {
        let _ = e.eval(&[0.9_f64, 0.3]);
        let r = shearfree::num_dual::Dual2_64::from_re(0.9).derivative();
        let z = shearfree::num_dual::Dual2_64::from_re(0.3);
        let _ = e.eval(&[r, z]);
        // The same formula as a foliation: frame and check must not panic either.
        let fol = shearfree::model::foliation::LevelSet(e.clone());
        let _ = shearfree::kernel::frame::ShearFreeFrame::at(shearfree::model::geometry::Geometry::Axisymmetric, &fol, 0.9, 0.3);
    }
});
