//! `rodflow validate`: rodflow's numbers checked against an independent
//! code and against published values, as a table of checks.
//!
//! - [`lammps`]: the same frictional sphere model sheared in LAMMPS
//!   (`bench/lammps/crosscheck.py`); its numbers are committed
//!   (`validation/lammps/reference*.csv`, compiled into the program), so
//!   validating needs no LAMMPS: rodflow runs the same cases again and the
//!   means over seeds are compared.
//! - [`published`]: the quasistatic limits of a sweep's `mu(I)` and
//!   `phi(I)` fits against the literature, and the paper's findings stated
//!   as checks, on a sweep directory (by default `validation/paper/grid`,
//!   the committed campaign). Checks whose runs are not in the sweep yet
//!   are listed as "no data", not passed.
//!
//! - [`seeds`]: the error bars against the scatter of runs that differ
//!   only in their seed (by default the committed sweeps of the barostat's
//!   gain scans, `validation/barostat/`).
//! - [`barostat`]: the campaign's pressure control (`g = 1`, 1000 grains)
//!   against the 4000-grain runs of both controls and against a quarter of
//!   the gain (`validation/barostat/`).
//!
//! A check passes when rodflow and the reference differ by at most
//! `max(3 combined standard errors, the stated tolerance)`; a range
//! reference passes when the value is inside it or within 2 standard
//! errors of it.

pub mod barostat;
pub mod lammps;
pub mod published;
pub mod report;
pub mod seeds;

use crate::error::{DataError, RunError};
use std::path::PathBuf;

/// Why the validation suite could not be run (a check that fails is a
/// result, not an error).
#[derive(Debug, thiserror::Error)]
pub enum ValidateError {
    /// A line of the committed LAMMPS reference that does not parse.
    #[error("reference line {line}: {message}")]
    Reference { line: usize, message: String },
    /// A case that stopped with an error.
    #[error("{case}: {source}")]
    Run {
        case: String,
        #[source]
        source: RunError,
    },
    /// The sweep the published checks read.
    #[error(transparent)]
    Data(#[from] DataError),
}

/// What a value is compared with.
#[derive(Clone, Debug, PartialEq)]
pub enum Reference {
    /// A number with its standard error (another code's run).
    Value { mean: f64, error: f64 },
    /// A published range.
    Range { low: f64, high: f64 },
    /// A statement (a trend, a sign): `value` is 1 when it holds.
    Claim,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Outcome {
    Pass,
    Fail,
    /// The data the check needs are not there (yet).
    NoData,
}

impl Outcome {
    pub fn label(self) -> &'static str {
        match self {
            Outcome::Pass => "pass",
            Outcome::Fail => "FAIL",
            Outcome::NoData => "no data",
        }
    }
}

/// The groups of checks: the code against LAMMPS, against established
/// values of the literature, and against the paper's findings.
pub const LAMMPS: &str = "LAMMPS";
pub const LITERATURE: &str = "literature";
pub const PAPER: &str = "paper";

/// One line of the report.
#[derive(Clone, Debug)]
pub struct Check {
    /// [`LAMMPS`], [`LITERATURE`] or [`PAPER`].
    pub group: &'static str,
    pub case: String,
    pub quantity: String,
    pub value: f64,
    pub error: f64,
    pub reference: Reference,
    /// Allowed relative difference (for [`Reference::Value`]), beyond the
    /// 3 standard errors.
    pub tolerance: f64,
    pub outcome: Outcome,
    /// Where the reference comes from, and anything worth saying.
    pub note: String,
}

/// Standard errors allowed between two values.
pub const SIGMAS: f64 = 3.0;
/// Standard errors a value may lie outside a published range.
pub const RANGE_SIGMAS: f64 = 2.0;

impl Check {
    /// A comparison with a number: passes within
    /// `max(SIGMAS * combined error, tolerance * |reference|)`.
    pub fn against_value(
        group: &'static str,
        case: String,
        quantity: &str,
        (value, error): (f64, f64),
        (mean, ref_error): (f64, f64),
        tolerance: f64,
        note: String,
    ) -> Self {
        let allowed = (SIGMAS * error.hypot(ref_error)).max(tolerance * mean.abs());
        let outcome = if !(value.is_finite() && mean.is_finite()) {
            Outcome::NoData
        } else if (value - mean).abs() <= allowed {
            Outcome::Pass
        } else {
            Outcome::Fail
        };
        Check {
            group,
            case,
            quantity: quantity.to_string(),
            value,
            error,
            reference: Reference::Value {
                mean,
                error: ref_error,
            },
            tolerance,
            outcome,
            note,
        }
    }

