//! Weighted least-squares fit of `X(I) = X_c + X_1 I^beta`.
//!
//! For a fixed `beta` the model is linear in `(X_c, X_1)`, solved exactly;
//! `chi^2(beta)` of that solution is minimised over `beta` in
//! `[BETA_MIN, BETA_MAX]` (a log-spaced scan, then golden-section search
//! around the best point). Uncertainties are the square roots of the
//! diagonal of `(J^T W J)^-1` at the optimum (`W = diag(1/sigma^2)`, the
//! points' standard errors taken as known, not rescaled by `chi^2`); the
//! goodness of fit is `chi^2` with `n - 3` degrees of freedom and its
//! p-value `Q(dof/2, chi^2/2)`.

use serde::Serialize;

pub const BETA_MIN: f64 = 0.05;
pub const BETA_MAX: f64 = 4.0;

/// One data point: `x`, `y` and the standard error of `y`.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct Point {
    pub x: f64,
    pub y: f64,
    pub sigma: f64,
}

/// The fitted parameters `X_c, X_1, beta` with errors and goodness of fit.
#[derive(Clone, Debug, Serialize)]
pub struct PowerLawFit {
    pub x_c: f64,
    pub x_c_err: f64,
    pub x_1: f64,
    pub x_1_err: f64,
    pub beta: f64,
    pub beta_err: f64,
    /// Covariance of `(X_c, X_1, beta)`.
    pub covariance: [[f64; 3]; 3],
    pub chi2: f64,
    pub dof: usize,
    /// `Q(dof/2, chi2/2)`; 1 when `dof = 0`.
    pub p_value: f64,
    /// `beta` ended on a bound of its search interval.
    pub beta_at_bound: bool,
    /// `beta` was fixed, not fitted (`beta_err` is 0, `dof = n - 2`).
    pub beta_fixed: bool,
    /// The errors and covariance were multiplied by this
    /// (`sqrt(chi2/dof)` where it exceeds 1, or for an unweighted fit; 1
    /// otherwise).
    pub error_scale: f64,
    /// Weighted by the points' errors; `false`: some points had none that
    /// could be measured, all were weighted alike and the errors come from
    /// the scatter about the fit (`chi2` and the p-value are then NaN).
    pub weighted: bool,
}

impl PowerLawFit {
    pub fn eval(&self, x: f64) -> f64 {
        self.x_c + self.x_1 * x.powf(self.beta)
    }

    /// The parameters' errors and covariance multiplied by `factor`.
    pub fn scale_errors(&mut self, factor: f64) {
        self.x_c_err *= factor;
        self.x_1_err *= factor;
        self.beta_err *= factor;
        for row in &mut self.covariance {
            for c in row.iter_mut() {
                *c *= factor * factor;
            }
        }
        self.error_scale *= factor;
    }
}

/// Best `(X_c, X_1)` and `chi^2` for a fixed `beta`.
fn linear(points: &[Point], beta: f64) -> (f64, f64, f64) {
    let (mut s, mut sx, mut sxx, mut sy, mut sxy) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for p in points {
        let w = 1.0 / (p.sigma * p.sigma);
        let u = p.x.powf(beta);
        s += w;
        sx += w * u;
        sxx += w * u * u;
        sy += w * p.y;
        sxy += w * u * p.y;
    }
    let det = s * sxx - sx * sx;
    if det.abs() <= 1e-300 {
        return (f64::NAN, f64::NAN, f64::INFINITY);
    }
    let c = (sxx * sy - sx * sxy) / det;
    let a = (s * sxy - sx * sy) / det;
    let chi2 = points
        .iter()
        .map(|p| ((p.y - c - a * p.x.powf(beta)) / p.sigma).powi(2))
        .sum();
    (c, a, chi2)
}

