//! Torque-free rotation of an axisymmetric rigid body, exactly.
//!
//! With world-frame angular momentum `L` (constant without torque), body
//! axis `e = q z`, and moments `I_par`, `I_perp`, the angular velocity is
//! `w = L/I_perp + W_s e`, `W_s = (L.e)(1/I_par - 1/I_perp)`, where `L.e`
//! is conserved. Since `e q = q z`, `dq/dt = (1/2) w q` splits into a
//! constant world-frame rotation and a constant body-frame spin:
//! `q(t) = exp(t L / 2 I_perp) q(0) exp(t W_s z / 2)`.
//! The map is exact, so energy and angular momentum of a free rod are
//! conserved to rounding and the scheme is symplectic and time reversible.

use glam::{DQuat, DVec3};

/// Orientation after free rotation over `dt`, given the body axis
/// `e = q z` (which the particles keep).
#[inline]
pub fn free_rotation(q: DQuat, e: DVec3, l: DVec3, i_par: f64, i_perp: f64, dt: f64) -> DQuat {
    let spin = l.dot(e) * (1.0 / i_par - 1.0 / i_perp);
    let precession = DQuat::from_scaled_axis(l * (dt / i_perp));
    (precession * q * spin_about_z(spin * dt)).normalize()
}

/// `DQuat::from_scaled_axis((0, 0, angle))` without its length and
/// divisions: the same bits (`sqrt(angle^2) = |angle|` exactly).
#[inline]
fn spin_about_z(angle: f64) -> DQuat {
    if angle == 0.0 {
        return DQuat::IDENTITY;
    }
    let (s, c) = (angle.abs() * 0.5).sin_cos();
    DQuat::from_xyzw(0.0, 0.0, s.copysign(angle), c)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::particles::omega_from;

    #[test]
    fn spin_is_the_scaled_axis_quaternion() {
        for angle in [0.0, 1e-12, -3e-7, 2e-3, -0.7, 1.3, -3.0] {
            let a = spin_about_z(angle);
            let b = DQuat::from_scaled_axis(DVec3::new(0.0, 0.0, angle));
            assert_eq!(
                a.to_array().map(f64::to_bits),
                b.to_array().map(f64::to_bits),
                "{angle}"
            );
        }
    }

    /// Small-step integration of dq/dt = w q / 2 converges to the exact map.
    #[test]
    fn agrees_with_fine_explicit_integration() {
        let (ip, it) = (0.15, 0.4);
        let l = DVec3::new(0.3, -0.2, 0.5);
        let q0 = DQuat::from_axis_angle(DVec3::new(1.0, 2.0, 0.5).normalize(), 0.7);
        let exact = free_rotation(q0, q0 * DVec3::Z, l, ip, it, 1.0);
        let mut q = q0;
        let n = 200_000;
        let h = 1.0 / n as f64;
        for _ in 0..n {
            let w = omega_from(l, q * DVec3::Z, ip, it);
            // Midpoint rule on the quaternion ODE.
            let wq = DQuat::from_xyzw(w.x, w.y, w.z, 0.0) * q;
            let qm = (q + wq * (0.25 * h)).normalize();
            let wm = omega_from(l, qm * DVec3::Z, ip, it);
            q = (q + DQuat::from_xyzw(wm.x, wm.y, wm.z, 0.0) * qm * (0.5 * h)).normalize();
        }
        let d = (q.dot(exact)).abs();
        assert!((1.0 - d) < 1e-10, "dot = {d}");
    }
}
