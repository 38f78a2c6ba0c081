//! Coarse-graining synthetic particles with known fields: exact recovery of
//! a rigid rotation and a cylindrical stress, mass and momentum
//! conservation, and time-block errors that cover the truth.

use shearfree::model::geometry::Geometry;
use shearfree::particles::dump::BoxBounds;
use shearfree::particles::{
    Axis, CoarseGrainSpec, CoarseGrained, CoarseGrainer, ColumnMap, Field, Grid, Kernel, Particle,
    Plateau, Snapshot,
};
use std::f64::consts::PI;

use crate::common::Rng;

fn grain(position: [f64; 3], velocity: [f64; 3], d: f64) -> Particle {
    let volume = PI * d.powi(3) / 6.0;
    Particle {
        position,
        velocity,
        mass: 2.0 * volume,
        volume,
        diameter: d,
        stress_volume: [0.0; 6],
    }
}

fn snapshot(
    t: i64,
    bounds: [[f64; 2]; 3],
    periodic: [bool; 3],
    particles: Vec<Particle>,
) -> Snapshot {
    Snapshot {
        timestep: t,
        box_bounds: BoxBounds { bounds, periodic },
        particles,
        has_stress: true,
    }
}

fn spec(
    geometry: Geometry,
    h: [f64; 3],
    z: [f64; 3],
    kernel: Kernel,
    width: f64,
) -> CoarseGrainSpec {
    let axis = |a: [f64; 3]| Axis {
        lo: a[0],
        hi: a[1],
        n: a[2] as usize,
    };
    CoarseGrainSpec {
        geometry,
        grid: Grid::new(axis(h), axis(z)).unwrap(),
        kernel,
        width,
        axis: [0.0, 0.0],
        map: ColumnMap::default(),
    }
}

fn field(cg: &CoarseGrained, f: Field) -> (&[f64], Option<&[f64]>) {
    let k = cg.fields.iter().position(|x| *x == f).unwrap();
    (&cg.values[k], cg.errors.as_ref().map(|e| e[k].as_slice()))
}

/// Grains uniform in the annulus r in [r0, r1], z in [z0, z1] (by volume).
fn annulus(rng: &mut Rng, n: usize, [r0, r1]: [f64; 2], [z0, z1]: [f64; 2]) -> Vec<[f64; 3]> {
    (0..n)
        .map(|_| {
            let r = (r0 * r0 + (r1 * r1 - r0 * r0) * rng.unit()).sqrt();
            let p = 2.0 * PI * rng.unit();
            [r * p.cos(), r * p.sin(), z0 + (z1 - z0) * rng.unit()]
        })
        .collect()
}

#[test]
fn a_rigid_rotation_is_recovered_to_the_kernels_smoothing_error() {
    // omega(r, z) = a + b r + c z: v_phi = omega r. The kernel average of
    // v_phi is exact for the linear parts and adds b <dr^2> for r^2, with
    // <dr^2> = 5 c^2 / 56 for Lucy's kernel of cutoff c.
    let (a, b, c) = (0.05, 0.01, 0.02);
    let width = 1.2;
    let mut rng = Rng(7);
    let mut cg = CoarseGrainer::new(spec(
        Geometry::Axisymmetric,
        [4.0, 8.0, 5.0],
        [2.0, 4.0, 3.0],
        Kernel::Lucy,
        width,
    ))
    .unwrap();
    for t in 0..40 {
        let grains = annulus(&mut rng, 60_000, [1.0, 11.0], [0.0, 6.0])
            .into_iter()
            .map(|p| {
                let r = p[0].hypot(p[1]);
                let w = a + b * r + c * p[2];
                grain(p, [-w * p[1], w * p[0], 0.0], 1.0)
            })
            .collect();
        cg.add(
            &snapshot(
                t,
                [[-12.0, 12.0], [-12.0, 12.0], [0.0, 6.0]],
                [false; 3],
                grains,
            ),
            "synthetic",
        )
        .unwrap();
    }
    let cg = cg.finish().unwrap();
    let (omega, std) = field(&cg, Field::Omega);
    let std = std.unwrap();
    let var_r = 5.0 * width * width / 56.0;
    // chi^2 against the smoothed truth, and against the unsmoothed field
    // (which the test must tell apart).
    let (mut chi2, mut chi2_unsmoothed) = (0.0, 0.0);
    for i in 0..cg.grid.h.n {
        for j in 0..cg.grid.z.n {
            let (r, z) = (cg.grid.h.node(i), cg.grid.z.node(j));
            let k = cg.grid.index(i, j);
            let expected = a + b * (r * r + var_r) / r + c * z;
            let err = (omega[k] - expected).abs();
            assert!(
                err <= 4.0 * std[k],
                "omega at ({r}, {z}): {} vs {expected}, std {}",
                omega[k],
                std[k]
            );
            chi2 += (err / std[k]).powi(2);
            chi2_unsmoothed += ((omega[k] - a - b * r - c * z) / std[k]).powi(2);
        }
    }
    let n = cg.grid.len() as f64;
    assert!(chi2 < 2.0 * n, "chi^2 {chi2} over {n} nodes");
    assert!(
        chi2_unsmoothed > 10.0 * n,
        "the smoothing term is not resolved: chi^2 {chi2_unsmoothed}"
    );
}

