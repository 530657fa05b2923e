//! Library errors, as typed enums; the command line renders them for people.

use std::path::{Path, PathBuf};
use thiserror::Error;

#[derive(Debug, Error)]
pub enum ConfigError {
    #[error("invalid configuration file: {detail}")]
    Parse {
        /// The parser's message alone.
        message: String,
        /// The message with the place in the file.
        detail: String,
        /// Byte range of the offending text.
        span: Option<std::ops::Range<usize>>,
        /// The dotted key there, where the text names one.
        key: Option<String>,
    },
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
        "blow-up at step {step}: the {what} of particle {particle} is not finite; \
         the time step is probably too long for the stiffness (a collision of this particle \
         lasts {steps_per_collision:.1} steps; the default resolves every collision by at least 50)"
    )]
    NonFinite {
        step: u64,
        particle: u32,
        what: &'static str,
        steps_per_collision: f64,
    },
    #[error(
        "blow-up at step {step}: particle {particle} moved {distance:.3e} relative to the mean flow \
         in one step (speed {speed:.3e}), more than the neighbour skin {skin}; the time step is \
         probably too long for the stiffness (a collision of this particle lasts \
         {steps_per_collision:.1} steps; the default resolves every collision by at least 50)"
    )]
    Displacement {
        step: u64,
        particle: u32,
        distance: f64,
        skin: f64,
        speed: f64,
        steps_per_collision: f64,
    },
    #[error(
        "blow-up at step {step}: particles {} and {} overlap by {overlap:.3} of the smaller diameter, \
         more than run.max_overlap = {limit}{}; the time step is too long for the stiffness \
         (their collision lasts {steps_per_collision:.1} steps; the default resolves every \
         collision by at least 50) or the pressure too high for it",
        particles.0, particles.1, outlier_text(*.overlap, *.mean, *.ratio)
    )]
    Overlap {
        step: u64,
        particles: (u32, u32),
        overlap: f64,
        limit: f64,
        /// Mean overlap of the step's contacts (same units).
        mean: f64,
        /// `run.max_overlap_ratio`.
        ratio: f64,
        steps_per_collision: f64,
    },
    #[error("could not place {count} particles without overlap at volume fraction {phi}: lower preparation.initial_volume_fraction")]
    Placement { count: usize, phi: f64 },
}

#[derive(Debug, Error)]
pub enum RunError {
    #[error(transparent)]
    Config(#[from] ConfigError),
    #[error(transparent)]
    Sim(#[from] SimError),
    #[error("{}", blow_up_text(.source, .phase, .checkpoint, .dir, .remedy))]
    BlowUp {
        source: SimError,
        phase: &'static str,
        /// The newest checkpoint written before the blow-up.
        checkpoint: Option<PathBuf>,
        dir: PathBuf,
        remedy: Remedy,
    },
    #[error(
        "interrupted ({progress}); checkpoint {} written. Resume with: rodflow resume {}",
        .checkpoint.display(), .dir.display()
    )]
    Interrupted {
        dir: PathBuf,
        checkpoint: PathBuf,
        progress: String,
    },
    #[error("cannot resume {}: {reason}", .dir.display())]
    NothingToResume { dir: PathBuf, reason: String },
    #[error(
        "{} already holds a run (it has checkpoints): resume it with `rodflow resume {}` \
         or choose another --out",
        .dir.display(), .dir.display()
    )]
    DirInUse { dir: PathBuf },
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

/// How far the blow-up's overlap stands out of its step's distribution.
fn outlier_text(overlap: f64, mean: f64, ratio: f64) -> String {
    if !(overlap < crate::sim::OVERLAP_CEILING) {
        format!(
            " and half the smaller diameter (a blow-up whatever the other contacts; their mean \
             overlap is {mean:.2e})"
        )
    } else if ratio > 0.0 {
        format!(
            " and {:.0} times the mean overlap of the step's contacts ({mean:.2e}; \
             run.max_overlap_ratio = {ratio}: an outlier, not the tail of the load)",
            overlap / mean
        )
    } else {
        String::new()
    }
}

