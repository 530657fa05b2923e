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
pub const MEASURED_US_PER_PARTICLE_STEP: &[(f64, f64)] = &[
    (1.0, 0.124),
    (1.5, 0.158),
    (2.0, 0.184),
    (2.5, 0.185),
    (3.0, 0.194),
];

/// Seconds per particle-step at aspect ratio `alpha`: linear between the
/// measured points, the nearest end outside them.
pub fn seconds_per_particle_step(alpha: f64) -> f64 {
    let t = MEASURED_US_PER_PARTICLE_STEP;
    let us = match t.iter().position(|&(a, _)| a >= alpha) {
        Some(0) => t[0].1,
        None => t[t.len() - 1].1,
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
