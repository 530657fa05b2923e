//! Measurements: the stress tensor, the time series sampler, the
//! orientation, contact, velocity, deformation and surface observables,
//! the steady-state detection and summary.

pub mod blocking;
pub mod contacts;
pub mod deformation;
pub mod linalg;
pub mod observable;
pub mod observers;
pub mod orientation;
pub mod steady;
pub mod structure;
pub mod summary;
pub mod summary_json;
pub mod surface;
pub mod timeseries;
pub mod velocity;

/// The stress tensor is the step's own measurement (`sim::stress`).
pub use crate::sim::stress;
pub use observers::Observers;
pub use stress::{kinetic_tensor, Tensor};
pub use summary_json::Summary;
pub use timeseries::{col, Column, Row, Sample, Sampler, COLUMNS};
