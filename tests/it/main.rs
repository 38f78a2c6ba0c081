//! The integration tests, one binary (each file a module): the library,
//! the CLI binary and the Python-facing formats against independent
//! oracles. `cargo test --test it MODULE::` runs one file's tests.

#[allow(dead_code)]
mod common;

mod balance;
mod balance_cli;
mod batch;
mod calibration;
mod centre;
mod centre_dome;
mod cli;
mod closed_forms;
mod contradiction;
mod data;
mod data_cli;
mod derivations;
mod divergence_identities;
mod dome;
mod failure_modes;
mod fenistein;
mod forward;
mod fuzz_corpus;
mod gridded_cli;
mod hostile;
mod jacobian;
mod kernel_guards;
mod law_zone;
mod measure;
mod measure_cli;
mod node_errors;
mod particles;
mod particles_cli;
mod properties;
mod residuals;
mod small_theta;
mod study_cli;
mod unger;
mod verdicts;
