//! Unger's whole picture (issue 16): the dome branch, the selection by
//! torque, and the transition height.

use shearfree::studies::dome::{self, Branch};
use shearfree::studies::unger::{self, UngerOptions};

/// eq:26 evaluated on a polyline [[z, r], ...] by the trapezoid rule in arclength.
fn functional(curve: &[[f64; 2]], height: f64) -> f64 {
    curve
        .windows(2)
        .map(|w| {
            let ([z0, r0], [z1, r1]) = (w[0], w[1]);
            let ds = ((z1 - z0).powi(2) + (r1 - r0).powi(2)).sqrt();
            0.5 * ds * ((height - z0) * r0 * r0 + (height - z1) * r1 * r1)
        })
        .sum()
}

#[test]
fn the_dome_closes_on_the_axis_reaches_the_slit_and_its_torque_is_the_functional() {
    let opt = UngerOptions {
        samples: 4001,
        ..UngerOptions::default()
    };
    // From H/Rs of about 1.1 the dome is flat enough to reach the bottom
    // before it has turned down by `dome::SWITCH`.
    for h in [0.73, 0.8, 1.0, 1.5, 3.0] {
        let d = dome::solve(h, 1.0, &opt).unwrap();
        let first = d.curve[0];
        let last = *d.curve.last().unwrap();
        assert_eq!(first, [d.apex_height, 0.0]);
        assert!(d.apex_height > 0.0 && d.apex_height < h);
        assert_eq!(last[0], 0.0);
        assert!((last[1] - 1.0).abs() < 1e-9, "r(0) = {}", last[1]);
        // Leaving the apex horizontally: z changes to second order in r.
        let near = d.curve.iter().find(|p| p[1] > 0.01).unwrap();
        assert!(
            (d.apex_height - near[0]).abs() < near[1] * near[1],
            "{near:?}"
        );
        let f = functional(&d.curve, h);
        assert!(
            (f - d.torque).abs() <= 2e-5 * d.torque,
            "H = {h}: {f} vs {}",
            d.torque
        );
    }
}

#[test]
fn the_torque_selects_the_open_band_below_the_transition_and_the_dome_above() {
    let opt = UngerOptions::default();
    let t = dome::transition(1.0, &opt).unwrap();
    let h = t.transition_height;
    // Independent solutions of eq:26 put the switch at H/Rs ~ 0.726-0.727 with
    // the apex near 0.37 Rs.
    assert!((0.724..0.728).contains(&h), "{h}");
    assert!((0.36..0.38).contains(&t.apex_height_at_transition), "{t:?}");
    assert!((t.open_limit - 0.7426792).abs() < 1e-6, "{t:?}");
    assert!(h < t.open_limit);
    for (dh, want) in [
        (-2e-3, Branch::Open),
        (-1e-5, Branch::Open),
        (1e-5, Branch::Dome),
        (5e-3, Branch::Dome),
    ] {
        let s = dome::select(h + dh, 1.0, &opt).unwrap();
        assert_eq!(s.branch, want, "H = {}", h + dh);
        // Both exist between the transition and the open limit.
        assert!(s.open.is_some() && s.dome.is_some());
    }
    let s = dome::select(0.74, 1.0, &opt).unwrap();
    assert!(s.dome.as_ref().unwrap().torque < s.open.as_ref().unwrap().torque);
    // Above the limit only the dome; well below, only the open band.
    let above = dome::select(0.8, 1.0, &opt).unwrap();
    assert!(above.open.is_none() && above.branch == Branch::Dome);
    let below = dome::select(0.5, 1.0, &opt).unwrap();
    assert!(below.dome.is_none() && below.branch == Branch::Open);
}

#[test]
fn the_transition_converges_under_refinement_and_scales_with_rs() {
    let at = |tol: f64, s0: f64| {
        let opt = UngerOptions {
            tol,
            series_start: s0,
            ..UngerOptions::default()
        };
        dome::transition(1.0, &opt).unwrap()
    };
    let coarse = at(1e-9, 1e-4);
    let fine = at(1e-12, 1e-5);
    assert!(
        (coarse.transition_height - fine.transition_height).abs() < 1e-6,
        "{coarse:?} {fine:?}"
    );
    assert!((coarse.apex_height_at_transition - fine.apex_height_at_transition).abs() < 1e-6);
    // Lengths scale with Rs.
    let opt = UngerOptions::default();
    let t2 = dome::transition(2.0, &opt).unwrap();
    assert!(
        (t2.transition_height / 2.0 - fine.transition_height).abs() < 1e-6,
        "{t2:?}"
    );
}

