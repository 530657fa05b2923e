//! Is the barostat neutral? The campaign holds `p_yy = p_y` with the
//! proportional law at gain `g = 1` on 1000 grains; a reader must know
//! that neither the gain nor the control shifts what it measures. Read
//! from the committed runs of `validation/barostat/` (run directories:
//! `summary.json` and `config.toml`), the means over seeds of each
//! control at each point, compared for `mu` (allowed [`MU_BIAS`]) and
//! `N2/p` ([`N2_BIAS`]) or 3 combined standard errors, whichever is
//! larger ([`Check::against_value`]):
//! - `g = 1` at 1000 grains against the large-system limit, the
//!   4000-grain runs of both controls (pressure at `g = 1`, imposed
//!   volume) where they exist;
//! - `g = 1` against `g = 0.25` at 1000 grains at every point of the gain
//!   scans (the gain's own effect over a factor 4).
//!
//! Imposed volume at 1000 grains is not a reference: it differs from
//! itself at 4000 grains by more than the barostat does
//! (`validation/barostat/README.md`). The error of a mean over seeds is
//! the larger of the seeds' stated errors combined and their scatter.

use super::{Check, Reference, ValidateError};
use crate::observe::{Column, Summary};
use crate::sweep::index::{mean_over_seeds, Measured};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The group of checks.
pub const BAROSTAT: &str = "barostat";

/// The committed directories of runs (from the repository's root).
pub const DEFAULT_DIRS: &[&str] = &[
    "validation/barostat/gain-scan/runs",
    "validation/barostat/gain-scan-I0.01/runs",
    "validation/barostat/volume/runs",
    "validation/barostat/n4000/runs",
];

/// Allowed bias in `mu` and in `N2/p` (issue "Numbers a physicist can
/// trust", item 2).
pub const MU_BIAS: f64 = 0.003;
pub const N2_BIAS: f64 = 0.005;

/// How the box was held: the barostat's gain (its bit pattern, so that
/// keys order and compare exactly), or imposed volume.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Control {
    Gain(u64),
    Volume,
}

impl Control {
    fn gain(g: f64) -> Self {
        Control::Gain(g.to_bits())
    }
}

/// `(alpha, mu_p, I)` as read (bit patterns, so that they order and
/// compare exactly), the grain count and the control.
pub type Key = ([u64; 3], usize, Control);

/// One run: its point and its `(mean, stderr)` of `mu` and `N2/p`.
struct Run {
    point: [f64; 3],
    particles: usize,
    control: Control,
    mu: (f64, f64),
    n2: (f64, f64),
}

fn read_run(dir: &Path) -> Option<Run> {
    let summary = Summary::read(dir)?;
    let text = std::fs::read_to_string(dir.join("config.toml")).ok()?;
    let config: toml::Table = text.parse().ok()?;
    let get = |section: &str, key: &str| config.get(section)?.get(key).cloned();
    let float = |section: &str, key: &str| {
        get(section, key).and_then(|v| v.as_float().or(v.as_integer().map(|i| i as f64)))
    };
    let control = match get("shear", "control").as_ref().and_then(|v| v.as_str()) {
        Some("volume") => Control::Volume,
        _ => Control::gain(float("shear", "barostat_gain").unwrap_or(1.0)),
    };
    Some(Run {
        point: [
            float("particles", "aspect_ratio")?,
            float("contact", "friction")?,
            float("shear", "inertial_number")?,
        ],
        particles: summary.run.particles,
        control,
        mu: summary.mean(Column::mu),
        n2: summary.mean(Column::N2_over_p),
    })
}

/// The seeds' means of `mu` and `N2/p` per point, grain count and control
/// (`(mean, stderr)`, combined by [`mean_over_seeds`]), and how many seeds.
pub type Groups = BTreeMap<Key, ((f64, f64), (f64, f64), usize)>;

fn measured((mean, err): (f64, f64)) -> Measured {
    Measured { mean, err }
}

fn pair(m: Measured) -> (f64, f64) {
    (m.mean, m.err)
}

fn groups(runs: &[Run]) -> Groups {
    let mut raw: BTreeMap<Key, (Vec<Measured>, Vec<Measured>)> = BTreeMap::new();
    for r in runs {
        if !(r.mu.0.is_finite() && r.n2.0.is_finite()) {
            continue;
        }
        let key = (r.point.map(f64::to_bits), r.particles, r.control);
        let entry = raw.entry(key).or_default();
        entry.0.push(measured(r.mu));
        entry.1.push(measured(r.n2));
    }
    raw.into_iter()
        .map(|(k, (mu, n2))| {
            (
                k,
                (
                    pair(mean_over_seeds(&mu)),
                    pair(mean_over_seeds(&n2)),
                    mu.len(),
                ),
            )
        })
        .collect()
}

