//! Orientational order and shear alignment.
//!
//! - nematic tensor `Q = < (3/2) e e - 1/2 >` over particles, its largest
//!   eigenvalue `S` and eigenvector, the director;
//! - in-plane angle `theta = atan2(e_y, e_x)` (the axis projected on the
//!   flow-gradient plane, from `x` towards `y`) and out-of-plane angle
//!   `phi = atan2(e_z, e_x)` (projected on the flow-vorticity plane, from
//!   `x` towards `z`), both defined modulo `pi` and reported in
//!   `[-90, 90)` degrees;
//! - the shear alignment angle as the director's `theta` and as
//!   `(1/2) arg <exp(2 i theta)>`;
//! - circular variances `Var[2 theta] = 1 - |<exp(2 i theta)>|` and
//!   `Var[2 phi]`: 0 for aligned rods, about 1 for isotropic ones.

use super::linalg::{symmetric_eigen, Mat3};
use super::observable::mergeable;
use glam::DVec3;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Orientation {
    pub q: Mat3,
    /// Largest eigenvalue of `Q`.
    pub s: f64,
    pub director: DVec3,
    /// In-plane angle of the director, degrees.
    pub theta_director: f64,
    /// `(1/2) arg <exp(2 i theta)>`, degrees.
    pub theta_arg: f64,
    pub var_2theta: f64,
    pub var_2phi: f64,
}

/// An angle defined modulo `pi`, mapped to `[-pi/2, pi/2)`.
pub fn half_turn(a: f64) -> f64 {
    let r = (a + 0.5 * PI).rem_euclid(PI) - 0.5 * PI;
    if r >= 0.5 * PI {
        -0.5 * PI
    } else {
        r
    }
}

/// In-plane angle `theta` of an axis, radians in `[-pi/2, pi/2)`.
pub fn theta(e: DVec3) -> f64 {
    half_turn(e.y.atan2(e.x))
}

/// Out-of-plane angle `phi` of an axis, radians in `[-pi/2, pi/2)`.
pub fn phi(e: DVec3) -> f64 {
    half_turn(e.z.atan2(e.x))
}

/// The order of a set of unit axes.
pub fn orientation(axes: &[DVec3]) -> Orientation {
    let n = axes.len().max(1) as f64;
    let mut q = [[0.0; 3]; 3];
    let (mut c2t, mut s2t, mut c2p, mut s2p) = (0.0, 0.0, 0.0, 0.0);
    for e in axes {
        let a = e.to_array();
        for (i, row) in q.iter_mut().enumerate() {
            for (j, x) in row.iter_mut().enumerate() {
                *x += 1.5 * a[i] * a[j] - if i == j { 0.5 } else { 0.0 };
            }
        }
        let (t, p) = (2.0 * theta(*e), 2.0 * phi(*e));
        c2t += t.cos();
        s2t += t.sin();
        c2p += p.cos();
        s2p += p.sin();
    }
    for x in q.iter_mut().flatten() {
        *x /= n;
    }
    let (values, vectors) = symmetric_eigen(&q);
    let director = vectors[0];
    let (c2t, s2t, c2p, s2p) = (c2t / n, s2t / n, c2p / n, s2p / n);
    Orientation {
        q,
        s: values[0],
        director,
        theta_director: theta(director).to_degrees(),
        theta_arg: (0.5 * s2t.atan2(c2t)).to_degrees(),
        var_2theta: 1.0 - c2t.hypot(s2t),
        var_2phi: 1.0 - c2p.hypot(s2p),
    }
}

/// Histograms of `theta` and `phi` over `[-90, 90)` degrees.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AngleHistograms {
    pub theta: Vec<u64>,
    pub phi: Vec<u64>,
}

impl AngleHistograms {
    pub fn new(bins: usize) -> Self {
        Self {
            theta: vec![0; bins],
            phi: vec![0; bins],
        }
    }

    fn bin(&self, a: f64) -> usize {
        let b = self.theta.len();
        (((a + 0.5 * PI) / PI * b as f64) as usize).min(b - 1)
    }

    pub fn add(&mut self, axes: &[DVec3]) {
        for e in axes {
            let (t, p) = (self.bin(theta(*e)), self.bin(phi(*e)));
            self.theta[t] += 1;
            self.phi[p] += 1;
        }
    }

    pub fn merge(&mut self, other: &Self) {
        for (a, b) in self.theta.iter_mut().zip(&other.theta) {
            *a += b;
        }
        for (a, b) in self.phi.iter_mut().zip(&other.phi) {
            *a += b;
        }
    }

