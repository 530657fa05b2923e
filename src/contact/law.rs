//! The contact law: linear spring-dashpot normal force and an incremental
//! (Cundall-Strack / Mindlin) tangential spring with a Coulomb cap.
//!
//! For overlap `delta > 0`, unit normal `n` (from `j` to `i`) and relative
//! velocity `v_c` of `i` with respect to `j` at the contact point:
//! - normal: `F_n = (k delta - b v_n) n`, `v_n = v_c.n`, with
//!   `b = 2 sqrt(m_eff k) (-ln e) / sqrt(pi^2 + ln^2 e)` from the restitution `e`
//!   (optionally clipped to `F_n >= 0`);
//! - tangential: the stored spring `xi` is rotated into the current tangent
//!   plane (normal part removed, magnitude kept), incremented by
//!   `-k_t v_t dt` (`v_t dt` the tangential relative displacement of the
//!   step), and scaled back to `mu_p |F_n|` if longer (sliding).
//!
//! Sub-step timing of the damping impulse. The force of one evaluation acts
//! over a window of `dt` centred on it; the damping force jumps at the
//! onset and at the release of a contact, so the first and the last window
//! are weighted by the fraction the contact really occupies, estimated from
//! the overlap and the normal velocity: at the onset `1/2 + delta/(|v_n| dt)`;
//! when the contact will have opened before the next evaluation
//! (`0 < delta < v_n dt`) also `1/2 + delta/(v_n dt)`, the part beyond 1
//! paid in advance for the next window (and deducted there if the contact
//! lasts after all). Without it the restitution depends on the phase of the
//! onset relative to the step by `+- b dt / 2m_eff` (about 1.5% at
//! `dt = t_c/50`); with it (and the velocity prediction of the force
//! kernel) it is within 0.5% of `e` at any phase.
//!
//! Dissipation is bookkept exactly for the discrete scheme:
//! `P_coll = (k delta - F_n) v_n` (`= b v_n^2` when not clipped) and
//! `P_slide = -(xi_old + xi_new)/2 . v_t - (|xi_new|^2 - |xi_old|^2)/(2 k_t dt)`
//! on sliding steps: the work the tangential force does on the slip minus
//! what the spring stores, i.e. the work of the Coulomb truncation. It is
//! `mu_p |F_n| |v_t|` in steady sliding and exactly zero while sticking.
//! (The elastic energy cut off the trial spring, `(|xi_trial|^2 - cap^2)/2k_t`,
//! would overcount it by `k_t |v_t|^2 dt / 2` per step, which is not small
//! when `k_t |v_t| dt` is comparable to `mu_p |F_n|`.)

use crate::lanes::{F4, M4, V4};
use glam::DVec3;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// What a contact law needs to know about one touching pair.
#[derive(Clone, Copy, Debug)]
pub struct ContactInput {
    /// Overlap `delta = R_i + R_j - r > 0`.
    pub overlap: f64,
    /// Unit normal pointing from `j` to `i`.
    pub normal: DVec3,
    /// Velocity of `i` relative to `j` at the contact point, at the time of
    /// the evaluation (used by the damping).
    pub velocity: DVec3,
    /// Relative velocity at the contact point over the last step, i.e. the
    /// relative displacement divided by `dt` (used by the tangential spring,
    /// which then behaves like a position-based spring: no numerical
    /// dissipation while sticking).
    pub step_velocity: DVec3,
    /// Translational reduced mass `m_i m_j / (m_i + m_j)`.
    pub reduced_mass: f64,
    /// `R_i R_j / (R_i + R_j)` of the two grains' radii (laws whose
    /// stiffness depends on the curvature read it).
    pub effective_radius: f64,
    /// The pair was not touching at the previous evaluation.
    pub new_contact: bool,
    /// Fraction of this step's damping window paid by the previous step.
    pub prepaid: f64,
}

