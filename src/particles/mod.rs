//! Particle state in structure-of-arrays form.
//!
//! One `Particles` owns every per-particle array. Orientation is the unit
//! quaternion `q` taking the body frame (symmetry axis `+z`) to the world
//! frame; the angular momentum `L` is stored in the world frame and the axis
//! `e = q z` and angular velocity `w` are derived from `(q, L)` after every
//! rotation step (see `integrate::rotation`).
//!
//! The arrays are read through slices (`pos()`, `axis()`, ...); outside
//! the engine a particle is added with [`Particles::push`] and set in
//! motion with [`Particles::set_velocity`] and
//! [`Particles::set_angular_momentum`], which keep the derived arrays
//! (`omega`) in line, so the invariants `check` tests hold by construction.

pub mod predicted;
pub mod shape;

use glam::{DQuat, DVec3};
use serde::{Deserialize, Serialize};

pub use predicted::Predicted;
pub use shape::Spherocylinder;

#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct Particles {
    /// Identity, stable under re-sorting: keys the contact history.
    pub(crate) id: Vec<u32>,
    pub(crate) pos: Vec<DVec3>,
    pub(crate) vel: Vec<DVec3>,
    pub(crate) orient: Vec<DQuat>,
    /// Angular momentum in the world frame.
    pub(crate) ang_mom: Vec<DVec3>,
    /// Unit symmetry axis in the world frame (derived from `orient`).
    pub(crate) axis: Vec<DVec3>,
    /// Angular velocity in the world frame (derived from `orient`, `ang_mom`).
    pub(crate) omega: Vec<DVec3>,
    /// Total contact force of the last force evaluation.
    pub(crate) force: Vec<DVec3>,
    /// Total contact torque about the centre, world frame.
    pub(crate) torque: Vec<DVec3>,
    pub(crate) radius: Vec<f64>,
    /// Half length of the axis segment (`0` for a sphere).
    pub(crate) half_length: Vec<f64>,
    pub(crate) mass: Vec<f64>,
    pub(crate) inertia_par: Vec<f64>,
    pub(crate) inertia_perp: Vec<f64>,
    pub(crate) volume: Vec<f64>,
    /// `1 / m`, `1 / I_perp` and `1 / I_par - 1 / I_perp`: the step
    /// multiplies by these instead of dividing (see [`omega_from`]).
    pub(crate) inv_mass: Vec<f64>,
    pub(crate) inv_inertia_perp: Vec<f64>,
    pub(crate) inv_inertia_diff: Vec<f64>,
}

