//! Per-node errors given with grid data (a coarse-graining's `v_y_std`):
//! theta's error bars propagated from them, with the correlation a
//! smoothing kernel gives neighbouring nodes, against a known zone.

use crate::common::*;
use shearfree::kernel::frame::ShearFreeFrame;
use shearfree::kernel::uncertainty::frame_std;
use shearfree::model::field::ScalarField;
use shearfree::model::foliation::LevelSet;
use shearfree::model::geometry::Geometry;
use shearfree::model::sampled::{SampledField, SampledFoliation};
use shearfree::model::table::{GridSamples, NodeErrors};
use shearfree::numerics::pspline::PSplineOptions;
use shearfree::numerics::rng::SplitMix64;

/// A planar zone bending and widening upwards, resolved by 6 to 9 grid
/// spacings.
#[derive(Clone, Copy)]
struct Zone;
impl ScalarField for Zone {
    fn value<D: shearfree::ad::DualF64>(&self, x: D, z: D) -> D {
        let centre = z * z * 0.5;
        let w = z * 0.1 + 0.15;
        (((x - centre) / w).tanh() + 1.0) * 0.5
    }
}

const H: [f64; 2] = [-0.5, 0.7];
const Z: [f64; 2] = [0.0, 0.6];
const STEP: f64 = 0.025;

/// Lucy's kernel of radius c.
fn lucy(r: f64, c: f64) -> f64 {
    let q = r / c;
    if q >= 1.0 {
        0.0
    } else {
        (1.0 + 3.0 * q) * (1.0 - q).powi(3)
    }
}

/// The zone on the grid with noise of std `sigma(x, z)` correlated as a
/// Lucy kernel of radius `c` correlates it (white noise on a lattice of
/// half the grid's spacing, smoothed by the kernel), and the kernel's
/// correlation length sqrt(A / pi), A = (sum W)^2 / sum W^2 times the
/// lattice's cell.
fn correlated_samples(
    sigma: impl Fn(f64, f64) -> f64,
    c: f64,
    seed: u64,
) -> (GridSamples, NodeErrors, f64) {
    let n = |r: [f64; 2]| ((r[1] - r[0]) / STEP).round() as usize + 1;
    let (nh, nz) = (n(H), n(Z));
    let hs: Vec<f64> = (0..nh).map(|i| H[0] + STEP * i as f64).collect();
    let zs: Vec<f64> = (0..nz).map(|j| Z[0] + STEP * j as f64).collect();
    let fine = STEP / 2.0;
    let reach = (c / fine).ceil() as i64;
    let (mh, mz) = (2 * nh as i64 + 2 * reach, 2 * nz as i64 + 2 * reach);
    let mut rng = SplitMix64(seed);
    let white: Vec<f64> = (0..mh * mz).map(|_| rng.normal()).collect();
    let mut weights = Vec::new();
    for a in -reach..=reach {
        for b in -reach..=reach {
            let w = lucy(fine * (a as f64).hypot(b as f64), c);
            if w > 0.0 {
                weights.push((a, b, w));
            }
        }
    }
    let norm = weights.iter().map(|w| w.2 * w.2).sum::<f64>().sqrt();
    let sum = weights.iter().map(|w| w.2).sum::<f64>();
    let length = (sum * sum / (norm * norm) * fine * fine / std::f64::consts::PI).sqrt();
    let (mut omega, mut std) = (vec![], vec![]);
    for (i, &x) in hs.iter().enumerate() {
        for (j, &z) in zs.iter().enumerate() {
            let (u, v) = (2 * i as i64 + reach, 2 * j as i64 + reach);
            let e: f64 = weights
                .iter()
                .map(|&(a, b, w)| w * white[((u + a) * mz + v + b) as usize])
                .sum::<f64>()
                / norm;
            let s = sigma(x, z);
            omega.push(Zone.value(x, z) + s * e);
            std.push(s);
        }
    }
    let samples = GridSamples {
        geometry: Geometry::Planar,
        h: hs.clone(),
        z: zs.clone(),
        omega,
        source: "v_y".into(),
    };
    let errors = NodeErrors {
        column: "v_y_std".into(),
        h: hs,
        z: zs,
        std,
        correlation_length: Some(length),
    };
    (samples, errors, length)
}

