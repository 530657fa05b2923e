//! The steady-state summary: mean, standard error and number of
//! independent samples of every time-series column over the steady window,
//! plus run information. Written as `summary.json`.
//!
//! The window starts at the end of the start-up transient: found by
//! MSER-5 (`observe::steady`) with `output.transient = "auto"`, or at
//! `output.average_from` of the run with `"fixed"`. Errors are the larger
//! of block averaging and the integrated autocorrelation time
//! (`observe::blocking::Estimate`); `n_eff = var / stderr^2` is the number
//! of independent samples they imply.

use super::blocking::{mean_and_error, Estimate};
use super::steady::{mser_truncation, BATCH, STEADY_COLUMNS};
use super::summary_json::{
    ColumnSummary, DriftRecord, MuPrecision, PowerBalance, SteadyWindow, Stopped, Summary,
};
use super::timeseries::{col, column, Row, CLOCK_COLUMNS, COLUMNS};
use crate::config::{Config, Transient};

/// The steady window: first row, its strain, and how it was found.
#[derive(Clone, Debug, PartialEq)]
pub struct Window {
    pub first_row: usize,
    pub from_strain: f64,
    pub to_strain: f64,
    pub method: &'static str,
    /// MSER cut at its limit (half the rows): the transient may be longer
    /// than the run can show; run longer.
    pub at_limit: bool,
}

/// Where the steady state starts in `rows`.
pub fn steady_window(rows: &[Row], config: &Config) -> Window {
    let strain = col::strain;
    let to_strain = rows.last().map_or(0.0, |r| r[strain]);
    let mut at_limit = false;
    let (first_row, method) = match config.output.transient {
        Transient::Fixed => {
            // A run that stops on its error bar has no fixed length.
            let length = if config.run.target_stderr > 0.0 {
                to_strain
            } else {
                config.run.strain
            };
            let from = config.output.average_from * length;
            (
                rows.iter()
                    .position(|r| r[strain] >= from)
                    .unwrap_or(rows.len()),
                "fixed",
            )
        }
        Transient::Auto => {
            let d = STEADY_COLUMNS
                .iter()
                .map(|name| {
                    let k = column(name);
                    let x: Vec<f64> = rows.iter().map(|r| r[k]).collect();
                    if x.iter().all(|v| v.is_finite()) {
                        mser_truncation(&x)
                    } else {
                        0
                    }
                })
                .max()
                .unwrap_or(0);
            // The largest cut mser_truncation can make.
            let limit = (rows.len() / BATCH) / 2 * BATCH;
            at_limit = rows.len() >= 4 * BATCH && d >= limit;
            (d, "MSER-5")
        }
    };
    // The strain at the start of the first kept interval.
    let from_strain = match first_row {
        0 => 0.0,
        k if k <= rows.len() => rows[k - 1][strain],
        _ => to_strain,
    };
    Window {
        first_row: first_row.min(rows.len()),
        from_strain,
        to_strain,
        method,
        at_limit,
    }
}

/// The finite values of column `k` of `rows`.
fn finite_column(rows: &[Row], k: usize) -> Vec<f64> {
    rows.iter()
        .map(|r| r[k])
        .filter(|v| v.is_finite())
        .collect()
}

/// The rows of the steady window.
pub fn kept<'a>(rows: &'a [Row], window: &Window) -> &'a [Row] {
    &rows[window.first_row.min(rows.len())..]
}

