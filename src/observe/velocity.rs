//! Velocity fluctuations `v* = v - gamma_dot y x`.
//!
//! - `<v*_a^2>` per component (`a = x, y, z`), reported over `(gamma_dot d)^2`;
//! - the distribution of each component in units of its rms at the same
//!   sample (tails to `range` rms; values beyond are counted as overflow);
//! - the normalised autocorrelation `C(tau) = <v*(t) . v*(t + tau)> /
//!   <v*(t) . v*(t)>` (and per component), averaged over particles and time
//!   origins, for lags up to a window, against the strain `gamma_dot tau`.
//!   Particles are followed by identity, so re-sorting does not matter.

use super::observable::mergeable;
use crate::domain::LeesEdwardsBox;
use crate::particles::Particles;
use glam::DVec3;
use serde::{Deserialize, Serialize};
use std::collections::VecDeque;

/// `v*` of every particle, in the order of their identities.
pub fn fluctuations_by_id(p: &Particles, domain: &LeesEdwardsBox) -> Vec<DVec3> {
    let mut out = vec![DVec3::ZERO; p.len()];
    for k in 0..p.len() {
        out[p.id[k] as usize] = p.vel[k] - domain.streaming_velocity(p.pos[k]);
    }
    out
}

/// `<v*_a^2>` for `a = x, y, z`.
pub fn mean_square(v: &[DVec3]) -> [f64; 3] {
    let n = v.len().max(1) as f64;
    let s = v.iter().fold(DVec3::ZERO, |s, u| s + *u * *u);
    [s.x / n, s.y / n, s.z / n]
}

/// Histograms of `v*_a / rms_a`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct VelocityHistogram {
    pub range: f64,
    pub counts: [Vec<u64>; 3],
    pub outside: [u64; 3],
}

impl VelocityHistogram {
    pub fn new(bins: usize, range: f64) -> Self {
        Self {
            range,
            counts: [vec![0; bins], vec![0; bins], vec![0; bins]],
            outside: [0; 3],
        }
    }

    pub fn add(&mut self, v: &[DVec3]) {
        let ms = mean_square(v);
        let bins = self.counts[0].len();
        for a in 0..3 {
            let rms = ms[a].sqrt();
            if !(rms > 0.0) {
                continue;
            }
            for u in v {
                let x = u.to_array()[a] / rms;
                let f = (x + self.range) / (2.0 * self.range);
                if (0.0..1.0).contains(&f) {
                    self.counts[a][((f * bins as f64) as usize).min(bins - 1)] += 1;
                } else {
                    self.outside[a] += 1;
                }
            }
        }
    }

    pub fn merge(&mut self, other: &Self) {
        for a in 0..3 {
            for (x, y) in self.counts[a].iter_mut().zip(&other.counts[a]) {
                *x += y;
            }
            self.outside[a] += other.outside[a];
        }
    }

    /// Rows `(v/rms at bin centre, pdf_x, pdf_y, pdf_z)`; the pdfs include
    /// the overflow in their normalisation.
    pub fn table(&self) -> Vec<[f64; 4]> {
        let bins = self.counts[0].len();
        let width = 2.0 * self.range / bins as f64;
        let totals: Vec<f64> = (0..3)
            .map(|a| (self.counts[a].iter().sum::<u64>() + self.outside[a]).max(1) as f64)
            .collect();
        (0..bins)
            .map(|k| {
                let mut row = [-self.range + (k as f64 + 0.5) * width, 0.0, 0.0, 0.0];
                for a in 0..3 {
                    row[a + 1] = self.counts[a][k] as f64 / (totals[a] * width);
                }
                row
            })
            .collect()
    }
}

/// Autocorrelation of `v*` over a window of lags.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Autocorrelation {
    /// Strain between two frames.
    pub interval_strain: f64,
    /// Frames kept: lags `0..lags`.
    pub lags: usize,
    frames: VecDeque<Vec<DVec3>>,
    /// `sum_origins sum_particles v*_a(t0) v*_a(t0 + lag)` per lag.
    sums: Vec<[f64; 3]>,
    origins: Vec<u64>,
}

impl Autocorrelation {
    pub fn new(interval_strain: f64, lags: usize) -> Self {
        Self {
            interval_strain,
            lags: lags.max(1),
            frames: VecDeque::new(),
            sums: vec![[0.0; 3]; lags.max(1)],
            origins: vec![0; lags.max(1)],
        }
    }

    /// Add the frame of the current time (velocities by identity).
    pub fn add(&mut self, v: Vec<DVec3>) {
        if self.frames.len() == self.lags {
            self.frames.pop_back();
        }
        self.frames.push_front(v);
        let now = &self.frames[0];
        for (lag, past) in self.frames.iter().enumerate() {
            let mut s = [0.0; 3];
            for (a, b) in past.iter().zip(now) {
                let p = *a * *b;
                s[0] += p.x;
                s[1] += p.y;
                s[2] += p.z;
            }
            for c in 0..3 {
                self.sums[lag][c] += s[c];
            }
            self.origins[lag] += 1;
        }
    }

    /// Merge the sums of another accumulator (frames are not merged).
    pub fn merge(&mut self, other: &Self) {
        for (a, b) in self.sums.iter_mut().zip(&other.sums) {
            for c in 0..3 {
                a[c] += b[c];
            }
        }
        for (a, b) in self.origins.iter_mut().zip(&other.origins) {
            *a += b;
        }
    }

    /// An empty accumulator for the next block that takes over the recent
    /// frames (the next block goes on correlating with them; finished
    /// blocks keep only their sums).
    pub fn next_block_taking_frames(&mut self) -> Self {
        Self {
            interval_strain: self.interval_strain,
            lags: self.lags,
            frames: std::mem::take(&mut self.frames),
            sums: vec![[0.0; 3]; self.lags],
            origins: vec![0; self.lags],
        }
    }

