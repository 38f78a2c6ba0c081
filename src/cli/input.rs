//! From flag values to library inputs: the scene options shared by `check`
//! and `residual`, lists and sweeps, and the flag names that errors get.
//!
//! The library names the quantity that is wrong; this module adds the flag
//! it came from (ripgrep's rule: the parser adds the flag name).

use crate::cli::args::{BalanceArgs, LawArgs, SceneArgs};
use shearfree::app::{
    add_law_names, filling_height, FoliationSource, LawSpec, Note, OrientationMode, SceneSpec,
    LAW_NAMES,
};
use shearfree::error::Error;
use shearfree::model::constitutive::{BodyForce, LawFormulas};
use shearfree::model::foliation::{FoliationKind, FoliationSpec, Orientation};
use shearfree::model::parametric::{
    parse_free, BuildOptions, FoliationInput, ParametricScene, StressInput,
};
use shearfree::model::points::{
    check_explicit_point, parse_grid, parse_grid_up_to, parse_params, parse_point, Grid,
    MAX_STREAMED_POINTS,
};
use shearfree::model::sampled::sampled_from_table;
use shearfree::model::table::read_data_file;
use shearfree::numerics::pspline::{Criterion, PSplineOptions};
use shearfree::quantity::Quantity;

/// How `--orientation` orients e3.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum OrientationChoice {
    /// Reverse e1 and e3 where most of the points would otherwise have
    /// cos(theta) < 0 (with a note).
    Auto,
    /// Keep e3 along grad omega.
    AsGiven,
}

/// How `--data-model` models omega to find the sheets.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum DataModel {
    /// A P-spline of omega, with error bars.
    Spline,
    /// Fenistein's per-height erfc fit: an analytic foliation.
    Erfc,
}

impl OrientationChoice {
    /// The library's mode.
    pub fn mode(self) -> OrientationMode {
        match self {
            OrientationChoice::Auto => OrientationMode::Auto,
            OrientationChoice::AsGiven => OrientationMode::AsGiven,
        }
    }
}

/// The flag that gives a quantity on the command line (`None`: no flag
/// gives it, e.g. a quantity read from a file).
pub fn flag_for(quantity: Quantity) -> Option<&'static str> {
    Some(match quantity {
        Quantity::Omega => "--omega",
        Quantity::Theta => "--theta",
        Quantity::Family => "--family",
        Quantity::Label => "--label",
        Quantity::Orientation => "--orientation",
        Quantity::Mu => "--mu",
        Quantity::Nu => "--nu",
        Quantity::Pressure => "--pressure",
        Quantity::PPrime => "--pp",
        Quantity::P => "--p",
        Quantity::Tau => "--tau",
        Quantity::Law => "--law",
        Quantity::Height => "--height",
        Quantity::RhoG => "--rho-g",
        Quantity::Incline => "--incline",
        Quantity::Rs => "--rs",
        Quantity::InnerRadius => "--inner-radius",
        Quantity::OuterRadius => "--outer-radius",
        Quantity::Tol => "--tol",
        Quantity::Tolerance => "--tol",
        Quantity::Q => "--q",
        Quantity::Alpha => "--alpha",
        Quantity::AlphaRange => "--alpha",
        Quantity::Widths => "--widths",
        Quantity::CentrePositions => "--fit",
        Quantity::Point => "--at",
        Quantity::Points => "--points",
        Quantity::Grid => "--grid",
        Quantity::GridAxis => "--grid",
        Quantity::Parameter => "--param",
        Quantity::FreeParameter => "--free",
        Quantity::FreeParameters => "--free",
        Quantity::Bound => "--bound",
        Quantity::Weights => "--weights",
        Quantity::Sweep => "--sweep",
        Quantity::Data => "--data",
        Quantity::Column => "--column",
        Quantity::ColumnMap => "--map",
        Quantity::CorrelationLength => "--correlation-length",
        Quantity::Window => "--window",
        Quantity::Criterion => "--criterion",
        Quantity::SmoothingCriterion => "--criterion",
        Quantity::Smoothing => "--smoothing",
        Quantity::SegmentsAlongH => "--segments",
        Quantity::SegmentsAlongZ => "--segments",
        Quantity::SplineCoefficients => "--segments",
        Quantity::StressSign => "--stress-sign",
        Quantity::ThetaRange => "--theta-range",
        Quantity::Bins => "--bins",
        Quantity::Kernel => "--kernel",
        Quantity::KernelWidth => "--width",
        Quantity::SlitRadius => "--rs",
        Quantity::Start => "--start",
        Quantity::FoliationKind
        | Quantity::FrictionLaw
        | Quantity::QuadraticFrictionLaw
        | Quantity::FitAngle
        | Quantity::GridR
        | Quantity::OutputSlice
        | Quantity::ParameterScan
        | Quantity::SplineDegree
        | Quantity::PenaltyOrder
        | Quantity::ScatteredPoints
        | Quantity::Particles
        | Quantity::OuterFactor
        | Quantity::OuterOffset
        | Quantity::CorrelatedNodes
        | Quantity::FitRangeStart
        | Quantity::FitRangeEnd
        | Quantity::GridLinesAlongH
        | Quantity::GridLinesAlongZ
        | Quantity::ThetaMax
        | Quantity::Dump => return None,
    })
}