/// The statistics of every column over the window's rows, the power
/// balance and the window with its `drifts` ([`drift`]): a [`Summary`]
/// whose run record the runner fills in.
pub fn averages(rows: &[Row], window: &Window, drifts: &[Drift]) -> Summary {
    let kept = kept(rows, window);
    let mut out = Summary::default();
    for (k, name) in COLUMNS.iter().enumerate() {
        if CLOCK_COLUMNS.contains(name) {
            continue;
        }
        let x = finite_column(kept, k);
        let e = Estimate::of(&x);
        let (mean, err) = (e.mean, e.stderr);
        let var = if x.len() > 1 {
            x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (x.len() - 1) as f64
        } else {
            f64::NAN
        };
        let n_eff = if err > 0.0 {
            var / (err * err)
        } else {
            x.len() as f64
        };
        out.columns.insert(
            name.to_string(),
            ColumnSummary {
                mean: mean.into(),
                stderr: err.into(),
                n_eff: n_eff.into(),
                stderr_blocking: e.blocking.into(),
                stderr_autocorrelation: e.autocorrelation.into(),
                tau_rows: e.tau.into(),
            },
        );
    }
    out.power_balance = power_balance(kept);
    out.steady_window = SteadyWindow {
        from_strain: window.from_strain.into(),
        to_strain: window.to_strain.into(),
        rows: kept.len(),
        method: window.method.to_string(),
        cut_at_half_the_run: window.at_limit,
        drift: drifts
            .iter()
            .map(|d| DriftRecord {
                column: d.column.to_string(),
                first_half: d.first.0.into(),
                first_half_stderr: d.first.1.into(),
                second_half: d.second.0.into(),
                second_half_stderr: d.second.1.into(),
                sigmas: d.sigmas.into(),
            })
            .collect(),
    };
    out
}

/// Columns checked for a drift within the steady window.
pub const DRIFT_COLUMNS: &[&str] = &["mu", "p_yy", "phi", "z", "S", "theta"];

/// Two halves further apart than this many combined standard errors count
/// as a drift (about 3 in 1000 by chance per column, for errors that are
/// right).
pub const DRIFT_SIGMAS: f64 = 3.0;

/// A column whose two halves of the window disagree.
#[derive(Clone, Debug, PartialEq)]
pub struct Drift {
    pub column: &'static str,
    /// `(mean, stderr)` of the first and second half.
    pub first: (f64, f64),
    pub second: (f64, f64),
    pub sigmas: f64,
}

/// The columns of [`DRIFT_COLUMNS`] whose means over the two halves of
/// `kept` differ by more than [`DRIFT_SIGMAS`] combined block-averaging
/// errors: the series wanders on times comparable to the window, so its
/// error bar (which assumes it does not) is too small. Windows of fewer
/// than 40 rows are not judged.
pub fn drift(kept: &[Row]) -> Vec<Drift> {
    if kept.len() < 40 {
        return Vec::new();
    }
    let half = kept.len() / 2;
    DRIFT_COLUMNS
        .iter()
        .filter_map(|&name| {
            let k = column(name);
            let part = |rows: &[Row]| {
                let x: Vec<f64> = rows
                    .iter()
                    .map(|r| r[k])
                    .filter(|v| v.is_finite())
                    .collect();
                mean_and_error(&x)
            };
            let (first, second) = (part(&kept[..half]), part(&kept[half..]));
            let sigmas = (first.0 - second.0).abs() / (first.1.powi(2) + second.1.powi(2)).sqrt();
            (sigmas > DRIFT_SIGMAS).then_some(Drift {
                column: name,
                first,
                second,
                sigmas,
            })
        })
        .collect()
}

/// How well a run's rows pin down the steady mean of mu (the test of
/// `run.target_stderr`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Precision {
    /// Standard error of mu over the steady window ([`Estimate`]).
    pub mu_stderr: f64,
    /// The correlation time of mu was measured within the window.
    pub mu_error_judged: bool,
    /// mu drifts between the halves of the window ([`drift`]).
    pub mu_drifts: bool,
    /// The transient detection cut at its limit (the steady state may not
    /// have begun).
    pub at_limit: bool,
}

impl Precision {
    pub fn of(rows: &[Row], config: &Config) -> Self {
        let window = steady_window(rows, config);
        let kept = kept(rows, &window);
        let e = Estimate::of(&finite_column(kept, col::mu));
        Precision {
            mu_stderr: e.stderr,
            mu_error_judged: e.judged(),
            mu_drifts: drift(kept).iter().any(|d| d.column == "mu"),
            at_limit: window.at_limit,
        }
    }

