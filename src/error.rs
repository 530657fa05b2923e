//! Library errors, as typed enums; the command line renders them for people.

use thiserror::Error;

#[derive(Debug, Error)]
pub enum ConfigError {
    #[error("invalid configuration file: {message}")]
    Parse { message: String },
    #[error("`{key}` = {value} is out of range: allowed is {allowed}")]
    OutOfRange {
        key: String,
        value: String,
        allowed: String,
    },
    #[error("bad --set `{arg}`: {message}")]
    Override { arg: String, message: String },
}

#[derive(Debug, Error)]
pub enum SimError {
    #[error(transparent)]
    Neighbour(#[from] crate::neighbour::verlet::NeighbourError),
    #[error(
        "the simulation blew up at step {step}: {what} of particle {particle} is not finite; \
         the time step may be too long for the stiffness"
    )]
    NonFinite {
        step: u64,
        particle: usize,
        what: &'static str,
    },
    #[error(
        "overlap of {overlap:.3} diameters at step {step} exceeds the limit of {limit}: \
         the time step is too long or the pressure too high for the stiffness"
    )]
    Overlap { step: u64, overlap: f64, limit: f64 },
    #[error("could not place {count} particles without overlap at volume fraction {phi}: lower preparation.initial_volume_fraction")]
    Placement { count: usize, phi: f64 },
}

#[derive(Debug, Error)]
pub enum RunError {
    #[error(transparent)]
    Config(#[from] ConfigError),
    #[error(transparent)]
    Sim(#[from] SimError),
    #[error("{context}: {source}")]
    Io {
        context: String,
        source: std::io::Error,
    },
}

impl RunError {
    pub fn io(context: impl Into<String>) -> impl FnOnce(std::io::Error) -> Self {
        let context = context.into();
        move |source| RunError::Io { context, source }
    }
}