#[test]
fn a_cylindrical_stress_is_recovered_in_the_cylindrical_basis() {
    // Each grain carries sigma V with sigma constant in the (r, phi, z)
    // basis; the coarse-grained contact stress over phi is that sigma times
    // the solid fraction, to rounding.
    let cyl = [1.0, 0.5, 2.0, 0.1, 0.3, -0.2]; // rr, pp, zz, rp, rz, pz
    let mut rng = Rng(11);
    let grains: Vec<Particle> = annulus(&mut rng, 20_000, [2.0, 10.0], [0.0, 4.0])
        .into_iter()
        .map(|p| {
            let r = p[0].hypot(p[1]);
            let (cs, sn) = (p[0] / r, p[1] / r);
            let [rr, pp, zz, rp, rz, pz] = cyl;
            // Cartesian components: sigma = R^T sigma_cyl R, rows of R = (e_r, e_phi, e_z).
            let xx = cs * cs * rr - 2.0 * cs * sn * rp + sn * sn * pp;
            let yy = sn * sn * rr + 2.0 * cs * sn * rp + cs * cs * pp;
            let xy = cs * sn * (rr - pp) + (cs * cs - sn * sn) * rp;
            let xz = cs * rz - sn * pz;
            let yz = sn * rz + cs * pz;
            let mut g = grain(p, [0.0; 3], 0.9);
            g.stress_volume = [xx, yy, zz, xy, xz, yz].map(|s| s * g.volume);
            g
        })
        .collect();
    let mut cg = CoarseGrainer::new(spec(
        Geometry::Axisymmetric,
        [4.0, 8.0, 3.0],
        [1.5, 2.5, 2.0],
        Kernel::Gaussian,
        0.5,
    ))
    .unwrap();
    cg.add(
        &snapshot(
            0,
            [[-10.0, 10.0], [-10.0, 10.0], [0.0, 4.0]],
            [false; 3],
            grains,
        ),
        "cyl",
    )
    .unwrap();
    let cg = cg.finish().unwrap();
    let (phi, _) = field(&cg, Field::SolidFraction);
    for (k, want) in cyl.iter().enumerate() {
        let (s, _) = field(&cg, Field::Stress(k));
        for node in 0..cg.grid.len() {
            let got = s[node] / phi[node];
            assert!((got - want).abs() < 1e-12, "component {k}: {got} vs {want}");
        }
    }
}

#[test]
fn the_kernels_conserve_mass_and_momentum() {
    // A periodic planar box: the integral of rho (and rho v) over the cell,
    // by the trapezoid rule on a fine grid, is the grains' total.
    let mut rng = Rng(3);
    let (lx, ly) = (10.0, 3.0);
    let grains: Vec<Particle> = (0..400)
        .map(|_| {
            let p = [
                lx * (rng.unit() - 0.5),
                ly * rng.unit(),
                3.0 + 4.0 * rng.unit(),
            ];
            grain(
                p,
                [rng.normal(), 0.3 + rng.normal(), rng.normal()],
                0.8 + 0.4 * rng.unit(),
            )
        })
        .collect();
    let mass: f64 = grains.iter().map(|g| g.mass).sum();
    let momentum: f64 = grains.iter().map(|g| g.mass * g.velocity[1]).sum();
    for (kernel, width, n) in [
        (Kernel::Lucy, 1.5, 201),
        (Kernel::Gaussian, 0.5, 201),
        (Kernel::Bins, 0.0, 21),
    ] {
        let (h, z) = if kernel == Kernel::Bins {
            // Bins of width 0.5 centred on the nodes tile [-5, 5] x [0, 10].
            ([-4.75, 4.75, 20.0], [0.25, 9.75, 20.0])
        } else {
            ([-5.0, 5.0, n as f64], [0.0, 10.0, n as f64])
        };
        let mut cg = CoarseGrainer::new(spec(Geometry::Planar, h, z, kernel, width)).unwrap();
        cg.add(
            &snapshot(
                0,
                [[-5.0, 5.0], [0.0, ly], [0.0, 10.0]],
                [true, true, false],
                grains.clone(),
            ),
            "box",
        )
        .unwrap();
        let cg = cg.finish().unwrap();
        let (rho, _) = field(&cg, Field::Density);
        let (vy, _) = field(&cg, Field::Velocity(1));
        let g = cg.grid;
        let trapezoid = |i: usize, a: &Axis| {
            if kernel != Kernel::Bins && (i == 0 || i == a.n - 1) {
                0.5
            } else {
                1.0
            }
        };
        let (mut m, mut p) = (0.0, 0.0);
        for i in 0..g.h.n {
            for j in 0..g.z.n {
                let k = g.index(i, j);
                let dv = trapezoid(i, &g.h) * trapezoid(j, &g.z) * g.h.step() * g.z.step() * ly;
                m += rho[k] * dv;
                if rho[k] > 0.0 {
                    p += rho[k] * vy[k] * dv;
                }
            }
        }
        let tol = if kernel == Kernel::Bins { 1e-12 } else { 1e-4 };
        assert!(
            (m / mass - 1.0).abs() < tol,
            "{kernel:?}: mass {m} vs {mass}"
        );
        assert!(
            (p - momentum).abs() < tol * mass,
            "{kernel:?}: momentum {p} vs {momentum}"
        );
    }
}