/// Fit `points` (at least 3 with distinct positive `x` and positive
/// `sigma`); `None` if they cannot determine the three parameters.
pub fn fit_power_law(points: &[Point]) -> Option<PowerLawFit> {
    let mut xs: Vec<f64> = points.iter().map(|p| p.x).collect();
    xs.sort_by(f64::total_cmp);
    xs.dedup();
    if xs.len() < 3
        || points
            .iter()
            .any(|p| !(p.x > 0.0 && p.sigma > 0.0 && p.y.is_finite() && p.sigma.is_finite()))
    {
        return None;
    }
    let chi2 = |b: f64| linear(points, b).2;
    // Scan, then golden-section refinement in the bracket around the best.
    let n = 200;
    let grid: Vec<f64> = (0..=n)
        .map(|i| (BETA_MIN.ln() + (BETA_MAX / BETA_MIN).ln() * i as f64 / n as f64).exp())
        .collect();
    let best = (0..=n)
        .min_by(|&i, &j| chi2(grid[i]).total_cmp(&chi2(grid[j])))
        .expect("grid");
    let (mut lo, mut hi) = (grid[best.saturating_sub(1)], grid[(best + 1).min(n)]);
    let g = 0.5 * (5f64.sqrt() - 1.0);
    let (mut c, mut d) = (hi - g * (hi - lo), lo + g * (hi - lo));
    for _ in 0..100 {
        if chi2(c) < chi2(d) {
            hi = d;
        } else {
            lo = c;
        }
        c = hi - g * (hi - lo);
        d = lo + g * (hi - lo);
        if hi - lo < 1e-12 * hi {
            break;
        }
    }
    let beta = 0.5 * (lo + hi);
    let (x_c, x_1, chi2_min) = linear(points, beta);
    if !x_c.is_finite() {
        return None;
    }
    // J^T W J with J = d(model)/d(X_c, X_1, beta).
    let mut m = [[0.0; 3]; 3];
    for p in points {
        let u = p.x.powf(beta);
        let j = [1.0, u, x_1 * u * p.x.ln()];
        let w = 1.0 / (p.sigma * p.sigma);
        for a in 0..3 {
            for b in 0..3 {
                m[a][b] += w * j[a] * j[b];
            }
        }
    }
    let covariance = invert3(&m).unwrap_or([[f64::NAN; 3]; 3]);
    let err = |k: usize| {
        let v = covariance[k][k];
        if v >= 0.0 {
            v.sqrt()
        } else {
            f64::NAN
        }
    };
    let dof = points.len() - 3;
    Some(PowerLawFit {
        x_c,
        x_c_err: err(0),
        x_1,
        x_1_err: err(1),
        beta,
        beta_err: err(2),
        covariance,
        chi2: chi2_min,
        dof,
        p_value: if dof == 0 {
            1.0
        } else {
            gamma_q(0.5 * dof as f64, 0.5 * chi2_min)
        },
        beta_at_bound: !(BETA_MIN * 1.01..=BETA_MAX * 0.99).contains(&beta),
        beta_fixed: false,
        error_scale: 1.0,
        weighted: true,
    })
}

/// Fit `X_c` and `X_1` with `beta` fixed (at least 2 distinct positive `x`):
/// a linear weighted least-squares problem, with the exact covariance of
/// the two parameters and `dof = n - 2`.
pub fn fit_power_law_fixed(points: &[Point], beta: f64) -> Option<PowerLawFit> {
    let mut xs: Vec<f64> = points.iter().map(|p| p.x).collect();
    xs.sort_by(f64::total_cmp);
    xs.dedup();
    if xs.len() < 2
        || !(beta > 0.0 && beta.is_finite())
        || points
            .iter()
            .any(|p| !(p.x > 0.0 && p.sigma > 0.0 && p.y.is_finite() && p.sigma.is_finite()))
    {
        return None;
    }
    let (x_c, x_1, chi2) = linear(points, beta);
    if !x_c.is_finite() {
        return None;
    }
    let (mut s, mut su, mut suu) = (0.0, 0.0, 0.0);
    for p in points {
        let (w, u) = (1.0 / (p.sigma * p.sigma), p.x.powf(beta));
        s += w;
        su += w * u;
        suu += w * u * u;
    }
    let det = s * suu - su * su;
    let mut covariance = [[0.0; 3]; 3];
    covariance[0][0] = suu / det;
    covariance[1][1] = s / det;
    covariance[0][1] = -su / det;
    covariance[1][0] = -su / det;
    let dof = points.len() - 2;
    Some(PowerLawFit {
        x_c,
        x_c_err: covariance[0][0].sqrt(),
        x_1,
        x_1_err: covariance[1][1].sqrt(),
        beta,
        beta_err: 0.0,
        covariance,
        chi2,
        dof,
        p_value: if dof == 0 {
            1.0
        } else {
            gamma_q(0.5 * dof as f64, 0.5 * chi2)
        },
        beta_at_bound: false,
        beta_fixed: true,
        error_scale: 1.0,
        weighted: true,
    })
}