/// What helps after a blow-up.
#[derive(Clone, Debug, PartialEq)]
pub enum Remedy {
    /// Continue from the last checkpoint with this shorter time step.
    ShorterStep { dt: f64 },
    /// The box became too thin for the neighbour search: no time step
    /// helps, a new run with at least this many particles does.
    MoreParticles { count: u64 },
}

fn blow_up_text(
    source: &SimError,
    phase: &str,
    checkpoint: &Option<PathBuf>,
    dir: &Path,
    remedy: &Remedy,
) -> String {
    match (remedy, checkpoint) {
        (Remedy::MoreParticles { count }, _) => format!(
            "{source} (during the {phase}): the box became too small for rods of this length \
             (it shrinks as the grains pack denser: at imposed pressure only L_y, and long rods \
             pack denser as they align). No time step helps; start a new run with more \
             particles, particles.count >= {count} (at imposed volume: or a lower \
             shear.volume_fraction){}",
            checkpoint.as_ref().map_or(String::new(), |c| format!(
                " (the last good checkpoint, {}, holds the state before)",
                c.display()
            ))
        ),
        (Remedy::ShorterStep { dt }, Some(c)) => format!(
            "{source} (during the {phase}).\nThe last good checkpoint is {}; continue from it \
             with a shorter time step: rodflow resume {} --set run.dt={dt:.4e}",
            c.display(),
            dir.display()
        ),
        (Remedy::ShorterStep { dt }, None) => format!(
            "{source} (during the {phase}); no checkpoint was written yet: start again with a \
             shorter run.dt (e.g. {dt:.4e})"
        ),
    }
}

/// A boxed source error (a CSV, JSON, I/O or drawing backend's error).
pub type Source = Box<dyn std::error::Error + Send + Sync>;

/// Reading or writing the files a run or a sweep leaves (`runs.csv`,
/// `plan.json`, `fits.csv`, figures): the path, what went wrong and, where
/// it helps, what the user probably meant.
#[derive(Debug, Error)]
pub enum DataError {
    /// A file that is missing or unreadable, or whose format is broken.
    #[error("reading {}: {source}{}", .path.display(), hint_text(.hint))]
    Read {
        path: PathBuf,
        source: Source,
        /// A guess at the mistake, e.g. "is DIR a sweep directory?".
        hint: Option<String>,
    },
    /// A value of a file that is not one the reader knows.
    #[error("{}, row {row}: {message}", .path.display())]
    Value {
        path: PathBuf,
        /// 1-based, counting the header.
        row: usize,
        message: String,
    },
    /// A directory without the files a command needs.
    #[error("{}: {message}", .dir.display())]
    Missing { dir: PathBuf, message: String },
    /// A file or directory that could not be written.
    #[error("writing {}: {source}", .path.display())]
    Write { path: PathBuf, source: Source },
    /// A figure the drawing backend failed on.
    #[error("drawing {}: {message}", .path.display())]
    Draw { path: PathBuf, message: String },
}

impl DataError {
    /// `map_err(DataError::read(path))`: reading `path` failed.
    pub fn read<E: Into<Source>>(path: &Path) -> impl FnOnce(E) -> Self + '_ {
        move |e| DataError::Read {
            path: path.to_path_buf(),
            source: e.into(),
            hint: None,
        }
    }

    /// `map_err(DataError::write(path))`: writing `path` failed.
    pub fn write<E: Into<Source>>(path: &Path) -> impl FnOnce(E) -> Self + '_ {
        move |e| DataError::Write {
            path: path.to_path_buf(),
            source: e.into(),
        }
    }
}

fn hint_text(hint: &Option<String>) -> String {
    hint.as_ref().map(|h| format!(" ({h})")).unwrap_or_default()
}

/// The message of a caught panic (`std::panic::catch_unwind`, a joined
/// thread): its `String` or `&str` payload, else "unknown".
pub fn panic_message(payload: &(dyn std::any::Any + Send)) -> String {
    payload
        .downcast_ref::<String>()
        .cloned()
        .or_else(|| payload.downcast_ref::<&str>().map(|s| s.to_string()))
        .unwrap_or_else(|| "unknown".into())
}