#[test]
fn the_lammps_stress_sign_gives_compression_positive_stress() {
    // A dump row's c_sa = -P V (LAMMPS' per-atom stress under compression P).
    let text =
        "ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n1\nITEM: BOX BOUNDS pp pp fm\n-1 1\n0 1\n0 2\n\
ITEM: ATOMS id type x y z vx vy vz diameter mass c_sa[1] c_sa[2] c_sa[3] c_sa[4] c_sa[5] c_sa[6]\n\
1 1 0 0.5 1 0 0 0 1 1 -3 -2 -1 0.5 0 0\n";
    let mut r =
        shearfree::particles::DumpReader::new(text.as_bytes(), "one.dump", ColumnMap::default());
    let s = r.next_snapshot().unwrap().unwrap();
    assert_eq!(
        s.particles[0].stress_volume,
        [3.0, 2.0, 1.0, -0.5, 0.0, 0.0]
    );
    assert!(r.next_snapshot().unwrap().is_none());
}

/// The coverage of the 2-sigma time-block errors of v_y over `runs`
/// independent runs of `snapshots` snapshots; velocities AR(1) in time
/// with coefficient `corr`; grains fixed in space.
fn coverage(runs: usize, snapshots: usize, corr: f64) -> (f64, Vec<Plateau>) {
    let (v0, noise) = (0.2, 0.05);
    let (mut inside, mut total, mut plateaus) = (0, 0, Vec::new());
    let mut rng = Rng(2024);
    for run in 0..runs {
        let positions: Vec<[f64; 3]> = (0..300)
            .map(|_| [8.0 * rng.unit() - 4.0, 2.0 * rng.unit(), 4.0 * rng.unit()])
            .collect();
        let mut xi: Vec<f64> = positions.iter().map(|_| rng.normal()).collect();
        let mut cg = CoarseGrainer::new(spec(
            Geometry::Planar,
            [-3.0, 3.0, 4.0],
            [1.0, 3.0, 3.0],
            Kernel::Lucy,
            1.5,
        ))
        .unwrap();
        for t in 0..snapshots {
            for x in xi.iter_mut() {
                *x = corr * *x + (1.0 - corr * corr).sqrt() * rng.normal();
            }
            let grains = positions
                .iter()
                .zip(&xi)
                .map(|(p, x)| grain(*p, [0.0, v0 + noise * x, 0.0], 1.0))
                .collect();
            cg.add(
                &snapshot(
                    t as i64,
                    [[-4.0, 4.0], [0.0, 2.0], [0.0, 4.0]],
                    [true, true, false],
                    grains,
                ),
                "ar1",
            )
            .unwrap();
        }
        let cg = cg.finish().unwrap();
        plateaus.push(cg.blocks.unwrap().plateau);
        let (v, std) = field(&cg, Field::Velocity(1));
        // The truth: the time average's expectation, the mass-weighted v0
        // (the grains do not move, so the weights are the same each time).
        for (k, (vk, sk)) in v.iter().zip(std.unwrap()).enumerate() {
            let _ = (run, k);
            total += 1;
            if (vk - v0).abs() <= 2.0 * sk {
                inside += 1;
            }
        }
    }
    (inside as f64 / total as f64, plateaus)
}

#[test]
fn time_block_errors_cover_the_truth_for_uncorrelated_snapshots() {
    let (c, _) = coverage(60, 64, 0.0);
    assert!((0.90..=0.98).contains(&c), "2-sigma coverage {c}");
}

#[test]
fn time_block_errors_cover_the_truth_for_correlated_snapshots() {
    // Integrated correlation time (1 + 0.9) / (1 - 0.9) = 19 snapshots:
    // single snapshots as blocks would under-report the error about 4-fold;
    // the blocking analysis finds longer blocks.
    let (c, plateaus) = coverage(60, 512, 0.9);
    assert!((0.90..=0.98).contains(&c), "2-sigma coverage {c}");
    let reached = plateaus.iter().filter(|p| **p == Plateau::Reached).count();
    assert!(
        reached * 2 > plateaus.len(),
        "plateau reached in {reached} of {}",
        plateaus.len()
    );
}
