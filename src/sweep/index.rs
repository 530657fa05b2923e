//! `runs.csv`: one row per run of a sweep, its parameters, its status and
//! every steady-state mean with its standard error (from the run's
//! `summary.json`); and the reader that `rodflow fit` and `rodflow plot` use.

use super::spec::PlannedRun;
use super::Status;
use crate::io::write_atomic;
use crate::observe::timeseries::{CLOCK_COLUMNS, COLUMNS};
use std::collections::BTreeMap;
use std::path::Path;

/// Parameter columns always present, whether varied or not.
pub const STANDARD_PARAMETERS: &[&str] = &[
    "particles.aspect_ratio",
    "contact.friction",
    "shear.inertial_number",
];

/// The measured quantities of a row: every time-series column but the clock.
pub fn quantities() -> impl Iterator<Item = &'static str> {
    COLUMNS
        .iter()
        .copied()
        .filter(|c| !CLOCK_COLUMNS.contains(c))
}

fn parameter_columns(runs: &[PlannedRun]) -> Vec<String> {
    let mut cols: Vec<String> = STANDARD_PARAMETERS.iter().map(|s| s.to_string()).collect();
    for r in runs {
        for (k, _) in &r.params {
            if !cols.contains(k) {
                cols.push(k.clone());
            }
        }
    }
    cols
}

fn config_value(table: &toml::Table, key: &str) -> String {
    let (section, name) = key.split_once('.').unwrap_or((key, ""));
    match table.get(section).and_then(|s| s.get(name)) {
        Some(toml::Value::String(s)) => s.clone(),
        Some(v) => v.to_string(),
        None => String::new(),
    }
}

/// Write `dir/runs.csv` for `runs` with their `statuses` and errors.
pub fn write(
    dir: &Path,
    runs: &[PlannedRun],
    statuses: &[(Status, Option<String>)],
) -> std::io::Result<()> {
    let params = parameter_columns(runs);
    let mut header: Vec<String> = vec!["run".into(), "status".into()];
    header.extend(params.iter().cloned());
    for q in quantities() {
        header.push(q.to_string());
        header.push(format!("{q}_err"));
    }
    header.extend(
        [
            "steady_from_strain",
            "strain",
            "window_cut_at_half_the_run",
            "drift",
            "power_balance_residual",
            "power_balance_residual_err",
            "error",
        ]
        .map(String::from),
    );
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(&header)?;
    for (run, (status, error)) in runs.iter().zip(statuses) {
        let mut rec: Vec<String> = vec![run.name.clone(), status.as_str().into()];
        let table = toml::Table::try_from(&run.config).expect("config serialises");
        rec.extend(params.iter().map(|k| config_value(&table, k)));
        let summary: Option<serde_json::Value> = (*status == Status::Done)
            .then(|| std::fs::read_to_string(dir.join("runs").join(&run.name).join("summary.json")))
            .and_then(Result::ok)
            .and_then(|t| serde_json::from_str(&t).ok());
        let num = |v: &serde_json::Value| v.as_f64().map(|x| x.to_string()).unwrap_or_default();
        let null = serde_json::Value::Null;
        let s = summary.as_ref().unwrap_or(&null);
        for q in quantities() {
            rec.push(num(&s[q]["mean"]));
            rec.push(num(&s[q]["stderr"]));
        }
        rec.push(num(&s["steady_window"]["from_strain"]));
        rec.push(num(&s["run"]["strain"]));
        rec.push(
            s["steady_window"]["cut_at_half_the_run"]
                .as_bool()
                .map(|b| b.to_string())
                .unwrap_or_default(),
        );
        // The columns that drift within the steady window, `;`-separated.
        let drift: Vec<&str> = s["steady_window"]["drift"]
            .as_array()
            .map(|a| a.iter().filter_map(|d| d["column"].as_str()).collect())
            .unwrap_or_default();
        rec.push(drift.join(";"));
        rec.push(num(&s["power_balance"]["residual"]));
        rec.push(num(&s["power_balance"]["residual_stderr"]));
        rec.push(error.clone().unwrap_or_default());
        w.write_record(&rec)?;
    }
    let bytes = w.into_inner().map_err(|e| e.into_error())?;
    write_atomic(&dir.join("runs.csv"), &bytes)
}

/// `runs.csv` read back: one map from column to text per run.
#[derive(Clone, Debug)]
pub struct RunsTable {
    pub header: Vec<String>,
    pub rows: Vec<BTreeMap<String, String>>,
}

impl RunsTable {
    pub fn read(dir: &Path) -> Result<Self, String> {
        let path = dir.join("runs.csv");
        let mut r = csv::Reader::from_path(&path).map_err(|e| {
            format!(
                "reading {}: {e} (is {} a sweep directory?)",
                path.display(),
                dir.display()
            )
        })?;
        let header: Vec<String> = r
            .headers()
            .map_err(|e| format!("reading {}: {e}", path.display()))?
            .iter()
            .map(String::from)
            .collect();
        let mut rows = Vec::new();
        for rec in r.records() {
            let rec = rec.map_err(|e| format!("reading {}: {e}", path.display()))?;
            rows.push(
                header
                    .iter()
                    .cloned()
                    .zip(rec.iter().map(String::from))
                    .collect(),
            );
        }
        Ok(Self { header, rows })
    }

    /// Finished runs only.
    pub fn done(&self) -> impl Iterator<Item = &BTreeMap<String, String>> {
        self.rows
            .iter()
            .filter(|r| r.get("status").map(String::as_str) == Some("done"))
    }

    /// The parameter columns (between `status` and the first quantity).
    pub fn parameters(&self) -> Vec<String> {
        let first = quantities().next().expect("columns");
        self.header
            .iter()
            .skip(2)
            .take_while(|c| c.as_str() != first)
            .cloned()
            .collect()
    }
}

/// A column of a row as a number (missing or empty: `None`).
pub fn number(row: &BTreeMap<String, String>, key: &str) -> Option<f64> {
    row.get(key)
        .and_then(|s| s.parse::<f64>().ok())
        .filter(|x| x.is_finite())
}
