//! Fuzz the LAMMPS `fix ave/chunk` reader: any text as such a file, in both
//! scenes. Errors are fine, panics are not.
#![no_main]
use libfuzzer_sys::fuzz_target;
use shearfree::model::geometry::Geometry;

fuzz_target!(|data: &[u8]| {
    let Ok(src) = std::str::from_utf8(data) else { return };
    for g in [Geometry::Planar, Geometry::Axisymmetric] {
        let _ = shearfree::model::chunk::parse_ave_chunk(src, "fuzz.txt", g);
    }
});
