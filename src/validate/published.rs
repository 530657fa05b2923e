//! Checks on a sweep against published values: the quasistatic limits of
//! the `mu(I)` and `phi(I)` fits (`X(I) = X_c + X_1 I^beta`, fitted over
//! 1e-3 <= I <= 1e-1 as `rodflow fit` does) against the literature, and
//! the findings of Nagy et al. (2020) stated as checks on the runs.
//!
//! Every check names the runs it needs; where the sweep does not have them
//! (yet) it is reported as "no data".

use super::Check;
use crate::analysis::{fit_table, FitOptions, GroupFit};
use crate::observe::Column;
use crate::sweep::index::RunsTable;
use std::path::Path;

const ALPHA: &str = crate::config::keys::name::ASPECT_RATIO;
const FRICTION: &str = crate::config::keys::name::FRICTION;
const INERTIAL: &str = crate::config::keys::name::INERTIAL_NUMBER;

/// A published range for the quasistatic limit of spheres.
pub struct Limit {
    pub friction: &'static [f64],
    pub quantity: &'static str,
    pub range: (f64, f64),
    pub source: &'static str,
}

/// The literature's quasistatic limits of polydisperse spheres.
pub const SPHERE_LIMITS: &[Limit] = &[
    Limit {
        friction: &[0.0],
        quantity: Column::mu.name(),
        range: (0.10, 0.12),
        source:
            "frictionless spheres: mu_c = tan(5.76 deg) ~ 0.10 (Peyneau & Roux, Phys. Rev. E 78, \
                 011307, 2008); 0.10-0.12 across later 3D studies",
    },
    Limit {
        friction: &[0.0],
        quantity: Column::phi.name(),
        range: (0.634, 0.646),
        source: "frictionless spheres flow at random close packing, phi_c ~ 0.639 (Peyneau & Roux \
                 2008; slightly higher with 10 % polydispersity)",
    },
    Limit {
        friction: &[1.0, 10.0],
        quantity: Column::mu.name(),
        range: (0.35, 0.38),
        source: "frictional spheres, mu_p >= 0.5: mu_c ~ 0.35-0.38 (Chialvo, Sun & Sundaresan, \
                 Phys. Rev. E 85, 021305, 2012)",
    },
    Limit {
        friction: &[1.0, 10.0],
        quantity: Column::phi.name(),
        range: (0.585, 0.595),
        source: "frictional spheres, mu_p >= 0.5: phi_c ~ 0.585-0.595 (Chialvo, Sun & Sundaresan \
                 2012)",
    },
];

/// The fits of a sweep's runs, by `(alpha, mu_p)`.
pub struct Fits {
    pub table: RunsTable,
    pub fits: Vec<GroupFit>,
}

impl Fits {
    pub fn read(dir: &Path) -> Result<Self, crate::error::DataError> {
        let table = RunsTable::read(dir)?.combine_seeds();
        let options = FitOptions {
            // The quantities whose quasistatic limits a check reads.
            quantities: vec![
                Column::mu.name().into(),
                Column::phi.name().into(),
                Column::N1_over_p.name().into(),
                Column::N2_over_p.name().into(),
            ],
            ..FitOptions::default()
        };
        let fits = fit_table(&table, &options);
        Ok(Self { table, fits })
    }

    /// The determined fit of `quantity` for `(alpha, mu_p)`.
    pub fn limit(&self, alpha: f64, mu_p: f64, quantity: &str) -> Option<(f64, f64)> {
        let g = self.fits.iter().find(|g| {
            g.quantity == quantity
                && same(group_value(g, ALPHA).unwrap_or(1.0), alpha)
                && group_value(g, FRICTION).is_some_and(|m| same(m, mu_p))
        })?;
        let f = g.determined()?;
        Some((f.x_c, f.x_c_err))
    }

    /// The finished runs' `(I, mean, stderr)` of `quantity` at
    /// `(alpha, mu_p)`, by I.
    pub fn points(&self, alpha: f64, mu_p: f64, quantity: &str) -> Vec<(f64, f64, f64)> {
        let mut v: Vec<(f64, f64, f64)> = self
            .table
            .done()
            .filter(|r| {
                same(r.param(ALPHA).unwrap_or(1.0), alpha)
                    && r.param(FRICTION).is_some_and(|m| same(m, mu_p))
            })
            .filter_map(|r| {
                let (mean, err) = r.with_error(quantity)?;
                Some((r.param(INERTIAL)?, mean, err))
            })
            .collect();
        v.sort_by(|a, b| a.0.total_cmp(&b.0));
        v
    }
}