    /// A comparison with a published range: passes inside it or within
    /// [`RANGE_SIGMAS`] standard errors of it.
    pub fn against_range(
        case: String,
        quantity: &str,
        (value, error): (f64, f64),
        (low, high): (f64, f64),
        note: String,
    ) -> Self {
        let outside = (low - value).max(value - high).max(0.0);
        let outcome = if !value.is_finite() {
            Outcome::NoData
        } else if outside <= RANGE_SIGMAS * error.max(0.0) {
            Outcome::Pass
        } else {
            Outcome::Fail
        };
        Check {
            group: LITERATURE,
            case,
            quantity: quantity.to_string(),
            value,
            error,
            reference: Reference::Range { low, high },
            tolerance: 0.0,
            outcome,
            note,
        }
    }

    /// A check whose data are not there: `note` says what is missing.
    pub fn no_data(
        group: &'static str,
        case: String,
        quantity: &str,
        reference: Reference,
        note: String,
    ) -> Self {
        Check {
            group,
            case,
            quantity: quantity.to_string(),
            value: f64::NAN,
            error: f64::NAN,
            reference,
            tolerance: 0.0,
            outcome: Outcome::NoData,
            note,
        }
    }

    /// A statement about the data; `None` when the data are missing.
    pub fn claim(case: String, quantity: &str, holds: Option<bool>, note: String) -> Self {
        Check {
            group: PAPER,
            case,
            quantity: quantity.to_string(),
            value: match holds {
                Some(true) => 1.0,
                Some(false) => 0.0,
                None => f64::NAN,
            },
            error: f64::NAN,
            reference: Reference::Claim,
            tolerance: 0.0,
            outcome: match holds {
                Some(true) => Outcome::Pass,
                Some(false) => Outcome::Fail,
                None => Outcome::NoData,
            },
            note,
        }
    }

    /// The difference from the reference in combined standard errors
    /// (for a range: from its nearest end; 0 inside).
    pub fn sigmas(&self) -> f64 {
        match self.reference {
            Reference::Value { mean, error } => (self.value - mean) / self.error.hypot(error),
            Reference::Range { low, high } => {
                let d = if self.value < low {
                    self.value - low
                } else if self.value > high {
                    self.value - high
                } else {
                    0.0
                };
                if d == 0.0 {
                    0.0
                } else {
                    d / self.error
                }
            }
            Reference::Claim => f64::NAN,
        }
    }

    /// The relative difference from the reference (the middle of a range).
    pub fn relative(&self) -> f64 {
        match self.reference {
            Reference::Value { mean, .. } => (self.value - mean) / mean,
            Reference::Range { low, high } => {
                let mid = 0.5 * (low + high);
                (self.value - mid) / mid
            }
            Reference::Claim => f64::NAN,
        }
    }

