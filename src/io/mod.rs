//! Files: atomic writes and the run directory.

pub mod atomic;
pub mod run_dir;

pub use atomic::write_atomic;