/// The error as the command line shows it: with the flag that gave the
/// wrong value in front, and how to give an unknown name a value.
pub fn explain(e: Error) -> String {
    let hint = e.unknown_name().map(|n| match e.about() {
        Some(Quantity::Pressure) if n.starts_with("hyd") => {
            "\n  (did you mean `--pressure hydrostatic`?)".to_string()
        }
        Some(Quantity::Family) => format!(
            "\n  (if `{n}` labels the curves, name it with --label {n}; otherwise give it a value with --param {n}=VALUE)"
        ),
        _ => format!("\n  (give `{n}` a value with --param {n}=VALUE)"),
    });
    let e = match &e {
        Error::Context { .. } => e,
        _ => match e.about().and_then(flag_for) {
            Some(flag) => e.context(flag),
            None => e,
        },
    };
    format!("{e}{}", hint.unwrap_or_default())
}

/// The parsed scene options.
pub struct Scene {
    pub foliation: shearfree::model::foliation::Oriented<FoliationSpec>,
    pub orientation: Orientation,
    /// Notes for stderr, said once the command has run (bad input stays a
    /// clean one-line error).
    pub notes: Vec<String>,
    /// The note for commands that evaluate a law of theta: points at
    /// |theta| > pi/2.
    pub law_note: Option<String>,
    pub params: shearfree::expr::Params,
    pub points: Vec<[f64; 2]>,
    pub grid: Option<Grid>,
    pub kind: &'static str,
    pub source: String,
    /// The erfc model when --data-model erfc built the foliation (for its
    /// error bars).
    pub erfc: Option<shearfree::studies::fenistein::ErfcModel>,
    /// The notes of the scene's rules (H from the data's top), said after
    /// the others.
    pub scene_notes: Vec<String>,
    /// The law, when the command evaluates one.
    pub law: Option<shearfree::model::constitutive::Constitutive>,
    /// The filling height the law uses.
    pub height: Option<f64>,
}

/// The notes for --param names that no formula mentions (`implied`: the
/// names the scene gives itself, e.g. [`shearfree::app::LAW_NAMES`]).
pub fn unused_params(
    params: &shearfree::expr::Params,
    sources: &[&str],
    implied: &[&str],
) -> Vec<String> {
    let used: Vec<String> = sources
        .iter()
        .flat_map(|s| shearfree::expr::names_in(s))
        .collect();
    params
        .iter()
        .filter(|(k, _)| !used.contains(k) && !implied.contains(&k.as_str()))
        .map(|(k, v)| format!("note: --param {k}={v} is not used by any formula"))
        .collect()
}

