//! Measurements: the stress tensor, the time series sampler and the
//! steady-state summary.

pub mod blocking;
pub mod stress;
pub mod summary;
pub mod timeseries;

pub use stress::{kinetic_tensor, Tensor};
pub use timeseries::{Row, Sampler, COLUMNS};
