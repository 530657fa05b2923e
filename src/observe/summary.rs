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

use super::blocking::{ar1_error, mean_and_error, Estimate};
use super::steady::{judged, mser_truncation, BATCH, SLOW_COLUMNS, STEADY_COLUMNS};
use super::summary_json::{
    ColumnSummary, DriftRecord, PowerBalance, PrecisionRecord, SteadyWindow, Stopped, Summary,
};
use super::timeseries::{col, Column, Row, CLOCK_COLUMNS, COLUMNS};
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
            let alpha = config.particles.aspect_ratio;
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
            if alpha > 1.0 && !at_limit {
                match settled_from(rows, d, limit) {
                    Some(s) => (s.max(d), "MSER-5, then the alignment settled"),
                    None => {
                        at_limit = true;
                        (limit, "MSER-5; the alignment did not settle")
                    }
                }
            } else {
                (d, "MSER-5")
            }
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
pub fn averages(rows: &[Row], window: &Window, check: &DriftCheck) -> Summary {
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
        } else if err == 0.0 {
            x.len() as f64
        } else {
            f64::NAN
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
        drift_not_judged: check.not_judged.iter().map(|c| c.to_string()).collect(),
        drift: check
            .drifts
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

/// The index of a column named by one of this module's lists (all of
/// them made of [`Column`] names).
fn column(name: &str) -> usize {
    Column::named(name)
        .expect("a column of the time series")
        .index()
}

/// Columns checked for a drift within the steady window (for spheres
/// without the orientation's).
pub const DRIFT_COLUMNS: &[&str] = &[
    Column::mu.name(),
    Column::p_yy.name(),
    Column::phi.name(),
    Column::z.name(),
    Column::S.name(),
    Column::theta.name(),
];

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

/// Rods: the first row, from `from` on and at most `limit`, in steps of
/// 5 batches, after which none of [`SLOW_COLUMNS`] trends: each is judged
/// (its fluctuations' correlation time measured) and does not drift
/// ([`drift`]), and the window does not start inside a relaxation of
/// [`START_COLUMNS`] ([`starts_settled`]). `None`: they still trend, or
/// cannot be judged, wherever the window starts before `limit`.
pub fn settled_from(rows: &[Row], from: usize, limit: usize) -> Option<usize> {
    let step = 5 * BATCH;
    let mut cut = from;
    while cut <= limit {
        let rest = &rows[cut..];
        if rest.len() >= 40
            && SLOW_COLUMNS
                .iter()
                .all(|c| column_drift(rest, c) == Ok(None))
            && START_COLUMNS.iter().all(|c| starts_settled(rows, rest, c))
        {
            return Some(cut);
        }
        cut += step;
    }
    None
}

/// Columns whose value at the start of a rod's window must already be the
/// steady one ([`starts_settled`]).
pub const START_COLUMNS: &[&str] = &[Column::mu.name(), Column::S.name(), Column::theta.name()];

/// The part of the relaxation ([`starts_settled`]) a window's start may
/// still show.
pub const START_SHARE: f64 = 0.1;

/// Whether the window `rest` (the tail of `rows`) starts settled in column
/// `name`: the mean of its first fifth lies within the larger of
/// [`DRIFT_SIGMAS`] combined standard errors and [`START_SHARE`] of the
/// relaxation (the distance of the run's first unit of strain from the
/// steady value) of the mean of its second half, both errors with the
/// second half's correlation time. The halves test of [`drift`] judges the
/// fluctuations about a straight line; a relaxation in the first part of
/// the window is curved and, read as slow noise about the line, widens the
/// halves' errors until it passes: this test catches it. Where the first
/// fifth is shorter than twice the second half's correlation time (the
/// slow wandering of the orientation at high friction) it does not judge,
/// and the halves test decides alone; where that correlation time cannot
/// be measured at all (the second half still trends or swings), the
/// errors are white noise's, and in effect only a tenth of the
/// relaxation is allowed.
fn starts_settled(rows: &[Row], rest: &[Row], name: &str) -> bool {
    let k = column(name);
    let x: Vec<f64> = rest.iter().map(|r| r[k]).collect();
    if !x.iter().all(|v| v.is_finite()) {
        return true;
    }
    let (head, tail) = (&x[..x.len() / 5], &x[x.len() / 2..]);
    // A second half too correlated for its correlation time to be measured
    // (it still trends or swings on its own length) is judged with the
    // errors of white noise: in effect only a tenth of the relaxation is
    // allowed.
    let tau = match ar1_error(tail).0 {
        t if t.is_finite() => t,
        _ => 0.5,
    };
    let ((m1, e1), (m2, e2)) = (mean_with_tau(head, tau), mean_with_tau(tail, tau));
    if !(e1.is_finite() && e2.is_finite()) {
        return true;
    }
    let first: Vec<f64> = rows
        .iter()
        .take_while(|r| r[col::strain] <= 1.0)
        .map(|r| r[k])
        .filter(|v| v.is_finite())
        .collect();
    let relaxation = if first.is_empty() {
        0.0
    } else {
        (first.iter().sum::<f64>() / first.len() as f64 - m2).abs()
    };
    (m1 - m2).abs() <= (DRIFT_SIGMAS * e1.hypot(e2)).max(START_SHARE * relaxation)
}

/// The drift check of a window: the columns that drift, and those whose
/// drift cannot be judged because their error is not measurable there.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct DriftCheck {
    pub drifts: Vec<Drift>,
    pub not_judged: Vec<&'static str>,
}

