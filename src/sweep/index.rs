//! `runs.csv`: one row per run of a sweep, its parameters, its status and
//! every steady-state mean with its standard error (from the run's
//! `summary.json`); and the reader that `rodflow fit` and `rodflow plot` use.

use super::spec::PlannedRun;
use super::Status;
use crate::error::DataError;
use crate::io::write_atomic;
use crate::observe::summary_json::{Num, Summary};
use crate::observe::timeseries::{CLOCK_COLUMNS, COLUMNS};
use std::collections::BTreeMap;
use std::path::Path;

/// Parameter columns always present, whether varied or not.
pub const STANDARD_PARAMETERS: &[&str] = &[
    crate::config::keys::name::ASPECT_RATIO,
    crate::config::keys::name::FRICTION,
    crate::config::keys::name::INERTIAL_NUMBER,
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
                    let c = s.column_named(q);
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

/// A steady mean with its standard error (NaN where `runs.csv` has none).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Measured {
    pub mean: f64,
    pub err: f64,
}

/// One row of `runs.csv`, read back.
#[derive(Clone, Debug, PartialEq)]
pub struct RunRow {
    pub run: String,
    pub status: Status,
    /// The parameter columns as written (numbers, booleans or text).
    pub params: BTreeMap<String, String>,
    /// Every quantity with a finite mean.
    pub quantities: BTreeMap<String, Measured>,
    pub steady_from_strain: Option<f64>,
    pub strain: Option<f64>,
    pub window_cut_at_half_the_run: Option<bool>,
    /// The columns that drift within the steady window.
    pub drift: Vec<String>,
    pub power_balance_residual: Option<Measured>,
    pub error: Option<String>,
    /// Runs combined into this row ([`RunsTable::combine_seeds`]; 1 for a
    /// single run).
    pub seeds: usize,
}

impl RunRow {
    /// A row with no parameters, quantities or window (to be filled in).
    pub fn new(run: &str, status: Status) -> Self {
        RunRow {
            run: run.to_string(),
            status,
            params: BTreeMap::new(),
            quantities: BTreeMap::new(),
            steady_from_strain: None,
            strain: None,
            window_cut_at_half_the_run: None,
            drift: Vec::new(),
            power_balance_residual: None,
            error: None,
            seeds: 1,
        }
    }

    /// A numeric parameter (missing, empty or not a number: `None`).
    pub fn param(&self, key: &str) -> Option<f64> {
        self.params
            .get(key)
            .and_then(|s| s.parse::<f64>().ok())
            .filter(|x| x.is_finite())
    }

    /// A quantity's steady mean and error.
    pub fn measured(&self, quantity: &str) -> Option<Measured> {
        self.quantities.get(quantity).copied()
    }

    /// A quantity's mean and error, both finite.
    pub fn with_error(&self, quantity: &str) -> Option<(f64, f64)> {
        let m = self.measured(quantity)?;
        m.err.is_finite().then_some((m.mean, m.err))
    }
}

/// `runs.csv` read back.
#[derive(Clone, Debug)]
pub struct RunsTable {
    /// The parameter columns, in file order.
    pub parameters: Vec<String>,
    pub rows: Vec<RunRow>,
}

fn parse_status(text: &str) -> Option<Status> {
    [
        Status::Pending,
        Status::Running,
        Status::Done,
        Status::Failed,
        Status::Interrupted,
    ]
    .into_iter()
    .find(|s| s.as_str() == text)
}

