//! The sweep file: a run configuration (its sections fix values for every
//! run) plus a `[sweep]` table naming the values to vary.
//!
//! ```toml
//! [sweep]
//! base = "base.toml"          # optional, relative to this file; default: built-in
//! jobs = 0                    # concurrent runs; 0: cores / threads_per_run
//! threads_per_run = 1
//! order = "longest"           # or "shortest": which runs start first
//!
//! [sweep.vary]                # the grid is the product of these lists
//! particles.aspect_ratio = [1.0, 2.0]
//! contact.friction = [0.01, 0.4]
//! shear.inertial_number = { from = 1e-3, to = 1e-1, count = 5, log = true }
//!
//! [particles]                 # fixed for every run, as in a run config
//! count = 300
//!
//! [[sweep.where]]             # settings for some runs only (repeatable)
//! when = { particles.aspect_ratio = [2.0] }   # varied keys, the values matched
//! run.max_strain = 30.0       # then section.key = value, as in a run config
//! ```
//!
//! A `[[sweep.where]]` entry applies to the runs whose varied values match
//! every key of its `when` (a value or a list of values), after the
//! sweep file's own sections and before the varied values; the runs it
//! does not match keep the configuration (and so the hash, and a finished
//! run its `done`) they have without it. Later entries win over earlier
//! ones. Range values are rounded to 4 significant digits
//! (`1e-3, 3.162e-3, ...`).

use crate::config::{overrides, Config};
use crate::error::ConfigError;
use std::path::{Path, PathBuf};
use thiserror::Error;

#[derive(Debug, Error)]
pub enum SpecError {
    #[error("invalid sweep file: {message}")]
    Parse {
        message: String,
        span: Option<std::ops::Range<usize>>,
    },
    /// A bad value at `path` of the sweep file (table names, then the key).
    #[error("{message}")]
    Value { path: Vec<String>, message: String },
    #[error("reading {path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    /// The configuration of one run of the grid is invalid.
    #[error("run {run}: {error}")]
    Run { run: String, error: ConfigError },
}

/// One varied key and its values, in the order they are run.
#[derive(Clone, Debug)]
pub struct Axis {
    pub key: String,
    pub values: Vec<toml::Value>,
}

/// A parsed sweep file.
#[derive(Clone, Debug)]
pub struct SweepSpec {
    /// The sweep file's text and shown name (for diagnostics).
    pub text: String,
    pub name: String,
    /// The base configuration's text ("" for the built-in default) and name.
    pub base_text: String,
    pub base_name: String,
    /// `section.key=value` fixed by the sweep file's own sections.
    pub fixed: Vec<String>,
    pub axes: Vec<Axis>,
    /// `[[sweep.where]]`: settings for the runs that match.
    pub wheres: Vec<Where>,
    /// Concurrent runs (0: cores / threads_per_run).
    pub jobs: usize,
    pub threads_per_run: usize,
    /// Which runs each worker starts first.
    pub order: Order,
}

/// One `[[sweep.where]]` entry: the `section.key=value` settings of the
/// runs whose varied values match `when`.
#[derive(Clone, Debug)]
pub struct Where {
    /// Varied key and the values it must take (any of them), every key.
    pub when: Vec<(String, Vec<toml::Value>)>,
    pub sets: Vec<String>,
}

impl Where {
    fn matches(&self, params: &[(String, toml::Value)]) -> bool {
        self.when.iter().all(|(key, values)| {
            params
                .iter()
                .any(|(k, v)| k == key && values.iter().any(|w| same_value(v, w)))
        })
    }
}

/// `sweep.order`: the order in which a worker takes its runs, by estimated
/// cost.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Order {
    /// Longest first (the default): the last runs to finish are short, so
    /// the workers end together.
    Longest,
    /// Shortest first: a sweep that will be stopped and resumed over days
    /// has whole rows of cheap runs early.
    Shortest,
}

