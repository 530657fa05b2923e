//! Imposed pressure: feedback on the box size so that the mean normal
//! stress equals its target (`shear.control = "pressure"`, the paper's, and
//! the compression of the preparation).
//!
//! The law is an overdamped proportional feedback on the logarithmic strain
//! rate of the controlled box sides:
//!
//! `d ln L / dt = g f_alpha (p - p_target) d / (k t_c)`
//!
//! with `p = -sigma_yy` ([`Sides::Y`]) or `p = -tr(sigma)/3`
//! ([`Sides::All`]), `g` the dimensionless gain, `d` the mean diameter, `k`
//! the contact stiffness, `t_c` the binary collision time and `f_alpha`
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

use super::box_control::{Control, Sides};
use serde::{Deserialize, Serialize};

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Barostat {
    /// `L_y` on `-sigma_yy` (the shear) or all sides on `-tr(sigma)/3`
    /// (the compression).
    pub sides: Sides,
    /// Target pressure `p_target`.
    pub target: f64,
    /// Dimensionless gain `g`.
    pub gain: f64,
    /// `d / (k t_c)` (times [`long_rod_factor`]): turns a stress error
    /// into a strain rate.
    pub rate_scale: f64,
    /// Constant compression rate used while `p < p_target` (preparation only).
    pub fast_compression: Option<f64>,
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

impl Control for Barostat {
    fn sides(&self) -> Sides {
        self.sides
    }

    fn strain_rate(&self, p: f64, _ly: f64, _dt: f64) -> f64 {
        match self.fast_compression {
            Some(rate) if p < self.target => -rate,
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
            sides: Sides::Y,
            target: 1e-3,
            gain: 0.1,
            rate_scale: 0.5,
            fast_compression: None,
        };
        let rate = |b: &Barostat, p: f64| b.strain_rate(p, 10.0, 0.01);
        assert!(rate(&b, 2e-3) > 0.0);
        assert!(rate(&b, 0.5e-3) < 0.0);
        assert_eq!(rate(&b, 1e-3), 0.0);
        let fast = Barostat {
            fast_compression: Some(0.01),
            ..b
        };
        assert_eq!(rate(&fast, 0.0), -0.01);
        assert_eq!(rate(&fast, 2e-3), rate(&b, 2e-3));
    }
}
