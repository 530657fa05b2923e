//! The estimated cost of a run, from rates measured on the development
//! machine: what `--dry-run` prints, what orders a sweep's runs (longest
//! first) and what balances the shards of a job array.

use crate::config::Config;

/// Cost of a particle-step on one core against the aspect ratio, for the
/// estimate of `--dry-run`: `rodflow bench --particles 1000 --aspect-ratio A
/// --friction 0.4 --inertial-number 0.001 --threads 1 --steps 3000
/// --warmup 2000 --repeats 1`, the median of 9 rounds alternating over the
/// aspect ratios, on the development machine (AMD EPYC, Zen 5; 2026-12-20;
/// minima 8-15 % lower, BENCHMARKS.md). `I = 1e-3`,
/// because the lowest inertial number dominates a grid's cost (100 times
/// the steps per strain of `I = 0.1`); at `I = 0.1` they are 5-15% higher
/// (more neighbour rebuilds), so the estimate of a grid is a few percent low.
///
/// Long rods (2026-12-22, a loaded machine, so relative to `alpha = 2` in
/// the same 3 alternated rounds, medians, scaled to the 0.184 above):
/// alpha 5 (1000 rods) 1.41, 8 (1100) 1.94 and 10 (1700) 2.45 times the
/// cost of alpha 2 at `I = 1e-3` (the rebuild's share grows with the rod
/// length).
pub const MEASURED_US_PER_PARTICLE_STEP: &[(f64, f64)] = &[
    (1.0, 0.124),
    (1.5, 0.158),
    (2.0, 0.184),
    (2.5, 0.185),
    (3.0, 0.194),
    (5.0, 0.260),
    (8.0, 0.357),
    (10.0, 0.451),
];

/// Seconds per particle-step at aspect ratio `alpha`: linear between the
/// measured points and beyond the last two (longer rods cost more the
/// longer they are), the first point below them.
pub fn seconds_per_particle_step(alpha: f64) -> f64 {
    let t = MEASURED_US_PER_PARTICLE_STEP;
    let us = match t.iter().position(|&(a, _)| a >= alpha) {
        Some(0) => t[0].1,
        None => {
            let ((a0, c0), (a1, c1)) = (t[t.len() - 2], t[t.len() - 1]);
            c1 + (c1 - c0) * (alpha - a1) / (a1 - a0)
        }
        Some(k) => {
            let ((a0, c0), (a1, c1)) = (t[k - 1], t[k]);
            c0 + (c1 - c0) * (alpha - a0) / (a1 - a0)
        }
    };
    us * 1e-6
}

/// Estimated particle-steps of a run's shear: to `run.max_strain` for a
/// run that stops on `run.target_stderr` (an upper bound).
pub fn particle_steps(config: &Config) -> f64 {
    config.particles.count as f64 * config.derived().max_shear_steps as f64
}

/// Estimated seconds of a run's shear on one core.
pub fn estimated_seconds(config: &Config) -> f64 {
    particle_steps(config) * seconds_per_particle_step(config.particles.aspect_ratio)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_rate_follows_the_measured_points_and_their_last_slope() {
        let us = |a: f64| seconds_per_particle_step(a) * 1e6;
        assert!((us(1.0) - 0.124).abs() < 1e-12);
        assert!(
            (us(0.5) - 0.124).abs() < 1e-12,
            "below the first point: the first"
        );
        assert!((us(4.0) - 0.227).abs() < 1e-12, "halfway from 3 to 5");
        assert!((us(10.0) - 0.451).abs() < 1e-12);
        // Beyond alpha = 10 along the slope of 8-10 (0.047 per unit).
        assert!(
            (us(20.0) - (0.451 + 10.0 * 0.047)).abs() < 1e-12,
            "{}",
            us(20.0)
        );
    }
}
