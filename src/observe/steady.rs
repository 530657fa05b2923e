//! Detection of the end of the start-up transient.
//!
//! MSER (marginal standard error rule, White 1997): for a series
//! `x_1..x_n` and a truncation point `d`, `MSER(d) = sum_{i>d} (x_i -
//! mean_{>d})^2 / (n - d)^2`, the squared standard error of the mean of
//! the kept part as if it were uncorrelated; the truncation minimising it
//! over `d <= n/2` removes the start-up bias at the least cost in
//! variance. To be insensitive to noise, the series is first averaged in
//! batches of [`BATCH`] rows (MSER-5). The run's transient ends at the
//! latest truncation of the series of [`STEADY_COLUMNS`], or for rods
//! later, once the alignment ([`SLOW_COLUMNS`]) no longer trends.

use super::timeseries::Column;

/// Rows per batch.
pub const BATCH: usize = 5;

/// Time-series columns whose transients MSER detects.
pub const STEADY_COLUMNS: &[&str] = &[
    Column::mu.name(),
    Column::p_yy.name(),
    Column::phi.name(),
    Column::z.name(),
];

/// The alignment of rods (not judged for spheres): the slowest columns to
/// settle (rods align over several strain units, about 9 at `alpha = 3`,
/// `mu_p = 0.1`, `I = 0.01`, after `mu`, `phi` and `z` look steady), and
/// noisy on long times, where MSER is easily fooled (it often cuts a slow
/// excursion at its limit). Their transient ends instead at the first cut
/// after which they no longer trend (`observe::summary::settled_from`).
pub const SLOW_COLUMNS: &[&str] = &[Column::S.name(), Column::theta.name()];

/// Columns that describe the orientation of the axes: a sphere's axis is
/// an arbitrary body direction, so for spheres they are noise, and neither
/// their transient nor their drift is judged.
pub const ORIENTATION_COLUMNS: &[&str] = &[
    Column::S.name(),
    Column::theta.name(),
    Column::theta_arg.name(),
    Column::var_2theta.name(),
    Column::var_2phi.name(),
];

/// The columns of `list` that mean something for grains of aspect ratio
/// `alpha` (for spheres, `list` without [`ORIENTATION_COLUMNS`]).
pub fn judged(list: &'static [&'static str], alpha: f64) -> impl Iterator<Item = &'static str> {
    list.iter()
        .copied()
        .filter(move |c| alpha > 1.0 || !ORIENTATION_COLUMNS.contains(c))
}

/// Index of the first row of the steady part of `x` (MSER-5).
pub fn mser_truncation(x: &[f64]) -> usize {
    let batches: Vec<f64> = x
        .chunks(BATCH)
        .filter(|c| c.len() == BATCH)
        .map(|c| c.iter().sum::<f64>() / BATCH as f64)
        .collect();
    let n = batches.len();
    if n < 4 {
        return 0;
    }
    // Suffix sums for O(n).
    let (mut s, mut s2) = (vec![0.0; n + 1], vec![0.0; n + 1]);
    for k in (0..n).rev() {
        s[k] = s[k + 1] + batches[k];
        s2[k] = s2[k + 1] + batches[k] * batches[k];
    }
    let mut best = (f64::INFINITY, 0);
    for d in 0..=n / 2 {
        let m = (n - d) as f64;
        let var_sum = s2[d] - s[d] * s[d] / m;
        let score = var_sum.max(0.0) / (m * m);
        if score < best.0 {
            best = (score, d);
        }
    }
    best.1 * BATCH
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    #[test]
    fn finds_the_end_of_an_exponential_transient() {
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(5);
        // x = 0.5 + 0.4 exp(-i/40) + noise(0.01): the bias falls below
        // the noise around i = 40 ln(40) ~ 150.
        let x: Vec<f64> = (0..2000)
            .map(|i| {
                0.5 + 0.4 * (-(i as f64) / 40.0).exp() + 0.01 * (rng.random::<f64>() - 0.5) * 3.46
            })
            .collect();
        let d = mser_truncation(&x);
        assert!((80..400).contains(&d), "d = {d}");
    }

    #[test]
    fn a_stationary_series_keeps_almost_everything() {
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(6);
        let x: Vec<f64> = (0..2000).map(|_| rng.random::<f64>()).collect();
        assert!(mser_truncation(&x) < 400);
    }
}
