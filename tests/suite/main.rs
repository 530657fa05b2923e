//! The integration and physics tests, as one test binary (one link
//! instead of one per file: `cargo test --release` after `cargo run
//! --release` builds far less). Each module is one former `tests/*.rs`
//! file; run one with `cargo test --release --test suite MODULE::`.

mod common;

mod blowup;
mod collisions;
mod config_cases;
mod conservation;
mod coulomb;
mod determinism;
mod hertz_mindlin;
mod history;
mod hostile;
mod lees_edwards;
mod observables;
mod power_balance;
mod pressure_control;
mod restart;
mod stopping;
mod sweep;
mod trajectory;
