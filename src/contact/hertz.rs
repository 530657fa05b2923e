//! The Hertz-Mindlin contact law: the elastic contact of two spheres
//! (Hertz) with Mindlin's tangential stiffness, a dashpot that gives a
//! restitution coefficient independent of the impact velocity, and the
//! Coulomb cap. The same law as LAMMPS's `pair granular hertz/material E e
//! nu damping coeff_restitution tangential mindlin NULL x_t mu_p`.
//!
//! For overlap `delta > 0`, effective radius `R* = R_i R_j / (R_i + R_j)`
//! (of the two grains' radii: for a rod, the radius of its cylinder and
//! caps) and contact radius `a = sqrt(R* delta)`:
//! - normal: `F_n = (4/3) E* a delta - b v_n`, `E* = E / (2 (1 - nu^2))`,
//!   with `b = sqrt(5) beta sqrt(m_eff (4/3) E* a)`,
//!   `beta = -ln e / sqrt(pi^2 + ln^2 e)` (Tsuji's form: `b` grows as
//!   `delta^(1/4)`, so that the restitution does not depend on the impact
//!   velocity; it is close to, not exactly, `e`: docs/MODEL.md gives the
//!   measured value);
//! - tangential: the spring `s` is an elastic *displacement* (not a force:
//!   its stiffness changes with the overlap), rotated into the tangent
//!   plane keeping its length, incremented by `-v_t dt`; the force is
//!   `k_t s - x_t b v_t` with `k_t = 8 G* a`, `G* = E / (4 (2 - nu)(1 + nu))`;
//!   if longer than `mu_p |F_n|` it is scaled back to that length and `s`
//!   set to the elastic part of the scaled force (sliding).
//!
//! As in LAMMPS, and unlike the linear law, the damping of the first and
//! last step of a contact is not weighted (Hertz's dashpot grows from zero
//! with the overlap, as `delta^(1/4)`, so there is no jump to time):
//! the pair's scalar (`Pair::prepaid`) holds instead the stiffness `k_t` of
//! the last evaluation. Dissipation: `P_coll` is the work
//! of the normal dashpot (`(F_el - F_n) v_n`) and, on sticking steps, of
//! the tangential one (`x_t b v_t . v_t`). The work of the spring's force
//! on the slip is the trapezoid of the forces applied at the last and this
//! evaluation (`k_t' s`, `k_t s'`); Mindlin's spring without the unloading
//! rescale is not conservative, and while sticking that work differs from
//! the change of its energy `k_t |s|^2 / 2` by the energy the stiffness
//! change made, `-(k_t - k_t') s.(s - v_t dt) / 2`, booked as
//! `spring_power` (with `P_open` in the balance); on sliding steps the
//! rest, plus the dashpot's work, is `P_slide` (`mu_p |F_n| |v_t|` in
//! steady sliding, as in the linear law). A spring discarded when its
//! contact opens takes `k_t |s|^2 / 2` with it
//! (`ContactModel::released_energy`). Without friction the spring is kept
//! at zero. validation/hertz/README.md has the size of these terms.

use super::law::{rotated_into_plane, tangential_part, ContactLanes, ContactLaw, OutputLanes};
use crate::lanes::{F4, M4, V4};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct HertzMindlin {
    /// `E* = E / (2 (1 - nu^2))` of two grains of one material.
    pub normal_modulus: f64,
    /// `G* = E / (4 (2 - nu)(1 + nu))`.
    pub shear_modulus: f64,
    /// `sqrt(5) beta`: `b = damping_factor sqrt(m_eff (4/3) E* a)`.
    pub damping_factor: f64,
    /// `x_t`: the tangential dashpot's coefficient over the normal one's.
    pub tangential_damping: f64,
    pub friction: f64,
    /// Clip a tensile normal force to zero.
    pub clip_tensile: bool,
    /// `a^2 = R* delta` of the contact whose tangent stiffness sets the
    /// time scale ([`HertzMindlin::reference_stiffness`]).
    pub reference_radius2: f64,
}

