//! Fuzz the LAMMPS/LIGGGHTS dump reader and the coarse-graining of what it
//! reads: any bytes as a dump. Errors are fine, panics are not.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    shearfree::particles::fuzz_dump(data);
});