/// The law flags as the scene takes them (H `None` where --height is not
/// given: the scene's rule decides).
pub fn law_spec(law: &LawArgs) -> LawSpec {
    LawSpec {
        mu: law.mu.clone(),
        nu: law.nu.clone(),
        pressure: law.pressure.clone(),
        height: law.height,
        rho_g: law.rho_g,
        incline: law.incline,
    }
}

/// The note of the scene's rules, in the command line's words.
fn note_text(note: &Note, a: &SceneArgs) -> String {
    match note {
        Note::HeightFromData { top } => {
            let name = a
                .data
                .as_ref()
                .map(|p| format!(" in {}", p.display()))
                .unwrap_or_default();
            format!(
                "note: --height not given: H = {top} is the top of the data{name} (their largest z), taken as the free surface for the hydrostatic pressure P = rho g (H - z) and for H in formulas; give --height H if the surface lies elsewhere"
            )
        }
    }
}

/// The scene, built by [`SceneSpec::build`] from the flags: with a law the
/// names H and rho_g are visible in the formulas; with `summary_only` the
/// grid is parsed up to [`MAX_STREAMED_POINTS`] and not materialised
/// (`points` holds a sample).
pub fn scene_core(a: &SceneArgs, law: Option<LawSpec>, summary_only: bool) -> Result<Scene, Error> {
    let mut reserved = a.geometry.coordinate_names().to_vec();
    if a.family.is_some() {
        reserved.push(a.label.as_str());
    }
    let params = parse_params(&a.params, &reserved)?;
    let mut erfc = None;
    let foliation = match (&a.omega, &a.theta, &a.family, &a.data) {
        (_, _, _, Some(path)) => {
            let (fol, model) = data_foliation(a, path)?;
            erfc = model;
            fol
        }
        (Some(s), _, _, _) => formula(FoliationKind::Omega, s, a),
        (_, Some(s), _, _) => formula(FoliationKind::Theta, s, a),
        (_, _, Some(s), _) => formula(FoliationKind::Family, s, a),
        _ => {
            return Err(Error::Invalid(
                "give one of --omega, --theta, --family, --data".into(),
            ))
        }
    };
    let kind = match &foliation {
        FoliationSource::Formula { kind, .. } => kind.name(),
        FoliationSource::Fitted(_) => "data",
    };
    let built = SceneSpec {
        geometry: a.geometry,
        foliation,
        params,
        law,
    }
    .build()?;
    let source = built.foliation.source().to_string();
    let (points, grid) = if summary_only {
        // A streamed summary: the grid is never held; the orientation is
        // surveyed on a sample of it.
        let g = a
            .grid
            .as_deref()
            .map(|g| parse_grid_up_to(g, MAX_STREAMED_POINTS))
            .transpose()?
            .ok_or_else(|| Error::Invalid("--summary streams a --grid; give one".into()))?;
        (g.sample(41), Some(g))
    } else {
        scene_points(a)?
    };
    let (foliation, orientation) = a.orientation.mode().orient(built.foliation, &points);
    let (mut notes, law_note) =
        orientation_notes(a.orientation == OrientationChoice::Auto, &orientation);
    if erfc.is_some() {
        notes.push(format!(
            "note: --data-model erfc: the sheets are the analytic foliation of Fenistein's fit (`shearfree fit --data-model erfc` shows its tables); the error bars (theta, kappa1, kappa3 and the residual) are propagated from the tables' errors: --omega '{}'",
            foliation.inner.source()
        ));
    }
    let scene_notes = built.notes.iter().map(|n| note_text(n, a)).collect();
    Ok(Scene {
        foliation,
        orientation,
        notes,
        scene_notes,
        law_note,
        params: built.params,
        points,
        grid,
        kind,
        source,
        erfc,
        law: built.law,
        height: built.height,
    })
}

/// Read `--data`, cut to `--window` when given.
pub fn read_data(
    path: &std::path::Path,
    geometry: shearfree::model::geometry::Geometry,
    window: Option<&str>,
) -> Result<shearfree::model::table::Table, Error> {
    let table = read_data_file(path, geometry)?;
    match window {
        Some(w) => {
            let w: shearfree::model::table::Window = w.parse()?;
            table.window(geometry, w, &path.display().to_string())
        }
        None => Ok(table),
    }
}