fn label(control: Control, particles: usize, seeds: usize) -> String {
    match control {
        Control::Gain(g) => format!(
            "g = {} at {particles} grains ({seeds} seeds)",
            f64::from_bits(g)
        ),
        Control::Volume => format!("imposed volume at {particles} grains ({seeds} seeds)"),
    }
}

/// The checks of the groups of runs (see the module documentation).
pub fn checks_of(g: &Groups) -> Vec<Check> {
    let mut out = Vec::new();
    for (&(point, particles, control), &(mu, n2, seeds)) in g {
        if particles != 1000 || control != Control::gain(1.0) {
            continue;
        }
        let [alpha, mu_p, inertial] = point.map(f64::from_bits);
        let case = format!("alpha {alpha}, mu_p {mu_p}, I {inertial}");
        let references = [
            (4000, Control::gain(1.0)),
            (4000, Control::Volume),
            (1000, Control::gain(0.25)),
        ];
        for (n, c) in references {
            let Some(&(rmu, rn2, rseeds)) = g.get(&(point, n, c)) else {
                continue;
            };
            let note = format!(
                "g = 1 at 1000 grains ({seeds} seeds) against {}",
                label(c, n, rseeds)
            );
            let against = match c {
                Control::Gain(g) => format!("g {}", f64::from_bits(g)),
                Control::Volume => "volume".into(),
            };
            let case = format!("{case}: vs {against}, N {n}");
            for (quantity, value, reference, bias) in [
                (Column::mu.name(), mu, rmu, MU_BIAS),
                (Column::N2_over_p.name(), n2, rn2, N2_BIAS),
            ] {
                out.push(Check::against_value(
                    BAROSTAT,
                    case.clone(),
                    quantity,
                    value,
                    reference,
                    bias / reference.0.abs(),
                    note.clone(),
                ));
            }
        }
    }
    out
}

/// The checks on the runs of those of [`DEFAULT_DIRS`] that are here.
pub fn run() -> Result<Vec<Check>, ValidateError> {
    let dirs: Vec<PathBuf> = DEFAULT_DIRS
        .iter()
        .map(PathBuf::from)
        .filter(|d| d.is_dir())
        .collect();
    let mut runs = Vec::new();
    for d in &dirs {
        let mut entries: Vec<PathBuf> = std::fs::read_dir(d)
            .map_err(|e| crate::error::DataError::Read {
                path: d.clone(),
                source: e.into(),
                hint: Some("a directory of run directories".into()),
            })?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .collect();
        entries.sort();
        runs.extend(entries.iter().filter_map(|e| read_run(e)));
    }
    let checks = checks_of(&groups(&runs));
    if checks.is_empty() {
        return Ok(vec![Check::no_data(
            BAROSTAT,
            "barostat".into(),
            "mu, N2_over_p",
            Reference::Value {
                mean: f64::NAN,
                error: f64::NAN,
            },
            format!(
                "no g = 1 runs at 1000 grains with a reference under {} (run from the repository's root)",
                DEFAULT_DIRS.join(", ")
            ),
        )]);
    }
    Ok(checks)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::validate::Outcome;

    fn key(n: usize, c: Control) -> Key {
        ([2.0f64, 1.0, 0.1].map(f64::to_bits), n, c)
    }

    #[test]
    fn a_bias_beyond_the_allowance_and_the_errors_fails() {
        let mut g = Groups::new();
        g.insert(
            key(1000, Control::gain(1.0)),
            ((0.580, 0.001), (-0.250, 0.002), 4),
        );
        // Within 0.003 in mu and 0.005 in N2/p: passes.
        g.insert(
            key(4000, Control::Volume),
            ((0.5825, 0.0002), (-0.2545, 0.0002), 3),
        );
        // 0.006 away in mu, errors far smaller: fails; N2/p equal: passes.
        g.insert(
            key(1000, Control::gain(0.25)),
            ((0.586, 0.0005), (-0.250, 0.002), 4),
        );
        let checks = checks_of(&g);
        let outcomes: Vec<(String, Outcome)> = checks
            .iter()
            .map(|c| (format!("{} {}", c.quantity, c.note), c.outcome))
            .collect();
        assert_eq!(checks.len(), 4, "{outcomes:?}");
        assert_eq!(checks[0].outcome, Outcome::Pass, "{outcomes:?}");
        assert_eq!(checks[1].outcome, Outcome::Pass, "{outcomes:?}");
        assert_eq!(checks[2].outcome, Outcome::Fail, "{outcomes:?}");
        assert_eq!(checks[3].outcome, Outcome::Pass, "{outcomes:?}");
        assert!(checks[2].note.contains("g = 0.25 at 1000 grains (4 seeds)"));
    }
}