#[test]
fn the_open_branch_is_unchanged() {
    let opt = UngerOptions::default();
    for (h, rc) in [(0.1, 0.994975), (0.5, 0.854084), (0.7, 0.614413)] {
        let s = dome::select(h, 1.0, &opt).unwrap();
        assert_eq!(s.branch, Branch::Open);
        let got = s.open.unwrap().rc;
        assert!((got - rc).abs() < 1e-6, "{h}: {got}");
        assert_eq!(got, unger::solve(h, 1.0, &opt).unwrap().rc);
    }
}

#[test]
fn the_inner_wall_branch_touches_the_wall_tangentially_and_its_torque_is_the_functional() {
    let opt = UngerOptions {
        samples: 4001,
        ..UngerOptions::default()
    };
    for (h, ri) in [(0.7, 0.62), (0.7, 0.7), (0.8, 0.5)] {
        let w = dome::solve_wall(h, 1.0, ri, &opt).unwrap();
        let top = w.curve[0];
        let bottom = *w.curve.last().unwrap();
        assert_eq!(top, [w.contact_height, ri]);
        assert!(
            (bottom[1] - 1.0).abs() < 1e-9 && bottom[0].abs() < 1e-12,
            "{bottom:?}"
        );
        // Tangential contact: r stays on the material's side and leaves the wall to second order.
        assert!(w.curve.iter().all(|p| p[1] >= ri));
        let next = w.curve[1];
        assert!(
            (next[1] - ri) <= 4.0 * (next[0] - top[0]).powi(2) / ri,
            "{next:?}"
        );
        let wall = 0.5 * ri * ri * (h - w.contact_height).powi(2);
        assert!((w.wall_torque - wall).abs() < 1e-15);
        let f = functional(&w.curve, h) + wall;
        assert!(
            (f - w.torque).abs() <= 2e-5 * w.torque,
            "{f} vs {}",
            w.torque
        );
    }
    // The wall constrains the open band: where the band would pass inside R_i the
    // wall branch takes over, with a torque no smaller than the free band's.
    let free = unger::solve(0.7, 1.0, &UngerOptions::default()).unwrap();
    assert!(free.rc < 0.62);
    let cell = dome::Cell {
        rs: 1.0,
        inner: Some(0.62),
        outer: None,
    };
    let s = dome::select_in(0.7, cell, &UngerOptions::default()).unwrap();
    assert_eq!(s.branch, Branch::InnerWall);
    assert!(s.open.is_none() && s.dome.is_none());
    assert!(
        s.torque() >= free.torque * (1.0 - 1e-9),
        "{} < {}",
        s.torque(),
        free.torque
    );
}

#[test]
fn fenisteins_cell_keeps_the_open_band_from_10_to_50_mm() {
    // Material between R_i = 65 and R_o = 105 mm, split at Rs = 85 mm.
    let cell = dome::Cell {
        rs: 85.0,
        inner: Some(65.0),
        outer: Some(105.0),
    };
    let opt = UngerOptions::default();
    for h in [10.0, 30.0, 50.0] {
        let s = dome::select_in(h, cell, &opt).unwrap();
        assert_eq!(s.branch, Branch::Open, "H = {h}");
        let o = s.open.unwrap();
        assert!(o.rc > 65.0 && o.rc < 85.0);
        // Scale invariance: the same R_c/Rs as in the unit cell.
        let unit = unger::solve(h / 85.0, 1.0, &opt).unwrap();
        assert!((o.rc / 85.0 - unit.rc).abs() < 1e-8);
    }
    let bad = dome::Cell {
        rs: 85.0,
        inner: Some(90.0),
        outer: None,
    };
    assert!(dome::select_in(30.0, bad, &opt).is_err());
}
