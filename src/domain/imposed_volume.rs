//! Imposed volume (`shear.control = "volume"`): `L_y` goes to its target
//! at a constant logarithmic rate and then stays; the pressure is then an
//! output of the run.

use super::box_control::{Control, Sides};
use serde::{Deserialize, Serialize};

/// `L_y` changes by at most this fraction per unit strain on its way to an
/// imposed volume: slower than the shear, so the packing dilates or
/// compacts through flowing states.
pub const VOLUME_RAMP_PER_STRAIN: f64 = 0.1;

/// `L_y` within this relative distance of its target is there (no further
/// rescaling by rounding errors).
const AT_TARGET: f64 = 1e-12;

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ImposedVolume {
    /// The `L_y` held.
    pub target_ly: f64,
    /// The largest `|d ln L_y / dt|` on the way there.
    pub ramp_rate: f64,
}

impl Control for ImposedVolume {
    fn sides(&self) -> Sides {
        Sides::Y
    }

    fn strain_rate(&self, _p: f64, ly: f64, dt: f64) -> f64 {
        let to_go = (self.target_ly / ly).ln();
        if to_go.abs() < AT_TARGET {
            0.0
        } else {
            (to_go / dt).clamp(-self.ramp_rate, self.ramp_rate)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn imposed_volume_ramps_to_its_target_and_stays() {
        let b = ImposedVolume {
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