/// Set the table's correlation length from `--correlation-length` when
/// given (it overrides the file's line); a negative or non-finite length is
/// an error.
pub fn override_correlation_length(
    table: &mut shearfree::model::table::Table,
    given: Option<f64>,
) -> Result<(), Error> {
    match given {
        Some(l) => Ok(table.set_correlation_length(l)?),
        None => Ok(()),
    }
}

/// The note on where theta's error bars come from when the file gives
/// per-node errors of the level function (its `NAME_std` column): the
/// fit propagated them (`used`: their rms and correlation length, as
/// `PSpline::node_errors` gives them), or (scattered samples) could not;
/// `estimated` is the fit's own noise estimate.
pub fn note_given_noise(
    table: &shearfree::model::table::Table,
    geometry: shearfree::model::geometry::Geometry,
    column: Option<&str>,
    estimated: f64,
    used: Option<[f64; 2]>,
) {
    let Some((source, median)) = table.given_error(geometry, column) else {
        return;
    };
    let text = match used {
        Some([rms, l]) if l > 0.0 => format!(
            "note: theta's error bars are propagated from the file's per-node errors {source}_std (rms {rms:.3e}), correlated over {l} (the correlation length; the fit's own noise estimate is {estimated:.3e})"
        ),
        Some([rms, _]) => format!(
            "note: theta's error bars are propagated from the file's per-node errors {source}_std (rms {rms:.3e}), taken as independent: the file declares no correlation length (a `# correlation_length: L` line, or --correlation-length L); a smoothing kernel's nodes are correlated and their errors are then too small"
        ),
        None => format!(
            "warning: the file's per-node errors {source}_std (median {median:.3e}) are not used: the samples are scattered, and only a grid fit takes them; theta's error bars scale with the fit's own noise estimate ({estimated:.3e})"
        ),
    };
    crate::cli::note(&text);
}

/// The points of `--at` and `--grid`, in that order.
pub fn scene_points(a: &SceneArgs) -> Result<(Vec<[f64; 2]>, Option<Grid>), Error> {
    let mut points = Vec::new();
    for s in &a.at {
        let p = parse_point(s)?;
        check_explicit_point(a.geometry, p)?;
        points.push(p);
    }
    if let Some(path) = &a.points {
        let table = read_data_file(path, a.geometry)?;
        for p in table.points(a.geometry, &path.display().to_string())? {
            check_explicit_point(a.geometry, p)
                .map_err(|e| e.context(format!("--points {}", path.display())))?;
            points.push(p);
        }
    }
    let grid = a.grid.as_deref().map(parse_grid).transpose()?;
    if let Some(g) = &grid {
        points.extend(g.points());
    }
    Ok((points, grid))
}

/// The notes on the orientation: reversed (for every command), and points
/// left at |theta| > pi/2 (for commands that evaluate a law of theta).
pub fn orientation_notes(auto: bool, orientation: &Orientation) -> (Vec<String>, Option<String>) {
    let mut notes = Vec::new();
    let mut law_note = None;
    if orientation.flip {
        notes.push(
            "note: cos(theta) < -1/2 at most points as given (omega increasing outward): e1 and e3 are reversed (theta + pi, the frame of -omega) so that theta follows the reference's convention; --orientation as-given keeps them".to_string(),
        );
    }
    if orientation.backwards_after > 0 {
        let why = if auto {
            "omega not monotone across the points, or sheets tilted past the horizontal"
        } else {
            "--orientation as-given"
        };
        law_note = Some(format!(
            "note: {} of {} points have |theta| > pi/2 ({why}); a law mu(theta) is evaluated there at those angles",
            orientation.backwards_after, orientation.defined
        ));
    }
    (notes, law_note)
}

