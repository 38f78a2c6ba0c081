use super::*;

/// One NaN component is not hidden by f64::max in the scale (pinned: the
/// NaN tests through formulas put NaN in both components, and a mutant
/// of the guard went unnoticed, docs/reliability.md).
#[test]
fn gradient_scale_rejects_one_nan_component_and_scales_exactly() {
    for (gh, gz) in [(f64::NAN, 1.0), (1.0, f64::NAN), (f64::INFINITY, 1.0)] {
        assert!(
            matches!(
                gradient_scale(gh, gz),
                Err(Undefined::NonFinite { what: "grad omega" })
            ),
            "({gh}, {gz})"
        );
    }
    assert!(matches!(
        gradient_scale(0.0, 0.0),
        Err(Undefined::DegenerateGradient)
    ));
    assert!(matches!(
        gradient_scale(1e-300, 0.0),
        Err(Undefined::GradientUnderflow { .. })
    ));
    // A power of two that brings the larger component into [1, 2).
    for (gh, gz) in [(3.0e-7, -1.0e-9), (-5.0e8, 2.0), (1.0, 0.5)] {
        let k = gradient_scale(gh, gz).unwrap();
        let m = (gh * k).abs().max((gz * k).abs());
        assert!((1.0..2.0).contains(&m), "{gh} {gz}: {k} gives {m}");
        assert_eq!(k.log2().fract(), 0.0);
    }
}

/// The level set's Cartesian theta (one flat second-order evaluation in
/// (X, Y, Z)) is the trait's default (first-order duals in (X, Y, Z)
/// nested in omega's gradient) to rounding, in both scenes, at any
/// azimuth, for compiled fields and formulas; its reasons too.
#[test]
fn the_flat_cartesian_theta_of_a_level_set_is_the_nested_one() {
    let nested = |f: &dyn Fn(Jet3, Jet3) -> Result<Jet3, Undefined>, g: Geometry, x| {
        let x = seed3(x);
        f(g.horizontal_at(x), x[2])
    };
    let parse = |s: &str| Expr::parse(s, &["r", "z"], &crate::expr::Params::default()).unwrap();
    let demo = parse("0.5*erfc((r - 1 + z^2.5)/(0.08*((z + 0.02)/0.6)^0.4))");
    let compiled = LevelSet(crate::scalar_field!(|x, z| (x * z).sin() + z * z * x.exp()));
    // The formula as the CLI differentiates it: through erfc's argument.
    let formula = LevelSet(demo.level_core().unwrap());
    let mut compared = 0;
    for g in [Geometry::Axisymmetric, Geometry::Planar] {
        for (h, z) in [(0.9, 0.3), (1.05, 0.1), (0.6, 0.45)] {
            for phi in [0.0, 0.7, 2.9, -1.3] {
                let x = g.embed(h, z, phi);
                let pairs = [
                    (
                        compiled.theta_cartesian(g, x).unwrap(),
                        nested(&|a, b| compiled.theta(a, b), g, x).unwrap(),
                    ),
                    (
                        formula.theta_cartesian(g, x).unwrap(),
                        nested(&|a, b| formula.theta(a, b), g, x).unwrap(),
                    ),
                ];
                for (flat, reference) in pairs {
                    let (fe, re) = (
                        flat.eps.unwrap_generic(Const::<3>, U1),
                        reference.eps.unwrap_generic(Const::<3>, U1),
                    );
                    assert!((flat.re - reference.re).abs() <= 4e-16 * (1.0 + reference.re.abs()));
                    let scale = re.abs().max();
                    assert!(scale > 0.0);
                    for j in 0..3 {
                        assert!(
                            (fe[j] - re[j]).abs() <= 1e-14 * scale,
                            "{g:?} ({h}, {z}) phi {phi}: d{j} {} vs {}",
                            fe[j],
                            re[j]
                        );
                    }
                    compared += 1;
                }
            }
        }
    }
    assert_eq!(compared, 2 * 3 * 4 * 2);
    // Undefined where omega is, with the reason.
    let bad = LevelSet(parse("ln(r - 1)"));
    assert!(matches!(
        bad.theta_cartesian(Geometry::Axisymmetric, [0.5, 0.0, 0.3]),
        Err(Undefined::NonFinite { what: "omega" })
    ));
    let flat = LevelSet(crate::scalar_field!(|x, z| x * 0.0 + z * 0.0 + 1.0));
    assert!(matches!(
        flat.theta_cartesian(Geometry::Planar, [0.5, 0.0, 0.3]),
        Err(Undefined::FlatOrUnderflow { .. })
    ));
    let saddle = LevelSet(crate::scalar_field!(|x, z| x * x - z * z));
    assert!(matches!(
        saddle.theta_cartesian(Geometry::Planar, [0.0, 0.4, 0.0]),
        Err(Undefined::DegenerateGradient)
    ));
}