/// One run of the grid.
#[derive(Clone, Debug)]
pub struct PlannedRun {
    /// Directory name, from the varied values, e.g. `alpha2_mup0.4_I0.01`.
    pub name: String,
    /// The varied `(key, value)` of this run, in axis order.
    pub params: Vec<(String, toml::Value)>,
    /// Every `--set` that makes its configuration from the base.
    pub sets: Vec<String>,
    pub config: Config,
}

/// Keys put first in run names, with their short names.
const ALIASES: &[(&str, &str)] = &[
    (crate::config::keys::name::ASPECT_RATIO, "alpha"),
    (crate::config::keys::name::FRICTION, "mup"),
    (crate::config::keys::name::INERTIAL_NUMBER, "I"),
];

/// `--only KEY=VALUE`: the runs whose varied `key` has `value`.
#[derive(Clone, Debug, PartialEq)]
pub struct Only {
    pub key: String,
    pub value: toml::Value,
}

impl Only {
    pub fn matches(&self, run: &PlannedRun) -> bool {
        run.params
            .iter()
            .any(|(k, v)| *k == self.key && same_value(v, &self.value))
    }
}

/// Equal values, numbers compared to 9 significant digits (`2` is `2.0`).
fn same_value(a: &toml::Value, b: &toml::Value) -> bool {
    let number = |v: &toml::Value| match v {
        toml::Value::Integer(n) => Some(*n as f64),
        toml::Value::Float(x) => Some(*x),
        _ => None,
    };
    match (number(a), number(b)) {
        (Some(x), Some(y)) => (x - y).abs() <= 1e-9 * x.abs().max(y.abs()),
        _ => a == b,
    }
}

impl SweepSpec {
    /// Parse `--only KEY=VALUE` (KEY a varied key or its short name: alpha,
    /// mup, I) against this sweep's axes.
    pub fn only(&self, text: &str) -> Result<Only, String> {
        let keys = || {
            self.axes
                .iter()
                .map(|a| a.key.as_str())
                .collect::<Vec<_>>()
                .join(", ")
        };
        let Some((key, value)) = text.split_once('=') else {
            return Err(format!(
                "--only {text}: expected KEY=VALUE with KEY one of the varied keys ({})",
                keys()
            ));
        };
        let key = key.trim();
        let key = ALIASES
            .iter()
            .find(|(_, short)| *short == key)
            .map_or(key, |(full, _)| full);
        let Some(axis) = self.axes.iter().find(|a| a.key == key) else {
            return Err(format!(
                "--only {text}: `{key}` is not varied by this sweep (varied: {})",
                keys()
            ));
        };
        let value: toml::Value = toml::from_str::<toml::Table>(&format!("v = {}", value.trim()))
            .ok()
            .and_then(|mut t| t.remove("v"))
            .unwrap_or_else(|| toml::Value::String(value.trim().to_string()));
        if !axis.values.iter().any(|v| same_value(v, &value)) {
            let values: Vec<String> = axis.values.iter().map(|v| v.to_string()).collect();
            return Err(format!(
                "--only {text}: {key} takes the values {} in this sweep",
                values.join(", ")
            ));
        }
        Ok(Only {
            key: key.to_string(),
            value,
        })
    }

