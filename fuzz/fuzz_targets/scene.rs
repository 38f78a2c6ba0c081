//! Fuzz the scene-file reader: any bytes as a scene file. Errors are fine,
//! panics are not. (Valid scenes are not run: their checks are slow by design.)
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(src) = std::str::from_utf8(data) else { return };
    let _ = shearfree::derivation::scene::Scene::parse("fuzz.toml", src);
});
