//! Do the error bars hold over seeds? Runs that differ only in
//! `run.seed` are independent measurements of the same steady state, so
//! their scatter tests the error bars each run states: for each quantity,
//! over every group of seeds, `chi2 = sum_i (x_i - xbar)^2 / e_i^2`
//! (`xbar` the group's weighted mean, `k - 1` degrees of freedom for `k`
//! seeds), pooled over the groups. With honest errors `chi2 / dof` lies in
//! the central 95 % of the `chi^2_dof / dof` distribution: above it the
//! errors are too small, below it too large. `p_yy` is judged from above
//! only: under pressure control the barostat pins its mean, so its
//! fluctuation-based error is larger than the seeds' scatter by design.
//!
//! The seeds are read from sweep directories (`runs.csv`), by default the
//! committed ones of [`DEFAULT_DIRS`] (the barostat's gain scans and the
//! default run at two gains: every gain is a steady state of its own, and
//! its seeds test the error bars as well as any). A quantity whose error is not
//! measurable in a run (null in `summary.json`, empty in `runs.csv`) leaves
//! that group out of its test, which the note counts; a quantity with no
//! group left has no data. The orientation of spheres is not tested.

use super::{Check, Outcome, Reference, ValidateError};
use crate::analysis::fit::gamma_q;
use crate::observe::steady::ORIENTATION_COLUMNS;
use crate::observe::Column;
use crate::sweep::index::{RunRow, RunsTable, SEED};
use std::path::PathBuf;

/// The group of checks.
pub const SEEDS: &str = "seeds";

/// The committed sweeps with seeds (`rodflow validate` from the
/// repository's root).
pub const DEFAULT_DIRS: &[&str] = &[
    "validation/barostat/gain-scan",
    "validation/barostat/gain-scan-I0.01",
    "validation/barostat/default-gain",
];

/// The quantities whose error bars are tested.
pub const QUANTITIES: &[&str] = &[
    Column::mu.name(),
    Column::p_yy.name(),
    Column::phi.name(),
    Column::z.name(),
    Column::N1_over_p.name(),
    Column::N2_over_p.name(),
    Column::S.name(),
    Column::theta.name(),
    Column::var_2theta.name(),
    Column::var_2phi.name(),
    Column::v2.name(),
];

/// Judged from above only (see the module documentation).
const ONE_SIDED: &[&str] = &[Column::p_yy.name()];

/// The pooled test of one quantity.
#[derive(Clone, Debug, PartialEq)]
pub struct Pooled {
    pub chi2: f64,
    pub dof: usize,
    pub groups: usize,
    /// Groups left out: some seed's error not measurable.
    pub not_measurable: usize,
}

/// The `chi2 / dof` interval holding the central 95 % of `chi^2_dof / dof`.
pub fn interval(dof: usize) -> (f64, f64) {
    (
        quantile(dof, 0.025) / dof as f64,
        quantile(dof, 0.975) / dof as f64,
    )
}