    /// Read the sweep file at `path` (and its base file, if named).
    pub fn read(path: &Path) -> Result<Self, SpecError> {
        let text = std::fs::read_to_string(path).map_err(|source| SpecError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let dir = path.parent().unwrap_or(Path::new("."));
        Self::parse(&text, &path.display().to_string(), dir)
    }

    /// Parse sweep-file `text`; a `base` file is looked for relative to `dir`.
    pub fn parse(text: &str, name: &str, dir: &Path) -> Result<Self, SpecError> {
        let table: toml::Table = toml::from_str(text).map_err(|e| SpecError::Parse {
            message: e.message().to_string(),
            span: e.span(),
        })?;
        let value_error = |path: &[&str], message: String| SpecError::Value {
            path: path.iter().map(|s| s.to_string()).collect(),
            message,
        };
        let Some(toml::Value::Table(sweep)) = table.get("sweep") else {
            return Err(value_error(
                &[],
                "a sweep file needs a [sweep] table with [sweep.vary] listing the values to vary"
                    .into(),
            ));
        };
        for key in sweep.keys() {
            if !["base", "jobs", "threads_per_run", "order", "vary", "where"]
                .contains(&key.as_str())
            {
                return Err(value_error(
                    &["sweep", key],
                    format!(
                        "unknown key `sweep.{key}`: allowed are base, jobs, threads_per_run, \
                         order, vary, where"
                    ),
                ));
            }
        }
        let count = |key: &str, default: i64, min: i64| -> Result<usize, SpecError> {
            match sweep.get(key) {
                None => Ok(default as usize),
                Some(toml::Value::Integer(n)) if *n >= min => Ok(*n as usize),
                Some(v) => Err(value_error(
                    &["sweep", key],
                    format!("`sweep.{key}` = {v} is out of range: allowed is an integer >= {min}"),
                )),
            }
        };
        let jobs = count("jobs", 0, 0)?;
        let threads_per_run = count("threads_per_run", 1, 1)?;
        let order = match sweep.get("order") {
            None => Order::Longest,
            Some(toml::Value::String(o)) if o == "longest" => Order::Longest,
            Some(toml::Value::String(o)) if o == "shortest" => Order::Shortest,
            Some(v) => {
                return Err(value_error(
                    &["sweep", "order"],
                    format!(
                        "`sweep.order` = {v} is out of range: allowed is \"longest\" (longest \
                         runs first, the default) or \"shortest\""
                    ),
                ))
            }
        };
        let (base_text, base_name) = match sweep.get("base") {
            None => (String::new(), "the built-in default".to_string()),
            Some(toml::Value::String(file)) => {
                let path = dir.join(file);
                let text = std::fs::read_to_string(&path).map_err(|e| {
                    value_error(
                        &["sweep", "base"],
                        format!("cannot read the base configuration {}: {e}", path.display()),
                    )
                })?;
                (text, path.display().to_string())
            }
            Some(v) => {
                return Err(value_error(
                    &["sweep", "base"],
                    format!("`sweep.base` = {v}: expected a file name"),
                ))
            }
        };
        let mut fixed = Vec::new();
        for (section, value) in &table {
            if section == "sweep" {
                continue;
            }
            let toml::Value::Table(keys) = value else {
                return Err(value_error(
                    &[section],
                    format!(
                        "`{section}` must be a section of the run configuration, e.g. [particles]"
                    ),
                ));
            };
            for (key, v) in keys {
                fixed.push(format!("{section}.{key}={v}"));
            }
        }
        let mut axes = Vec::new();
        match sweep.get("vary") {
            Some(toml::Value::Table(vary)) => collect_axes(vary, "", &mut axes)?,
            _ => {
                return Err(value_error(
                    &["sweep"],
                    "missing [sweep.vary]: list the values of at least one key, e.g. \
                     contact.friction = [0.1, 0.4]"
                        .into(),
                ))
            }
        }
        // Run names and the grid's order: alpha, mu_p, I first (slowest to
        // fastest), then the other keys alphabetically.
        axes.sort_by_key(|a| (rank(&a.key), a.key.clone()));
        if axes.is_empty() {
            return Err(value_error(
                &["sweep", "vary"],
                "[sweep.vary] lists no key to vary".into(),
            ));
        }
        let wheres =
            match sweep.get("where") {
                None => Vec::new(),
                Some(toml::Value::Array(entries)) => entries
                    .iter()
                    .enumerate()
                    .map(|(i, entry)| parse_where(i, entry, &axes))
                    .collect::<Result<_, _>>()?,
                Some(_) => return Err(value_error(
                    &["sweep", "where"],
                    "`sweep.where` must be written as [[sweep.where]] tables, each with `when` \
                     and the settings of the runs it matches"
                        .into(),
                )),
            };
        Ok(Self {
            text: text.to_string(),
            name: name.to_string(),
            base_text,
            base_name,
            fixed,
            axes,
            wheres,
            jobs,
            threads_per_run,
            order,
        })
    }

    /// Every run of the grid (the first axis varies slowest), each
    /// configuration validated.
    pub fn plan(&self) -> Result<Vec<PlannedRun>, SpecError> {
        let total: usize = self.axes.iter().map(|a| a.values.len()).product();
        let mut runs = Vec::with_capacity(total);
        for mut k in 0..total {
            let mut pick = vec![0; self.axes.len()];
            for (a, axis) in self.axes.iter().enumerate().rev() {
                pick[a] = k % axis.values.len();
                k /= axis.values.len();
            }
            let params: Vec<(String, toml::Value)> = self
                .axes
                .iter()
                .zip(&pick)
                .map(|(a, &i)| (a.key.clone(), a.values[i].clone()))
                .collect();
            let name = params
                .iter()
                .map(|(k, v)| short_name(k, v))
                .collect::<Vec<_>>()
                .join("_");
            let mut sets = self.fixed.clone();
            for w in self.wheres.iter().filter(|w| w.matches(&params)) {
                sets.extend(w.sets.iter().cloned());
            }
            sets.extend(params.iter().map(|(k, v)| format!("{k}={v}")));
            let config =
                overrides::resolve(&self.base_text, &sets).map_err(|error| SpecError::Run {
                    run: name.clone(),
                    error,
                })?;
            runs.push(PlannedRun {
                name,
                params,
                sets,
                config,
            });
        }
        let mut names: Vec<&str> = runs.iter().map(|r| r.name.as_str()).collect();
        names.sort_unstable();
        if let Some(w) = names.windows(2).find(|w| w[0] == w[1]) {
            return Err(SpecError::Value {
                path: vec!["sweep".into(), "vary".into()],
                message: format!("two runs would both be named {}: a value is repeated", w[0]),
            });
        }
        Ok(runs)
    }
}

fn rank(key: &str) -> usize {
    ALIASES
        .iter()
        .position(|(a, _)| *a == key)
        .unwrap_or(ALIASES.len())
}

fn collect_axes(table: &toml::Table, prefix: &str, axes: &mut Vec<Axis>) -> Result<(), SpecError> {
    for (k, v) in table {
        let key = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        let path = || {
            let mut p = vec!["sweep".to_string(), "vary".to_string()];
            p.extend(key.split('.').map(str::to_string));
            p
        };
        let values = match v {
            toml::Value::Array(values) if !values.is_empty() => values.clone(),
            toml::Value::Table(t) if t.contains_key("from") => {
                range(t).map_err(|message| SpecError::Value {
                    path: path(),
                    message: format!("`sweep.vary.{key}`: {message}"),
                })?
            }
            toml::Value::Table(t) => {
                collect_axes(t, &key, axes)?;
                continue;
            }
            _ => {
                return Err(SpecError::Value {
                    path: path(),
                    message: format!(
                        "`sweep.vary.{key}` = {v}: expected a non-empty list of values or a range \
                         {{ from = .., to = .., count = .., log = true|false }}"
                    ),
                })
            }
        };
        if key.split('.').count() != 2 {
            return Err(SpecError::Value {
                path: path(),
                message: format!("`{key}` must be section.key, e.g. contact.friction"),
            });
        }
        axes.push(Axis { key, values });
    }
    Ok(())
}

/// Entry `i` of `[[sweep.where]]`, checked against the varied `axes`.
fn parse_where(i: usize, entry: &toml::Value, axes: &[Axis]) -> Result<Where, SpecError> {
    let index = i.to_string();
    let error = |tail: &[&str], message: String| {
        let mut path = vec!["sweep".to_string(), "where".to_string(), index.clone()];
        path.extend(tail.iter().map(|s| s.to_string()));
        SpecError::Value { path, message }
    };
    let n = i + 1;
    let toml::Value::Table(entry) = entry else {
        return Err(error(
            &[],
            format!("[[sweep.where]] entry {n} must be a table"),
        ));
    };
    let Some(toml::Value::Table(when_table)) = entry.get("when") else {
        return Err(error(
            &[],
            format!(
                "[[sweep.where]] entry {n} needs `when`, the varied values it applies to, e.g. \
                 when = {{ particles.aspect_ratio = [2.5, 3.0] }}"
            ),
        ));
    };
    let mut when = Vec::new();
    let mut flat = Vec::new();
    flatten(when_table, "", &mut flat);
    for (key, value) in flat {
        let tail: Vec<&str> = std::iter::once("when").chain(key.split('.')).collect();
        let Some(axis) = axes.iter().find(|a| a.key == key) else {
            let varied: Vec<&str> = axes.iter().map(|a| a.key.as_str()).collect();
            return Err(error(
                &tail,
                format!(
                    "unknown key `{key}` in [[sweep.where]] entry {n}'s `when`: it matches varied \
                     keys only ({})",
                    varied.join(", ")
                ),
            ));
        };
        let values = match value {
            toml::Value::Array(v) => v.clone(),
            v => vec![v.clone()],
        };
        if let Some(v) = values
            .iter()
            .find(|v| !axis.values.iter().any(|a| same_value(a, v)))
        {
            let taken: Vec<String> = axis.values.iter().map(|v| v.to_string()).collect();
            return Err(error(
                &tail,
                format!(
                    "[[sweep.where]] entry {n}: `{key}` = {v} is none of the values it takes in \
                     this sweep ({}); such an entry would match no run",
                    taken.join(", ")
                ),
            ));
        }
        when.push((key, values));
    }
    if when.is_empty() {
        return Err(error(
            &["when"],
            format!("[[sweep.where]] entry {n}: `when` names no varied key"),
        ));
    }
    let mut sets = Vec::new();
    for (section, value) in entry.iter().filter(|(k, _)| *k != "when") {
        let toml::Value::Table(keys) = value else {
            return Err(error(
                &[section],
                format!(
                    "[[sweep.where]] entry {n}: `{section}` must be a section.key setting, e.g. \
                     run.max_strain = 30.0"
                ),
            ));
        };
        for (key, v) in keys {
            let full = format!("{section}.{key}");
            if axes.iter().any(|a| a.key == full) {
                return Err(error(
                    &[section, key],
                    format!(
                        "[[sweep.where]] entry {n} sets `{full}`, which [sweep.vary] varies: the \
                         varied value would win"
                    ),
                ));
            }
            sets.push(format!("{full}={v}"));
        }
    }
    if sets.is_empty() {
        return Err(error(
            &[],
            format!(
                "[[sweep.where]] entry {n} sets nothing (write section.key = value after `when`)"
            ),
        ));
    }
    Ok(Where { when, sets })
}

/// The leaves of nested tables as `(dotted key, value)`.
fn flatten(table: &toml::Table, prefix: &str, out: &mut Vec<(String, toml::Value)>) {
    for (k, v) in table {
        let key = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        match v {
            toml::Value::Table(t) => flatten(t, &key, out),
            v => out.push((key, v.clone())),
        }
    }
}

/// `{ from, to, count, log }` as a list of values.
fn range(t: &toml::Table) -> Result<Vec<toml::Value>, String> {
    for k in t.keys() {
        if !["from", "to", "count", "log"].contains(&k.as_str()) {
            return Err(format!(
                "unknown key `{k}` in a range: allowed are from, to, count, log"
            ));
        }
    }
    let number = |k: &str| -> Result<f64, String> {
        match t.get(k) {
            Some(toml::Value::Float(x)) => Ok(*x),
            Some(toml::Value::Integer(n)) => Ok(*n as f64),
            _ => Err(format!("a range needs a number `{k}`")),
        }
    };
    let (from, to) = (number("from")?, number("to")?);
    let count = match t.get("count") {
        Some(toml::Value::Integer(n)) if *n >= 1 => *n as usize,
        _ => return Err("a range needs `count`, an integer >= 1".into()),
    };
    let log = match t.get("log") {
        None => false,
        Some(toml::Value::Boolean(b)) => *b,
        Some(_) => return Err("`log` must be true or false".into()),
    };
    if log && (from <= 0.0 || to <= 0.0) {
        return Err("a log range needs from > 0 and to > 0".into());
    }
    Ok((0..count)
        .map(|i| {
            let f = if count == 1 {
                0.0
            } else {
                i as f64 / (count - 1) as f64
            };
            let x = if log {
                (from.ln() + f * (to.ln() - from.ln())).exp()
            } else {
                from + f * (to - from)
            };
            toml::Value::Float(round_significant(x, 4))
        })
        .collect())
}

/// `x` rounded to `digits` significant digits.
pub fn round_significant(x: f64, digits: usize) -> f64 {
    format!("{:.*e}", digits.saturating_sub(1), x)
        .parse()
        .unwrap_or(x)
}

/// `alpha2`, `mup0.4`, `I0.001`, `count300`: the short name of a key and
/// its value, safe in a file name.
fn short_name(key: &str, value: &toml::Value) -> String {
    let head = ALIASES
        .iter()
        .find(|(k, _)| *k == key)
        .map(|(_, a)| a.to_string())
        .unwrap_or_else(|| key.rsplit('.').next().unwrap_or(key).to_string());
    let v = match value {
        toml::Value::Float(x) => format!("{x}"),
        toml::Value::String(s) => s.clone(),
        other => other.to_string(),
    };
    let v: String = v
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || "+-.".contains(c) {
                c
            } else {
                '-'
            }
        })
        .collect();
    format!("{head}{v}")
}