    /// The difference as a fraction of what is allowed: |x| <= 1 passes.
    pub fn normalised(&self) -> f64 {
        match self.reference {
            Reference::Value { mean, error } => {
                let allowed = (SIGMAS * self.error.hypot(error)).max(self.tolerance * mean.abs());
                (self.value - mean) / allowed
            }
            Reference::Range { .. } => self.sigmas() / RANGE_SIGMAS,
            Reference::Claim => match self.outcome {
                Outcome::Pass => 0.0,
                Outcome::Fail => 2.0,
                Outcome::NoData => f64::NAN,
            },
        }
    }
}

/// What `rodflow validate` runs.
#[derive(Clone, Debug)]
pub struct Options {
    /// The quick suite: two LAMMPS cases at one seed (about a minute on
    /// 2 cores) and the checks on the sweep.
    pub quick: bool,
    /// Concurrent rodflow runs (0: all cores).
    pub jobs: usize,
    /// Where the rodflow runs and the report go.
    pub out: PathBuf,
    /// The sweep directory of the published checks.
    pub sweep: Option<PathBuf>,
    /// The sweep directories of the seed checks (none: those of
    /// [`seeds::DEFAULT_DIRS`] that are here).
    pub seeds: Vec<PathBuf>,
}

/// The sweep checked when none is named: the committed campaign, found
/// from the working directory (a clone's root) if it is there.
pub const DEFAULT_SWEEP: &str = "validation/paper/grid";

/// Run the suite: the LAMMPS cases (rodflow runs, `jobs` at a time), then
/// the published checks on the sweep. `say` hears the progress.
pub fn run(options: &Options, say: &(dyn Fn(&str) + Sync)) -> Result<Vec<Check>, ValidateError> {
    let jobs = match options.jobs {
        0 => std::thread::available_parallelism().map_or(1, |n| n.get()),
        j => j,
    };
    let mut checks = lammps::run(options, jobs, say)?;
    let sweep = options.sweep.clone().or_else(|| {
        let d = PathBuf::from(DEFAULT_SWEEP);
        d.join("runs.csv").exists().then_some(d)
    });
    let fits = match &sweep {
        Some(dir) => {
            say(&format!("published checks on the sweep {}", dir.display()));
            Some(published::Fits::read(dir)?)
        }
        None => {
            say(&format!(
                "no sweep to check against published values (none named with --sweep, no {DEFAULT_SWEEP} here): \
                 those checks have no data"
            ));
            None
        }
    };
    checks.extend(published::literature(fits.as_ref()));
    checks.extend(published::paper(fits.as_ref()));
    checks.extend(seeds::run(&options.seeds)?);
    checks.extend(barostat::run()?);
    Ok(checks)
}

/// The report's verdict: every check passed or had no data.
pub fn all_passed(checks: &[Check]) -> bool {
    checks.iter().all(|c| c.outcome != Outcome::Fail)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_value_passes_within_three_sigma_or_the_tolerance() {
        let c = |v: f64, tol: f64| {
            Check::against_value(
                "LAMMPS",
                "c".into(),
                "mu",
                (v, 0.003),
                (0.40, 0.004),
                tol,
                String::new(),
            )
        };
        // Combined error 0.005: 3 sigma = 0.015.
        assert_eq!(c(0.414, 0.0).outcome, Outcome::Pass);
        assert_eq!(c(0.416, 0.0).outcome, Outcome::Fail);
        // 5 % of 0.4 = 0.02 allows more.
        assert_eq!(c(0.416, 0.05).outcome, Outcome::Pass);
        assert!((c(0.41, 0.0).sigmas() - 2.0).abs() < 1e-9);
        assert!((c(0.41, 0.0).relative() - 0.025).abs() < 1e-9);
        assert!(c(f64::NAN, 0.0).outcome == Outcome::NoData);
    }

    #[test]
    fn a_range_passes_inside_or_within_two_sigma() {
        let r =
            |v: f64| Check::against_range("c".into(), "mu_c", (v, 0.005), (0.10, 0.12), "".into());
        assert_eq!(r(0.11).outcome, Outcome::Pass);
        assert_eq!(r(0.129).outcome, Outcome::Pass);
        assert_eq!(r(0.131).outcome, Outcome::Fail);
        assert_eq!(r(0.11).sigmas(), 0.0);
        assert!((r(0.13).sigmas() - 2.0).abs() < 1e-9);
        assert!(!all_passed(&[r(0.11), r(0.2)]));
        assert!(all_passed(&[
            r(0.11),
            Check::claim("c".into(), "x", None, "".into())
        ]));
    }
}