/// The `p`-quantile of `chi^2_dof` (bisection on the regularised gamma
/// function).
fn quantile(dof: usize, p: f64) -> f64 {
    let cdf = |x: f64| 1.0 - gamma_q(0.5 * dof as f64, 0.5 * x);
    let (mut lo, mut hi) = (0.0, 10.0 * dof as f64 + 100.0);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if cdf(mid) < p {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// Pool every quantity of [`QUANTITIES`] over the groups of seeds of the
/// `tables` (in each, runs that differ only in `run.seed`, at least two
/// done).
pub fn pool(tables: &[RunsTable]) -> Vec<(&'static str, Pooled)> {
    let mut groups: Vec<Vec<&RunRow>> = Vec::new();
    for table in tables {
        let params: Vec<String> = table
            .parameters()
            .into_iter()
            .filter(|p| p != SEED)
            .collect();
        let mut keyed: Vec<(Vec<String>, Vec<&RunRow>)> = Vec::new();
        for row in table.done() {
            let key: Vec<String> = params
                .iter()
                .map(|p| row.params.get(p).cloned().unwrap_or_default())
                .collect();
            match keyed.iter_mut().find(|(g, _)| *g == key) {
                Some((_, members)) => members.push(row),
                None => keyed.push((key, vec![row])),
            }
        }
        groups.extend(keyed.into_iter().map(|(_, m)| m));
    }
    QUANTITIES
        .iter()
        .map(|&q| {
            let mut p = Pooled {
                chi2: 0.0,
                dof: 0,
                groups: 0,
                not_measurable: 0,
            };
            for members in groups.iter().filter(|m| m.len() >= 2) {
                let spheres = members[0]
                    .param(crate::config::keys::name::ASPECT_RATIO)
                    .is_some_and(|a| a <= 1.0);
                if spheres && ORIENTATION_COLUMNS.contains(&q) {
                    continue;
                }
                let values: Option<Vec<(f64, f64)>> = members
                    .iter()
                    .map(|r| r.with_error(q).filter(|(_, e)| *e > 0.0))
                    .collect();
                let Some(values) = values else {
                    p.not_measurable += 1;
                    continue;
                };
                let w: f64 = values.iter().map(|(_, e)| 1.0 / (e * e)).sum();
                let mean = values.iter().map(|(x, e)| x / (e * e)).sum::<f64>() / w;
                p.chi2 += values
                    .iter()
                    .map(|(x, e)| ((x - mean) / e).powi(2))
                    .sum::<f64>();
                p.dof += values.len() - 1;
                p.groups += 1;
            }
            (q, p)
        })
        .collect()
}

/// One check per quantity on the seeds of the sweeps `tables` (read from
/// `dirs`, named in the notes).
pub fn checks_of(tables: &[RunsTable], dirs: &[PathBuf]) -> Vec<Check> {
    let names: Vec<String> = dirs.iter().map(|d| d.display().to_string()).collect();
    pool(tables)
        .into_iter()
        .map(|(q, p)| {
            let value = if p.dof > 0 {
                p.chi2 / p.dof as f64
            } else {
                f64::NAN
            };
            let (low, high) = if p.dof > 0 {
                interval(p.dof)
            } else {
                (f64::NAN, f64::NAN)
            };
            let one_sided = ONE_SIDED.contains(&q);
            let outcome = if p.dof == 0 {
                Outcome::NoData
            } else if value <= high && (one_sided || value >= low) {
                Outcome::Pass
            } else {
                Outcome::Fail
            };
            let verdict = if p.dof == 0 {
                String::new()
            } else if value > high {
                "; the errors are too small".to_string()
            } else if value < low && !one_sided {
                "; the errors are too large".to_string()
            } else {
                String::new()
            };
            Check {
                group: SEEDS,
                case: format!("{} groups of seeds", p.groups),
                quantity: q.to_string(),
                value,
                error: 0.0,
                reference: Reference::Range {
                    low: if one_sided { 0.0 } else { low },
                    high,
                },
                tolerance: 0.0,
                outcome,
                note: format!(
                    "chi2/dof of the seeds about their weighted means ({} dof{}) against the central \
                     95 % of chi2_dof/dof{}{}; from {}",
                    p.dof,
                    if p.not_measurable > 0 {
                        format!(
                            "; {} more groups left out: an error not measurable in a run",
                            p.not_measurable
                        )
                    } else {
                        String::new()
                    },
                    if one_sided {
                        "; judged from above only: the barostat pins the mean"
                    } else {
                        ""
                    },
                    verdict,
                    names.join(", ")
                ),
            }
        })
        .collect()
}

/// The seed checks of the sweeps `dirs` (default: those of
/// [`DEFAULT_DIRS`] that are here); no data (one check saying so) when
/// there is none.
pub fn run(dirs: &[PathBuf]) -> Result<Vec<Check>, ValidateError> {
    let dirs: Vec<PathBuf> = if dirs.is_empty() {
        DEFAULT_DIRS
            .iter()
            .map(PathBuf::from)
            .filter(|d| d.join("runs.csv").exists())
            .collect()
    } else {
        dirs.to_vec()
    };
    if dirs.is_empty() {
        return Ok(vec![Check::no_data(
            SEEDS,
            "seeds".into(),
            "every error bar",
            Reference::Range {
                low: f64::NAN,
                high: f64::NAN,
            },
            format!(
                "none of {} here (run from the repository's root, or name sweeps with --seeds)",
                DEFAULT_DIRS.join(", ")
            ),
        )]);
    }
    let tables = dirs
        .iter()
        .map(|d| RunsTable::read(d))
        .collect::<Result<Vec<_>, _>>()?;
    Ok(checks_of(&tables, &dirs))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_interval_is_that_of_chi2_tables() {
        // chi^2 tables: dof 9: 2.700 and 19.023; dof 30: 16.791 and 46.979.
        let (lo, hi) = interval(9);
        assert!((lo * 9.0 - 2.700).abs() < 1e-3 && (hi * 9.0 - 19.023).abs() < 1e-3);
        let (lo, hi) = interval(30);
        assert!((lo * 30.0 - 16.791).abs() < 1e-3 && (hi * 30.0 - 46.979).abs() < 1e-3);
    }

    /// Seeds drawn with known errors pass; the same values with errors
    /// three times too small fail as "too small", three times too large
    /// as "too large".
    #[test]
    fn seeds_test_their_error_bars() {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(3);
        let gauss = |rng: &mut rand_xoshiro::Xoshiro256PlusPlus| -> f64 {
            (0..12).map(|_| rng.random::<f64>()).sum::<f64>() - 6.0
        };
        let table = |scale: f64, rng: &mut rand_xoshiro::Xoshiro256PlusPlus| {
            let mut text =
                String::from("run,status,particles.aspect_ratio,run.seed,Ly,mu,mu_err\n");
            for g in 0..6 {
                for seed in 1..=5 {
                    let err = 0.002 * (1.0 + 0.3 * ((g + seed) % 3) as f64);
                    let mu = 0.3 + 0.01 * g as f64 + err * gauss(rng);
                    text.push_str(&format!(
                        "g{g}s{seed},done,2.{g},{seed},10,{mu},{}\n",
                        err * scale
                    ));
                }
            }
            let dir = tempfile::tempdir().unwrap();
            std::fs::write(dir.path().join("runs.csv"), text).unwrap();
            let t = RunsTable::read(dir.path()).unwrap();
            let c = checks_of(&[t], &[dir.path().to_path_buf()]);
            c.into_iter()
                .find(|c| c.quantity == Column::mu.name())
                .unwrap()
        };
        let honest = table(1.0, &mut rng);
        assert_eq!(honest.outcome, Outcome::Pass, "{honest:?}");
        let small = table(1.0 / 3.0, &mut rng);
        assert!(small.outcome == Outcome::Fail && small.note.contains("too small"));
        let large = table(3.0, &mut rng);
        assert!(large.outcome == Outcome::Fail && large.note.contains("too large"));
    }
}
