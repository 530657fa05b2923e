//! Standard error of the mean of a correlated series by block averaging
//! (Flyvbjerg & Petersen 1989): the series is halved into blocks of
//! doubling length; the naive error of the block means grows with the
//! block length until blocks are longer than the correlation time, and the
//! plateau is the error of the mean. We take the largest estimate over
//! levels that still have at least `MIN_BLOCKS` blocks (conservative).

const MIN_BLOCKS: usize = 16;

pub fn mean(x: &[f64]) -> f64 {
    x.iter().sum::<f64>() / x.len() as f64
}

/// `(mean, standard error)`; the error is NaN for fewer than 2 values.
pub fn mean_and_error(x: &[f64]) -> (f64, f64) {
    let n = x.len();
    if n == 0 {
        return (f64::NAN, f64::NAN);
    }
    let m = mean(x);
    if n < 2 {
        return (m, f64::NAN);
    }
    let mut blocks: Vec<f64> = x.to_vec();
    let mut best = naive_error(&blocks, m);
    while blocks.len() / 2 >= MIN_BLOCKS {
        blocks = blocks
            .chunks_exact(2)
            .map(|c| 0.5 * (c[0] + c[1]))
            .collect();
        best = best.max(naive_error(&blocks, mean(&blocks)));
    }
    (m, best)
}

/// The stated error of a steady mean ([`ar1_error`]), with the two older
/// estimates beside it for comparison: block averaging and Sokal's
/// windowed autocorrelation time. Both of those read low when the
/// correlation time is more than a few percent of the window (blocking
/// by 2-7 times for `S` and `theta`, checked against seeds: see
/// `validation/seeds/README.md`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Estimate {
    pub mean: f64,
    /// [`ar1_error`]; NaN where the window is too short to measure it.
    pub stderr: f64,
    pub blocking: f64,
    pub autocorrelation: f64,
    /// The integrated autocorrelation time in samples that `stderr`
    /// implies (NaN: not measurable).
    pub tau: f64,
}

impl Estimate {
    pub fn of(x: &[f64]) -> Self {
        let (mean, blocking) = mean_and_error(x);
        let (_, autocorrelation) = autocorrelation_error(x);
        let (tau, stderr) = ar1_error(x);
        Estimate {
            mean,
            stderr,
            blocking,
            autocorrelation,
            tau,
        }
    }

    /// Whether the error could be measured within the window.
    pub fn judged(&self) -> bool {
        self.stderr.is_finite()
    }
}

/// Blocks of the coarse-grained series of [`ar1_error`]: at least this many.
const AR1_MIN_BLOCKS: usize = 32;
/// [`ar1_error`] coarse-grains until the blocks' lag-1 correlation is at
/// most this.
const AR1_MAX_RHO: f64 = 0.5;
/// [`ar1_error`]: fewer independent samples than this in the window and the
/// error is not measurable.
pub const MIN_INDEPENDENT: f64 = 2.0;

/// The standard error of the mean of a correlated series, and the
/// integrated autocorrelation time (in samples) it implies; NaN for both
/// when the series is too short to measure them.
///
/// The series is averaged in pairs (blocks of 1, 2, 4, ... samples) until
/// the lag-1 correlation of the blocks, corrected for its small-sample bias
/// (`(n r + 1) / (n - 3)`, Marriott & Pope 1954), is at most 1/2, keeping at
/// least 32 blocks (a series of 16 to 63 values is not averaged); the blocks are then taken as an AR(1) series with that
/// correlation `rho`, for which the variance of the mean of `n` blocks is
/// exactly `sigma^2 g / n`, `g = 1 + 2 sum_{k<n} (1 - k/n) rho^k`, and the
/// sample variance about the sample mean is low by `(n - g)/(n - 1)`:
/// both are corrected. Not measurable when fewer than two independent
/// samples (`n / g < 2`) remain. Unlike block averaging with many blocks or
/// a windowed autocorrelation sum, this does not read low when the
/// correlation time is a tenth of the window (tested against independent
/// copies below and against seeds in `validation/seeds/`); it assumes the
/// correlations beyond the blocks' decay geometrically, so a series that
/// wanders on times longer than the window is not seen (compare seeds).
pub fn ar1_error(x: &[f64]) -> (f64, f64) {
    let n = x.len();
    if n < 16 {
        return (f64::NAN, f64::NAN);
    }
    let mut blocks = x.to_vec();
    let mut rho = lag1(&blocks);
    while rho > AR1_MAX_RHO && blocks.len() / 2 >= AR1_MIN_BLOCKS {
        blocks = blocks
            .chunks_exact(2)
            .map(|c| 0.5 * (c[0] + c[1]))
            .collect();
        rho = lag1(&blocks);
    }
    let nb = blocks.len() as f64;
    let m = mean(&blocks);
    let s2 = blocks.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / (nb - 1.0);
    if !(s2 > 0.0) {
        return (0.5, if s2 == 0.0 { 0.0 } else { f64::NAN });
    }
    let rho = rho.clamp(-0.5, 0.995);
    let g = ar1_variance_factor(nb, rho);
    if nb / g < MIN_INDEPENDENT {
        return (f64::NAN, f64::NAN);
    }
    let sigma2 = s2 * (nb - 1.0) / (nb - g);
    let per_block = n as f64 / nb;
    (0.5 * g * per_block, (sigma2 * g / nb).sqrt())
}