    /// Whether the error bar of mu is at most `target` and to be believed:
    /// its correlation time was measured, mu does not drift and the steady
    /// window is not cut at its limit.
    pub fn meets(&self, target: f64) -> bool {
        self.mu_stderr.is_finite()
            && self.mu_stderr <= target
            && self.mu_error_judged
            && !self.mu_drifts
            && !self.at_limit
    }
}

/// Why a finished run stopped, for `summary.json`: `"strain"` (it ran to
/// `run.strain`), `"target_stderr"` (mu's error bar reached
/// `run.target_stderr`) or `"max_strain"` (it did not, by `run.max_strain`).
pub fn stop_reason(rows: &[Row], config: &Config) -> Stopped {
    let target = config.run.target_stderr;
    if target <= 0.0 {
        return Stopped::Strain {
            strain: config.run.strain,
        };
    }
    let p = Precision::of(rows, config);
    let record = MuPrecision {
        target_stderr: target,
        mu_stderr: p.mu_stderr.into(),
        mu_drifts: p.mu_drifts,
        mu_error_judged: p.mu_error_judged,
        window_cut_at_limit: p.at_limit,
        min_strain: config.run.strain,
        max_strain: config.run.max_strain,
    };
    if p.meets(target) {
        Stopped::TargetStderr(record)
    } else {
        Stopped::MaxStrain(record)
    }
}

/// `sigma_xy gamma_dot V = P_coll + P_slide + P_open + P_box + dE/dt` over
/// the window: the means of the powers, and the relative residual
/// `<shear_power - P_coll - P_slide - P_open - P_box - dE/dt> / <shear_power>`
/// with its error (block averaging of the per-row values). `dE/dt` is the
/// change of the stored energy (kinetic, rotational, elastic: values at the
/// rows' ends) over each row: it averages to zero in a steady state, but
/// taking it out of each row leaves only the sampling noise of the powers
/// in the residual's error, not the energy the packing stores and releases
/// on the time of the window.
pub fn power_balance(kept: &[Row]) -> PowerBalance {
    let (w, c, s) = (col::shear_power, col::P_coll, col::P_slide);
    let (o, b) = (col::P_open, col::P_box);
    let mean = |k: usize| kept.iter().map(|r| r[k]).sum::<f64>() / kept.len() as f64;
    let mean_work = mean(w);
    let stored =
        |r: &Row| r[col::kinetic_energy] + r[col::rotational_energy] + r[col::elastic_energy];
    let residual: Vec<f64> = kept
        .windows(2)
        .map(|pair| {
            let (before, r) = (&pair[0], &pair[1]);
            let storing = (stored(r) - stored(before)) / (r[col::time] - before[col::time]);
            (r[w] - r[c] - r[s] - r[o] - r[b] - storing) / mean_work
        })
        .collect();
    let (res, err) = mean_and_error(&residual);
    PowerBalance {
        shear_power: mean_work.into(),
        dissipation: (mean(c) + mean(s) + mean(o)).into(),
        collisional: mean(c).into(),
        sliding: mean(s).into(),
        opening: mean(o).into(),
        box_control: mean(b).into(),
        residual: res.into(),
        residual_stderr: err.into(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Rows whose `mu` follows `f(k)` plus a deterministic jitter.
    fn rows(n: usize, f: impl Fn(usize) -> f64) -> Vec<Row> {
        (0..n)
            .map(|k| {
                let mut r: Row = vec![1.0; COLUMNS.len()];
                let jitter = ((k * 7919) % 101) as f64 / 101.0 - 0.5;
                r[col::mu] = f(k) + 0.01 * jitter;
                r
            })
            .collect()
    }

    #[test]
    fn a_trend_across_the_window_is_a_drift_and_noise_is_not() {
        assert!(drift(&rows(400, |_| 0.5)).is_empty());
        let d = drift(&rows(400, |k| 0.5 + 1e-4 * k as f64));
        assert_eq!(d.len(), 1, "{d:?}");
        assert_eq!(d[0].column, "mu");
        assert!(d[0].second.0 > d[0].first.0 && d[0].sigmas > DRIFT_SIGMAS);
        // Too short a window is not judged.
        assert!(drift(&rows(30, |k| k as f64)).is_empty());
    }
}
