//! Local deformation of mesoscopic regions.
//!
//! The box is cut into a grid of regions of linear size about
//! `region_fraction` of its largest side (`n_a = max(1, round(L_a / l))`
//! regions along each axis, so they tile the primary cell). In each region
//! with at least [`MIN_PARTICLES`] particles, the local velocity gradient
//! `G_ab = d v_a / d x_b` is the least-squares fit of the lab-frame
//! velocities on the positions, `v = v0 + G (x - <x>)`:
//! `G = C_vx C_xx^-1` with `C_vx = sum (v - <v>)(x - <x>)^T`,
//! `C_xx = sum (x - <x>)(x - <x>)^T`. Regions tile the wrapped primary cell,
//! where positions and lab-frame velocities are continuous, so no region
//! straddles the sheared boundary. Reported, normalised by `gamma_dot`:
//! the local pure shear rate `eps_loc = (G_xy + G_yx) / 2` and the local
//! angular velocity `omega_loc = (G_xy - G_yx) / 2`; both are `1/2` for the
//! mean flow `v_x = gamma_dot y`.

use super::linalg::{inverse, Mat3};
use super::observable::mergeable;
use crate::domain::LeesEdwardsBox;
use crate::particles::Particles;
use glam::DVec3;
use serde::{Deserialize, Serialize};

pub use crate::config::MIN_REGION_PARTICLES as MIN_PARTICLES;

/// `(eps_loc, omega_loc)` over `gamma_dot` of every region with a gradient.
pub fn local_rates(
    p: &Particles,
    domain: &LeesEdwardsBox,
    region_fraction: f64,
) -> Vec<(f64, f64)> {
    let l = domain.lengths().to_array();
    let side = region_fraction * l.iter().cloned().fold(0.0, f64::max);
    let n = l.map(|x| ((x / side).round() as usize).max(1));
    let mut members: Vec<Vec<usize>> = vec![Vec::new(); n[0] * n[1] * n[2]];
    for (k, x) in p.pos.iter().enumerate() {
        let f = [x.x / l[0], (x.y + 0.5 * l[1]) / l[1], x.z / l[2]];
        let c: Vec<usize> = (0..3)
            .map(|a| ((f[a].rem_euclid(1.0) * n[a] as f64) as usize).min(n[a] - 1))
            .collect();
        members[(c[2] * n[1] + c[1]) * n[0] + c[0]].push(k);
    }
    let gd = domain.shear_rate;
    members
        .iter()
        .filter(|m| m.len() >= MIN_PARTICLES)
        .filter_map(|m| gradient(m.iter().map(|&k| (p.pos[k], p.vel[k]))))
        .map(|g| {
            (
                0.5 * (g[0][1] + g[1][0]) / gd,
                0.5 * (g[0][1] - g[1][0]) / gd,
            )
        })
        .collect()
}

/// Least-squares velocity gradient of `(position, velocity)` samples.
pub fn gradient(samples: impl Iterator<Item = (DVec3, DVec3)> + Clone) -> Option<Mat3> {
    let (mut sx, mut sv, mut n) = (DVec3::ZERO, DVec3::ZERO, 0.0);
    for (x, v) in samples.clone() {
        sx += x;
        sv += v;
        n += 1.0;
    }
    let (mx, mv) = (sx / n, sv / n);
    let (mut cxx, mut cvx) = ([[0.0; 3]; 3], [[0.0; 3]; 3]);
    for (x, v) in samples {
        let (dx, dv) = ((x - mx).to_array(), (v - mv).to_array());
        for a in 0..3 {
            for b in 0..3 {
                cxx[a][b] += dx[a] * dx[b];
                cvx[a][b] += dv[a] * dx[b];
            }
        }
    }
    let inv = inverse(&cxx)?;
    let mut g = [[0.0; 3]; 3];
    for a in 0..3 {
        for b in 0..3 {
            g[a][b] = (0..3).map(|k| cvx[a][k] * inv[k][b]).sum();
        }
    }
    Some(g)
}

/// `(mean, standard deviation)` of values.
pub fn mean_std(x: impl Iterator<Item = f64> + Clone) -> (f64, f64) {
    let n = x.clone().count().max(1) as f64;
    let m = x.clone().sum::<f64>() / n;
    let var = x.map(|v| (v - m) * (v - m)).sum::<f64>() / n;
    (m, var.sqrt())
}

/// Histograms of `eps_loc` and `omega_loc` (over `gamma_dot`) on
/// `[lo, hi)`; values outside are counted apart.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RateHistograms {
    pub lo: f64,
    pub hi: f64,
    pub eps: Vec<u64>,
    pub omega: Vec<u64>,
    pub outside: [u64; 2],
}

impl RateHistograms {
    pub fn new(bins: usize, lo: f64, hi: f64) -> Self {
        Self {
            lo,
            hi,
            eps: vec![0; bins],
            omega: vec![0; bins],
            outside: [0; 2],
        }
    }