/// Lag-1 autocorrelation of `x` about its mean, corrected for its bias in
/// short series: `(n r + 1) / (n - 3)`.
fn lag1(x: &[f64]) -> f64 {
    let n = x.len() as f64;
    let m = mean(x);
    let (mut c0, mut c1) = (0.0, 0.0);
    for (k, v) in x.iter().enumerate() {
        let d = v - m;
        c0 += d * d;
        if k + 1 < x.len() {
            c1 += d * (x[k + 1] - m);
        }
    }
    if c0 <= 0.0 {
        return 0.0;
    }
    (n * c1 / c0 + 1.0) / (n - 3.0)
}

/// `n Var(mean) / sigma^2` of `n` samples of an AR(1) series with lag-1
/// correlation `rho`: `1 + 2 sum_{k=1}^{n-1} (1 - k/n) rho^k`.
fn ar1_variance_factor(n: f64, rho: f64) -> f64 {
    let q = 1.0 - rho;
    1.0 + 2.0 * (rho / q - rho * (1.0 - rho.powf(n)) / (n * q * q))
}

/// The integrated autocorrelation time of `x` (in samples) and the
/// standard error of the mean it implies, `sqrt(2 tau var / n)`: a second
/// error estimate, independent of the blocking, to check it against.
/// `tau = 1/2 + sum_{t=1}^{W} rho(t)` with Sokal's window, the smallest
/// `W >= 5 tau(W)`; NaN when the series is too short for the window
/// (`W` above `n/4`): the correlation time is then comparable to the
/// series and neither estimate can be trusted.
pub fn autocorrelation_error(x: &[f64]) -> (f64, f64) {
    let n = x.len();
    if n < 16 {
        return (f64::NAN, f64::NAN);
    }
    let m = mean(x);
    let d: Vec<f64> = x.iter().map(|v| v - m).collect();
    let c0 = d.iter().map(|v| v * v).sum::<f64>() / n as f64;
    if c0 <= 0.0 {
        return (0.5, 0.0);
    }
    let mut tau = 0.5;
    for t in 1..n / 4 {
        let c = d[..n - t]
            .iter()
            .zip(&d[t..])
            .map(|(a, b)| a * b)
            .sum::<f64>()
            / n as f64;
        tau += c / c0;
        if t as f64 >= 5.0 * tau {
            let var = c0 * n as f64 / (n as f64 - 1.0);
            return (tau, (2.0 * tau.max(0.5) * var / n as f64).sqrt());
        }
    }
    (f64::NAN, f64::NAN)
}