fn invert3(m: &[[f64; 3]; 3]) -> Option<[[f64; 3]; 3]> {
    let c = |r: usize, s: usize| {
        let (r1, r2) = ((r + 1) % 3, (r + 2) % 3);
        let (s1, s2) = ((s + 1) % 3, (s + 2) % 3);
        m[r1][s1] * m[r2][s2] - m[r1][s2] * m[r2][s1]
    };
    let det = m[0][0] * c(0, 0) + m[0][1] * c(0, 1) + m[0][2] * c(0, 2);
    let scale = m.iter().flatten().map(|x| x.abs()).fold(0.0, f64::max);
    if !(det.abs() > 1e-14 * scale.powi(3)) {
        return None;
    }
    let mut inv = [[0.0; 3]; 3];
    for (r, row) in inv.iter_mut().enumerate() {
        for (s, v) in row.iter_mut().enumerate() {
            *v = c(s, r) / det;
        }
    }
    Some(inv)
}

/// `ln Gamma(x)` for `x > 0` (Lanczos, g = 7, 9 terms).
fn ln_gamma(x: f64) -> f64 {
    const C: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if x < 0.5 {
        let pi = std::f64::consts::PI;
        return (pi / (pi * x).sin()).ln() - ln_gamma(1.0 - x);
    }
    let x = x - 1.0;
    let t = x + 7.5;
    let mut a = C[0];
    for (i, c) in C.iter().enumerate().skip(1) {
        a += c / (x + i as f64);
    }
    0.5 * (2.0 * std::f64::consts::PI).ln() + (x + 0.5) * t.ln() - t + a.ln()
}