    /// Rows `(angle at bin centre in degrees, pdf of theta, pdf of phi)`,
    /// pdfs per radian.
    pub fn table(&self) -> Vec<[f64; 3]> {
        let b = self.theta.len();
        let width = PI / b as f64;
        let nt = self.theta.iter().sum::<u64>().max(1) as f64;
        let np = self.phi.iter().sum::<u64>().max(1) as f64;
        (0..b)
            .map(|k| {
                [
                    (-90.0 + (k as f64 + 0.5) * 180.0 / b as f64),
                    self.theta[k] as f64 / (nt * width),
                    self.phi[k] as f64 / (np * width),
                ]
            })
            .collect()
    }
}

mergeable!(AngleHistograms, |h| AngleHistograms::new(h.theta.len()));

impl crate::observe::observable::Observable for AngleHistograms {
    const FILE: &'static str = "orientation_histograms.csv";

    fn from_config(config: &crate::config::Config) -> Option<(Self, f64)> {
        let o = &config.orientation;
        o.enabled
            .then(|| (AngleHistograms::new(o.bins), o.every_strain))
    }

    fn sample(&mut self, sim: &crate::sim::Simulation, _: &crate::config::Config) {
        self.add(&sim.particles.axis);
    }

    fn write(
        &self,
        dir: &std::path::Path,
        _: &crate::config::Config,
        window: serde_json::Value,
    ) -> std::io::Result<serde_json::Value> {
        crate::observe::observable::write_csv(
            &dir.join(Self::FILE),
            &["angle_deg", "p_theta", "p_phi"],
            &self.table(),
        )?;
        Ok(serde_json::json!({
            "columns": {
                "angle_deg": "bin centre, degrees in [-90, 90)",
                "p_theta": "pdf of the in-plane angle theta = atan2(e_y, e_x) mod pi, per radian",
                "p_phi": "pdf of the out-of-plane angle phi = atan2(e_z, e_x) mod pi, per radian",
            },
            "samples": self.theta.iter().sum::<u64>(),
            "window": window,
        }))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    fn at(theta0: f64) -> DVec3 {
        DVec3::new(theta0.cos(), theta0.sin(), 0.0)
    }

    #[test]
    fn aligned_rods_give_their_angle_and_no_variance() {
        for theta0 in [-1.2f64, -0.3, 0.0, 0.2, 0.7, 1.5] {
            // Half of them pointing the other way: e and -e are one axis.
            let axes: Vec<DVec3> = (0..10)
                .map(|k| if k % 2 == 0 { at(theta0) } else { -at(theta0) })
                .collect();
            let o = orientation(&axes);
            assert!(
                (o.theta_director - theta0.to_degrees()).abs() < 1e-9,
                "{o:?}"
            );
            assert!((o.theta_arg - theta0.to_degrees()).abs() < 1e-9, "{o:?}");
            assert!(o.var_2theta.abs() < 1e-12 && o.var_2phi.abs() < 1e-12);
            assert!((o.s - 1.0).abs() < 1e-12);
        }
    }

    #[test]
    fn isotropic_rods_have_no_order() {
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(3);
        let axes: Vec<DVec3> = (0..200_000)
            .map(|_| {
                let z: f64 = rng.random_range(-1.0..1.0);
                let a: f64 = rng.random_range(0.0..std::f64::consts::TAU);
                let r = (1.0 - z * z).sqrt();
                DVec3::new(r * a.cos(), r * a.sin(), z)
            })
            .collect();
        let o = orientation(&axes);
        assert!(o.s < 0.01, "S = {}", o.s);
        assert!(o.var_2theta > 0.99 && o.var_2phi > 0.99, "{o:?}");
        let mut h = AngleHistograms::new(18);
        h.add(&axes);
        for row in h.table() {
            assert!((row[1] - 1.0 / PI).abs() < 0.01 && (row[2] - 1.0 / PI).abs() < 0.01);
        }
    }

    #[test]
    fn half_turn_maps_into_range() {
        for a in [-7.0f64, -PI, -0.5 * PI, 0.0, 0.5 * PI, PI, 4.0] {
            let h = half_turn(a);
            assert!((-0.5 * PI..0.5 * PI).contains(&h));
            let k = (a - h) / PI;
            assert!((k - k.round()).abs() < 1e-12);
        }
    }
}
