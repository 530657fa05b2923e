//! Mass and body-frame inertia of a spherocylinder.
//!
//! A spherocylinder of radius `R` and total length `l` is the set of points
//! within `R` of a segment of length `L_c = l - 2R` (body axis `z`). With
//! cylinder mass `m_c = rho pi R^2 L_c` and hemisphere mass
//! `m_h = rho (2/3) pi R^3`:
//! - `I_par  = R^2 (m_c/2 + 4 m_h/5)`
//! - `I_perp = m_c (L_c^2/12 + R^2/4) + 2 m_h (83 R^2/320 + (L_c/2 + 3R/8)^2)`

use std::f64::consts::PI;

/// Mass properties of one spherocylinder.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Spherocylinder {
    /// Radius `R` of the rounding (half the diameter).
    pub radius: f64,
    /// Half length `h = L_c / 2` of the axis segment (0 for a sphere).
    pub half_length: f64,
    pub mass: f64,
    /// Moment of inertia about the symmetry axis.
    pub inertia_par: f64,
    /// Moment of inertia about an axis through the centre, perpendicular to the symmetry axis.
    pub inertia_perp: f64,
}

impl Spherocylinder {
    /// Spherocylinder of diameter `d`, aspect ratio `alpha = l/d >= 1` and density `rho`.
    pub fn new(diameter: f64, aspect_ratio: f64, density: f64) -> Self {
        let r = 0.5 * diameter;
        let lc = diameter * (aspect_ratio - 1.0);
        let m_c = density * PI * r * r * lc;
        let m_h = density * 2.0 / 3.0 * PI * r * r * r;
        let inertia_par = r * r * (0.5 * m_c + 0.8 * m_h);
        let arm = 0.5 * lc + 0.375 * r;
        // A sphere is isotropic: exactly, not to the rounding of the
        // spherocylinder formula (the drift then skips the body spin).
        let inertia_perp = if lc == 0.0 {
            inertia_par
        } else {
            m_c * (lc * lc / 12.0 + 0.25 * r * r) + 2.0 * m_h * (83.0 / 320.0 * r * r + arm * arm)
        };
        Self {
            radius: r,
            half_length: 0.5 * lc,
            mass: m_c + 2.0 * m_h,
            inertia_par,
            inertia_perp,
        }
    }

    /// Volume `pi d^3 (3 alpha - 1) / 12`.
    pub fn volume(&self) -> f64 {
        PI * self.radius * self.radius * (2.0 * self.half_length + 4.0 / 3.0 * self.radius)
    }

    /// Total length `l = 2h + 2R`.
    pub fn length(&self) -> f64 {
        2.0 * (self.half_length + self.radius)
    }
}

/// Volume-equivalent diameter `d_v = d ((3 alpha - 1)/2)^(1/3)`.
pub fn volume_equivalent_diameter(diameter: f64, aspect_ratio: f64) -> f64 {
    diameter * ((3.0 * aspect_ratio - 1.0) / 2.0).cbrt()
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn sphere_is_two_fifths_m_r2() {
        let s = Spherocylinder::new(1.0, 1.0, 1.0);
        assert_eq!(s.half_length, 0.0);
        assert_relative_eq!(s.mass, PI / 6.0, max_relative = 1e-14);
        assert_relative_eq!(s.inertia_par, 0.4 * s.mass * 0.25, max_relative = 1e-14);
        assert_relative_eq!(s.inertia_perp, 0.4 * s.mass * 0.25, max_relative = 1e-14);
    }

    #[test]
    fn alpha_two_matches_model_values() {
        let s = Spherocylinder::new(1.0, 2.0, 1.0);
        assert_relative_eq!(s.inertia_par, 0.1505, max_relative = 5e-4);
        assert_relative_eq!(s.inertia_perp, 0.3960, max_relative = 5e-4);
        assert_relative_eq!(s.mass, PI * 5.0 / 12.0, max_relative = 1e-14);
        assert_relative_eq!(s.volume(), PI * 5.0 / 12.0, max_relative = 1e-14);
        assert_relative_eq!(s.length(), 2.0);
    }

    /// Monte Carlo integration of the inertia tensor of the solid.
    #[test]
    fn inertia_matches_numerical_integration() {
        use rand::{RngExt, SeedableRng};
        let s = Spherocylinder::new(1.0, 3.0, 1.0);
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(7);
        let (r, h) = (s.radius, s.half_length);
        let (mut n_in, mut ipar, mut iperp) = (0u64, 0.0, 0.0);
        let n = 2_000_000;
        for _ in 0..n {
            let x = rng.random_range(-r..r);
            let y = rng.random_range(-r..r);
            let z = rng.random_range(-(h + r)..(h + r));
            let zc = z.clamp(-h, h);
            if x * x + y * y + (z - zc) * (z - zc) <= r * r {
                n_in += 1;
                ipar += x * x + y * y;
                iperp += y * y + z * z;
            }
        }
        let box_vol = 4.0 * r * r * 2.0 * (h + r);
        let dv = box_vol / n as f64;
        assert_relative_eq!(n_in as f64 * dv, s.mass, max_relative = 3e-3);
        assert_relative_eq!(ipar * dv, s.inertia_par, max_relative = 5e-3);
        assert_relative_eq!(iperp * dv, s.inertia_perp, max_relative = 5e-3);
    }
}
