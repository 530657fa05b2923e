//! The contact law a run uses (`contact.law`), built from the
//! configuration in one place ([`ContactModel::of`]). The force kernel is
//! monomorphised for each law ([`ContactModel::evaluate_forces`] matches
//! once per step), so the linear law's loop is the one it always was.
//!
//! A new law is a type implementing [`ContactLaw`] (its file beside
//! `law.rs` and `hertz.rs`), a variant here with its four scales below,
//! and its keys (`config/keys.rs`, `LawKind`).

use super::forces::{evaluate_forces, ForceScratch};
use super::hertz::HertzMindlin;
use super::kernel::Measure;
use super::law::LinearSpringDashpot;
use super::sums::ContactSums;
use crate::config::{Config, LawKind};
use crate::domain::LeesEdwardsBox;
use crate::neighbour::NeighbourList;
use crate::particles::Particles;
use serde::{Deserialize, Serialize};

/// The contact law of a simulation.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum ContactModel {
    Linear(LinearSpringDashpot),
    HertzMindlin(HertzMindlin),
}

/// The force that sets the Hertz-Mindlin time scale, in units of
/// `p_y d^2`: ten times a typical contact force, where the tail of the
/// force distribution lies (the largest forces are 5-12 times the mean).
pub const HERTZ_REFERENCE_FORCE: f64 = 10.0;

impl ContactModel {
    /// The law of a configuration.
    pub fn of(config: &Config) -> Self {
        let c = &config.contact;
        match c.law {
            LawKind::Linear => ContactModel::Linear(LinearSpringDashpot::new(
                c.stiffness,
                c.restitution,
                c.friction,
                c.clip_tensile,
            )),
            LawKind::HertzMindlin => {
                let d = config.particles.diameter;
                ContactModel::HertzMindlin(HertzMindlin::new(
                    c.youngs_modulus,
                    c.poisson_ratio,
                    c.restitution,
                    c.friction,
                    c.tangential_damping,
                    c.clip_tensile,
                    d,
                    HERTZ_REFERENCE_FORCE * config.shear.pressure * d * d,
                ))
            }
        }
    }

    /// The interparticle friction coefficient `mu_p`.
    pub fn friction(&self) -> f64 {
        match self {
            ContactModel::Linear(l) => l.friction,
            ContactModel::HertzMindlin(h) => h.friction,
        }
    }

    /// The stiffness scale: `k` of the linear law; of Hertz-Mindlin, the
    /// tangent stiffness of two mean spheres at [`HERTZ_REFERENCE_FORCE`].
    pub fn stiffness(&self) -> f64 {
        match self {
            ContactModel::Linear(l) => l.normal_stiffness,
            ContactModel::HertzMindlin(h) => h.reference_stiffness(),
        }
    }

    /// The binary collision time for reduced mass `m_eff` (of
    /// Hertz-Mindlin: of a linear spring-dashpot with the stiffness and
    /// damping at the reference force).
    pub fn collision_time(&self, reduced_mass: f64) -> f64 {
        match self {
            ContactModel::Linear(l) => l.collision_time(reduced_mass),
            ContactModel::HertzMindlin(h) => h.collision_time(reduced_mass),
        }
    }

    /// The elastic energy of the tangential springs discarded at the
    /// evaluation that summed `sums` (their contacts opened): the linear
    /// law's `sum |xi|^2 / 2k_t`; Hertz-Mindlin's `sum k_t |s|^2 / 2`, with
    /// the stiffness of each spring's last touching step.
    pub fn released_energy(&self, sums: &ContactSums) -> f64 {
        match self {
            ContactModel::Linear(l) => l.spring_energy(sums.released_spring),
            ContactModel::HertzMindlin(_) => 0.5 * sums.released_weighted,
        }
    }

    /// [`evaluate_forces`] with this law.
    pub fn evaluate_forces(
        &self,
        particles: &mut Particles,
        neighbours: &mut NeighbourList,
        domain: &LeesEdwardsBox,
        dt: f64,
        measure: Measure,
        scratch: &mut ForceScratch,
    ) -> ContactSums {
        match self {
            ContactModel::Linear(l) => {
                evaluate_forces(l, particles, neighbours, domain, dt, measure, scratch)
            }
            ContactModel::HertzMindlin(h) => {
                evaluate_forces(h, particles, neighbours, domain, dt, measure, scratch)
            }
        }
    }
}

impl From<LinearSpringDashpot> for ContactModel {
    fn from(l: LinearSpringDashpot) -> Self {
        ContactModel::Linear(l)
    }
}

impl From<HertzMindlin> for ContactModel {
    fn from(h: HertzMindlin) -> Self {
        ContactModel::HertzMindlin(h)
    }
}