fn group_value(g: &GroupFit, key: &str) -> Option<f64> {
    g.group.iter().find(|(k, _)| k == key).map(|(_, v)| *v)
}

/// An exponent within 2 standard errors of the paper's range (about 0.4 to
/// slightly more than 1, read as 0.3 to 1.3); a fit without an error
/// must lie inside it.
fn beta_in_range(beta: f64, err: f64) -> bool {
    let slack = if err.is_finite() { 2.0 * err } else { 0.0 };
    beta >= 0.3 - slack && beta <= 1.3 + slack
}

fn same(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-9 * a.abs().max(b.abs()).max(1e-12)
}

/// The literature checks of the spheres' quasistatic limits.
pub fn literature(fits: Option<&Fits>) -> Vec<Check> {
    let mut out = Vec::new();
    for limit in SPHERE_LIMITS {
        for &mu_p in limit.friction {
            let value = fits
                .and_then(|f| f.limit(1.0, mu_p, limit.quantity))
                .unwrap_or((f64::NAN, f64::NAN));
            let mut c = Check::against_range(
                format!("spheres mu_p = {mu_p}"),
                &format!("{}_c", limit.quantity),
                value,
                limit.range,
                limit.source.to_string(),
            );
            if !value.0.is_finite() {
                c.note = format!(
                    "needs a determined fit of alpha = 1, mu_p = {mu_p} over 1e-3 <= I <= 1e-1; {}",
                    limit.source
                );
            }
            out.push(c);
        }
    }
    out
}

/// The paper's findings on the rows the sweep has.
pub fn paper(fits: Option<&Fits>) -> Vec<Check> {
    let mut out = Vec::new();
    for claim in CLAIMS {
        let holds = fits.and_then(|f| (claim.test)(f));
        out.push(Check::claim(
            claim.case.to_string(),
            claim.quantity,
            holds,
            format!("{} [{}]", claim.statement, claim.source),
        ));
    }
    out
}

/// A finding of the paper, tested on the data (`None`: the runs it needs
/// are missing).
pub struct Claim {
    pub case: &'static str,
    pub quantity: &'static str,
    pub statement: &'static str,
    pub source: &'static str,
    pub test: fn(&Fits) -> Option<bool>,
}

/// The frictions of the paper's grid.
pub const FRICTIONS: &[f64] = &[0.0, 0.001, 0.01, 0.1, 0.4, 1.0, 10.0];

/// Whether `x` grows with I along `points` (each step up within 2 errors,
/// and the last above the first by more than 2 combined errors).
pub fn increasing(points: &[(f64, f64, f64)]) -> Option<bool> {
    if points.len() < 3 {
        return None;
    }
    let steps_ok = points
        .windows(2)
        .all(|w| w[1].1 - w[0].1 > -2.0 * w[0].2.hypot(w[1].2));
    let (a, b) = (points[0], points[points.len() - 1]);
    Some(steps_ok && b.1 - a.1 > 2.0 * a.2.hypot(b.2))
}

/// [`increasing`] of the negated values.
pub fn decreasing(points: &[(f64, f64, f64)]) -> Option<bool> {
    let neg: Vec<(f64, f64, f64)> = points.iter().map(|p| (p.0, -p.1, p.2)).collect();
    increasing(&neg)
}

/// Every row of the paper's frictions at `alpha` passes `test` (rows with
/// too few runs are skipped; `None` when none can be judged).
fn every_friction(
    f: &Fits,
    alpha: f64,
    quantity: &str,
    test: fn(&[(f64, f64, f64)]) -> Option<bool>,
) -> Option<bool> {
    let judged: Vec<bool> = FRICTIONS
        .iter()
        .filter_map(|&m| test(&f.points(alpha, m, quantity)))
        .collect();
    (!judged.is_empty()).then(|| judged.iter().all(|&b| b))
}