#[cfg(test)]
mod tests {
    use super::*;

    const SPEC: &str = r#"
[sweep]
jobs = 2
[sweep.vary]
shear.inertial_number = { from = 1e-3, to = 1e-1, count = 3, log = true }
contact.friction = [0.1, 1.0]
particles.aspect_ratio = [2.0]
[particles]
count = 300
[run]
strain = 2.0
"#;

    #[test]
    fn grid_names_and_sets() {
        let spec = SweepSpec::parse(SPEC, "s.toml", Path::new(".")).unwrap();
        assert_eq!(spec.jobs, 2);
        let runs = spec.plan().unwrap();
        assert_eq!(runs.len(), 6);
        let names: Vec<&str> = runs.iter().map(|r| r.name.as_str()).collect();
        assert_eq!(names[0], "alpha2_mup0.1_I0.001");
        assert!(names.contains(&"alpha2_mup1_I0.01"), "{names:?}");
        assert!(names.contains(&"alpha2_mup0.1_I0.1"), "{names:?}");
        for r in &runs {
            assert_eq!(r.config.particles.count, 300);
            assert_eq!(r.config.run.strain, 2.0);
            assert_eq!(r.config.particles.aspect_ratio, 2.0);
        }
        // alpha slowest, then mu_p, then I fastest.
        assert_eq!(runs[1].config.shear.inertial_number, 0.01);
        assert_eq!(runs[2].config.shear.inertial_number, 0.1);
        assert_eq!(runs[3].config.contact.friction, 1.0);
        assert_eq!(runs[3].config.shear.inertial_number, 0.001);
    }