/// Where --height is not given and the foliation comes from --data: H is
/// the top of the data (their largest z), with the note that says so; the
/// data's unit is unknown, so no fixed default can stand for it. Formula
/// scenes keep [`crate::cli::args::DEFAULT_HEIGHT`].
pub fn resolve_height(law: &mut LawArgs, scene: &SceneArgs) -> Result<Option<String>, Error> {
    let (None, Some(path)) = (law.height, &scene.data) else {
        return Ok(None);
    };
    let name = path.display().to_string();
    let table = read_data(path, scene.geometry, scene.window.as_deref())?;
    let top = table
        .points(scene.geometry, &name)?
        .iter()
        .map(|p| p[1])
        .fold(f64::NEG_INFINITY, f64::max);
    let (height, note) = filling_height(None, Some(top));
    law.height = Some(height);
    Ok(note.map(|n| note_text(&n, scene)))
}

/// A parametric scene, its points and the notes for stderr.
pub type BalanceScene = (ParametricScene, Vec<[f64; 2]>, Vec<String>);

/// The parametric scene of `balance`: the scene options with the free names
/// as variables of every formula; `mu` overrides `--mu` (for --compare).
pub fn balance_scene(a: &BalanceArgs, mu: &str, drop_unused: bool) -> Result<BalanceScene, Error> {
    let s = &a.scene;
    let mut reserved = s.geometry.coordinate_names().to_vec();
    if s.family.is_some() {
        reserved.push(s.label.as_str());
    }
    let mut params = parse_params(&s.params, &reserved)?;
    let free = parse_free(&a.free, &a.bounds)?;
    let free_names: Vec<&str> = free.iter().map(|f| f.name.as_str()).collect();
    add_law_names(
        &mut params,
        a.constitutive.height(),
        a.constitutive.rho_g,
        &free_names,
    )?;
    let (points, _) = scene_points(s)?;
    let foliation = match (&s.omega, &s.theta, &s.family, &s.data) {
        (_, _, _, Some(path)) => FoliationInput::Given(
            data_foliation(s, path)?
                .0
                .into_spec(s.geometry, &Default::default())?,
        ),
        (Some(src), _, _, _) => FoliationInput::Formula {
            kind: "omega",
            source: src,
            label: &s.label,
        },
        (_, Some(src), _, _) => FoliationInput::Formula {
            kind: "theta",
            source: src,
            label: &s.label,
        },
        (_, _, Some(src), _) => FoliationInput::Formula {
            kind: "family",
            source: src,
            label: &s.label,
        },
        _ => {
            return Err(Error::Invalid(
                "give one of --omega, --theta, --family, --data".into(),
            ))
        }
    };
    let stress = match (&a.pp, &a.p, &a.tau) {
        (Some(pp), Some(p), Some(tau)) => StressInput::Fields { pp, p, tau },
        _ => StressInput::Law {
            law: LawFormulas {
                mu,
                nu: &a.constitutive.nu,
                pressure: &a.constitutive.pressure,
            },
            height: a.constitutive.height(),
        },
    };
    let body = BodyForce {
        rho_g: a.constitutive.rho_g,
        incline: a.constitutive.incline,
    };
    let options = BuildOptions {
        orient: s.orientation == OrientationChoice::Auto,
        drop_unused,
    };
    let scene = ParametricScene::from_formulas(
        s.geometry, foliation, stress, body, &params, free, &points, options,
    )?;
    let (mut notes, law_note) =
        orientation_notes(s.orientation == OrientationChoice::Auto, &scene.orientation);
    notes.extend(law_note);
    let fol_src = s
        .omega
        .as_deref()
        .or(s.theta.as_deref())
        .or(s.family.as_deref())
        .unwrap_or("");
    let mut sources = vec![
        fol_src,
        mu,
        a.constitutive.nu.as_str(),
        a.constitutive.pressure.as_str(),
    ];
    sources.extend(
        [&a.pp, &a.p, &a.tau]
            .into_iter()
            .flatten()
            .map(|x| x.as_str()),
    );
    notes.extend(unused_params(&params, &sources, &LAW_NAMES));
    Ok((scene, points, notes))
}