/// 2-sigma coverage of theta and the median theta std over the interior
/// points where the zone's omega is within 0.1..0.9.
fn theta_coverage(fol: &SampledFoliation) -> (usize, usize, f64) {
    let exact = LevelSet(&Zone);
    let (mut covered, mut values, mut stds) = (0, 0, vec![]);
    for i in 0..30 {
        for j in 0..30 {
            let x = H[0] + (H[1] - H[0]) * (i as f64 + 0.5) / 30.0;
            let z = Z[0] + (Z[1] - Z[0]) * (j as f64 + 0.5) / 30.0;
            if !(0.1..=0.9).contains(&Zone.value(x, z)) {
                continue;
            }
            let (Ok(a), Ok(b), Ok(sd)) = (
                ShearFreeFrame::at(Geometry::Planar, fol, x, z),
                ShearFreeFrame::at(Geometry::Planar, &exact, x, z),
                frame_std(fol, x, z),
            ) else {
                continue;
            };
            values += 1;
            covered += usize::from((a.theta - b.theta).abs() <= 2.0 * sd.theta);
            stds.push(sd.theta);
        }
    }
    stds.sort_by(f64::total_cmp);
    (covered, values, stds[stds.len() / 2])
}

/// Kernel-correlated noise (Lucy, radius 3 grid spacings: about 11 nodes
/// per independent value), 2 % of the field's range, larger in the zone's
/// lower half: with the given errors and their correlation length theta's
/// 2-sigma bands cover the truth at 90-98 % over the draws; the fit's own
/// noise estimate, which takes the correlated noise for signal, covers far
/// less, and so do the given errors taken as independent.
#[test]
fn given_correlated_errors_make_theta_bands_cover_the_truth() {
    let sigma = |_: f64, z: f64| 0.004 * (1.5 - z);
    let opt = PSplineOptions::default();
    let (mut given, mut own, mut independent) = ([0, 0], [0, 0], [0, 0]);
    for seed in 0..8 {
        let (s, e, length) = correlated_samples(sigma, 3.0 * STEP, 100 + seed);
        assert!((length / (3.0 * STEP) - (21.0f64 / 55.0).sqrt()).abs() < 0.02);
        let fit = SampledField::fit(&s, &opt).unwrap();
        let (c, n, _) = theta_coverage(&SampledFoliation::new(fit));
        own = [own[0] + c, own[1] + n];
        let with = SampledField::fit_with_errors(&s, &e, &opt).unwrap();
        let (c, n, _) = theta_coverage(&SampledFoliation::new(with));
        given = [given[0] + c, given[1] + n];
        let alone = NodeErrors {
            correlation_length: None,
            ..e
        };
        let alone = SampledField::fit_with_errors(&s, &alone, &opt).unwrap();
        let (c, n, _) = theta_coverage(&SampledFoliation::new(alone));
        independent = [independent[0] + c, independent[1] + n];
    }
    let rate = |c: [usize; 2]| c[0] as f64 / c[1] as f64;
    eprintln!(
        "theta 2-sigma coverage: given {:.3} ({} values), independent {:.3} ({}), own estimate {:.3} ({})",
        rate(given),
        given[1],
        rate(independent),
        independent[1],
        rate(own),
        own[1]
    );
    assert!((0.90..=0.98).contains(&rate(given)), "{}", rate(given));
    assert!(rate(own) < 0.5, "{}", rate(own));
    assert!(rate(independent) < 0.85, "{}", rate(independent));
}

