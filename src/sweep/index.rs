//! `runs.csv`: one row per run of a sweep, its parameters, its status and
//! every steady-state mean with its standard error (from the run's
//! `summary.json`); and the reader that `rodflow fit` and `rodflow plot` use.

use super::spec::PlannedRun;
use super::Status;
use crate::io::write_atomic;
use crate::observe::summary_json::{Num, Summary};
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
        let summary = (*status == Status::Done)
            .then(|| Summary::read(&dir.join("runs").join(&run.name)))
            .flatten();
        let num = |x: Num| x.finite().map(|v| v.to_string()).unwrap_or_default();
        match &summary {
            Some(s) => {
                for q in quantities() {
                    let c = s.column(q);
                    rec.push(num(c.mean));
                    rec.push(num(c.stderr));
                }
                rec.push(num(s.steady_window.from_strain));
                rec.push(num(s.run.strain.into()));
                rec.push(s.steady_window.cut_at_half_the_run.to_string());
                // The columns that drift within the steady window, `;`-separated.
                let drift: Vec<&str> = s
                    .steady_window
                    .drift
                    .iter()
                    .map(|d| d.column.as_str())
                    .collect();
                rec.push(drift.join(";"));
                rec.push(num(s.power_balance.residual));
                rec.push(num(s.power_balance.residual_stderr));
            }
            None => rec.extend(std::iter::repeat_n(
                String::new(),
                2 * quantities().count() + 6,
            )),
        }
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

/// The parameter that repeats a run instead of changing it: runs that
/// differ only in it are combined by [`RunsTable::combine_seeds`].
pub const SEED: &str = "run.seed";

impl RunsTable {
    /// The finished runs with runs that differ only in [`SEED`] combined
    /// into one row: each quantity the mean over the seeds, its error the
    /// larger of the seeds' errors combined (`sqrt(sum e^2) / n`) and the
    /// scatter of their means (`sd / sqrt(n)`), so that neither stated
    /// errors that are too small nor a lucky agreement of few seeds hides
    /// the other. The seed column is dropped, a `seeds` column (their
    /// number) appended; `run` is the first seed's run (whose distribution
    /// files the figures show). Without a seed column: the finished runs.
    pub fn combine_seeds(&self) -> RunsTable {
        let params = self.parameters();
        let done: Vec<&BTreeMap<String, String>> = self.done().collect();
        if !params.iter().any(|p| p == SEED) {
            return RunsTable {
                header: self.header.clone(),
                rows: done.into_iter().cloned().collect(),
            };
        }
        let others: Vec<&String> = params.iter().filter(|p| *p != SEED).collect();
        let mut groups: Vec<(Vec<String>, Vec<&BTreeMap<String, String>>)> = Vec::new();
        for row in done {
            let key: Vec<String> = others
                .iter()
                .map(|p| row.get(*p).cloned().unwrap_or_default())
                .collect();
            match groups.iter_mut().find(|(k, _)| *k == key) {
                Some((_, rows)) => rows.push(row),
                None => groups.push((key, vec![row])),
            }
        }
        let mut header: Vec<String> = self.header.iter().filter(|c| *c != SEED).cloned().collect();
        header.push("seeds".into());
        let rows = groups
            .into_iter()
            .map(|(_, rows)| {
                let mut out = rows[0].clone();
                out.remove(SEED);
                let n = rows.len() as f64;
                for q in quantities() {
                    let err_key = format!("{q}_err");
                    let values: Vec<(f64, f64)> = rows
                        .iter()
                        .filter_map(|r| {
                            Some((number(r, q)?, number(r, &err_key).unwrap_or(f64::NAN)))
                        })
                        .collect();
                    if values.len() != rows.len() {
                        continue;
                    }
                    let mean = values.iter().map(|v| v.0).sum::<f64>() / n;
                    let stated = values.iter().map(|v| v.1 * v.1).sum::<f64>().sqrt() / n;
                    let scatter = if values.len() > 1 {
                        (values.iter().map(|v| (v.0 - mean).powi(2)).sum::<f64>() / (n - 1.0))
                            .sqrt()
                            / n.sqrt()
                    } else {
                        f64::NAN
                    };
                    out.insert(q.to_string(), mean.to_string());
                    let err = match (stated.is_finite(), scatter.is_finite()) {
                        (true, true) => stated.max(scatter),
                        (true, false) => stated,
                        (false, true) => scatter,
                        (false, false) => f64::NAN,
                    };
                    out.insert(
                        err_key,
                        if err.is_finite() {
                            err.to_string()
                        } else {
                            String::new()
                        },
                    );
                }
                out.insert("seeds".into(), rows.len().to_string());
                out
            })
            .collect();
        RunsTable { header, rows }
    }
}

/// A column of a row as a number (missing or empty: `None`).
pub fn number(row: &BTreeMap<String, String>, key: &str) -> Option<f64> {
    row.get(key)
        .and_then(|s| s.parse::<f64>().ok())
        .filter(|x| x.is_finite())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn table(rows: &[(&str, &str, &str, f64, f64)]) -> RunsTable {
        let header: Vec<String> = ["run", "status", "shear.inertial_number", SEED]
            .iter()
            .map(|s| s.to_string())
            .chain(quantities().flat_map(|q| [q.to_string(), format!("{q}_err")]))
            .collect();
        let rows = rows
            .iter()
            .map(|(run, status, seed, mu, err)| {
                let mut r = BTreeMap::new();
                r.insert("run".to_string(), run.to_string());
                r.insert("status".to_string(), status.to_string());
                r.insert("shear.inertial_number".to_string(), "0.1".to_string());
                r.insert(SEED.to_string(), seed.to_string());
                r.insert("mu".to_string(), mu.to_string());
                r.insert("mu_err".to_string(), err.to_string());
                r
            })
            .collect();
        RunsTable { header, rows }
    }

    #[test]
    fn seeds_are_combined_with_the_larger_of_stated_and_scatter_errors() {
        // Stated errors 0.01 each: combined 0.01/sqrt(2) ~ 0.0071; the means
        // 0.40 and 0.44 scatter by sd/sqrt(2) = 0.02.
        let t = table(&[
            ("a_seed1", "done", "1", 0.40, 0.01),
            ("a_seed2", "done", "2", 0.44, 0.01),
            ("a_seed3", "failed", "3", 9.0, 0.01),
        ]);
        let c = t.combine_seeds();
        assert_eq!(c.rows.len(), 1);
        assert!(!c.parameters().contains(&SEED.to_string()));
        let r = &c.rows[0];
        assert_eq!(r["run"], "a_seed1");
        assert_eq!(r["seeds"], "2");
        assert!((number(r, "mu").unwrap() - 0.42).abs() < 1e-12);
        assert!((number(r, "mu_err").unwrap() - 0.02).abs() < 1e-12);
        // Seeds that agree better than their errors keep the stated error.
        let t = table(&[
            ("b1", "done", "1", 0.42, 0.01),
            ("b2", "done", "2", 0.4201, 0.01),
        ]);
        let r = &t.combine_seeds().rows[0];
        assert!((number(r, "mu_err").unwrap() - 0.01 / 2f64.sqrt()).abs() < 1e-12);
    }
}
