//! Files: atomic writes, the run directory, checkpoints and trajectories.

pub mod atomic;
pub mod checkpoint;
pub mod gsd;
pub mod run_dir;
pub mod trajectory;

pub use atomic::write_atomic;
