//! The steady-state summary: mean and standard error of every time-series
//! column over the averaging window (rows with strain >= `average_from` of
//! the run), plus run information. Written as `summary.json`.

use super::blocking::mean_and_error;
use super::timeseries::{Row, CLOCK_COLUMNS, COLUMNS};
use serde_json::{json, Map, Value};

/// `{column: {"mean": .., "stderr": ..}}` over the rows with `strain >= from`.
pub fn averages(rows: &[Row], from_strain: f64) -> Map<String, Value> {
    let strain_col = COLUMNS
        .iter()
        .position(|c| *c == "strain")
        .expect("strain column");
    let window: Vec<&Row> = rows
        .iter()
        .filter(|r| r[strain_col] >= from_strain)
        .collect();
    let mut out = Map::new();
    for (k, name) in COLUMNS.iter().enumerate() {
        if CLOCK_COLUMNS.contains(name) {
            continue;
        }
        let x: Vec<f64> = window.iter().map(|r| r[k]).collect();
        let (mean, err) = mean_and_error(&x);
        out.insert(
            name.to_string(),
            json!({ "mean": finite(mean), "stderr": finite(err) }),
        );
    }
    out
}

fn finite(x: f64) -> Value {
    if x.is_finite() {
        json!(x)
    } else {
        Value::Null
    }
}
