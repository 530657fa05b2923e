//! Analysis of a finished (or partly finished) sweep: the `mu(I)` fits of
//! `rodflow fit` ([`fit`], [`fit_sweep`]).

pub mod fit;

use crate::error::DataError;
use crate::io::write_atomic;
use crate::observe::Column;
use crate::sweep::index::{RunRow, RunsTable};
use fit::{fit_power_law, fit_power_law_fixed, Point, PowerLawFit};
use serde::Serialize;
use std::path::Path;

/// Quantities fitted by default.
pub const DEFAULT_QUANTITIES: &[&str] = &[
    Column::mu.name(),
    Column::N1_over_p.name(),
    Column::N2_over_p.name(),
    Column::phi.name(),
    Column::z.name(),
];
pub const INERTIAL_NUMBER: &str = crate::config::keys::name::INERTIAL_NUMBER;

/// Which fits to make.
#[derive(Clone, Debug)]
pub struct FitOptions {
    pub quantities: Vec<String>,
    pub i_min: f64,
    pub i_max: f64,
    /// Fix the exponent instead of fitting it.
    pub beta: Option<f64>,
}

impl Default for FitOptions {
    fn default() -> Self {
        Self {
            quantities: DEFAULT_QUANTITIES.iter().map(|s| s.to_string()).collect(),
            i_min: 1e-3,
            i_max: 1e-1,
            beta: None,
        }
    }
}

/// The fit of one quantity for one group of runs (same parameters but I).
#[derive(Clone, Debug, Serialize)]
pub struct GroupFit {
    /// The group's parameters (every parameter column but I) as numbers
    /// (NaN for a value that is not one, e.g. `true`)...
    pub group: Vec<(String, f64)>,
    /// ... and as written in `runs.csv` (what groups the runs).
    pub labels: Vec<(String, String)>,
    pub quantity: String,
    /// The points used: (I, mean, stderr).
    pub points: Vec<Point>,
    /// `None` with `reason` when the points cannot determine the fit.
    pub fit: Option<PowerLawFit>,
    pub reason: Option<String>,
    /// Why the data do not determine the fit's parameters (empty: they
    /// do); see [`GroupFit::judge`].
    pub undetermined: Vec<String>,
}

/// What to do about fits the data do not determine.
pub fn undetermined_advice(options: &FitOptions) -> &'static str {
    if options.beta.is_some() {
        "add runs at more I, or longer ones"
    } else {
        "fix beta (--beta 1) or add runs at more I"
    }
}

/// Below this p-value a fit is called poor.
pub const POOR_P_VALUE: f64 = 1e-3;

impl GroupFit {
    pub fn param(&self, key: &str) -> Option<f64> {
        self.group.iter().find(|(k, _)| k == key).map(|(_, v)| *v)
    }

    /// A fit whose parameters the data do not determine: three points for
    /// three parameters (no test of the model), the exponent on a bound of
    /// its search, a limit `X_c` whose error exceeds both its value and the
    /// spread of the data, or a poor fit (`p < 0.001`). Such fits are
    /// flagged in fits.csv and drawn dashed, their limits left out.
    pub fn judge(fit: &PowerLawFit, points: &[Point]) -> Vec<String> {
        let mut why = Vec::new();
        if !fit.beta_fixed && fit.dof == 0 {
            why.push("3 points for 3 parameters".to_string());
        }
        if fit.beta_at_bound {
            why.push("beta on a bound of its search".to_string());
        }
        let (lo, hi) = points
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
                (a.min(p.y), b.max(p.y))
            });
        if !(fit.x_c_err <= fit.x_c.abs().max(hi - lo)) {
            why.push("X_c error larger than its value and the data's spread".to_string());
        }
        if fit.dof > 0 && fit.p_value < POOR_P_VALUE {
            why.push(format!("poor fit (p = {:.1e})", fit.p_value));
        }
        why
    }

    /// The fit, if the data determine it.
    pub fn determined(&self) -> Option<&PowerLawFit> {
        self.fit.as_ref().filter(|_| self.undetermined.is_empty())
    }
}

