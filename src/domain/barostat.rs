//! Pressure control: feedback on the box size so that the mean normal stress
//! equals its target.
//!
//! The law is an overdamped proportional feedback on the logarithmic strain
//! rate of the controlled box sides:
//!
//! `d ln L / dt = g (p - p_target) d / (k t_c)`
//!
//! with `p = -sigma_yy` (mode `Y`) or `p = -tr(sigma)/3` (mode `Isotropic`),
//! `g` the dimensionless gain, `d` the mean diameter, `k` the contact
//! stiffness and `t_c` the binary collision time. `k/d` is the stiffness
//! scale of the contact network, so the elastic response of a dense packing
//! relaxes in about `t_c / (g K/(k/d))` (a few `t_c` for `g = 1`, the default) and the
//! loop cannot ring with the contact dynamics. Positions are rescaled
//! affinely about `y = 0` (and about the box origin in `x`, `z`).
//! Because the rate is proportional to `p - p_target`, a stationary `L_y`
//! means that the time average of `p` equals the target exactly.
//!
//! During preparation an optional constant compression rate is used while
//! `p` is below the target (a dilute gas has `p ~ 0`, and the proportional
//! law alone would take very long to compress it).

use serde::{Deserialize, Serialize};

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum BarostatMode {
    Off,
    /// Control `-sigma_yy` with `L_y`.
    Y,
    /// Control `-tr(sigma)/3` with all three sides.
    Isotropic,
}

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Barostat {
    pub mode: BarostatMode,
    /// Target pressure `p_target`.
    pub target: f64,
    /// Dimensionless gain `g`.
    pub gain: f64,
    /// `d / (k t_c)`: turns a stress error into a strain rate.
    pub rate_scale: f64,
    /// Constant compression rate used while `p < p_target` (preparation only).
    pub fast_compression: Option<f64>,
}

impl Barostat {
    /// Logarithmic strain rate of the controlled sides for measured pressure `p`.
    pub fn strain_rate(&self, p: f64) -> f64 {
        match (self.mode, self.fast_compression) {
            (BarostatMode::Off, _) => 0.0,
            (_, Some(rate)) if p < self.target => -rate,
            _ => self.gain * (p - self.target) * self.rate_scale,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn expands_when_pressure_is_too_high() {
        let b = Barostat {
            mode: BarostatMode::Y,
            target: 1e-3,
            gain: 0.1,
            rate_scale: 0.5,
            fast_compression: None,
        };
        assert!(b.strain_rate(2e-3) > 0.0);
        assert!(b.strain_rate(0.5e-3) < 0.0);
        assert_eq!(b.strain_rate(1e-3), 0.0);
        let off = Barostat {
            mode: BarostatMode::Off,
            ..b
        };
        assert_eq!(off.strain_rate(5.0), 0.0);
        let fast = Barostat {
            fast_compression: Some(0.01),
            ..b
        };
        assert_eq!(fast.strain_rate(0.0), -0.01);
        assert_eq!(fast.strain_rate(2e-3), b.strain_rate(2e-3));
    }
}
