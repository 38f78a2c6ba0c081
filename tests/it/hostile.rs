//! The CLI on hostile inputs (tests/hostile_inputs.txt): each gets a clean
//! error and the expected exit status, never a panic, and no output file is
//! left half-written.

use std::path::Path;
use std::process::Command;

fn expand(arg: &str, dir: &Path) -> String {
    let deep = "(".repeat(10_000) + "r" + &")".repeat(10_000);
    let long = "r+".repeat(10_000) + "r";
    let wide = "theta+".repeat(5000);
    arg.replace("{DIR}", &dir.display().to_string())
        .replace("{OUT}", &dir.join("out.file").display().to_string())
        .replace("{EMPTY}", &dir.join("empty.toml").display().to_string())
        .replace("{BIG}", &dir.join("big.toml").display().to_string())
        .replace("{BIN}", &dir.join("bin.toml").display().to_string())
        .replace("{DEEP}", &deep)
        .replace("{LONG}", &long)
        .replace("{WIDE}", &wide)
}

#[test]
fn every_hostile_input_gets_a_clean_error() {
    let dir = std::env::temp_dir().join(format!("shearfree-hostile-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("empty.toml"), "").unwrap();
    std::fs::write(dir.join("big.toml"), "# ".repeat(1 << 20)).unwrap();
    std::fs::write(dir.join("bin.toml"), [0xc3, 0x28, 0xff, 0xfe, b'\n']).unwrap();
    let list = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/hostile_inputs.txt"
    ))
    .unwrap();
    let mut n = 0;
    for line in list
        .lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
    {
        let mut parts = line.split('\t');
        let code: i32 = parts.next().unwrap().parse().unwrap();
        let args: Vec<String> = parts.map(|a| expand(a, &dir)).collect();
        let out_file = dir.join("out.file");
        let _ = std::fs::remove_file(&out_file);
        let o = Command::new(env!("CARGO_BIN_EXE_shearfree"))
            .args(&args)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        let shown: String = line.chars().take(120).collect();
        assert_eq!(o.status.code(), Some(code), "`{shown}`: {err}");
        assert!(
            !err.contains("panicked") && !err.contains("RUST_BACKTRACE"),
            "`{shown}` panicked: {err}"
        );
        if code == 2 {
            assert!(
                err.starts_with("error") || err.contains("Usage"),
                "`{shown}`: unclear error `{err}`"
            );
            assert!(o.stdout.is_empty(), "`{shown}` printed results");
            let first = err.lines().next().unwrap_or("");
            assert!(
                first.len() < 2000,
                "`{shown}`: error line of {} characters",
                first.len()
            );
        }
        // Nothing is left where an output file was asked for.
        assert!(!out_file.exists(), "`{shown}` left {}", out_file.display());
        let leftovers: Vec<_> = std::fs::read_dir(&dir)
            .unwrap()
            .filter_map(|e| e.ok())
            .filter(|e| e.file_name().to_string_lossy().contains(".tmp-"))
            .collect();
        assert!(leftovers.is_empty(), "`{shown}` left temporary files");
        n += 1;
    }
    assert!(n >= 50, "only {n} hostile inputs");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn interrupted_writes_keep_the_old_file() {
    // write_atomic never exposes a partial file: the target is replaced by rename.
    let dir = std::env::temp_dir().join(format!("shearfree-atomic-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let target = dir.join("good.csv");
    std::fs::write(&target, "old, complete content\n").unwrap();
    // Writing into a path whose parent is missing fails and leaves the old file alone.
    let bad = dir.join("missing").join("x.csv");
    assert!(shearfree::render::output::write_atomic(&bad, b"new").is_err());
    assert_eq!(
        std::fs::read_to_string(&target).unwrap(),
        "old, complete content\n"
    );
    shearfree::render::output::write_atomic(&target, b"new content\n").unwrap();
    assert_eq!(std::fs::read_to_string(&target).unwrap(), "new content\n");
    let names: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names, vec!["good.csv".to_string()]);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn output_is_deterministic_across_runs_and_threads() {
    let run = |args: &[&str]| {
        Command::new(env!("CARGO_BIN_EXE_shearfree"))
            .args(args)
            .output()
            .unwrap()
            .stdout
    };
    let a = [
        "residual",
        "--omega",
        "0.5*erfc((r-1+z^2.5)/0.08)",
        "--grid",
        "0.8:1.1:9,0.05:0.55:7",
        "--json",
    ];
    assert_eq!(run(&a), run(&a));
    let d = [
        "derive",
        concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/derivations/couette-constant-mu.toml"
        ),
    ];
    assert_eq!(run(&d), run(&d));
    // The streamed grid summary reduces in a fixed order: the same bits on 1 and 2 threads.
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap()
        .install(|| shearfree::bench::w3_eval(120));
    let two = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap()
        .install(|| shearfree::bench::w3_eval(120));
    assert_eq!(one[0].to_bits(), two[0].to_bits());
    assert_eq!(one[1].to_bits(), two[1].to_bits());
}

#[test]
fn grid_reports_do_not_depend_on_the_thread_count() {
    use shearfree::expr::Params;
    use shearfree::model::foliation::FoliationSpec;
    use shearfree::model::geometry::Geometry;
    let g = Geometry::Axisymmetric;
    let fol = FoliationSpec::from_formula(
        "omega",
        "0.5*erfc((r-1+z^2.5)/0.08)",
        g,
        "A",
        &Params::new(),
    )
    .unwrap();
    let stress =
        shearfree::model::stress::FormulaStress::from_formulas(g, None, None, None, &Params::new())
            .unwrap();
    let pts = shearfree::model::points::parse_grid("0.05:1.2:40,0:0.6:30")
        .unwrap()
        .points();
    let on = |n: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .unwrap()
            .install(|| {
                serde_json::to_string(
                    &shearfree::kernel::check::run_check(g, &fol, &stress, &pts, 1e-10).unwrap(),
                )
                .unwrap()
            })
    };
    assert_eq!(on(1), on(2));
}

#[test]
fn a_missing_peer_is_reported_as_skipped() {
    let dir = std::env::temp_dir().join(format!("shearfree-peer-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let r =
        shearfree::bench::peers::run(&dir, "p.py", "import no_such_module_for_shearfree\n", &[]);
    let why = r.unwrap_err();
    assert!(
        why.contains("not installed") || why.contains("python3 not available"),
        "{why}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