#[derive(Clone, Copy, Debug, Default)]
pub struct ContactOutput {
    /// Total force on `i` (normal + tangential).
    pub force: DVec3,
    /// Signed magnitude of the normal force (positive = repulsive).
    pub normal_force: f64,
    /// Power dissipated by the normal damping.
    pub collisional_power: f64,
    /// Power dissipated by the Coulomb truncation.
    pub sliding_power: f64,
    /// Elastic energy stored in the normal and tangential springs.
    pub elastic_energy: f64,
    /// Power leaving the tangential spring other than as the contact
    /// forces' work (Hertz-Mindlin: its stiffness following the overlap;
    /// 0 for the linear law).
    pub spring_power: f64,
    pub sliding: bool,
    /// Fraction of the next step's damping window paid by this one.
    pub prepay_next: f64,
}

/// What a contact law needs to know about four touching pairs (the fields
/// of [`ContactInput`], one lane per pair).
#[derive(Clone, Copy, Debug, Default)]
pub struct ContactLanes {
    pub overlap: F4,
    pub normal: V4,
    pub velocity: V4,
    pub step_velocity: V4,
    pub reduced_mass: F4,
    pub effective_radius: F4,
    pub new_contact: M4,
    pub prepaid: F4,
}

/// [`ContactOutput`] of four pairs.
#[derive(Clone, Copy, Debug, Default)]
pub struct OutputLanes {
    pub force: V4,
    pub normal_force: F4,
    pub collisional_power: F4,
    pub sliding_power: F4,
    pub elastic_energy: F4,
    pub spring_power: F4,
    pub sliding: M4,
    pub prepay_next: F4,
}

/// A pairwise contact force law, monomorphised into the force kernel.
///
/// The kernel evaluates four touching pairs at once ([`ContactLaw::evaluate4`],
/// branch-free, one SIMD lane per pair); [`ContactLaw::evaluate`] is one pair
/// through the same code, so both give the same bits.
pub trait ContactLaw: Sync + Send {
    /// Forces on `i` for four touching pairs; `spring` holds their
    /// tangential histories, updated in place.
    fn evaluate4(&self, c: &ContactLanes, spring: &mut V4, dt: f64) -> OutputLanes;