/// `mean +- err` with as many decimals as the error's two leading digits
/// need (`0.001234 +- 0.000021`, not `0.0012 +- 2.1e-5`), so that two
/// such values printed side by side show how far apart they are.
pub fn with_error(mean: f64, err: f64) -> String {
    if !(err.is_finite() && err > 0.0) {
        return format!("{mean:.6}");
    }
    let decimals = (1 - err.log10().floor() as i32).clamp(0, 12) as usize;
    format!("{mean:.decimals$} +- {err:.decimals$}")
}

/// The columns of [`DRIFT_COLUMNS`] (for spheres without the orientation's)
/// whose means over the two halves of `kept` differ by more than
/// [`DRIFT_SIGMAS`] combined standard errors: the series still relaxes or
/// wanders on times comparable to the window, so its error bar (which
/// assumes it does not) is too small. The fluctuations are measured about
/// the straight line that fits the window best, so that a trend is judged
/// against the noise around it, not taken for a long correlation time:
/// their correlation time on the whole window ([`ar1_error`]; a half alone
/// is too short to measure it) and each half's own variance about the line
/// make each half's error. A column whose fluctuations' correlation time
/// the window cannot measure is not judged; windows of fewer than 40 rows
/// are not judged at all.
pub fn drift(kept: &[Row], alpha: f64) -> DriftCheck {
    let mut out = DriftCheck::default();
    if kept.len() < 40 {
        return out;
    }
    for name in judged(DRIFT_COLUMNS, alpha) {
        match column_drift(kept, name) {
            Ok(Some(d)) => out.drifts.push(d),
            Ok(None) => {}
            Err(NotJudged) => out.not_judged.push(name),
        }
    }
    out
}

/// A column whose drift a window cannot judge.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NotJudged;

/// [`drift`] of one column of `kept` (at least 40 rows).
fn column_drift(kept: &[Row], name: &'static str) -> Result<Option<Drift>, NotJudged> {
    let k = column(name);
    let x: Vec<f64> = kept.iter().map(|r| r[k]).collect();
    if !x.iter().all(|v| v.is_finite()) {
        return Err(NotJudged);
    }
    let noise = about_the_line(&x);
    let (tau, _) = ar1_error(&noise);
    if !tau.is_finite() {
        return Err(NotJudged);
    }
    let half = x.len() / 2;
    let part = |values: &[f64], noise: &[f64]| {
        let m = values.iter().sum::<f64>() / values.len() as f64;
        (m, mean_with_tau(noise, tau).1)
    };
    let (first, second) = (
        part(&x[..half], &noise[..half]),
        part(&x[half..], &noise[half..]),
    );
    let sigmas = (first.0 - second.0).abs() / (first.1.powi(2) + second.1.powi(2)).sqrt();
    Ok((sigmas > DRIFT_SIGMAS).then_some(Drift {
        column: name,
        first,
        second,
        sigmas,
    }))
}