/// The erfc zone of `data_cli` on r = 0.6..1.2, z = 0..0.6 (spacing 0.02)
/// with 1 % noise, its `omega_std` column and a header comment declaring
/// `length` as the correlation length; `bad_line` (a data line number)
/// gets omega_std = 0.
fn zone_file(test: &str, length: Option<f64>, bad_line: Option<usize>) -> std::path::PathBuf {
    let mut rng = SplitMix64(5);
    let mut s = String::new();
    if let Some(l) = length {
        s.push_str(&format!("# correlation_length: {l}\n"));
    }
    s.push_str("r,z,omega,omega_std\n");
    for i in 0..=30 {
        for j in 0..=30 {
            let (r, z) = (0.6 + 0.02 * i as f64, 0.02 * j as f64);
            let w = 0.5 * libm::erfc((r - (1.0 - z.powf(2.5))) / (0.05 + 0.05 * z));
            let line = s.lines().count() + 1;
            let std = if bad_line == Some(line) { 0.0 } else { 0.01 };
            s.push_str(&format!("{r},{z},{},{std}\n", w + 0.01 * rng.normal()));
        }
    }
    let dir = std::env::temp_dir().join(format!("shearfree-{}-{test}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("zone.csv");
    std::fs::write(&p, s).unwrap();
    p
}

/// `fit`, `check` and `measure`'s common path take a file's `omega_std`
/// column and its declared correlation length, say so, report them in the
/// JSON, let `--correlation-length` override the file, and reject an error
/// that is not positive with its line (exit 2).
#[test]
fn the_command_line_takes_a_files_per_node_errors() {
    let f = zone_file("node-errors", Some(0.03), None);
    let path = f.to_str().unwrap();
    let o = run(&["fit", "--data", path, "--json"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(0), "{err}");
    assert!(
        err.contains("propagated from the file's per-node errors omega_std"),
        "{err}"
    );
    let v = json(&o);
    let s = &v["summary"];
    assert!(
        (s["given_noise_rms"].as_f64().unwrap() - 0.01).abs() < 1e-12,
        "{s}"
    );
    assert_eq!(s["given_noise_correlation_length"].as_f64(), Some(0.03));
    let o = run(&["fit", "--data", path, "--json", "--correlation-length", "0"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("taken as independent"), "{err}");
    assert_eq!(
        json(&o)["summary"]["given_noise_correlation_length"].as_f64(),
        Some(0.0)
    );
    // Independent errors of the size of the noise: theta's bars from the
    // file and from the fit's own estimate agree within a fifth.
    let theta_std = |extra: &[&str]| {
        let mut a = vec!["check", "--at", "0.9,0.3", "--json"];
        a.extend_from_slice(extra);
        run_ok_json(&a)["points"][0]["uncertainty"]["theta"]
            .as_f64()
            .unwrap()
    };
    let plain = zone_file("node-errors-plain", None, None);
    let own = theta_std(&[
        "--data",
        plain.to_str().unwrap(),
        "--correlation-length",
        "0",
    ]);
    let given = theta_std(&["--data", path, "--correlation-length", "0"]);
    assert!((given / own - 1.0).abs() < 0.2, "{given} against {own}");
    let o = run(&["fit", "--data", path, "--correlation-length", "-1"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("correlation length"), "{err}");
    let o = run(&["measure", "--data", path, "--correlation-length", "-1"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("correlation length"));
    // Scattered samples do not take the column, and say so.
    let mut rng = SplitMix64(8);
    let mut text = "r,z,omega,omega_std\n".to_string();
    for _ in 0..900 {
        let (r, z) = (rng.uniform(0.6, 1.2), rng.uniform(0.0, 0.6));
        let w = 0.5 * libm::erfc((r - (1.0 - z.powf(2.5))) / (0.05 + 0.05 * z));
        text.push_str(&format!("{r},{z},{},0.01\n", w + 0.01 * rng.normal()));
    }
    let scattered = f.with_file_name("scattered.csv");
    std::fs::write(&scattered, text).unwrap();
    let o = run(&["fit", "--data", scattered.to_str().unwrap(), "--json"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("are not used: the samples are scattered"),
        "{err}"
    );
    assert!(json(&o)["summary"]["given_noise_rms"].is_null());
    let bad = zone_file("node-errors-bad", None, Some(40));
    let o = run(&["fit", "--data", bad.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("`omega_std` is missing, infinite or not positive") && err.contains("40"),
        "{err}"
    );
}
