//! The steady-state summary: mean, standard error and number of
//! independent samples of every time-series column over the steady window,
//! plus run information. Written as `summary.json`.
//!
//! The window starts at the end of the start-up transient: found by
//! MSER-5 (`observe::steady`) with `output.transient = "auto"`, or at
//! `output.average_from` of the run with `"fixed"`. Errors come from block
//! averaging (`observe::blocking`); `n_eff = var / stderr^2` is the number
//! of independent samples they imply.

use super::blocking::mean_and_error;
use super::steady::{mser_truncation, BATCH, STEADY_COLUMNS};
use super::timeseries::{column, Row, CLOCK_COLUMNS, COLUMNS};
use crate::config::{Config, Transient};
use serde_json::{json, Map, Value};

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
    let strain = column("strain");
    let to_strain = rows.last().map_or(0.0, |r| r[strain]);
    let mut at_limit = false;
    let (first_row, method) = match config.output.transient {
        Transient::Fixed => {
            let from = config.output.average_from * config.run.strain;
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

/// `{column: {"mean", "stderr", "n_eff"}}` over `rows[window.first_row..]`,
/// and `"steady_window"`.
pub fn averages(rows: &[Row], window: &Window) -> Map<String, Value> {
    let kept = &rows[window.first_row.min(rows.len())..];
    let mut out = Map::new();
    for (k, name) in COLUMNS.iter().enumerate() {
        if CLOCK_COLUMNS.contains(name) {
            continue;
        }
        let x: Vec<f64> = kept
            .iter()
            .map(|r| r[k])
            .filter(|v| v.is_finite())
            .collect();
        let (mean, err) = mean_and_error(&x);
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
        out.insert(
            name.to_string(),
            json!({ "mean": finite(mean), "stderr": finite(err), "n_eff": finite(n_eff) }),
        );
    }
    out.insert("power_balance".into(), power_balance(kept));
    out.insert(
        "steady_window".into(),
        json!({
            "from_strain": window.from_strain,
            "to_strain": window.to_strain,
            "rows": kept.len(),
            "method": window.method,
            "cut_at_half_the_run": window.at_limit,
        }),
    );
    out
}

fn finite(x: f64) -> Value {
    if x.is_finite() {
        json!(x)
    } else {
        Value::Null
    }
}

/// `sigma_xy gamma_dot V = P_coll + P_slide` over the window: the means,
/// the relative residual `1 - (<P_coll> + <P_slide>) / <shear_power>` and
/// its error (block averaging of the per-row difference).
pub fn power_balance(kept: &[Row]) -> Value {
    let (w, c, s) = (column("shear_power"), column("P_coll"), column("P_slide"));
    let work: Vec<f64> = kept.iter().map(|r| r[w]).collect();
    let (mean_work, _) = mean_and_error(&work);
    let residual: Vec<f64> = kept
        .iter()
        .map(|r| (r[w] - r[c] - r[s]) / mean_work)
        .collect();
    let (res, err) = mean_and_error(&residual);
    json!({
        "shear_power": finite(mean_work),
        "dissipation": finite(mean_work * (1.0 - res)),
        "residual": finite(res),
        "residual_stderr": finite(err),
    })
}