impl RunsTable {
    pub fn read(dir: &Path) -> Result<Self, DataError> {
        let path = dir.join("runs.csv");
        // Opened first, so that a missing file is an `io::Error` (NotFound).
        let file = std::fs::File::open(&path).map_err(|e| DataError::Read {
            path: path.clone(),
            source: e.into(),
            hint: Some(format!("is {} a sweep directory?", dir.display())),
        })?;
        let mut r = csv::Reader::from_reader(std::io::BufReader::new(file));
        let header: Vec<String> = r
            .headers()
            .map_err(DataError::read(&path))?
            .iter()
            .map(String::from)
            .collect();
        let first = quantities().next().expect("columns");
        let parameters: Vec<String> = header
            .iter()
            .skip(2)
            .take_while(|c| c.as_str() != first)
            .cloned()
            .collect();
        let column: std::collections::HashMap<&str, usize> = header
            .iter()
            .enumerate()
            .map(|(i, h)| (h.as_str(), i))
            .collect();
        let mut rows = Vec::new();
        for (k, rec) in r.records().enumerate() {
            let rec = rec.map_err(DataError::read(&path))?;
            let cell = |name: &str| {
                column
                    .get(name)
                    .and_then(|&i| rec.get(i))
                    .filter(|v| !v.is_empty())
            };
            let num = |name: &str| {
                cell(name)
                    .and_then(|v| v.parse::<f64>().ok())
                    .filter(|x| x.is_finite())
            };
            let status = cell("status").unwrap_or_default();
            let status = parse_status(status).ok_or_else(|| DataError::Value {
                path: path.clone(),
                row: k + 2,
                message: format!(
                    "status `{status}` is not one of pending, running, done, failed, interrupted"
                ),
            })?;
            let quantities = quantities()
                .filter_map(|q| {
                    let mean = num(q)?;
                    let err = num(&format!("{q}_err")).unwrap_or(f64::NAN);
                    Some((q.to_string(), Measured { mean, err }))
                })
                .collect();
            rows.push(RunRow {
                run: cell("run").unwrap_or_default().to_string(),
                status,
                params: parameters
                    .iter()
                    .map(|p| (p.clone(), cell(p).unwrap_or_default().to_string()))
                    .collect(),
                quantities,
                steady_from_strain: num("steady_from_strain"),
                strain: num("strain"),
                window_cut_at_half_the_run: cell("window_cut_at_half_the_run")
                    .and_then(|v| v.parse().ok()),
                drift: cell("drift")
                    .map(|d| d.split(';').map(String::from).collect())
                    .unwrap_or_default(),
                power_balance_residual: num("power_balance_residual").map(|mean| Measured {
                    mean,
                    err: num("power_balance_residual_err").unwrap_or(f64::NAN),
                }),
                error: cell("error").map(String::from),
                seeds: num("seeds").map_or(1, |n| n as usize),
            });
        }
        Ok(Self { parameters, rows })
    }

    /// Finished runs only.
    pub fn done(&self) -> impl Iterator<Item = &RunRow> {
        self.rows.iter().filter(|r| r.status == Status::Done)
    }

    /// The parameter columns.
    pub fn parameters(&self) -> Vec<String> {
        self.parameters.clone()
    }
}

/// The parameter that repeats a run instead of changing it: runs that
/// differ only in it are combined by [`RunsTable::combine_seeds`].
pub const SEED: &str = crate::config::keys::name::SEED;