    #[test]
    fn where_entries_set_the_runs_they_match_only() {
        let spec = format!(
            "{SPEC}
[[sweep.where]]
when = {{ contact.friction = 1.0 }}
run.max_strain = 30.0
[[sweep.where]]
when = {{ contact.friction = [1.0], shear.inertial_number = [0.1, 0.01] }}
run.max_overlap = 0.3
run.max_strain = 25.0
"
        );
        let plain = SweepSpec::parse(SPEC, "s.toml", Path::new("."))
            .unwrap()
            .plan()
            .unwrap();
        let runs = SweepSpec::parse(&spec, "s.toml", Path::new("."))
            .unwrap()
            .plan()
            .unwrap();
        for (r, p) in runs.iter().zip(&plain) {
            assert_eq!(r.name, p.name);
            let c = &r.config;
            match (c.contact.friction, c.shear.inertial_number) {
                (f, i) if f == 1.0 && i >= 0.01 => {
                    assert_eq!(
                        (c.run.max_strain, c.run.max_overlap),
                        (25.0, 0.3),
                        "{}",
                        r.name
                    )
                }
                (f, _) if f == 1.0 => {
                    assert_eq!(c.run.max_strain, 30.0, "{}", r.name);
                    assert_eq!(c.run.max_overlap, p.config.run.max_overlap);
                }
                // Unmatched runs: the very configuration (and hash) they
                // have without the entries.
                _ => assert_eq!(
                    crate::sweep::disk::hash_of(c),
                    crate::sweep::disk::hash_of(&p.config),
                    "{}",
                    r.name
                ),
            }
        }
    }

