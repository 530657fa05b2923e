//! The velocities of the force evaluation, predicted by the integrator's
//! drift pass (or by `contact::predict`) and read by the pair kernel.

use super::omega_from;
use glam::DVec3;

/// Per-particle velocities at the time of the force evaluation.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Predicted {
    pub velocity: DVec3,
    pub omega: DVec3,
}

impl Predicted {
    /// Half a kick `h` ahead of `(v, L)` with the forces of the last
    /// evaluation: `v + F h/m` and `w` from `L + T h` (axis `e`).
    #[inline(always)]
    pub fn ahead(
        h: f64,
        (v, f, inv_m): (DVec3, DVec3, f64),
        (l, t, e, inv_perp, inv_diff): (DVec3, DVec3, DVec3, f64, f64),
    ) -> Self {
        Predicted {
            velocity: v + f * (h * inv_m),
            omega: omega_from(l + t * h, e, inv_perp, inv_diff),
        }
    }
}