/// The mean of one quantity over seeds, its error the larger of the
/// seeds' errors combined (`sqrt(sum e^2) / n`) and the scatter of their
/// means (`sd / sqrt(n)`); either alone where the other is not finite.
pub fn mean_over_seeds(values: &[Measured]) -> Measured {
    let n = values.len() as f64;
    let mean = values.iter().map(|v| v.mean).sum::<f64>() / n;
    let stated = values.iter().map(|v| v.err * v.err).sum::<f64>().sqrt() / n;
    let scatter = if values.len() > 1 {
        (values.iter().map(|v| (v.mean - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt() / n.sqrt()
    } else {
        f64::NAN
    };
    let err = match (stated.is_finite(), scatter.is_finite()) {
        (true, true) => stated.max(scatter),
        (true, false) => stated,
        (false, true) => scatter,
        (false, false) => f64::NAN,
    };
    Measured { mean, err }
}

impl RunsTable {
    /// The finished runs with runs that differ only in [`SEED`] combined
    /// into one row: each quantity the mean over the seeds, its error the
    /// larger of the seeds' errors combined (`sqrt(sum e^2) / n`) and the
    /// scatter of their means (`sd / sqrt(n)`), so that neither stated
    /// errors that are too small nor a lucky agreement of few seeds hides
    /// the other. The seed parameter is dropped and `seeds` counts them;
    /// `run` is the first seed's run (whose distribution files the figures
    /// show). Without a seed parameter: the finished runs.
    pub fn combine_seeds(&self) -> RunsTable {
        let done: Vec<&RunRow> = self.done().collect();
        if !self.parameters.iter().any(|p| p == SEED) {
            return RunsTable {
                parameters: self.parameters.clone(),
                rows: done.into_iter().cloned().collect(),
            };
        }
        let others: Vec<&String> = self.parameters.iter().filter(|p| *p != SEED).collect();
        let mut groups: Vec<(Vec<String>, Vec<&RunRow>)> = Vec::new();
        for row in done {
            let key: Vec<String> = others
                .iter()
                .map(|p| row.params.get(*p).cloned().unwrap_or_default())
                .collect();
            match groups.iter_mut().find(|(k, _)| *k == key) {
                Some((_, rows)) => rows.push(row),
                None => groups.push((key, vec![row])),
            }
        }
        let rows = groups
            .into_iter()
            .map(|(_, rows)| {
                let mut out = rows[0].clone();
                out.params.remove(SEED);
                out.quantities.clear();
                for q in quantities() {
                    let values: Vec<Measured> = rows.iter().filter_map(|r| r.measured(q)).collect();
                    if values.len() != rows.len() {
                        continue;
                    }
                    out.quantities
                        .insert(q.to_string(), mean_over_seeds(&values));
                }
                out.seeds = rows.len();
                out
            })
            .collect();
        RunsTable {
            parameters: others.into_iter().cloned().collect(),
            rows,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reading_a_directory_without_runs_csv_or_with_a_bad_status_says_which_file_and_row() {
        let dir = tempfile::tempdir().unwrap();
        let e = RunsTable::read(dir.path()).unwrap_err();
        assert!(matches!(e, DataError::Read { .. }), "{e:?}");
        let text = e.to_string();
        assert!(text.starts_with("reading "), "{text}");
        assert!(text.contains("runs.csv"), "{text}");
        assert!(text.ends_with("a sweep directory?)"), "{text}");

        std::fs::write(
            dir.path().join("runs.csv"),
            "run,status,mu\na,done,0.3\nb,fine,0.4\n",
        )
        .unwrap();
        let e = RunsTable::read(dir.path()).unwrap_err();
        match &e {
            DataError::Value { row, message, .. } => {
                assert_eq!(*row, 3);
                assert!(message.contains("`fine`"), "{message}");
            }
            other => panic!("{other:?}"),
        }
    }

    fn table(rows: &[(&str, &str, &str, f64, f64)]) -> RunsTable {
        let rows = rows
            .iter()
            .map(|(run, status, seed, mu, err)| RunRow {
                params: [
                    ("shear.inertial_number".to_string(), "0.1".to_string()),
                    (SEED.to_string(), seed.to_string()),
                ]
                .into(),
                quantities: [(
                    "mu".to_string(),
                    Measured {
                        mean: *mu,
                        err: *err,
                    },
                )]
                .into(),
                ..RunRow::new(run, parse_status(status).unwrap())
            })
            .collect();
        RunsTable {
            parameters: vec!["shear.inertial_number".into(), SEED.into()],
            rows,
        }
    }

    #[test]
    fn one_quantity_over_seeds_takes_the_larger_of_stated_and_scatter() {
        let m = |mean, err| Measured { mean, err };
        let c = mean_over_seeds(&[m(1.0, 0.1), m(1.0, 0.1)]);
        assert_eq!(c.mean, 1.0);
        assert!((c.err - 0.1 / 2f64.sqrt()).abs() < 1e-12);
        let c = mean_over_seeds(&[m(1.0, 0.001), m(2.0, 0.001)]);
        assert_eq!(c.mean, 1.5);
        assert!((c.err - 0.5).abs() < 1e-12);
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
        assert_eq!(r.run, "a_seed1");
        assert_eq!(r.seeds, 2);
        let mu = r.measured("mu").unwrap();
        assert!((mu.mean - 0.42).abs() < 1e-12);
        assert!((mu.err - 0.02).abs() < 1e-12);
        // Seeds that agree better than their errors keep the stated error.
        let t = table(&[
            ("b1", "done", "1", 0.42, 0.01),
            ("b2", "done", "2", 0.4201, 0.01),
        ]);
        let r = &t.combine_seeds().rows[0];
        assert!((r.measured("mu").unwrap().err - 0.01 / 2f64.sqrt()).abs() < 1e-12);
    }
}