    #[test]
    fn bad_where_entries_say_what_is_wrong() {
        let err = |entry: &str| {
            SweepSpec::parse(&format!("{SPEC}\n{entry}"), "s.toml", Path::new("."))
                .and_then(|s| s.plan().map(|_| s))
                .unwrap_err()
                .to_string()
        };
        let cases = [
            ("[[sweep.where]]\nrun.max_strain = 3.0", "needs `when`"),
            (
                "[[sweep.where]]\nwhen = { particles.count = 3 }\nrun.max_strain = 3.0",
                "it matches varied keys only",
            ),
            (
                "[[sweep.where]]\nwhen = { contact.friction = 0.7 }\nrun.max_strain = 3.0",
                "would match no run",
            ),
            (
                "[[sweep.where]]\nwhen = { contact.friction = 1.0 }\ncontact.friction = 2.0",
                "which [sweep.vary] varies",
            ),
            (
                "[[sweep.where]]\nwhen = { contact.friction = 1.0 }",
                "sets nothing",
            ),
            (
                "[[sweep.where]]\nwhen = { contact.friction = 1.0 }\nparticles.count = 0",
                "run alpha2_mup1_I0.001: `particles.count` = 0 is out of range",
            ),
            (
                "[[sweep.where]]\nwhen = { contact.friction = 1.0 }\nrun.max_strian = 30.0",
                "unknown key `run.max_strian`",
            ),
        ];
        for (entry, message) in cases {
            let e = err(entry);
            assert!(e.contains(message), "{entry}: {e}");
        }
    }

