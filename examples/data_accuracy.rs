//! Accuracy of frames from sampled data against the exact foliation, over
//! grid spacing and noise, for two synthetic zones (docs/data.md):
//! erfc: omega = 1/2 erfc((r - (1 - z^2.5)) / (0.05 + 0.05 z)), axisymmetric,
//!       r in [0.6, 1.2], z in [0, 0.6];
//! tanh: omega = (1 + tanh((x - z^2/2) / (0.06 + 0.1 z))) / 2, planar,
//!       x in [-0.4, 0.6], z in [0, 0.6].
//! Errors are taken over a 40 x 40 interior lattice where 0.1 <= omega <= 0.9
//! and the frame is defined; kappa errors relative to max(1, |kappa|);
//! "2-sigma" is the fraction of (theta, kappa1, kappa3) values whose error is
//! within twice the reported standard deviation. Noise: Gaussian, seed 7.
//! The erfc model (`studies::fenistein`, `--data-model erfc`) is the second
//! model: exact in shape for the erfc zone, a shape mismatch for the tanh one.
//! The peer is what a user without a smoother would write: bicubic
//! Catmull-Rom interpolation of the samples (C1; its second derivatives,
//! which the curvatures need, jump between cells), differentiated by the
//! same AD.
//!
//! Run: `cargo run --release --example data_accuracy [-- --svg chart.svg]`;
//! with `--svg`, also the chart of docs/data.md: the median kappa1 error
//! against the grid spacing for each zone and noise level, the P-spline
//! against the Catmull-Rom peer.

use shearfree::ad::special::{erfc, powf};
use shearfree::ad::DualF64;
use shearfree::kernel::frame::ShearFreeFrame;
use shearfree::kernel::uncertainty::frame_std;
use shearfree::model::field::ScalarField;
use shearfree::model::foliation::LevelSet;
use shearfree::model::geometry::Geometry;
use shearfree::model::sampled::{SampledField, SampledFoliation};
use shearfree::model::table::GridSamples;
use shearfree::numerics::pspline::PSplineOptions;
use shearfree::numerics::rng::SplitMix64;
use std::time::Instant;

struct Erfc;
impl ScalarField for Erfc {
    fn value<D: DualF64>(&self, r: D, z: D) -> D {
        erfc((r - (-powf(z, 2.5) + 1.0)) / (z * 0.05 + 0.05)) * 0.5
    }
}
struct Tanh;
impl ScalarField for Tanh {
    fn value<D: DualF64>(&self, x: D, z: D) -> D {
        (((x - z * z * 0.5) / (z * 0.1 + 0.06)).tanh() + 1.0) * 0.5
    }
}

/// Bicubic Catmull-Rom interpolation on a uniform grid, generic over the
/// dual types (the naive peer).
struct CatmullRom<'a> {
    s: &'a GridSamples,
    step: f64,
}

impl ScalarField for CatmullRom<'_> {
    fn value<D: DualF64>(&self, h: D, z: D) -> D {
        let (nh, nz) = (self.s.h.len(), self.s.z.len());
        let th = (h - self.s.h[0]) / self.step;
        let tz = (z - self.s.z[0]) / self.step;
        let i = (th.re().floor() as isize).clamp(1, nh as isize - 3) as usize;
        let j = (tz.re().floor() as isize).clamp(1, nz as isize - 3) as usize;
        let (u, v) = (th - i as f64, tz - j as f64);
        // Catmull-Rom weights for p[-1], p[0], p[1], p[2] at local t.
        let w = |t: D| {
            let (t2, t3) = (t * t, t * t * t);
            [
                (-t3 + t2 * 2.0 - t) * 0.5,
                (t3 * 3.0 - t2 * 5.0 + 2.0) * 0.5,
                (-t3 * 3.0 + t2 * 4.0 + t) * 0.5,
                (t3 - t2) * 0.5,
            ]
        };
        let (wu, wv) = (w(u), w(v));
        let mut acc = D::zero();
        for (a, wa) in wu.iter().enumerate() {
            for (b, wb) in wv.iter().enumerate() {
                acc += *wa * *wb * self.s.at(i + a - 1, j + b - 1);
            }
        }
        acc
    }
}

