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

fn naive_error(x: &[f64], m: f64) -> f64 {
    let n = x.len() as f64;
    let var = x.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / (n - 1.0);
    (var / n).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    /// AR(1) with coefficient a: the variance of the mean of n values is
    /// ~ sigma^2/n (1+a)/(1-a) with sigma^2 = 1/(1-a^2) for unit noise.
    #[test]
    fn recovers_the_error_of_a_correlated_series() {
        let a: f64 = 0.9;
        let n = 1 << 16;
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(11);
        let mut x = 0.0;
        let series: Vec<f64> = (0..n)
            .map(|_| {
                // Sum of 12 uniforms - 6: unit variance noise.
                let noise: f64 = (0..12).map(|_| rng.random::<f64>()).sum::<f64>() - 6.0;
                x = a * x + noise;
                x
            })
            .collect();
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
