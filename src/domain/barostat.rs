//! Pressure control: feedback on the box size so that the mean normal stress
//! equals its target.
//!
//! The law is an overdamped proportional feedback on the logarithmic strain
//! rate of the controlled box sides:
//!
//! `d ln L / dt = g f_alpha (p - p_target) d / (k t_c)`
//!
//! with `p = -sigma_yy` (mode `Y`) or `p = -tr(sigma)/3` (mode `Isotropic`),
//! `g` the dimensionless gain, `d` the mean diameter, `k` the contact
//! stiffness, `t_c` the binary collision time and `f_alpha`
//! ([`long_rod_factor`]) 1 up to `alpha = 3`. `k/d` is the stiffness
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
//!
//! Imposed volume (mode `Volume`, `shear.control = "volume"`): `L_y` goes
//! to its target at a constant logarithmic rate (`ramp_rate`, 10 % per
//! unit strain) and then stays; the pressure is then an output.

use serde::{Deserialize, Serialize};

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum BarostatMode {
    Off,
    /// Control `-sigma_yy` with `L_y`.
    Y,
    /// Control `-tr(sigma)/3` with all three sides.
    Isotropic,
    /// Hold `L_y` at `target_ly` (reached at `ramp_rate`).
    Volume,
}

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Barostat {
    pub mode: BarostatMode,
    /// Target pressure `p_target`.
    pub target: f64,
    /// Dimensionless gain `g`.
    pub gain: f64,
    /// `d / (k t_c)` (times [`long_rod_factor`]): turns a stress error
    /// into a strain rate.
    pub rate_scale: f64,
    /// Constant compression rate used while `p < p_target` (preparation only).
    pub fast_compression: Option<f64>,
    /// Mode `Volume`: the `L_y` held, and the largest `|d ln L_y / dt|`
    /// on the way there.
    pub target_ly: f64,
    pub ramp_rate: f64,
}

/// The factor on the barostat's rate for rods longer than `alpha = 3`:
/// `max(1, alpha / 3)^2` (1 up to `alpha = 3`, so the paper's grid is as
/// before; 2.8 at 5, 7.1 at 8, 11 at 10, 44 at 20). A random packing of long
/// rods must dilate to let them turn towards the flow, and the law follows
/// a dilation only with a pressure error `k t_c / (g d)` times its rate;
/// with `t_c` of heavy rods and `g = 1` that error grows to 2-3 `p_y` within
/// the first strain at `alpha = 10`, `mu_p = 1`, `I = 0.1` (1700 rods),
/// and the overlaps with it until the run blows up; with the factor's 11,
/// `p_yy` stays within 0.9-1.2 `p_y` (and within 1.4 at 4), without ringing.
pub fn long_rod_factor(alpha: f64) -> f64 {
    (alpha / 3.0).max(1.0).powi(2)
}

/// Mode `Volume`: `L_y` within this relative distance of its target is
/// there (no further rescaling by rounding errors).
const AT_TARGET: f64 = 1e-12;

impl Barostat {
    /// Logarithmic strain rate of the controlled sides over the next `dt`
    /// for measured pressure `p` and box height `ly`.
    pub fn strain_rate(&self, p: f64, ly: f64, dt: f64) -> f64 {
        match (self.mode, self.fast_compression) {
            (BarostatMode::Off, _) => 0.0,
            (BarostatMode::Volume, _) => {
                let to_go = (self.target_ly / ly).ln();
                if to_go.abs() < AT_TARGET {
                    0.0
                } else {
                    (to_go / dt).clamp(-self.ramp_rate, self.ramp_rate)
                }
            }
            (_, Some(rate)) if p < self.target => -rate,
            _ => self.gain * (p - self.target) * self.rate_scale,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_long_rod_factor_leaves_the_papers_rods_alone() {
        // 1 up to alpha = 3 (the campaign's runs stay bit-identical), then
        // (alpha/3)^2.
        for alpha in [1.0, 1.3, 2.0, 2.5, 3.0] {
            assert_eq!(long_rod_factor(alpha), 1.0);
        }
        assert!((long_rod_factor(6.0) - 4.0).abs() < 1e-12);
        assert!((long_rod_factor(10.0) - 100.0 / 9.0).abs() < 1e-12);
    }

    #[test]
    fn expands_when_pressure_is_too_high() {
        let b = Barostat {
            mode: BarostatMode::Y,
            target: 1e-3,
            gain: 0.1,
            rate_scale: 0.5,
            fast_compression: None,
            target_ly: 0.0,
            ramp_rate: 0.0,
        };
        let rate = |b: &Barostat, p: f64| b.strain_rate(p, 10.0, 0.01);
        assert!(rate(&b, 2e-3) > 0.0);
        assert!(rate(&b, 0.5e-3) < 0.0);
        assert_eq!(rate(&b, 1e-3), 0.0);
        let off = Barostat {
            mode: BarostatMode::Off,
            ..b
        };
        assert_eq!(rate(&off, 5.0), 0.0);
        let fast = Barostat {
            fast_compression: Some(0.01),
            ..b
        };
        assert_eq!(rate(&fast, 0.0), -0.01);
        assert_eq!(rate(&fast, 2e-3), rate(&b, 2e-3));
    }

    #[test]
    fn imposed_volume_ramps_to_its_target_and_stays() {
        let b = Barostat {
            mode: BarostatMode::Volume,
            target: 1e-3,
            gain: 1.0,
            rate_scale: 0.5,
            fast_compression: None,
            target_ly: 10.0,
            ramp_rate: 1e-3,
        };
        let dt = 0.1;
        // Far below the target: the ramp's rate, whatever the pressure.
        assert_eq!(b.strain_rate(5.0, 9.0, dt), 1e-3);
        assert_eq!(b.strain_rate(0.0, 11.0, dt), -1e-3);
        // Within one step of it: exactly there.
        let ly = 10.0 * (-0.5e-4f64).exp();
        let s = (b.strain_rate(0.0, ly, dt) * dt).exp();
        assert!((ly * s / 10.0 - 1.0).abs() < 1e-14);
        assert_eq!(b.strain_rate(7.0, 10.0, dt), 0.0);
    }
}