#[test]
fn reversing_the_orientation_turns_theta_by_pi_and_flips_the_curvatures() {
    let f = LevelSet(crate::scalar_field!(|x, z| x + z * z * 0.3));
    let (o, found) = Oriented::auto(f.clone(), &[[0.1, 0.2], [0.3, 0.4], [0.5, 0.1]]);
    assert!(found.flip && found.defined == 3 && found.backwards_after == 0);
    for p in [[0.1, 0.2], [0.3, -0.4]] {
        let a = f.theta_jet(p[0], p[1]).unwrap();
        let b = o.theta_jet(p[0], p[1]).unwrap();
        let d = (b.re - a.re).abs();
        assert!((d - std::f64::consts::PI).abs() < 1e-15, "{d}");
        assert!(b.re.abs() <= std::f64::consts::FRAC_PI_2 + 1e-15);
        assert_eq!(crate::ad::jet::grad2(a), crate::ad::jet::grad2(b));
        let t: f64 = o.theta(p[0], p[1]).unwrap();
        assert_eq!(t, b.re);
    }
    // Already oriented: nothing changes.
    let g = LevelSet(crate::scalar_field!(|x, z| -x + z * z * 0.3));
    let (o, found) = Oriented::auto(g, &[[0.1, 0.2]]);
    assert!(!found.flip && !o.flip);
}

/// A level set's (sin theta, cos theta) come from its unit normal, the
/// same bits per point and in the batch, flipped or not, within 4 eps of
/// the sine and cosine of theta in every direction (a ring of normals
/// around a centre, the four axis directions exactly among them); an
/// angle field keeps `vmath::sin_cos` of its theta in both forms.
#[test]
fn level_sets_take_sin_cos_from_the_normal_in_the_batch_and_per_point_alike() {
    let ring = crate::scalar_field!(|x, z| {
        let (dx, dz) = (x - 1.0, z - 0.5);
        dx * dx + dz * dz * 1.7 + dx * dz * 0.2
    });
    let mut pts: Vec<[f64; 2]> = (0..400)
        .map(|i| {
            let a = std::f64::consts::TAU * i as f64 / 400.0;
            [1.0 + 0.3 * a.cos(), 0.5 + 0.3 * a.sin()]
        })
        .collect();
    pts.extend([[1.3, 0.5], [0.7, 0.5], [1.0, 0.8], [1.0, 0.2], [1.0, 0.5]]);
    fn check<F: Foliation>(fol: &F, pts: &[[f64; 2]], normal: bool, undefined: usize) {
        let n = pts.len();
        let mut out = vec![Err(Undefined::DegenerateGradient); n];
        let (mut sin, mut cos) = (vec![0.0; n], vec![0.0; n]);
        fol.theta_sin_cos_into(pts, &mut out, &mut sin, &mut cos);
        let mut defined = 0;
        for (i, p) in pts.iter().enumerate() {
            let Ok((t, (s, c))) = fol.theta_jet_sin_cos(p[0], p[1]) else {
                assert!(out[i].is_err(), "{p:?}");
                continue;
            };
            defined += 1;
            // The jets are theta_jet's, in both forms.
            assert!(out[i] == Ok(t), "{p:?}");
            assert!(fol.theta_jet(p[0], p[1]) == Ok(t), "{p:?}");
            let bits = (sin[i].to_bits(), cos[i].to_bits());
            assert_eq!(bits, (s.to_bits(), c.to_bits()), "{p:?}");
            let (es, ec) = t.re.sin_cos();
            assert!((s - es).abs() <= 4.0 * f64::EPSILON, "{p:?}: {s} {es}");
            assert!((c - ec).abs() <= 4.0 * f64::EPSILON, "{p:?}: {c} {ec}");
            assert!(s.abs() <= 1.0 && c.abs() <= 1.0);
            if !normal {
                assert_eq!((s, c), vmath::sin_cos(t.re), "{p:?}");
            }
        }
        assert_eq!(defined, n - undefined);
    }
    for flip in [false, true] {
        // The centre, where the normal vanishes, is the one undefined point.
        let fol = Oriented {
            inner: LevelSet(ring),
            flip,
        };
        check(&fol, &pts, true, 1);
    }
    // Where the normal is along an axis, sin and cos are exactly 0 and +-1.
    let fol = LevelSet(crate::scalar_field!(|x, z| {
        let (dx, dz) = (x - 1.0, z - 0.5);
        dx * dx + dz * dz * 1.7
    }));
    let (_, sc) = fol.theta_jet_sin_cos(1.3, 0.5).unwrap();
    assert_eq!(sc, (0.0, -1.0));
    let (_, sc) = fol.theta_jet_sin_cos(1.0, 0.8).unwrap();
    assert_eq!(sc, (1.0, 0.0));
    let angle = AngleField(crate::scalar_field!(|x, z| x * 2.0 - z * 3.0));
    check(&angle, &pts, false, 0);
}