/// `mu_c` (or another fit's quasistatic value) along the paper's
/// frictions at `alpha`: `(mu_p, X_c, error)` where determined.
fn limits_over_friction(f: &Fits, alpha: f64, quantity: &str) -> Vec<(f64, f64, f64)> {
    FRICTIONS
        .iter()
        .filter_map(|&m| f.limit(alpha, m, quantity).map(|(c, e)| (m, c, e)))
        .collect()
}

/// Whether the point at `at` is the extreme of `points` (the largest with
/// `sign = 1`, the smallest with `-1`) within 2 combined errors; `None`
/// unless `at` and at least one point on either side are there.
fn extreme_at(points: &[(f64, f64, f64)], at: f64, sign: f64) -> Option<bool> {
    let k = points.iter().position(|p| same(p.0, at))?;
    if k == 0 || k + 1 == points.len() {
        return None;
    }
    let p = points[k];
    Some(
        points
            .iter()
            .all(|q| sign * (p.1 - q.1) > -2.0 * p.2.hypot(q.2)),
    )
}

/// The value of `quantity` for the run at `(alpha, mu_p, I)`.
fn run_value(f: &Fits, alpha: f64, mu_p: f64, inertial: f64, quantity: &str) -> Option<(f64, f64)> {
    f.points(alpha, mu_p, quantity)
        .into_iter()
        .find(|p| same(p.0, inertial))
        .map(|p| (p.1, p.2))
}

/// The least-squares slope of `ln y` against `ln I` (each point weighted
/// by its relative error) and its error.
pub fn log_slope(points: &[(f64, f64, f64)]) -> Option<(f64, f64)> {
    let pts: Vec<(f64, f64, f64)> = points
        .iter()
        .filter(|p| p.0 > 0.0 && p.1 > 0.0 && p.2 > 0.0)
        .map(|p| (p.0.ln(), p.1.ln(), p.2 / p.1))
        .collect();
    if pts.len() < 3 {
        return None;
    }
    let w: Vec<f64> = pts.iter().map(|p| 1.0 / (p.2 * p.2)).collect();
    let sw: f64 = w.iter().sum();
    let mx = pts.iter().zip(&w).map(|(p, w)| w * p.0).sum::<f64>() / sw;
    let my = pts.iter().zip(&w).map(|(p, w)| w * p.1).sum::<f64>() / sw;
    let sxx: f64 = pts
        .iter()
        .zip(&w)
        .map(|(p, w)| w * (p.0 - mx).powi(2))
        .sum();
    let sxy: f64 = pts
        .iter()
        .zip(&w)
        .map(|(p, w)| w * (p.0 - mx) * (p.1 - my))
        .sum();
    Some((sxy / sxx, (1.0 / sxx).sqrt()))
}

/// The lowest inertial number of the paper's grid (Figs. 6(a), 7, 8).
pub const LOWEST_I: f64 = 1e-3;