fn naive_error(x: &[f64], m: f64) -> f64 {
    let n = x.len() as f64;
    let var = x.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / (n - 1.0);
    (var / n).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `n` values of `x_k = a x_{k-1} + noise`, the noise of unit variance
    /// (a sum of 12 uniforms minus 6).
    fn ar1(a: f64, n: usize, seed: u64) -> Vec<f64> {
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(seed);
        let mut x = 0.0;
        (0..n)
            .map(|_| {
                let noise: f64 = (0..12).map(|_| rng.random::<f64>()).sum::<f64>() - 6.0;
                x = a * x + noise;
                x
            })
            .collect()
    }

    /// The autocorrelation estimate agrees with the exact error of an AR(1)
    /// mean, tau = (1 + a) / (2 (1 - a)), and says so when the series is
    /// too short.
    #[test]
    fn autocorrelation_error_of_an_ar1_series() {
        let a: f64 = 0.8;
        let n = 1 << 15;
        let series = ar1(a, n, 5);
        let (tau, err) = autocorrelation_error(&series);
        let exact_tau = (1.0 + a) / (2.0 * (1.0 - a));
        assert!(
            (tau / exact_tau - 1.0).abs() < 0.15,
            "tau {tau} vs {exact_tau}"
        );
        let exact = ((1.0 + a) / (1.0 - a) / (1.0 - a * a) / n as f64).sqrt();
        assert!((err / exact - 1.0).abs() < 0.15, "{err} vs {exact}");
        let (_, block) = mean_and_error(&series);
        assert!(
            (block / err - 1.0).abs() < 0.3,
            "block {block} vs acf {err}"
        );
        // A slow drift over the whole series: no window fits.
        let ramp: Vec<f64> = (0..200).map(|k| k as f64).collect();
        assert!(autocorrelation_error(&ramp).1.is_nan());
    }
    use rand::{RngExt, SeedableRng};

    #[test]
    fn the_ar1_variance_factor_is_the_sum() {
        for (n, rho) in [(50.0, 0.3f64), (200.0, 0.9), (32.0, -0.4)] {
            let sum: f64 = (1..n as usize)
                .map(|k| (1.0 - k as f64 / n) * rho.powi(k as i32))
                .sum();
            assert!((ar1_variance_factor(n, rho) - (1.0 + 2.0 * sum)).abs() < 1e-9);
        }
    }

    /// Pairs of independent series of `n` values with integrated
    /// correlation time `tau` (in samples, AR(1)): the mean over pairs of
    /// `z^2 = (mean_1 - mean_2)^2 / (err_1^2 + err_2^2)`, and the fraction of
    /// series whose error was not measurable.
    fn calibration(estimator: fn(&[f64]) -> f64, a: f64, n: usize, pairs: usize) -> (f64, f64) {
        let (mut z2, mut counted, mut missing) = (0.0, 0, 0);
        for k in 0..pairs {
            let x = ar1(a, n + 500, 1000 + 2 * k as u64);
            let y = ar1(a, n + 500, 1001 + 2 * k as u64);
            let (x, y) = (&x[500..], &y[500..]);
            let (ex, ey) = (estimator(x), estimator(y));
            if !(ex.is_finite() && ey.is_finite()) {
                missing += 1;
                continue;
            }
            z2 += (mean(x) - mean(y)).powi(2) / (ex * ex + ey * ey);
            counted += 1;
        }
        (z2 / counted as f64, missing as f64 / pairs as f64)
    }

    /// Where the correlation time is a tenth of the series, block averaging
    /// (16 blocks at least) claims errors far too small, as the campaign's
    /// seeds showed for `S` and `theta`; the AR(1) error holds (mean `z^2`
    /// near 1) or says it cannot be measured.
    #[test]
    fn the_ar1_error_holds_where_block_averaging_reads_low() {
        // tau = (1 + a) / (2 (1 - a)) = 100 samples, 1500 samples.
        let a = 199.0 / 201.0;
        let (z2_blocking, _) = calibration(|x| mean_and_error(x).1, a, 1500, 200);
        let (z2_ar1, missing) = calibration(|x| ar1_error(x).1, a, 1500, 200);
        assert!(z2_blocking > 2.5, "blocking z^2 {z2_blocking}");
        assert!((0.6..1.5).contains(&z2_ar1), "AR(1) z^2 {z2_ar1}");
        assert!(missing < 0.5, "not measurable in {missing}");
        // A short correlation time: both hold, and the AR(1) error is
        // always measured.
        let (z2_short, missing_short) = calibration(|x| ar1_error(x).1, 0.8, 1500, 200);
        assert!((0.7..1.3).contains(&z2_short) && missing_short == 0.0);
        // A series shorter than two correlation times: not measurable.
        let ramp: Vec<f64> = (0..1000).map(|k| k as f64).collect();
        assert!(ar1_error(&ramp).1.is_nan());
    }

    /// AR(1) with coefficient a: the variance of the mean of n values is
    /// ~ sigma^2/n (1+a)/(1-a) with sigma^2 = 1/(1-a^2) for unit noise.
    #[test]
    fn recovers_the_error_of_a_correlated_series() {
        let a: f64 = 0.9;
        let n = 1 << 16;
        let series = ar1(a, n, 11);
        let (_, err) = mean_and_error(&series);
        let expect = ((1.0 / (1.0 - a * a)) / n as f64 * (1.0 + a) / (1.0 - a)).sqrt();
        assert!(
            (err / expect - 1.0).abs() < 0.25,
            "err {err} expected {expect}"
        );
        // The naive error would be too small by sqrt((1+a)/(1-a)) ~ 4.4.
        let naive = naive_error(&series, mean(&series));
        assert!(err > 3.0 * naive);
    }
}