/// `x` less the straight line that fits it best (least squares against
/// the index).
fn about_the_line(x: &[f64]) -> Vec<f64> {
    let n = x.len() as f64;
    let tm = (n - 1.0) / 2.0;
    let xm = x.iter().sum::<f64>() / n;
    let (mut sxt, mut stt) = (0.0, 0.0);
    for (k, v) in x.iter().enumerate() {
        let t = k as f64 - tm;
        sxt += t * (v - xm);
        stt += t * t;
    }
    let slope = if stt > 0.0 { sxt / stt } else { 0.0 };
    x.iter()
        .enumerate()
        .map(|(k, v)| v - xm - slope * (k as f64 - tm))
        .collect()
}

/// Mean and standard error of `x` for an integrated correlation time of
/// `tau` samples, `sqrt(2 tau sigma^2 / n)`, the variance corrected for
/// the sample mean (`(n - 1) / (n - 2 tau)`).
fn mean_with_tau(x: &[f64], tau: f64) -> (f64, f64) {
    let n = x.len() as f64;
    let m = x.iter().sum::<f64>() / n;
    let s2 = x.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / (n - 1.0);
    let g = (2.0 * tau).max(1.0);
    if n <= g {
        return (m, f64::NAN);
    }
    (m, (s2 * (n - 1.0) / (n - g) * g / n).sqrt())
}

/// How well a run's rows pin down the steady mean of the quantity of
/// `run.target_stderr` (`run.target_quantity`, mu by default).
#[derive(Clone, Debug, PartialEq)]
pub struct Precision {
    pub quantity: &'static str,
    /// Its standard error over the steady window ([`Estimate`]; NaN where
    /// not measurable).
    pub stderr: f64,
    /// It drifts between the halves of the window ([`drift`]).
    pub drifts: bool,
    /// Rods: the slow columns ([`SLOW_COLUMNS`]) that drift, or whose
    /// drift cannot be judged yet: the grains are still aligning, or the
    /// window is too short to tell.
    pub unsettled: Vec<&'static str>,
    /// The transient detection cut at its limit (the steady state may not
    /// have begun).
    pub at_limit: bool,
}

impl Precision {
    pub fn of(rows: &[Row], config: &Config) -> Self {
        let window = steady_window(rows, config);
        let kept = kept(rows, &window);
        let quantity =
            super::timeseries::measured(&config.run.target_quantity).unwrap_or(Column::mu.name());
        let e = Estimate::of(&finite_column(kept, column(quantity)));
        let alpha = config.particles.aspect_ratio;
        let check = drift(kept, alpha);
        let unsettled = judged(SLOW_COLUMNS, alpha)
            .filter(|c| check.not_judged.contains(c) || check.drifts.iter().any(|d| d.column == *c))
            .collect();
        Precision {
            quantity,
            stderr: e.stderr,
            drifts: check.drifts.iter().any(|d| d.column == quantity)
                || check.not_judged.contains(&quantity),
            unsettled,
            at_limit: window.at_limit,
        }
    }