fn wrap(d: f64) -> f64 {
    (d + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI
}

/// One cell of the study, for the chart: (zone, step, noise, median kappa1
/// error of the P-spline, of the Catmull-Rom peer, of the erfc model).
type Row = (&'static str, f64, f64, f64, f64, f64);

fn study<F: ScalarField>(
    name: &'static str,
    f: &F,
    g: Geometry,
    h: [f64; 2],
    z: [f64; 2],
    rows: &mut Vec<Row>,
) {
    for step in [0.005, 0.01, 0.02, 0.05] {
        for noise in [0.0, 0.005, 0.02] {
            let nh = ((h[1] - h[0]) / step).round() as usize + 1;
            let nz = ((z[1] - z[0]) / step).round() as usize + 1;
            let hs: Vec<f64> = (0..nh).map(|i| h[0] + step * i as f64).collect();
            let zs: Vec<f64> = (0..nz).map(|j| z[0] + step * j as f64).collect();
            let mut rng = SplitMix64(7);
            let mut omega = Vec::new();
            for &a in &hs {
                for &b in &zs {
                    omega.push(f.value(a, b) + noise * rng.normal());
                }
            }
            let s = GridSamples {
                geometry: g,
                h: hs,
                z: zs,
                omega,
                source: name.into(),
            };
            let t0 = Instant::now();
            let field = match SampledField::fit(&s, &PSplineOptions::default()) {
                Ok(f) => f,
                Err(e) => {
                    println!("{name:5} {step:6} {noise:6}  fit failed: {e}");
                    continue;
                }
            };
            let fit_ms = t0.elapsed().as_secs_f64() * 1e3;
            let fol = SampledFoliation::new(field);
            let ex = LevelSet(f);
            let peer = LevelSet(CatmullRom { s: &s, step });
            // The erfc model (Fenistein's procedure) as an analytic foliation.
            let erfc_fol = shearfree::studies::fenistein::erfc_model(&s)
                .ok()
                .and_then(|m| {
                    shearfree::expr::Expr::parse(
                        &m.omega,
                        &g.coordinate_names(),
                        &Default::default(),
                    )
                    .ok()
                    .map(LevelSet)
                });
            let (mut qt, mut q1) = (vec![], vec![]);
            let (mut pt, mut p1) = (vec![], vec![]);
            let (mut et, mut e1, mut e3, mut n, mut cov, mut vals) =
                (vec![], vec![], vec![], 0, 0, 0);
            let mut masked = 0;
            let t1 = Instant::now();
            for i in 0..40 {
                for j in 0..40 {
                    let p = [
                        h[0] + (h[1] - h[0]) * (i as f64 + 0.5) / 40.0,
                        z[0] + (z[1] - z[0]) * (j as f64 + 0.5) / 40.0,
                    ];
                    let w = f.value(p[0], p[1]);
                    if !(0.1..=0.9).contains(&w) {
                        continue;
                    }
                    n += 1;
                    let (Ok(a), Ok(b), Ok(sd)) = (
                        ShearFreeFrame::at(g, &fol, p[0], p[1]),
                        ShearFreeFrame::at(g, &ex, p[0], p[1]),
                        frame_std(&fol, p[0], p[1]),
                    ) else {
                        masked += 1;
                        continue;
                    };
                    let d = [
                        wrap(a.theta - b.theta).abs(),
                        (a.kappa1 - b.kappa1).abs(),
                        (a.kappa3 - b.kappa3).abs(),
                    ];
                    if let Some(Ok(c)) = erfc_fol
                        .as_ref()
                        .map(|f| ShearFreeFrame::at(g, f, p[0], p[1]))
                    {
                        qt.push(wrap(c.theta - b.theta).abs());
                        q1.push((c.kappa1 - b.kappa1).abs() / b.kappa1.abs().max(1.0));
                    }
                    if let Ok(c) = ShearFreeFrame::at(g, &peer, p[0], p[1]) {
                        pt.push(wrap(c.theta - b.theta).abs());
                        p1.push((c.kappa1 - b.kappa1).abs() / b.kappa1.abs().max(1.0));
                    }
                    et.push(d[0]);
                    e1.push(d[1] / b.kappa1.abs().max(1.0));
                    e3.push(d[2] / b.kappa3.abs().max(1.0));
                    for (d, s) in d.iter().zip([sd.theta, sd.kappa1, sd.kappa3]) {
                        vals += 1;
                        cov += usize::from(*d <= 2.0 * s);
                    }
                }
            }
            let eval_us = t1.elapsed().as_secs_f64() * 1e6 / (n.max(1) as f64);
            let stat = |v: &mut Vec<f64>| {
                v.sort_by(f64::total_cmp);
                if v.is_empty() {
                    (f64::NAN, f64::NAN)
                } else {
                    (v[v.len() / 2], v[v.len() - 1])
                }
            };
            let ((mt, xt), (m1, x1), (m3, x3)) = (stat(&mut et), stat(&mut e1), stat(&mut e3));
            let ((_, pxt), (pm1, px1)) = (stat(&mut pt), stat(&mut p1));
            let ((_, qxt), (qm1, qx1)) = (stat(&mut qt), stat(&mut q1));
            rows.push((name, step, noise, m1, pm1, qm1));
            println!(
                "{name:5} {step:6} {noise:6} {:5}/{n:<4} {mt:9.1e} {xt:9.1e} {m1:9.1e} {x1:9.1e} {m3:9.1e} {x3:9.1e} {:6.1}% {fit_ms:8.1} {eval_us:8.1} | {pxt:9.1e} {pm1:9.1e} {px1:9.1e} | {qxt:9.1e} {qm1:9.1e} {qx1:9.1e}",
                n - masked,
                100.0 * cov as f64 / vals.max(1) as f64
            );
        }
    }
}

fn chart(rows: &[Row], path: &str) -> Result<(), Box<dyn std::error::Error>> {
    use plotters::prelude::*;
    let root = SVGBackend::new(path, (1100, 480)).into_drawing_area();
    root.fill(&WHITE)?;
    let (left, right) = root.split_horizontally(550);
    for (zone, area) in [("erfc", &left), ("tanh", &right)] {
        let mut ch = ChartBuilder::on(area)
            .caption(
                format!("{zone} zone: median |kappa1 error| / max(1, |kappa1|)"),
                ("sans-serif", 16),
            )
            .margin(12)
            .x_label_area_size(45)
            .y_label_area_size(60)
            .build_cartesian_2d(
                (0.004f64..0.06f64).log_scale(),
                (1e-5f64..10f64).log_scale(),
            )?;
        ch.configure_mesh()
            .x_desc("grid spacing")
            .y_desc("median relative kappa1 error")
            .label_style(("sans-serif", 14))
            .draw()?;
        let colours = [BLUE, RGBColor(0, 140, 60), RED];
        for (k, noise) in [0.0, 0.005, 0.02].into_iter().enumerate() {
            let c = colours[k];
            let pick = |which: usize| -> Vec<(f64, f64)> {
                rows.iter()
                    .filter(|r| r.0 == zone && r.2 == noise)
                    .map(|r| (r.1, [r.3, r.4, r.5][which]))
                    .filter(|p| p.1.is_finite() && p.1 > 0.0)
                    .map(|(x, y)| (x, y.clamp(1e-5, 10.0)))
                    .collect()
            };
            let label = format!("noise {}%", noise * 100.0);
            ch.draw_series(LineSeries::new(pick(0), c.stroke_width(2)))?
                .label(format!("P-spline, {label}"))
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2))
                });
            ch.draw_series(pick(0).into_iter().map(|p| Circle::new(p, 4, c.filled())))?;
            ch.draw_series(DashedLineSeries::new(pick(1), 6, 4, c.stroke_width(1)))?
                .label(format!("Catmull-Rom, {label}"))
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(1))
                });
            ch.draw_series(
                pick(1)
                    .into_iter()
                    .map(|p| Cross::new(p, 4, c.stroke_width(1))),
            )?;
            ch.draw_series(LineSeries::new(pick(2), c.mix(0.6).stroke_width(1)))?
                .label(format!("erfc model, {label}"))
                .legend(move |(x, y)| TriangleMarker::new((x + 10, y), 5, c.filled()));
            ch.draw_series(
                pick(2)
                    .into_iter()
                    .map(|p| TriangleMarker::new(p, 5, c.filled())),
            )?;
        }
        ch.configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(("sans-serif", 12))
            .position(SeriesLabelPosition::LowerRight)
            .draw()?;
    }
    root.present()?;
    Ok(())
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let svg = args
        .iter()
        .position(|a| a == "--svg")
        .and_then(|i| args.get(i + 1));
    let mut rows = Vec::new();
    println!("zone  step   noise  defined    theta med   max     kappa1 med  max     kappa3 med  max     2-sigma  fit ms  us/point | Catmull-Rom: theta max  kappa1 med  max | erfc model: theta max  kappa1 med  max");
    study(
        "erfc",
        &Erfc,
        Geometry::Axisymmetric,
        [0.6, 1.2],
        [0.0, 0.6],
        &mut rows,
    );
    study(
        "tanh",
        &Tanh,
        Geometry::Planar,
        [-0.4, 0.6],
        [0.0, 0.6],
        &mut rows,
    );
    if let Some(path) = svg {
        chart(&rows, path)?;
        eprintln!("wrote {path}");
    }
    Ok(())
}