/// Regularised upper incomplete gamma function `Q(a, x)`: the probability
/// that `chi^2` with `2a` degrees of freedom exceeds `2x`.
pub fn gamma_q(a: f64, x: f64) -> f64 {
    if x <= 0.0 {
        return 1.0;
    }
    let front = (-x + a * x.ln() - ln_gamma(a)).exp();
    if x < a + 1.0 {
        // Series for P(a, x).
        let (mut term, mut sum, mut k) = (1.0 / a, 1.0 / a, a);
        for _ in 0..1000 {
            k += 1.0;
            term *= x / k;
            sum += term;
            if term.abs() < sum.abs() * 1e-15 {
                break;
            }
        }
        (1.0 - sum * front).clamp(0.0, 1.0)
    } else {
        // Continued fraction for Q(a, x) (modified Lentz).
        let tiny = 1e-300;
        let mut b = x + 1.0 - a;
        let mut c = 1.0 / tiny;
        let mut d = 1.0 / b;
        let mut h = d;
        for i in 1..1000 {
            let an = -(i as f64) * (i as f64 - a);
            b += 2.0;
            d = an * d + b;
            if d.abs() < tiny {
                d = tiny;
            }
            c = b + an / c;
            if c.abs() < tiny {
                c = tiny;
            }
            d = 1.0 / d;
            let delta = d * c;
            h *= delta;
            if (delta - 1.0).abs() < 1e-15 {
                break;
            }
        }
        (front * h).clamp(0.0, 1.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_xoshiro::Xoshiro256PlusPlus;

    fn normal(rng: &mut Xoshiro256PlusPlus) -> f64 {
        // Box-Muller.
        let u: f64 = rng.random::<f64>().max(1e-300);
        let v: f64 = rng.random();
        (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
    }

    #[test]
    fn exact_data_are_recovered() {
        let points: Vec<Point> = [1e-3, 3e-3, 1e-2, 3e-2, 1e-1]
            .iter()
            .map(|&x| Point {
                x,
                y: 0.35 + 0.9 * f64::powf(x, 0.6),
                sigma: 1e-3,
            })
            .collect();
        let f = fit_power_law(&points).unwrap();
        assert!((f.x_c - 0.35).abs() < 1e-7, "{f:?}");
        assert!((f.x_1 - 0.9).abs() < 1e-6, "{f:?}");
        assert!((f.beta - 0.6).abs() < 1e-6, "{f:?}");
        assert!(f.chi2 < 1e-8 && f.dof == 2 && f.p_value > 0.999);
    }

    /// Noisy synthetic data: each parameter within its stated error about
    /// as often as a normal distribution says (68 % within 1 sigma), and the
    /// chi^2 p-values spread over (0, 1).
    #[test]
    fn noisy_data_within_stated_uncertainty() {
        let (c0, a0, b0) = (0.32, 1.1, 0.55);
        let xs = [1e-3, 2e-3, 5e-3, 1e-2, 2e-2, 5e-2, 1e-1];
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(7);
        let trials = 400;
        let mut within = [0usize; 3];
        let mut within2 = [0usize; 3];
        let mut low_p = 0;
        for _ in 0..trials {
            let points: Vec<Point> = xs
                .iter()
                .map(|&x| {
                    let sigma = 0.004 * (1.0 + 2.0 * x);
                    Point {
                        x,
                        y: c0 + a0 * f64::powf(x, b0) + sigma * normal(&mut rng),
                        sigma,
                    }
                })
                .collect();
            let f = fit_power_law(&points).unwrap();
            for (k, (est, err, truth)) in [
                (f.x_c, f.x_c_err, c0),
                (f.x_1, f.x_1_err, a0),
                (f.beta, f.beta_err, b0),
            ]
            .into_iter()
            .enumerate()
            {
                within[k] += ((est - truth).abs() < err) as usize;
                within2[k] += ((est - truth).abs() < 2.0 * err) as usize;
            }
            low_p += (f.p_value < 0.1) as usize;
        }
        for k in 0..3 {
            let one = within[k] as f64 / trials as f64;
            let two = within2[k] as f64 / trials as f64;
            assert!(
                (0.58..0.78).contains(&one),
                "parameter {k}: {one} within 1 sigma"
            );
            assert!(two > 0.9, "parameter {k}: {two} within 2 sigma");
        }
        let frac = low_p as f64 / trials as f64;
        assert!(
            (0.05..0.17).contains(&frac),
            "p < 0.1 in {frac} of the fits"
        );
    }

    #[test]
    fn gamma_q_matches_chi2_tables() {
        // chi^2 = 3.841 at 1 dof and 5.991 at 2 dof have p = 0.05.
        assert!((gamma_q(0.5, 3.841 / 2.0) - 0.05).abs() < 2e-4);
        assert!((gamma_q(1.0, 5.991 / 2.0) - 0.05).abs() < 2e-4);
        // 2 dof: Q = exp(-x).
        assert!((gamma_q(1.0, 0.7) - (-0.7f64).exp()).abs() < 1e-12);
        // 20 dof, chi^2 = 60: exp(-30) sum_{k<10} 30^k / k!.
        assert!((gamma_q(10.0, 30.0) / 7.121_750_862_815_577e-6 - 1.0).abs() < 1e-9);
    }

    /// With beta fixed at its true value, X_c and X_1 are unbiased and
    /// within their stated errors as often as a normal distribution says.
    #[test]
    fn fixed_beta_errors_are_calibrated() {
        let (c0, a0, b0) = (0.4, 0.8, 1.0);
        let xs = [0.025, 0.05, 0.1, 0.2];
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(11);
        let trials = 400;
        let mut within = [0usize; 2];
        for _ in 0..trials {
            let points: Vec<Point> = xs
                .iter()
                .map(|&x| Point {
                    x,
                    y: c0 + a0 * x + 0.005 * normal(&mut rng),
                    sigma: 0.005,
                })
                .collect();
            let f = fit_power_law_fixed(&points, b0).unwrap();
            assert!(f.beta_fixed && f.dof == 2);
            within[0] += ((f.x_c - c0).abs() < f.x_c_err) as usize;
            within[1] += ((f.x_1 - a0).abs() < f.x_1_err) as usize;
        }
        for w in within {
            let one = w as f64 / trials as f64;
            assert!((0.6..0.76).contains(&one), "{one} within 1 sigma");
        }
        let p = |x| Point {
            x,
            y: 1.0,
            sigma: 0.1,
        };
        assert!(fit_power_law_fixed(&[p(0.1), p(0.1)], 1.0).is_none());
        assert!(fit_power_law_fixed(&[p(0.1), p(0.2)], 1.0).is_some());
    }

    #[test]
    fn too_few_points_are_refused() {
        let p = |x| Point {
            x,
            y: 1.0,
            sigma: 0.1,
        };
        assert!(fit_power_law(&[p(0.01), p(0.1)]).is_none());
        assert!(fit_power_law(&[p(0.01), p(0.01), p(0.1)]).is_none());
    }
}