    pub fn add(&mut self, rates: &[(f64, f64)]) {
        let bins = self.eps.len();
        let (lo, hi) = (self.lo, self.hi);
        let bin = |x: f64| -> Option<usize> {
            let f = (x - lo) / (hi - lo);
            (0.0..1.0)
                .contains(&f)
                .then(|| ((f * bins as f64) as usize).min(bins - 1))
        };
        for &(e, w) in rates {
            match bin(e) {
                Some(k) => self.eps[k] += 1,
                None => self.outside[0] += 1,
            }
            match bin(w) {
                Some(k) => self.omega[k] += 1,
                None => self.outside[1] += 1,
            }
        }
    }

    pub fn merge(&mut self, other: &Self) {
        for (a, b) in self.eps.iter_mut().zip(&other.eps) {
            *a += b;
        }
        for (a, b) in self.omega.iter_mut().zip(&other.omega) {
            *a += b;
        }
        self.outside[0] += other.outside[0];
        self.outside[1] += other.outside[1];
    }

    /// Rows `(rate over gamma_dot at bin centre, pdf of eps, pdf of omega)`.
    pub fn table(&self) -> Vec<[f64; 3]> {
        let bins = self.eps.len();
        let width = (self.hi - self.lo) / bins as f64;
        let ne = (self.eps.iter().sum::<u64>() + self.outside[0]).max(1) as f64;
        let nw = (self.omega.iter().sum::<u64>() + self.outside[1]).max(1) as f64;
        (0..bins)
            .map(|k| {
                [
                    self.lo + (k as f64 + 0.5) * width,
                    self.eps[k] as f64 / (ne * width),
                    self.omega[k] as f64 / (nw * width),
                ]
            })
            .collect()
    }
}

mergeable!(RateHistograms, |h| RateHistograms::new(
    h.eps.len(),
    h.lo,
    h.hi
));

impl crate::observe::observable::Observable for RateHistograms {
    const FILE: &'static str = "local_deformation.csv";

    fn from_config(config: &crate::config::Config) -> Option<(Self, f64)> {
        let g = &config.deformation;
        g.enabled
            .then(|| (RateHistograms::new(g.bins, g.min, g.max), g.every_strain))
    }

    fn sample(&mut self, sim: &crate::sim::Simulation, config: &crate::config::Config) {
        self.add(&local_rates(
            &sim.particles,
            &sim.domain,
            config.deformation.region_fraction,
        ));
    }

    fn write(
        &self,
        dir: &std::path::Path,
        config: &crate::config::Config,
        window: serde_json::Value,
    ) -> std::io::Result<serde_json::Value> {
        crate::observe::observable::write_csv(
            &dir.join(Self::FILE),
            &["rate_over_gamma_dot", "p_eps", "p_omega"],
            &self.table(),
        )?;
        Ok(serde_json::json!({
            "columns": {
                "rate_over_gamma_dot": "bin centre, in units of gamma_dot",
                "p_eps": "pdf of the local pure shear rate (G_xy + G_yx)/2 / gamma_dot",
                "p_omega": "pdf of the local angular velocity (G_xy - G_yx)/2 / gamma_dot",
            },
            "region_fraction": config.deformation.region_fraction,
            "regions_sampled": self.eps.iter().sum::<u64>() + self.outside[0],
            "outside_range": self.outside,
            "window": window,
        }))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::particles::Spherocylinder;
    use glam::DQuat;

    #[test]
    fn an_affine_shear_gives_one_half_everywhere() {
        let gd = 0.013;
        let mut domain = LeesEdwardsBox::new(12.0, 10.0, 11.0, gd);
        domain.offset = 3.7;
        let shape = Spherocylinder::new(1.0, 2.0, 1.0);
        let mut p = Particles::default();
        let mut k = 0u64;
        for ix in 0..12 {
            for iy in 0..10 {
                for iz in 0..11 {
                    // Jittered lattice (deterministic), so regions are not degenerate.
                    k = k
                        .wrapping_mul(6364136223846793005)
                        .wrapping_add(1442695040888963407);
                    let j = (k >> 40) as f64 / (1u64 << 24) as f64 - 0.5;
                    let x = DVec3::new(
                        ix as f64 + 0.5 + 0.3 * j,
                        iy as f64 - 4.5 - 0.2 * j,
                        iz as f64 + 0.5 + 0.1 * j,
                    );
                    p.push(&shape, x, DQuat::IDENTITY);
                }
            }
        }
        for k in 0..p.len() {
            p.vel[k] = domain.streaming_velocity(p.pos[k]) + DVec3::new(0.2, -0.1, 0.05);
        }
        let rates = local_rates(&p, &domain, 0.25);
        assert!(rates.len() >= 27, "{} regions", rates.len());
        for (e, w) in &rates {
            assert!((e - 0.5).abs() < 1e-9 && (w - 0.5).abs() < 1e-9, "{e} {w}");
        }
        let (m, s) = mean_std(rates.iter().map(|r| r.0));
        assert!((m - 0.5).abs() < 1e-9 && s < 1e-9);
    }
}