/// Read access to the arrays, one slice per field.
macro_rules! slices {
    ($($(#[$doc:meta])* $name:ident: $t:ty;)*) => {
        impl Particles {
            $($(#[$doc])* #[inline] pub fn $name(&self) -> &[$t] { &self.$name })*
        }
    };
}

slices! {
    /// Identities (stable under re-sorting; key the contact history).
    id: u32;
    /// Centres, in the box (`domain::lees_edwards`).
    pos: DVec3;
    vel: DVec3;
    /// Unit quaternions taking the body frame (axis `+z`) to the world frame.
    orient: DQuat;
    /// Angular momenta, world frame.
    ang_mom: DVec3;
    /// Unit symmetry axes, world frame.
    axis: DVec3;
    /// Angular velocities, world frame.
    omega: DVec3;
    /// Contact forces of the last force evaluation.
    force: DVec3;
    /// Contact torques about the centres, world frame.
    torque: DVec3;
    radius: f64;
    /// Half lengths of the axis segments (`0` for spheres).
    half_length: f64;
    mass: f64;
    /// Moments of inertia about the axis and across it.
    inertia_par: f64;
    inertia_perp: f64;
    volume: f64;
}

impl Particles {
    pub fn len(&self) -> usize {
        self.pos.len()
    }

    pub fn is_empty(&self) -> bool {
        self.pos.is_empty()
    }

    /// Whether the arrays hold together (a decoded checkpoint's): all of
    /// one length, identities unique, finite values, unit quaternions,
    /// positive sizes, masses and moments. Says what is wrong.
    pub fn check(&self) -> Result<(), String> {
        let p = self;
        let n = p.pos.len();
        let lengths = [
            ("id", p.id.len()),
            ("vel", p.vel.len()),
            ("orient", p.orient.len()),
            ("ang_mom", p.ang_mom.len()),
            ("axis", p.axis.len()),
            ("omega", p.omega.len()),
            ("force", p.force.len()),
            ("torque", p.torque.len()),
            ("radius", p.radius.len()),
            ("half_length", p.half_length.len()),
            ("mass", p.mass.len()),
            ("inertia_par", p.inertia_par.len()),
            ("inertia_perp", p.inertia_perp.len()),
            ("volume", p.volume.len()),
            ("inv_mass", p.inv_mass.len()),
            ("inv_inertia_perp", p.inv_inertia_perp.len()),
            ("inv_inertia_diff", p.inv_inertia_diff.len()),
        ];
        for (name, len) in lengths {
            if len != n {
                return Err(format!(
                    "particles.{name} has {len} entries for {n} particles"
                ));
            }
        }
        let mut ids = p.id.clone();
        ids.sort_unstable();
        if ids.windows(2).any(|w| w[0] == w[1]) {
            return Err("two particles share an identity".into());
        }
        for k in 0..n {
            let vectors = [
                p.pos[k],
                p.vel[k],
                p.ang_mom[k],
                p.axis[k],
                p.omega[k],
                p.force[k],
                p.torque[k],
            ];
            if !vectors.iter().all(|v| v.is_finite()) || !p.orient[k].is_finite() {
                return Err(format!(
                    "particle {k}: a non-finite position, velocity or force"
                ));
            }
            if (p.orient[k].length() - 1.0).abs() > 1e-6 {
                return Err(format!(
                    "particle {k}: its orientation is not a unit quaternion"
                ));
            }
            let positive = [
                p.radius[k],
                p.mass[k],
                p.inertia_par[k],
                p.inertia_perp[k],
                p.volume[k],
                p.inv_mass[k],
            ];
            if !positive.iter().all(|x| *x > 0.0 && x.is_finite())
                || !(p.half_length[k] >= 0.0 && p.half_length[k].is_finite())
                || !(p.inv_inertia_perp[k].is_finite() && p.inv_inertia_diff[k].is_finite())
            {
                return Err(format!(
                    "particle {k}: a size, mass or moment of inertia out of range"
                ));
            }
        }
        Ok(())
    }

    /// Append a particle at rest.
    pub fn push(&mut self, shape: &Spherocylinder, pos: DVec3, orient: DQuat) {
        self.id.push(self.pos.len() as u32);
        self.pos.push(pos);
        self.vel.push(DVec3::ZERO);
        self.orient.push(orient);
        self.ang_mom.push(DVec3::ZERO);
        self.axis.push(body_axis(orient));
        self.omega.push(DVec3::ZERO);
        self.force.push(DVec3::ZERO);
        self.torque.push(DVec3::ZERO);
        self.radius.push(shape.radius);
        self.half_length.push(shape.half_length);
        self.mass.push(shape.mass);
        self.inertia_par.push(shape.inertia_par);
        self.inertia_perp.push(shape.inertia_perp);
        self.volume.push(shape.volume());
        self.inv_mass.push(1.0 / shape.mass);
        self.inv_inertia_perp.push(1.0 / shape.inertia_perp);
        self.inv_inertia_diff
            .push(1.0 / shape.inertia_par - 1.0 / shape.inertia_perp);
    }

    /// Set the velocity of particle `i`.
    pub fn set_velocity(&mut self, i: usize, v: DVec3) {
        self.vel[i] = v;
    }

    /// Set the angular momentum (world frame) of particle `i`; its angular
    /// velocity follows.
    pub fn set_angular_momentum(&mut self, i: usize, l: DVec3) {
        self.ang_mom[i] = l;
        self.omega[i] = self.angular_velocity(i);
    }

    /// Angular velocity of particle `i` from its angular momentum:
    /// `w = L / I_perp + (1/I_par - 1/I_perp) (L.e) e`.
    #[inline]
    pub fn angular_velocity(&self, i: usize) -> DVec3 {
        omega_from(
            self.ang_mom[i],
            self.axis[i],
            self.inv_inertia_perp[i],
            self.inv_inertia_diff[i],
        )
    }

    /// Recompute `axis` and `omega` of every particle.
    pub fn update_derived(&mut self) {
        for i in 0..self.len() {
            self.axis[i] = body_axis(self.orient[i]);
            self.omega[i] = self.angular_velocity(i);
        }
    }

    /// Reorder the particles: the new particle `k` is the old `order[k]`.
    pub fn permute(&mut self, order: &[usize]) {
        fn apply<T: Copy>(v: &mut Vec<T>, order: &[usize]) {
            *v = order.iter().map(|&k| v[k]).collect();
        }
        apply(&mut self.id, order);
        apply(&mut self.pos, order);
        apply(&mut self.vel, order);
        apply(&mut self.orient, order);
        apply(&mut self.ang_mom, order);
        apply(&mut self.axis, order);
        apply(&mut self.omega, order);
        apply(&mut self.force, order);
        apply(&mut self.torque, order);
        apply(&mut self.radius, order);
        apply(&mut self.half_length, order);
        apply(&mut self.mass, order);
        apply(&mut self.inertia_par, order);
        apply(&mut self.inertia_perp, order);
        apply(&mut self.volume, order);
        apply(&mut self.inv_mass, order);
        apply(&mut self.inv_inertia_perp, order);
        apply(&mut self.inv_inertia_diff, order);
    }

    /// Bytes held by the particle arrays.
    pub fn heap_bytes(&self) -> usize {
        use std::mem::size_of;
        let v3 = [
            &self.pos,
            &self.vel,
            &self.ang_mom,
            &self.axis,
            &self.omega,
            &self.force,
            &self.torque,
        ];
        let s = [
            &self.radius,
            &self.half_length,
            &self.mass,
            &self.inertia_par,
            &self.inertia_perp,
            &self.volume,
            &self.inv_mass,
            &self.inv_inertia_perp,
            &self.inv_inertia_diff,
        ];
        v3.iter()
            .map(|v| v.capacity() * size_of::<DVec3>())
            .sum::<usize>()
            + s.iter()
                .map(|v| v.capacity() * size_of::<f64>())
                .sum::<usize>()
            + self.orient.capacity() * size_of::<DQuat>()
            + self.id.capacity() * size_of::<u32>()
    }

    pub fn total_volume(&self) -> f64 {
        self.volume.iter().sum()
    }

    pub fn max_radius(&self) -> f64 {
        self.radius.iter().cloned().fold(0.0, f64::max)
    }

    pub fn max_half_length(&self) -> f64 {
        self.half_length.iter().cloned().fold(0.0, f64::max)
    }

    /// Largest centre-to-centre distance at which two particles can touch.
    pub fn max_contact_distance(&self) -> f64 {
        2.0 * (self.max_radius() + self.max_half_length())
    }
}

/// The body axis `q z` of a unit quaternion: the third column of its
/// rotation matrix (a third of the arithmetic of a general `q v`).
#[inline]
pub fn body_axis(q: DQuat) -> DVec3 {
    let (x, y, z, w) = (q.x, q.y, q.z, q.w);
    DVec3::new(
        2.0 * (x * z + w * y),
        2.0 * (y * z - w * x),
        1.0 - 2.0 * (x * x + y * y),
    )
}

/// `w = L / I_perp + (1/I_par - 1/I_perp) (L.e) e` for an axisymmetric body,
/// given `inv_perp = 1/I_perp` and `inv_diff = 1/I_par - 1/I_perp` (kept by
/// the particles: no division in the step).
#[inline]
pub fn omega_from(l: DVec3, e: DVec3, inv_perp: f64, inv_diff: f64) -> DVec3 {
    l * inv_perp + inv_diff * l.dot(e) * e
}