/// Group the finished runs of `table` by their parameters other than `I`
/// and fit every quantity of `options` in each group.
pub fn fit_table(table: &RunsTable, options: &FitOptions) -> Vec<GroupFit> {
    let params: Vec<String> = table
        .parameters()
        .into_iter()
        .filter(|p| p != INERTIAL_NUMBER)
        .collect();
    // Grouped by the values' text, so that non-numeric values (`true`,
    // `"auto"`) keep their groups apart.
    let mut groups: Vec<(Vec<(String, String)>, Vec<&RunRow>)> = Vec::new();
    for row in table.done() {
        let key: Vec<(String, String)> = params
            .iter()
            .map(|p| (p.clone(), row.params.get(p).cloned().unwrap_or_default()))
            .collect();
        match groups.iter_mut().find(|(k, _)| *k == key) {
            Some((_, rows)) => rows.push(row),
            None => groups.push((key, vec![row])),
        }
    }
    // Numerically where the values are numbers, else by their text.
    let order = |a: &str, b: &str| match (a.parse::<f64>(), b.parse::<f64>()) {
        (Ok(x), Ok(y)) => x.total_cmp(&y),
        _ => a.cmp(b),
    };
    groups.sort_by(|a, b| {
        a.0.iter()
            .zip(&b.0)
            .map(|(x, y)| order(&x.1, &y.1))
            .find(|o| o.is_ne())
            .unwrap_or(std::cmp::Ordering::Equal)
    });
    let mut out = Vec::new();
    for (labels, rows) in &groups {
        let group: Vec<(String, f64)> = labels
            .iter()
            .map(|(k, v)| (k.clone(), v.parse().unwrap_or(f64::NAN)))
            .collect();
        for q in &options.quantities {
            // Points with their error; an error that could not be measured
            // (NaN) is kept as such, and the group is then fitted unweighted.
            let mut points: Vec<Point> = rows
                .iter()
                .filter_map(|r| {
                    let x = r.param(INERTIAL_NUMBER)?;
                    let m = r.measured(q)?;
                    (m.mean.is_finite()
                        && x >= options.i_min * (1.0 - 1e-9)
                        && x <= options.i_max * (1.0 + 1e-9)
                        && (m.err.is_nan() || m.err > 0.0))
                        .then_some(Point {
                            x,
                            y: m.mean,
                            sigma: m.err,
                        })
                })
                .collect();
            points.sort_by(|a, b| a.x.total_cmp(&b.x));
            let fit = fit_points(&points, options.beta);
            let reason = fit.is_none().then(|| {
                format!(
                    "{} points in {} <= I <= {}: {} distinct I are needed",
                    points.len(),
                    options.i_min,
                    options.i_max,
                    if options.beta.is_some() { 2 } else { 3 }
                )
            });
            let undetermined = fit
                .as_ref()
                .map(|f| GroupFit::judge(f, &points))
                .unwrap_or_default();
            out.push(GroupFit {
                group: group.clone(),
                labels: labels.clone(),
                quantity: q.clone(),
                points,
                fit,
                reason,
                undetermined,
            });
        }
    }
    out
}

/// The power-law fit of `points` (`beta` fixed if given), weighted by
/// `1/sigma^2`. Its errors are scaled by `sqrt(chi2/dof)` where that
/// exceeds 1: the points scatter more than their errors say, and the
/// parameters are then no better known than the scatter allows. If some
/// points have no error (not measurable in their windows), every point is
/// weighted alike and the errors come from the scatter about the fit
/// (`sqrt(chi2/dof)` of unit weights; none without a degree of freedom).
pub fn fit_points(points: &[Point], beta: Option<f64>) -> Option<PowerLawFit> {
    let weighted = points.iter().all(|p| p.sigma.is_finite());
    let alike: Vec<Point>;
    let used = if weighted {
        points
    } else {
        alike = points.iter().map(|p| Point { sigma: 1.0, ..*p }).collect();
        &alike
    };
    let mut fit = match beta {
        Some(beta) => fit_power_law_fixed(used, beta),
        None => fit_power_law(used),
    }?;
    let per_dof = if fit.dof > 0 {
        fit.chi2 / fit.dof as f64
    } else {
        f64::NAN
    };
    if !weighted {
        fit.scale_errors(per_dof.sqrt());
        fit.weighted = false;
        fit.chi2 = f64::NAN;
        fit.p_value = f64::NAN;
    } else if per_dof > 1.0 {
        fit.scale_errors(per_dof.sqrt());
    }
    Some(fit)
}