impl HertzMindlin {
    /// The law of grains of Young's modulus `youngs`, Poisson ratio
    /// `poisson`, restitution `restitution`; the time scale is that of two
    /// spheres of diameter `diameter` pressed by `reference_force`.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        youngs: f64,
        poisson: f64,
        restitution: f64,
        friction: f64,
        tangential_damping: f64,
        clip_tensile: bool,
        diameter: f64,
        reference_force: f64,
    ) -> Self {
        let normal_modulus = youngs / (2.0 * (1.0 - poisson * poisson));
        let ln_e = restitution.ln();
        // F = (4/3) E* sqrt(R*) delta^(3/2) with R* = d/4.
        let radius = 0.25 * diameter;
        let overlap = hertz_overlap(normal_modulus, radius, reference_force);
        Self {
            normal_modulus,
            shear_modulus: youngs / (4.0 * (2.0 - poisson) * (1.0 + poisson)),
            damping_factor: 5f64.sqrt() * (-ln_e) / (PI * PI + ln_e * ln_e).sqrt(),
            tangential_damping,
            friction,
            clip_tensile,
            reference_radius2: radius * overlap,
        }
    }

    /// The overlap at which a contact of effective radius `radius` carries
    /// the elastic force `force`.
    pub fn overlap_under(&self, force: f64, radius: f64) -> f64 {
        hertz_overlap(self.normal_modulus, radius, force)
    }

    /// `2 E* sqrt(R* delta)`, the tangent stiffness `dF_n/d delta` of two
    /// mean spheres at the reference force: what sets the time step and
    /// the barostat's rate (in place of the linear law's `k`).
    pub fn reference_stiffness(&self) -> f64 {
        2.0 * self.normal_modulus * self.reference_radius2.sqrt()
    }

    /// Damping coefficient at the reference overlap for reduced mass `m_eff`.
    fn reference_damping(&self, reduced_mass: f64) -> f64 {
        let a = self.reference_radius2.sqrt();
        self.damping_factor * (reduced_mass * 4.0 / 3.0 * self.normal_modulus * a).sqrt()
    }

    /// The collision time of a linear spring-dashpot with the reference
    /// stiffness and damping: `pi / sqrt(k/m_eff - (b/2m_eff)^2)`.
    pub fn collision_time(&self, reduced_mass: f64) -> f64 {
        let b = self.reference_damping(reduced_mass);
        let w2 = self.reference_stiffness() / reduced_mass - (b / (2.0 * reduced_mass)).powi(2);
        PI / w2.sqrt()
    }
}

/// `delta` of `F = (4/3) E* sqrt(R*) delta^(3/2)`.
fn hertz_overlap(normal_modulus: f64, radius: f64, force: f64) -> f64 {
    (force / (4.0 / 3.0 * normal_modulus * radius.sqrt())).powf(2.0 / 3.0)
}