pub const CLAIMS: &[Claim] = &[
    Claim {
        case: "alpha = 2, every mu_p",
        quantity: "mu(I)",
        statement: "mu(I) ~ mu_c + mu_1 I^beta with mu_1 > 0: the effective friction grows with I",
        source: "Eq. (1), Fig. 2(a), Sec. 3.1",
        test: |f| every_friction(f, 2.0, Column::mu.name(), increasing),
    },
    Claim {
        case: "alpha = 2, every mu_p",
        quantity: "beta of mu(I)",
        statement: "\"the values of the exponent beta ranged between about 0.4 and slightly more than 1\" \
                    (tested: every fitted beta within 2 of its standard errors of 0.3 <= beta <= 1.3)",
        source: "Sec. 3.1",
        test: |f| {
            let betas: Vec<(f64, f64)> = f
                .fits
                .iter()
                .filter(|g| g.quantity == Column::mu.name())
                .filter(|g| same(group_value(g, ALPHA).unwrap_or(1.0), 2.0))
                .filter_map(|g| g.determined().map(|fit| (fit.beta, fit.beta_err)))
                .collect();
            (!betas.is_empty()).then(|| betas.iter().all(|&(b, e)| beta_in_range(b, e)))
        },
    },
    Claim {
        case: "alpha = 2",
        quantity: "mu_c(mu_p)",
        statement: "\"the effective friction of the system is first gradually growing with increasing \
                    mu_p, but we find an interesting unexpected breakdown of this growing trend \
                    between 0.4 < mu_p < 1\" (tested: mu_c grows from mu_p = 0 to 0.4, and mu_c(1) is \
                    not above mu_c(0.4) by more than 2 errors)",
        source: "Fig. 2(d) inset, Sec. 3.1.2",
        test: |f| {
            let pts = limits_over_friction(f, 2.0, Column::mu.name());
            let upto: Vec<(f64, f64, f64)> =
                pts.iter().copied().filter(|p| p.0 <= 0.4 + 1e-12).collect();
            let grows = increasing(&upto)?;
            let at = |m: f64| pts.iter().find(|p| same(p.0, m)).copied();
            let (a, b) = (at(0.4)?, at(1.0)?);
            Some(grows && b.1 - a.1 <= 2.0 * a.2.hypot(b.2))
        },
    },
    Claim {
        case: "alpha = 2",
        quantity: "N1_c/p(mu_p)",
        statement: "\"N_1 ... reaches a peak at mu_p = 0.1\" (tested: N1_c at mu_p = 0.1 is the largest \
                    within 2 errors)",
        source: "Fig. 2(e) inset, Sec. 3.1.2",
        test: |f| extreme_at(&limits_over_friction(f, 2.0, Column::N1_over_p.name()), 0.1, 1.0),
    },
    Claim {
        case: "alpha = 2",
        quantity: "N2_c/p(mu_p)",
        statement: "\"At the same time N_2 ... also reaches its minimum\" (at mu_p = 0.1; tested within \
                    2 errors)",
        source: "Fig. 2(f) inset, Sec. 3.1.2",
        test: |f| extreme_at(&limits_over_friction(f, 2.0, Column::N2_over_p.name()), 0.1, -1.0),
    },
    Claim {
        case: "alpha = 2",
        quantity: "collisional fraction",
        statement: "three regimes: collisional loss dominates at small mu_p and large I, sliding at \
                    intermediate mu_p, collisional again at large mu_p (tested: > 0.5 at mu_p = 0.001, \
                    I = 0.1; < 0.5 at mu_p = 0.1 for every I; > 0.5 at mu_p = 10 for every I)",
        source: "Fig. 5(a), Sec. 3.2.1; Fig. 6(d) caption",
        test: |f| {
            let q = Column::collisional_fraction.name();
            let (low, _) = run_value(f, 2.0, 0.001, 0.1, q)?;
            let mid = f.points(2.0, 0.1, q);
            let high = f.points(2.0, 10.0, q);
            // Judged on whole rows (3 I or more).
            if mid.len() < 3 || high.len() < 3 {
                return None;
            }
            Some(low > 0.5 && mid.iter().all(|p| p.1 < 0.5) && high.iter().all(|p| p.1 > 0.5))
        },
    },
    Claim {
        case: "alpha = 2, mu_p = 0.01",
        quantity: "collisional fraction",
        statement: "\"for mu_p = 0.01 ... increasing I switches regimes from sliding to collisional at \
                    around I = 10^-2\" (tested: < 0.5 at I <= 3.2e-3, > 0.5 at I >= 3.2e-2)",
        source: "Sec. 3.2.1",
        test: |f| {
            let pts = f.points(2.0, 0.01, Column::collisional_fraction.name());
            let below: Vec<_> = pts.iter().filter(|p| p.0 < 5e-3).collect();
            let above: Vec<_> = pts.iter().filter(|p| p.0 > 2e-2).collect();
            if below.is_empty() || above.is_empty() {
                return None;
            }
            Some(below.iter().all(|p| p.1 < 0.5) && above.iter().all(|p| p.1 > 0.5))
        },
    },
    Claim {
        case: "alpha = 2",
        quantity: "<v*^2>/(gamma_dot d)^2 vs I",
        statement: "\"~ I^-1 in the collisional and collisional-frictional regimes, while practically \
                    independent of I (i.e., ~ I^0) in the sliding friction regime\" (tested: log slope in \
                    [-1.35, -0.65] at mu_p = 0.001 and 10, in [-0.35, 0.35] at mu_p = 0.1)",
        source: "Fig. 6(c), Sec. 3.2.2",
        test: |f| {
            let slope = |m: f64| log_slope(&f.points(2.0, m, Column::v2.name())).map(|s| s.0);
            let (a, b, c) = (slope(0.001)?, slope(0.1)?, slope(10.0)?);
            let steep = |s: f64| (-1.35..=-0.65).contains(&s);
            Some(steep(a) && steep(c) && (-0.35..=0.35).contains(&b))
        },
    },
    Claim {
        case: "alpha = 2, I = 1e-3",
        quantity: "<v*^2>/(gamma_dot d)^2 vs mu_p",
        statement: "velocity fluctuations are large at low and large mu_p and \"significantly smaller\" \
                    at intermediate mu_p (tested: at mu_p = 0.1 below both mu_p = 0.001 and 10)",
        source: "Fig. 6(a), Sec. 3.2.2",
        test: |f| {
            let v = |m: f64| run_value(f, 2.0, m, LOWEST_I, Column::v2.name()).map(|p| p.0);
            let (a, b, c) = (v(0.001)?, v(0.1)?, v(10.0)?);
            Some(b < a && b < c)
        },
    },
    Claim {
        case: "alpha = 2, I = 1e-3",
        quantity: "local deformation width",
        statement: "local pure shear and rotation rates have \"moderately narrow distribution ... in the \
                    sliding frictional regime, while the distribution is very wide in the other two\" \
                    (tested: eps_loc_std and omega_loc_std at mu_p = 0.1 below both mu_p = 0.001 and 10)",
        source: "Fig. 7, Sec. 3.2.3",
        test: |f| {
            let mut all = true;
            for q in [Column::eps_loc_std.name(), Column::omega_loc_std.name()] {
                let v = |m: f64| run_value(f, 2.0, m, LOWEST_I, q).map(|p| p.0);
                let (a, b, c) = (v(0.001)?, v(0.1)?, v(10.0)?);
                all &= b < a && b < c;
            }
            Some(all)
        },
    },
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exponents_are_judged_against_their_error_bars() {
        assert!(beta_in_range(0.8, 0.1));
        // Just above the range, well within its error: consistent.
        assert!(beta_in_range(1.3003, 0.22));
        // Far outside its error: not.
        assert!(!beta_in_range(1.9, 0.1));
        assert!(!beta_in_range(0.1, 0.05));
        assert!(!beta_in_range(1.31, f64::NAN));
    }

    #[test]
    fn trends_are_judged_against_their_error_bars() {
        let up = [
            (1e-3, 0.40, 0.003),
            (1e-2, 0.42, 0.003),
            (1e-1, 0.50, 0.003),
        ];
        assert_eq!(increasing(&up), Some(true));
        assert_eq!(decreasing(&up), Some(false));
        // A dip within the noise is allowed; a flat series is no trend.
        let noisy = [(1e-3, 0.40, 0.01), (1e-2, 0.395, 0.01), (1e-1, 0.45, 0.01)];
        assert_eq!(increasing(&noisy), Some(true));
        let flat = [(1e-3, 0.40, 0.01), (1e-2, 0.40, 0.01), (1e-1, 0.41, 0.01)];
        assert_eq!(increasing(&flat), Some(false));
        assert_eq!(increasing(&up[..2]), None);
    }

    #[test]
    fn log_slopes_and_extremes() {
        let pts: Vec<(f64, f64, f64)> = [1e-3, 1e-2, 1e-1]
            .iter()
            .map(|&i: &f64| (i, 2.0 / i, 0.01 * 2.0 / i))
            .collect();
        let (s, e) = log_slope(&pts).unwrap();
        assert!((s + 1.0).abs() < 1e-9 && e > 0.0);
        let peak = [
            (0.0, 0.1, 0.01),
            (0.1, 0.3, 0.01),
            (1.0, 0.29, 0.01),
            (10.0, 0.1, 0.01),
        ];
        assert_eq!(extreme_at(&peak, 0.1, 1.0), Some(true));
        assert_eq!(extreme_at(&peak, 1.0, 1.0), Some(true)); // within 2 errors
        assert_eq!(extreme_at(&peak, 10.0, 1.0), None); // at the end
        assert_eq!(extreme_at(&peak, 0.1, -1.0), Some(false));
    }

    #[test]
    fn without_a_sweep_every_published_check_has_no_data() {
        for c in literature(None).iter().chain(&paper(None)) {
            assert_eq!(c.outcome, super::super::Outcome::NoData, "{}", c.case);
        }
    }
}