    #[test]
    fn log_ranges_are_rounded() {
        let t: toml::Table =
            toml::from_str("from = 1e-3\nto = 1e-1\ncount = 5\nlog = true").unwrap();
        let v: Vec<f64> = range(&t)
            .unwrap()
            .iter()
            .map(|v| v.as_float().unwrap())
            .collect();
        assert_eq!(v, vec![0.001, 0.003162, 0.01, 0.03162, 0.1]);
    }

    #[test]
    fn bad_specs_name_the_key() {
        let err = |text: &str| {
            SweepSpec::parse(text, "s.toml", Path::new("."))
                .and_then(|s| s.plan().map(|_| s))
                .unwrap_err()
                .to_string()
        };
        assert!(err("[particles]\ncount = 3").contains("[sweep]"));
        assert!(err("[sweep]\njobs = 1").contains("missing [sweep.vary]"));
        assert!(
            err("[sweep]\nfoo = 1\n[sweep.vary]\ncontact.friction = [1.0]").contains("sweep.foo")
        );
        assert!(err("[sweep.vary]\ncontact.friction = 0.1").contains("expected a non-empty list"));
        assert!(err(
            "[sweep.vary]\nshear.inertial_number = { from = 0, to = 1, count = 3, log = true }"
        )
        .contains("log range"));
        let e = err("[sweep.vary]\ncontact.friction = [0.1, -0.5]");
        assert!(
            e.contains("run mup-0.5") && e.contains("contact.friction"),
            "{e}"
        );
        assert!(err("[sweep.vary]\ncontact.friction = [0.1, 0.1]").contains("repeated"));
        let e = err("[sweep]\norder = \"fastest\"\n[sweep.vary]\ncontact.friction = [1.0]");
        assert!(
            e.contains("sweep.order") && e.contains("\"shortest\""),
            "{e}"
        );
    }
}