/// Fit the sweep in `dir` and write `dir/fits.csv` and `dir/fits.json`.
pub fn fit_sweep(dir: &Path, options: &FitOptions) -> Result<Vec<GroupFit>, DataError> {
    let table = RunsTable::read(dir)?.combine_seeds();
    let fits = fit_table(&table, options);
    let mut w = csv::Writer::from_writer(Vec::new());
    let params: Vec<String> = fits
        .first()
        .map(|f| f.group.iter().map(|(k, _)| k.clone()).collect())
        .unwrap_or_default();
    let mut header = params.clone();
    header.extend(
        [
            "quantity",
            "X_c",
            "X_c_err",
            "X_1",
            "X_1_err",
            "beta",
            "beta_err",
            "chi2",
            "dof",
            "chi2_per_dof",
            "p_value",
            "points",
            "I_min",
            "I_max",
            "determined",
            "note",
        ]
        .map(String::from),
    );
    let csv_path = dir.join("fits.csv");
    w.write_record(&header)
        .map_err(DataError::write(&csv_path))?;
    for f in &fits {
        let mut rec: Vec<String> = f.labels.iter().map(|(_, v)| v.clone()).collect();
        rec.push(f.quantity.clone());
        let (lo, hi) = (
            f.points.first().map_or(f64::NAN, |p| p.x),
            f.points.last().map_or(f64::NAN, |p| p.x),
        );
        match &f.fit {
            Some(p) => {
                rec.extend(
                    [
                        p.x_c, p.x_c_err, p.x_1, p.x_1_err, p.beta, p.beta_err, p.chi2,
                    ]
                    .map(|x| x.to_string()),
                );
                rec.push(p.dof.to_string());
                rec.push(if p.dof > 0 {
                    (p.chi2 / p.dof as f64).to_string()
                } else {
                    String::new()
                });
                rec.push(p.p_value.to_string());
                rec.push(f.points.len().to_string());
                rec.push(lo.to_string());
                rec.push(hi.to_string());
                rec.push(f.undetermined.is_empty().to_string());
                let mut note: Vec<String> = Vec::new();
                if p.beta_fixed {
                    note.push("beta fixed".to_string());
                }
                if p.beta_at_bound {
                    note.push(format!(
                        "beta at the bound of [{}, {}]",
                        fit::BETA_MIN,
                        fit::BETA_MAX
                    ));
                }
                if p.dof == 0 {
                    note.push("exact fit, no goodness-of-fit test".to_string());
                }
                if !p.weighted {
                    let missing = f.points.iter().filter(|x| !x.sigma.is_finite()).count();
                    note.push(format!(
                        "unweighted: {missing} of {} points have no measurable error bar; \
                         errors from the scatter about the fit",
                        f.points.len()
                    ));
                } else if p.error_scale > 1.0 {
                    note.push(format!(
                        "errors scaled by sqrt(chi2/dof) = {:.2}",
                        p.error_scale
                    ));
                }
                if !f.undetermined.is_empty() {
                    note.push(format!(
                        "not determined: {} (try --beta 1 or more I)",
                        f.undetermined.join("; ")
                    ));
                }
                rec.push(note.join("; "));
            }
            None => {
                rec.extend(std::iter::repeat_n(String::new(), 10));
                rec.push(f.points.len().to_string());
                rec.push(lo.to_string());
                rec.push(hi.to_string());
                rec.push("false".to_string());
                rec.push(f.reason.clone().unwrap_or_default());
            }
        }
        w.write_record(&rec).map_err(DataError::write(&csv_path))?;
    }
    let bytes = w
        .into_inner()
        .map_err(|e| DataError::write(&csv_path)(e.to_string()))?;
    write_atomic(&csv_path, &bytes).map_err(DataError::write(&csv_path))?;
    let json = serde_json::json!({
        "model": "X(I) = X_c + X_1 I^beta, weighted by 1/stderr^2 of the steady-state means \
                  (errors scaled by sqrt(chi2/dof) where it exceeds 1; unweighted, errors from \
                  the scatter, where a point has no measurable error)",
        "I_range": [options.i_min, options.i_max],
        "beta_fixed": options.beta,
        "beta_range": [fit::BETA_MIN, fit::BETA_MAX],
        "fits": fits,
    });
    let text = serde_json::to_string_pretty(&json).expect("json") + "\n";
    let json_path = dir.join("fits.json");
    write_atomic(&json_path, text.as_bytes()).map_err(DataError::write(&json_path))?;
    Ok(fits)
}

#[cfg(test)]
mod tests {
    use super::fit::{Point, PowerLawFit};
    use super::GroupFit;

    fn fit(x_c_err: f64, dof: usize, p_value: f64, at_bound: bool) -> PowerLawFit {
        PowerLawFit {
            x_c: 0.3,
            x_c_err,
            x_1: 1.0,
            x_1_err: 0.1,
            beta: 1.0,
            beta_err: 0.1,
            covariance: [[0.0; 3]; 3],
            chi2: 1.0,
            dof,
            p_value,
            beta_at_bound: at_bound,
            beta_fixed: false,
            error_scale: 1.0,
            weighted: true,
        }
    }

    #[test]
    fn undetermined_fits_say_why() {
        let points: Vec<Point> = [0.30, 0.35, 0.40, 0.45]
            .iter()
            .enumerate()
            .map(|(k, &y)| Point {
                x: 0.01 * (k + 1) as f64,
                y,
                sigma: 0.01,
            })
            .collect();
        assert!(GroupFit::judge(&fit(0.01, 1, 0.5, false), &points).is_empty());
        let why = |f| GroupFit::judge(&f, &points).join("; ");
        assert!(why(fit(0.01, 0, 1.0, false)).contains("3 points for 3 parameters"));
        assert!(why(fit(0.01, 1, 0.5, true)).contains("beta on a bound"));
        // 0.31 is larger than both X_c = 0.3 and the spread 0.15.
        assert!(why(fit(0.31, 1, 0.5, false)).contains("X_c error"));
        assert!(why(fit(0.01, 1, 1e-5, false)).contains("poor fit"));
        assert!(why(fit(f64::NAN, 1, 0.5, false)).contains("X_c error"));
    }
}