    /// Whether the error bar is at most `target` and to be believed: it
    /// was measurable, the quantity does not drift, the alignment has
    /// settled (rods) and the steady window is not cut at its limit.
    pub fn meets(&self, target: f64) -> bool {
        self.stderr.is_finite()
            && self.stderr <= target
            && !self.drifts
            && self.unsettled.is_empty()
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
    let record = PrecisionRecord {
        quantity: p.quantity.to_string(),
        target_stderr: target,
        stderr: p.stderr.into(),
        drifts: p.drifts,
        error_judged: p.stderr.is_finite(),
        unsettled: p.unsettled.iter().map(|c| c.to_string()).collect(),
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

/// The steady-state statistics of a finished run directory recomputed
/// from its `timeseries.csv` and `config.toml` with this version's
/// estimators (window, errors, drift, power balance), keeping the old
/// `summary.json`'s run record, distributions and order verdict: for runs
/// made before an estimator changed (`rodflow summary DIR`). Columns the
/// file lacks (written by an older version) are NaN.
pub fn restate(dir: &std::path::Path) -> Result<Summary, crate::error::DataError> {
    use crate::error::DataError;
    let missing = |message: &str| DataError::Missing {
        dir: dir.to_path_buf(),
        message: message.to_string(),
    };
    let path = dir.join("timeseries.csv");
    let mut reader = csv::Reader::from_path(&path).map_err(DataError::read(&path))?;
    let header: Vec<String> = reader
        .headers()
        .map_err(DataError::read(&path))?
        .iter()
        .map(String::from)
        .collect();
    let at: Vec<Option<usize>> = COLUMNS
        .iter()
        .map(|c| header.iter().position(|h| h == c))
        .collect();
    let mut rows: Vec<Row> = Vec::new();
    for (k, rec) in reader.records().enumerate() {
        let rec = rec.map_err(DataError::read(&path))?;
        let row: Row = at
            .iter()
            .map(|a| {
                a.and_then(|i| rec.get(i))
                    .and_then(|v| v.parse().ok())
                    .unwrap_or(f64::NAN)
            })
            .collect();
        if !row[col::strain].is_finite() {
            return Err(DataError::Value {
                path: path.clone(),
                row: k + 2,
                message: "no strain".into(),
            });
        }
        rows.push(row);
    }
    if rows.is_empty() {
        return Err(missing("timeseries.csv has no rows"));
    }
    let config = std::fs::read_to_string(dir.join("config.toml"))
        .ok()
        .and_then(|t| Config::from_toml(&t).ok())
        .ok_or_else(|| missing("no readable config.toml"))?;
    let window = steady_window(&rows, &config);
    let check = drift(kept(&rows, &window), config.particles.aspect_ratio);
    let mut out = averages(&rows, &window, &check);
    if let Some(old) = Summary::read(dir) {
        out.run = old.run;
        out.distributions = old.distributions;
        out.ordered = old.ordered;
        out.particle_steps_per_second = old.particle_steps_per_second;
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_with_errors_get_the_digits_of_their_error() {
        assert_eq!(with_error(0.00123456, 2.1e-5), "0.001235 +- 0.000021");
        assert_eq!(with_error(0.5312, 0.0035), "0.5312 +- 0.0035");
        assert_eq!(with_error(14.7, 0.82), "14.70 +- 0.82");
        assert_eq!(with_error(1.0, f64::NAN), "1.000000");
    }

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
        assert!(drift(&rows(400, |_| 0.5), 2.0).drifts.is_empty());
        let d = drift(&rows(400, |k| 0.5 + 1e-4 * k as f64), 2.0).drifts;
        assert_eq!(d.len(), 1, "{d:?}");
        assert_eq!(d[0].column, "mu");
        assert!(d[0].second.0 > d[0].first.0 && d[0].sigmas > DRIFT_SIGMAS);
        // Too short a window is not judged.
        assert!(drift(&rows(30, |k| k as f64), 2.0).drifts.is_empty());
    }

    /// Rows whose `theta` and `S` fall across the window (rods still
    /// aligning) and whose other columns are noise.
    fn aligning(n: usize) -> Vec<Row> {
        (0..n)
            .map(|k| {
                let mut r: Row = vec![1.0; COLUMNS.len()];
                let jitter = ((k * 7919) % 101) as f64 / 101.0 - 0.5;
                for c in [col::mu, col::p_yy, col::phi, col::z] {
                    r[c] = 0.5 + 0.01 * jitter;
                }
                r[col::theta] = 20.0 - 0.01 * k as f64 + 0.3 * jitter;
                r[col::S] = 0.5 + 1e-4 * k as f64 + 0.003 * jitter;
                r
            })
            .collect()
    }

    #[test]
    fn the_alignment_is_judged_for_rods_only() {
        let rows = aligning(600);
        let rods = drift(&rows, 2.0);
        let mut columns: Vec<_> = rods.drifts.iter().map(|d| d.column).collect();
        columns.sort();
        assert_eq!(columns, ["S", "theta"]);
        assert!(drift(&rows, 1.0).drifts.is_empty());
        // Its transient is seen too: the window of rods starts later.
        let mut config = Config::default();
        let rods = steady_window(&rows, &config);
        config.particles.aspect_ratio = 1.0;
        let spheres = steady_window(&rows, &config);
        assert!(rods.first_row > spheres.first_row, "{rods:?} {spheres:?}");
    }

    /// Rows 0.01 strain apart whose `theta` and `S` relax towards their
    /// steady values as `exp(-k / 150)` (a curved relaxation, as the
    /// alignment's) and whose other columns are noise.
    fn relaxing(n: usize) -> Vec<Row> {
        let mut rows = aligning(n);
        for (k, r) in rows.iter_mut().enumerate() {
            let jitter = ((k * 7919) % 101) as f64 / 101.0 - 0.5;
            let e = (-(k as f64) / 150.0).exp();
            r[col::strain] = 0.01 * (k + 1) as f64;
            r[col::theta] = 15.0 + 20.0 * e + 0.3 * jitter;
            r[col::S] = 0.5 - 0.2 * e + 0.003 * jitter;
        }
        rows
    }

    #[test]
    fn a_window_does_not_start_inside_a_curved_relaxation() {
        let rows = relaxing(1000);
        // From row 150 theta is still 7 degrees above its steady value.
        assert!(!starts_settled(&rows, &rows[150..], "theta"));
        assert!(!starts_settled(&rows, &rows[150..], "S"));
        // From row 700 (0.2 degrees off) it has settled; noise has too.
        assert!(starts_settled(&rows, &rows[700..], "theta"));
        assert!(starts_settled(&rows, &rows[700..], "S"));
        assert!(starts_settled(&rows, &rows[150..], "mu"));
        // A window whose second half still swings (over 3000 rows: its
        // correlation time cannot be measured) is held to a tenth of the
        // relaxation: not settled.
        let mut slow = relaxing(1000);
        for (k, r) in slow.iter_mut().enumerate() {
            r[col::theta] = 15.0 + 3.0 * (std::f64::consts::TAU * k as f64 / 3000.0).sin();
        }
        let tail: Vec<f64> = slow[600..].iter().map(|r| r[col::theta]).collect();
        let (tau, _) = ar1_error(&tail);
        assert!(
            !tau.is_finite(),
            "its correlation time is measurable: {tau}"
        );
        assert!(!starts_settled(&slow, &slow[200..], "theta"));
        // The window waits for it: what is left of the relaxation over
        // its first fifth is within a tenth of the relaxation (the first
        // unit of strain's distance from the steady value), and it starts
        // no later than it needs to.
        let w = steady_window(&rows, &Config::default());
        assert!(!w.at_limit, "{w:?}");
        let excess = |rows: std::ops::Range<usize>| {
            let n = rows.len() as f64;
            rows.map(|k| 20.0 * (-(k as f64) / 150.0).exp())
                .sum::<f64>()
                / n
        };
        let head = excess(w.first_row..w.first_row + (1000 - w.first_row) / 5);
        assert!(head < 0.1 * excess(0..100) + 0.05, "{w:?}: {head}");
        assert!(w.first_row < 400, "{w:?}");
    }

    #[test]
    fn a_run_does_not_stop_on_its_error_bar_while_the_rods_align() {
        let rows = aligning(600);
        let mut config = Config::default();
        config.run.target_stderr = 0.01;
        let p = Precision::of(&rows, &config);
        assert!(p.stderr < 0.01, "{p:?}");
        assert!(!p.unsettled.is_empty() && !p.meets(0.01), "{p:?}");
        config.particles.aspect_ratio = 1.0;
        let p = Precision::of(&rows, &config);
        assert!(p.unsettled.is_empty() && p.meets(0.01), "{p:?}");
    }
}