    /// Force on `i` for one touching pair; `spring` is the pair's
    /// tangential history, updated in place.
    fn evaluate(&self, c: &ContactInput, spring: &mut DVec3, dt: f64) -> ContactOutput {
        let lanes = ContactLanes {
            overlap: F4::splat(c.overlap),
            normal: V4::splat(c.normal),
            velocity: V4::splat(c.velocity),
            step_velocity: V4::splat(c.step_velocity),
            reduced_mass: F4::splat(c.reduced_mass),
            effective_radius: F4::splat(c.effective_radius),
            new_contact: M4::splat(c.new_contact),
            prepaid: F4::splat(c.prepaid),
        };
        let mut xi = V4::splat(*spring);
        let out = self.evaluate4(&lanes, &mut xi, dt);
        *spring = xi.lane(0);
        ContactOutput {
            force: out.force.lane(0),
            normal_force: out.normal_force.0[0],
            collisional_power: out.collisional_power.0[0],
            sliding_power: out.sliding_power.0[0],
            elastic_energy: out.elastic_energy.0[0],
            spring_power: out.spring_power.0[0],
            sliding: out.sliding.lane(0),
            prepay_next: out.prepay_next.0[0],
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct LinearSpringDashpot {
    pub normal_stiffness: f64,
    pub tangential_stiffness: f64,
    /// `b / sqrt(m_eff) = 2 sqrt(k) (-ln e) / sqrt(pi^2 + ln^2 e)`.
    pub damping_per_sqrt_mass: f64,
    pub friction: f64,
    /// Clip a tensile normal force to zero.
    pub clip_tensile: bool,
}

impl LinearSpringDashpot {
    pub fn new(stiffness: f64, restitution: f64, friction: f64, clip_tensile: bool) -> Self {
        Self {
            normal_stiffness: stiffness,
            tangential_stiffness: stiffness,
            damping_per_sqrt_mass: damping_per_sqrt_mass(stiffness, restitution),
            friction,
            clip_tensile,
        }
    }

    /// The elastic energy of tangential springs whose squared lengths sum
    /// to `sum_xi2` (`ContactSums::released_spring`: the energy lost with
    /// the springs of contacts that opened).
    pub fn spring_energy(&self, sum_xi2: f64) -> f64 {
        0.5 * sum_xi2 / self.tangential_stiffness
    }

    /// Damping coefficient `b` for reduced mass `m_eff`.
    pub fn damping(&self, reduced_mass: f64) -> f64 {
        self.damping_per_sqrt_mass * reduced_mass.sqrt()
    }

    /// Binary collision time `t_c = pi / sqrt(k/m_eff - (b/2m_eff)^2)`.
    pub fn collision_time(&self, reduced_mass: f64) -> f64 {
        let b = self.damping(reduced_mass);
        let w2 = self.normal_stiffness / reduced_mass - (b / (2.0 * reduced_mass)).powi(2);
        PI / w2.sqrt()
    }
}

/// `2 sqrt(k) (-ln e) / sqrt(pi^2 + ln^2 e)`.
pub fn damping_per_sqrt_mass(stiffness: f64, restitution: f64) -> f64 {
    let ln_e = restitution.ln();
    2.0 * stiffness.sqrt() * (-ln_e) / (PI * PI + ln_e * ln_e).sqrt()
}

/// `(weight of this step's damping, part of it prepaid for the next step)`:
/// at the onset `min(1/2 + delta/(|v_n| dt), 3/2)`; when the contact opens
/// before the next evaluation (`0 < delta < v_n dt`) `1/2 + delta/(v_n dt)`,
/// the part beyond 1 prepaid; otherwise 1; less what was prepaid.
#[inline(always)]
fn damping_window(overlap: F4, vn: F4, new_contact: M4, prepaid: F4, dt: f64) -> (F4, F4) {
    let zero = F4::splat(0.0);
    let vdt = vn * dt;
    let q = overlap / vdt;
    let onset = new_contact & vn.lt(zero);
    let opening = vn.gt(zero) & overlap.lt(vdt);
    let natural = onset.select(
        (0.5 - q).min(F4::splat(1.5)),
        opening.select(0.5 + q, F4::splat(1.0)),
    );
    let weight = (natural - prepaid).max(zero);
    (weight, new_contact.select(zero, (natural - 1.0).max(zero)))
}

/// A tangential spring rotated into the plane normal to `n`, keeping its
/// length (every law's history follows the contact's tangent plane so).
#[inline(always)]
pub(super) fn rotated_into_plane(spring: V4, n: V4) -> V4 {
    let old_len2 = spring.length_squared();
    let xi = spring - spring.dot(n) * n;
    let proj_len2 = xi.length_squared();
    proj_len2
        .gt(F4::splat(0.0))
        .select_v((old_len2 / proj_len2).sqrt() * xi, xi)
}

/// The part of `v` normal to `n`.
#[inline(always)]
pub(super) fn tangential_part(v: V4, n: V4) -> V4 {
    v - v.dot(n) * n
}

impl ContactLaw for LinearSpringDashpot {
    #[inline(always)]
    fn evaluate4(&self, c: &ContactLanes, spring: &mut V4, dt: f64) -> OutputLanes {
        let zero = F4::splat(0.0);
        let n = c.normal;
        let vn = c.velocity.dot(n);
        let (weight, prepay_next) = damping_window(c.overlap, vn, c.new_contact, c.prepaid, dt);
        let b = (self.damping_per_sqrt_mass * c.reduced_mass.sqrt()) * weight;
        let elastic = self.normal_stiffness * c.overlap;
        let mut fn_mag = elastic - b * vn;
        if self.clip_tensile {
            fn_mag = fn_mag.lt(zero).select(zero, fn_mag);
        }
        let collisional_power = (elastic - fn_mag) * vn;

        let mut xi = rotated_into_plane(*spring, n);
        let rotated = xi;
        let vt = tangential_part(c.step_velocity, n);
        xi = xi - F4::splat(self.tangential_stiffness * dt) * vt;
        let cap = self.friction * fn_mag.abs();
        let trial2 = xi.length_squared();
        let sliding = trial2.gt(cap * cap);
        let scale = trial2.gt(zero).select(cap / trial2.sqrt(), zero);
        xi = sliding.select_v(scale * xi, xi);
        // Work of the (midpoint) spring force on the slip, minus the change
        // of the spring energy: mu |F_n| |v_t| in steady sliding.
        let work = -0.5 * (rotated + xi).dot(vt);
        let stored = (xi.length_squared() - rotated.length_squared())
            / (2.0 * self.tangential_stiffness * dt);
        let sliding_power = sliding.select(work - stored, zero);
        *spring = xi;
        OutputLanes {
            force: fn_mag * n + xi,
            normal_force: fn_mag,
            collisional_power,
            sliding_power,
            elastic_energy: 0.5 * elastic * c.overlap
                + 0.5 * xi.length_squared() / self.tangential_stiffness,
            spring_power: zero,
            sliding,
            prepay_next,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn law(mu: f64) -> LinearSpringDashpot {
        LinearSpringDashpot::new(1.0, 0.5, mu, false)
    }

    #[test]
    fn damping_for_restitution_one_is_zero() {
        assert_eq!(damping_per_sqrt_mass(1.0, 1.0), 0.0);
        let l = LinearSpringDashpot::new(1.0, 1.0, 0.0, false);
        assert_relative_eq!(
            l.collision_time(0.5),
            PI * 0.5f64.sqrt(),
            max_relative = 1e-14
        );
    }

    #[test]
    fn normal_force_has_spring_and_damper() {
        let l = law(0.0);
        let mut xi = DVec3::ZERO;
        let c = ContactInput {
            overlap: 1e-3,
            normal: DVec3::Y,
            velocity: DVec3::new(0.0, -0.01, 0.0),
            step_velocity: DVec3::new(0.0, -0.01, 0.0),
            reduced_mass: 0.5,
            effective_radius: 0.25,
            new_contact: false,
            prepaid: 0.0,
        };
        let out = l.evaluate(&c, &mut xi, 0.01);
        let b = l.damping(0.5);
        assert_relative_eq!(out.force.y, 1e-3 + b * 0.01, max_relative = 1e-14);
        assert_relative_eq!(out.collisional_power, b * 1e-4, max_relative = 1e-14);
    }

    #[test]
    fn clipping_removes_tensile_force() {
        let l = LinearSpringDashpot {
            clip_tensile: true,
            ..law(0.3)
        };
        let mut xi = DVec3::ZERO;
        let c = ContactInput {
            overlap: 1e-4,
            normal: DVec3::Y,
            velocity: DVec3::new(0.0, 1.0, 0.0),
            step_velocity: DVec3::new(0.0, 1.0, 0.0),
            reduced_mass: 0.5,
            effective_radius: 0.25,
            new_contact: false,
            prepaid: 0.0,
        };
        let out = l.evaluate(&c, &mut xi, 0.01);
        assert_eq!(out.normal_force, 0.0);
        // The released elastic energy is dissipated.
        assert_relative_eq!(out.collisional_power, 1e-4 * 1.0, max_relative = 1e-14);
    }

    #[test]
    fn spring_is_rotated_into_the_tangent_plane_keeping_its_length() {
        let l = law(10.0);
        let mut xi = DVec3::new(0.3, 0.4, 0.0); // normal part along y
        let c = ContactInput {
            overlap: 1e-1,
            normal: DVec3::Y,
            velocity: DVec3::ZERO,
            step_velocity: DVec3::ZERO,
            reduced_mass: 0.5,
            effective_radius: 0.25,
            new_contact: false,
            prepaid: 0.0,
        };
        l.evaluate(&c, &mut xi, 0.01);
        assert!(xi.y.abs() < 1e-15);
        assert_relative_eq!(xi.length(), 0.5, max_relative = 1e-14);
    }
}