    /// Rows `(strain lag, C, C_x, C_y, C_z)` normalised by lag 0.
    pub fn table(&self) -> Vec<[f64; 5]> {
        let mean = |lag: usize| -> [f64; 3] {
            let o = self.origins[lag].max(1) as f64;
            self.sums[lag].map(|s| s / o)
        };
        let zero = mean(0);
        let total0 = zero.iter().sum::<f64>();
        (0..self.lags)
            .filter(|&lag| self.origins[lag] > 0)
            .map(|lag| {
                let m = mean(lag);
                let r = |a: f64, b: f64| if b > 0.0 { a / b } else { f64::NAN };
                [
                    lag as f64 * self.interval_strain,
                    r(m.iter().sum(), total0),
                    r(m[0], zero[0]),
                    r(m[1], zero[1]),
                    r(m[2], zero[2]),
                ]
            })
            .collect()
    }
}

mergeable!(VelocityHistogram, |h| VelocityHistogram::new(
    h.counts[0].len(),
    h.range
));

impl crate::observe::observable::Observable for VelocityHistogram {
    const FILE: &'static str = "velocity_distribution.csv";

    fn from_config(config: &crate::config::Config) -> Option<(Self, f64)> {
        let v = &config.velocity;
        v.enabled
            .then(|| (VelocityHistogram::new(v.bins, v.range), v.every_strain))
    }

    fn sample(&mut self, sim: &crate::sim::Simulation, _: &crate::config::Config) {
        self.add(&fluctuations_by_id(&sim.particles, &sim.domain));
    }

    fn write(
        &self,
        dir: &std::path::Path,
        _: &crate::config::Config,
        window: serde_json::Value,
    ) -> std::io::Result<serde_json::Value> {
        crate::observe::observable::write_csv(
            &dir.join(Self::FILE),
            &["v_over_rms", "p_x", "p_y", "p_z"],
            &self.table(),
        )?;
        Ok(serde_json::json!({
            "columns": {
                "v_over_rms": "bin centre of v*_a / rms(v*_a), the rms of the same sample",
                "p_x": "pdf of the x (flow) component", "p_y": "pdf of the y (gradient) component", "p_z": "pdf of the z (vorticity) component",
            },
            "outside_range": self.outside,
            "window": window,
        }))
    }
}

mergeable!(Autocorrelation, |a| a.next_block_taking_frames());

impl crate::observe::observable::Observable for Autocorrelation {
    const FILE: &'static str = "velocity_autocorrelation.csv";

    fn from_config(config: &crate::config::Config) -> Option<(Self, f64)> {
        let v = &config.velocity;
        let lags = (v.acf_window / v.acf_interval).round() as usize + 1;
        v.enabled
            .then(|| (Autocorrelation::new(v.acf_interval, lags), v.acf_interval))
    }

    fn sample(&mut self, sim: &crate::sim::Simulation, _: &crate::config::Config) {
        self.add(fluctuations_by_id(&sim.particles, &sim.domain));
    }

    fn write(
        &self,
        dir: &std::path::Path,
        _: &crate::config::Config,
        window: serde_json::Value,
    ) -> std::io::Result<serde_json::Value> {
        crate::observe::observable::write_csv(
            &dir.join(Self::FILE),
            &["strain_lag", "C", "C_x", "C_y", "C_z"],
            &self.table(),
        )?;
        Ok(serde_json::json!({
            "columns": {
                "strain_lag": "lag gamma_dot tau",
                "C": "<v*(t).v*(t+tau)> / <v*(t).v*(t)> over particles and time origins",
                "C_x": "the same for the x component", "C_y": "y component", "C_z": "z component",
            },
            "window": window,
        }))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn autocorrelation_of_an_oscillation_is_a_cosine() {
        // Every particle oscillates with the same frequency, random phases.
        let w = 0.3;
        let phases: Vec<f64> = (0..500).map(|k| k as f64 * 2.39996).collect();
        let mut acf = Autocorrelation::new(0.1, 20);
        for t in 0..2000 {
            let v = phases
                .iter()
                .map(|p| {
                    let c = (w * t as f64 + p).cos();
                    DVec3::new(c, 2.0 * c, 0.0)
                })
                .collect();
            acf.add(v);
        }
        let table = acf.table();
        assert_eq!(table.len(), 20);
        for (lag, row) in table.iter().enumerate() {
            assert!((row[0] - 0.1 * lag as f64).abs() < 1e-12);
            let expected = (w * lag as f64).cos();
            assert!((row[1] - expected).abs() < 0.01, "lag {lag}: {row:?}");
            assert!((row[2] - expected).abs() < 0.01);
            assert!(row[4].is_nan(), "no z motion: undefined");
        }
    }

    #[test]
    fn histogram_of_a_uniform_spread_is_flat() {
        let v: Vec<DVec3> = (0..10_000)
            .map(|k| DVec3::splat((k as f64 + 0.5) / 10_000.0 * 2.0 - 1.0))
            .collect();
        let mut h = VelocityHistogram::new(20, 2.0);
        h.add(&v);
        // uniform on [-1, 1] has rms 1/sqrt(3): support |x| < sqrt(3).
        let t = h.table();
        let inside: f64 = t.iter().map(|r| r[1] * 0.2).sum();
        assert!((inside - 1.0).abs() < 1e-9);
        for r in &t {
            let expected = if r[0].abs() < 3f64.sqrt() - 0.1 {
                0.5 / 3f64.sqrt()
            } else {
                -1.0
            };
            if expected > 0.0 {
                assert!((r[1] - expected).abs() < 0.02, "{r:?}");
            }
        }
    }
}
