//! A short deterministic run of the fuzz corpora (tests/fuzz_corpus/: expr,
//! scene, dump, chunk; a minimised copy of what `cargo fuzz` kept): the
//! same code as the fuzz targets in fuzz/fuzz_targets, which must not panic
//! on any of them.

use shearfree::expr::{Expr, Params};
use shearfree::kernel::frame::ShearFreeFrame;
use shearfree::model::foliation::LevelSet;
use shearfree::model::geometry::Geometry;

fn files(kind: &str) -> Vec<std::path::PathBuf> {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fuzz_corpus")
        .join(kind);
    let mut v: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    v.sort();
    v
}

#[test]
fn expression_corpus_replays_without_panic() {
    let mut params = Params::new();
    params.insert("W".into(), 0.08);
    let all = files("expr");
    assert!(all.len() >= 50, "corpus too small: {}", all.len());
    let mut parsed = 0;
    for path in &all {
        let data = std::fs::read(path).unwrap();
        let Ok(src) = std::str::from_utf8(&data) else {
            continue;
        };
        if let Ok(e) = Expr::parse(src, &["r", "z"], &params) {
            parsed += 1;
            let _ = e.eval(&[0.9_f64, 0.3]);
            let r = shearfree::num_dual::Dual2_64::from_re(0.9).derivative();
            let _ = e.eval(&[r, shearfree::num_dual::Dual2_64::from_re(0.3)]);
            let _ = ShearFreeFrame::at(Geometry::Axisymmetric, &LevelSet(e), 0.9, 0.3);
        }
    }
    // The corpus exercises both the error paths and real formulas.
    assert!(
        parsed > 0 && parsed < all.len(),
        "{parsed} of {} parsed",
        all.len()
    );
}

#[test]
fn scene_corpus_replays_without_panic() {
    let all = files("scene");
    assert!(all.len() >= 20, "corpus too small: {}", all.len());
    for path in &all {
        let data = std::fs::read(path).unwrap();
        if let Ok(src) = std::str::from_utf8(&data) {
            let _ = shearfree::derivation::scene::Scene::parse("corpus.toml", src);
        }
    }
}

#[test]
fn dump_corpus_replays_without_panic() {
    let all = files("dump");
    assert!(all.len() >= 50, "corpus too small: {}", all.len());
    for path in &all {
        shearfree::particles::fuzz_dump(&std::fs::read(path).unwrap());
    }
}

#[test]
fn ave_chunk_corpus_replays_without_panic() {
    let all = files("chunk");
    assert!(all.len() >= 50, "corpus too small: {}", all.len());
    let mut read = 0;
    for path in &all {
        let Ok(src) = String::from_utf8(std::fs::read(path).unwrap()) else {
            continue;
        };
        for g in [Geometry::Planar, Geometry::Axisymmetric] {
            read += usize::from(shearfree::model::chunk::parse_ave_chunk(&src, "c.txt", g).is_ok());
        }
    }
    // Both the error paths and real files.
    assert!(
        read > 0 && read < 2 * all.len(),
        "{read} of {}",
        2 * all.len()
    );
}