fn formula(kind: FoliationKind, text: &str, a: &SceneArgs) -> FoliationSource {
    FoliationSource::Formula {
        kind,
        text: text.to_string(),
        label: a.label.clone(),
    }
}

/// Read and fit `--data FILE` with the smoothing options and the model:
/// the fitted sheets, or the erfc model's analytic sheets as a formula
/// (the model comes back too, for its error bars).
pub fn data_foliation(
    a: &SceneArgs,
    path: &std::path::Path,
) -> Result<
    (
        FoliationSource,
        Option<shearfree::studies::fenistein::ErfcModel>,
    ),
    Error,
> {
    let mut table = read_data(path, a.geometry, a.window.as_deref())?;
    override_correlation_length(&mut table, a.correlation_length)?;
    if a.data_model == DataModel::Erfc {
        let name = path.display().to_string();
        let model = shearfree::studies::fenistein::erfc_model_of_table(
            &table,
            &name,
            a.geometry,
            a.column.as_deref(),
        )?;
        let fol = formula(FoliationKind::Omega, &model.omega, a);
        return Ok((fol, Some(model)));
    }
    let opt = spline_options(a.smoothing.as_deref(), a.segments.as_deref(), None)?;
    let name = path.display().to_string();
    let fol = crate::cli::commands::with_spinner(&format!("fitting {name}"), || {
        sampled_from_table(&table, &name, a.geometry, a.column.as_deref(), &opt)
    })?;
    let spline = fol.field.spline();
    note_given_noise(
        &table,
        a.geometry,
        a.column.as_deref(),
        spline.noise,
        spline.node_errors(),
    );
    Ok((FoliationSource::Fitted(Box::new(fol)), None))
}

/// P-spline options from `--smoothing`, `--segments` and `--criterion`.
pub fn spline_options(
    smoothing: Option<&str>,
    segments: Option<&str>,
    criterion: Option<&str>,
) -> Result<PSplineOptions, Error> {
    let mut opt = PSplineOptions::default();
    if let Some(s) = smoothing {
        let v = parse_list(s, Quantity::Smoothing)?;
        opt.smoothing = Some(match v[..] {
            [l] => [l, l],
            [lh, lz] => [lh, lz],
            _ => {
                return Err(Error::Malformed {
                    quantity: Quantity::Smoothing,
                    text: s.to_string(),
                    reason: "expected LH,LZ or one value for both".into(),
                })
            }
        });
    }
    if let Some(s) = segments {
        let v = parse_list(s, Quantity::SegmentsAlongH)?;
        let ok = |x: f64| x >= 1.0 && x.fract() == 0.0 && x <= 120.0;
        match v[..] {
            [nh, nz] if ok(nh) && ok(nz) => opt.segments = Some([nh as usize, nz as usize]),
            _ => {
                return Err(Error::Malformed {
                    quantity: Quantity::SegmentsAlongH,
                    text: s.to_string(),
                    reason: "expected two whole numbers NH,NZ in 1..=120".into(),
                })
            }
        }
    }
    match criterion {
        None | Some("gcv") => {}
        Some("reml") => opt.criterion = Criterion::Reml,
        Some(other) => {
            return Err(Error::Malformed {
                quantity: Quantity::Criterion,
                text: other.to_string(),
                reason: "expected gcv or reml".into(),
            })
        }
    }
    Ok(opt)
}

/// A comma-separated list of finite numbers for `quantity`.
pub fn parse_list(s: &str, quantity: Quantity) -> Result<Vec<f64>, Error> {
    let v: Result<Vec<f64>, _> = s.split(',').map(|x| x.trim().parse::<f64>()).collect();
    match v {
        Ok(v) if !v.is_empty() && v.iter().all(|x| x.is_finite()) => Ok(v),
        _ => Err(Error::Malformed {
            quantity,
            text: s.to_string(),
            reason: "expected comma-separated numbers, e.g. 0.2,0.4".into(),
        }),
    }
}
