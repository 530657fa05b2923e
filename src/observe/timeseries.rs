//! The time series: per-step sums accumulated over each sampling interval
//! and written as one row of `timeseries.csv`.
//!
//! Stress, powers, coordination and sliding fraction are averages over the
//! interval (every step counts); `Ly`, `phi` and the energies are the values
//! at the end of the interval. `mu = sigma_xy / p_yy`,
//! `N1/p = (sigma_xx - sigma_yy)/p_yy`, `N2/p = (sigma_yy - sigma_zz)/p_yy`
//! with `p_yy = -sigma_yy` of the same interval; `I` is imposed, `I_meas`
//! and `I_v_meas` use the measured `p_yy` with the mean diameter and the
//! volume-equivalent diameter.

use crate::config::Config;
use crate::observe::stress::{add, Tensor};
use crate::particles::shape::volume_equivalent_diameter;
use crate::sim::Simulation;

pub const COLUMNS: &[&str] = &[
    "step",
    "time",
    "strain",
    "Ly",
    "phi",
    "z",
    "p_yy",
    "mu",
    "N1_over_p",
    "N2_over_p",
    "I",
    "I_meas",
    "I_v_meas",
    "kinetic_energy",
    "rotational_energy",
    "P_coll",
    "P_slide",
    "sliding_fraction",
    "sigma_xx",
    "sigma_yy",
    "sigma_zz",
    "sigma_xy",
    "sigma_yx",
];

/// Columns that describe where a row is, not what was measured.
pub const CLOCK_COLUMNS: &[&str] = &["step", "time", "strain"];

pub type Row = Vec<f64>;

#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Sampler {
    stress: Tensor,
    p_coll: f64,
    p_slide: f64,
    contacts: u64,
    sliding: u64,
    steps: u64,
}

impl Sampler {
    /// Add the current step to the interval.
    pub fn accumulate(&mut self, sim: &Simulation) {
        add(&mut self.stress, &sim.stress());
        self.p_coll += sim.contacts.collisional_power;
        self.p_slide += sim.contacts.sliding_power;
        self.contacts += sim.contacts.contacts;
        self.sliding += sim.contacts.sliding;
        self.steps += 1;
    }

    /// Close the interval: the row of averages, then start a new interval.
    pub fn row(&mut self, sim: &Simulation, config: &Config) -> Row {
        let k = self.steps.max(1) as f64;
        let s = self.stress.map(|r| r.map(|v| v / k));
        let p = -s[1][1];
        let n = sim.particles.len() as f64;
        let pc = &config.particles;
        let gd = sim.domain.shear_rate;
        let i_of = |d: f64| gd * d / (p / pc.density).sqrt();
        let row = vec![
            sim.step as f64,
            sim.time,
            sim.strain,
            sim.domain.ly,
            sim.volume_fraction(),
            2.0 * self.contacts as f64 / (n * k),
            p,
            s[0][1] / p,
            (s[0][0] - s[1][1]) / p,
            (s[1][1] - s[2][2]) / p,
            config.shear.inertial_number,
            i_of(pc.diameter),
            i_of(volume_equivalent_diameter(pc.diameter, pc.aspect_ratio)),
            sim.kinetic_energy(),
            sim.rotational_energy,
            self.p_coll / k,
            self.p_slide / k,
            if self.contacts > 0 {
                self.sliding as f64 / self.contacts as f64
            } else {
                0.0
            },
            s[0][0],
            s[1][1],
            s[2][2],
            s[0][1],
            s[1][0],
        ];
        debug_assert_eq!(row.len(), COLUMNS.len());
        *self = Sampler::default();
        row
    }
}