impl ContactLaw for HertzMindlin {
    #[inline(always)]
    fn evaluate4(&self, c: &ContactLanes, spring: &mut V4, dt: f64) -> OutputLanes {
        let zero = F4::splat(0.0);
        let n = c.normal;
        let vn = c.velocity.dot(n);
        let a = (c.effective_radius * c.overlap).sqrt();
        // (4/3) E* a: the secant stiffness F_el / delta.
        let secant = F4::splat(4.0 / 3.0 * self.normal_modulus) * a;
        let elastic = secant * c.overlap;
        let b = self.damping_factor * (c.reduced_mass * secant).sqrt();
        let mut fn_mag = elastic - b * vn;
        if self.clip_tensile {
            fn_mag = fn_mag.lt(zero).select(zero, fn_mag);
        }

        // The spring, a displacement, rotated into the tangent plane
        // keeping its length.
        let kt = F4::splat(8.0 * self.shear_modulus) * a;
        let s = rotated_into_plane(*spring, n);
        let rotated = kt * s;
        let vt = tangential_part(c.step_velocity, n);
        let vt_now = c.velocity - vn * n;
        let bt = b * self.tangential_damping;
        let damper = bt * vt_now;
        let trial_elastic = rotated - (kt * dt) * vt;
        let trial = trial_elastic - damper;
        let cap = self.friction * fn_mag.abs();
        let trial2 = trial.length_squared();
        let sliding = trial2.gt(cap * cap);
        let scale = trial2.gt(zero).select(cap / trial2.sqrt(), zero);
        let tangential = sliding.select_v(scale * trial, trial);
        // The elastic part of the (scaled) force; none without friction
        // (the force is capped to zero: LAMMPS's rule would keep the
        // dashpot's force in the spring, a spring that never acts).
        let frictionless = M4::splat(self.friction == 0.0);
        let none = V4::splat(glam::DVec3::ZERO);
        let xi = frictionless.select_v(none, sliding.select_v(tangential + damper, trial_elastic));
        let positive = kt.gt(zero);
        *spring = V4 {
            x: positive.select(xi.x / kt, zero),
            y: positive.select(xi.y / kt, zero),
            z: positive.select(xi.z / kt, zero),
        };
        let kt_safe = positive.select(kt, F4::splat(1.0));
        // Energy: the trapezoid of the elastic forces applied (k_t' s at the
        // last evaluation, xi now) on the slip, against the change of the
        // spring energy from k_t' |s|^2/2 to |xi|^2/2k_t. While sticking the
        // difference is exactly the energy the stiffness change made,
        // `spring_power` (-(k_t - k_t') s.(s - v_t dt)/2 dt), booked as
        // leaving the spring; on sliding steps the rest is the Coulomb
        // truncation's. The dashpot's work on the slip is viscous while
        // sticking and part of the Coulomb dissipation while sliding (the
        // cap is on the whole tangential force: sliding books -F_t.v_t).
        let applied = c.prepaid * s;
        let work = -0.5 * (applied + xi).dot(vt);
        let stored =
            xi.length_squared() / (2.0 * kt_safe * dt) - 0.5 * c.prepaid * s.length_squared() / dt;
        let spring_power = -0.5 * (kt - c.prepaid) * s.dot(s - F4::splat(dt) * vt) / dt;
        let dashpot = frictionless.select(zero, damper.dot(vt));
        let sliding_power =
            (sliding & !frictionless).select(work - stored - spring_power + dashpot, zero);
        let collisional_power = (elastic - fn_mag) * vn + sliding.select(zero, dashpot);
        OutputLanes {
            force: fn_mag * n + tangential,
            normal_force: fn_mag,
            collisional_power,
            sliding_power,
            elastic_energy: 0.4 * elastic * c.overlap + 0.5 * xi.length_squared() / kt_safe,
            spring_power,
            sliding,
            prepay_next: kt,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::contact::ContactInput;
    use approx::assert_relative_eq;
    use glam::DVec3;

    fn law(mu: f64, xt: f64) -> HertzMindlin {
        HertzMindlin::new(100.0, 0.3, 0.5, mu, xt, false, 1.0, 1e-3)
    }

    fn input(overlap: f64, velocity: DVec3) -> ContactInput {
        ContactInput {
            overlap,
            normal: DVec3::Y,
            velocity,
            step_velocity: velocity,
            reduced_mass: 0.5,
            effective_radius: 0.25,
            new_contact: false,
            prepaid: 0.0,
        }
    }

    #[test]
    fn moduli_and_normal_force_are_hertz() {
        let l = law(0.0, 0.0);
        assert_relative_eq!(l.normal_modulus, 100.0 / 1.82, max_relative = 1e-14);
        assert_relative_eq!(
            l.shear_modulus,
            100.0 / (4.0 * 1.7 * 1.3),
            max_relative = 1e-14
        );
        let mut s = DVec3::ZERO;
        let out = l.evaluate(&input(1e-3, DVec3::ZERO), &mut s, 0.01);
        let f = 4.0 / 3.0 * l.normal_modulus * (0.25f64).sqrt() * 1e-3f64.powf(1.5);
        assert_relative_eq!(out.normal_force, f, max_relative = 1e-14);
        assert_relative_eq!(out.elastic_energy, 0.4 * f * 1e-3, max_relative = 1e-14);
    }

    #[test]
    fn the_reference_stiffness_is_the_tangent_at_the_reference_force() {
        let l = law(0.0, 0.0);
        // Overlap where two mean spheres (R* = 1/4) carry the force 1e-3.
        let delta = (1e-3 / (4.0 / 3.0 * l.normal_modulus * 0.5)).powf(2.0 / 3.0);
        let k = 2.0 * l.normal_modulus * (0.25 * delta).sqrt();
        assert_relative_eq!(l.reference_stiffness(), k, max_relative = 1e-12);
    }

    #[test]
    fn a_sticking_spring_is_a_displacement_times_the_mindlin_stiffness() {
        let l = law(10.0, 0.0);
        let mut s = DVec3::ZERO;
        let dt = 0.01;
        let c = input(1e-3, DVec3::new(1e-3, 0.0, 0.0));
        let out = l.evaluate(&c, &mut s, dt);
        assert_relative_eq!(s.x, -1e-3 * dt, max_relative = 1e-14);
        let kt = 8.0 * l.shear_modulus * (0.25f64 * 1e-3).sqrt();
        assert_relative_eq!(out.force.x, kt * s.x, max_relative = 1e-14);
        assert!(!out.sliding);
        assert_eq!(out.sliding_power, 0.0);
    }

    #[test]
    fn sliding_caps_the_whole_tangential_force_and_keeps_its_elastic_part() {
        let l = law(0.1, 1.0);
        let mut s = DVec3::new(-1.0, 0.0, 0.0);
        let c = input(1e-3, DVec3::new(0.5, 0.0, 0.0));
        let out = l.evaluate(&c, &mut s, 0.01);
        assert!(out.sliding);
        let ft = DVec3::new(out.force.x, 0.0, out.force.z);
        assert_relative_eq!(ft.length(), 0.1 * out.normal_force, max_relative = 1e-12);
        assert!(out.sliding_power > 0.0);
        assert_eq!(
            out.collisional_power, 0.0,
            "no normal motion, and it slides"
        );
    }

    #[test]
    fn the_tangential_dashpot_dissipates_while_sticking() {
        let l = law(10.0, 1.0);
        let mut s = DVec3::ZERO;
        let v = DVec3::new(1e-3, 0.0, 0.0);
        let out = l.evaluate(&input(1e-3, v), &mut s, 0.01);
        assert!(!out.sliding);
        let b = l.damping_factor
            * (0.5 * 4.0 / 3.0 * l.normal_modulus * (0.25f64 * 1e-3).sqrt()).sqrt();
        assert_relative_eq!(out.collisional_power, b * 1e-6, max_relative = 1e-12);
    }
}
