//! Helpers shared by the physics tests.
#![allow(dead_code)]

use glam::{DQuat, DVec3};
use rodflow::contact::{ContactInput, ContactModel};
use rodflow::domain::{BoxControl, LeesEdwardsBox};
use rodflow::particles::{Particles, Spherocylinder};
use rodflow::Simulation;

pub fn no_barostat() -> BoxControl {
    BoxControl::Fixed
}

/// A simulation of the given particles in a large periodic box without shear.
pub fn free_simulation(
    particles: Particles,
    law: impl Into<ContactModel>,
    steps_per_collision: f64,
) -> Simulation {
    let law = law.into();
    let m = particles
        .mass()
        .iter()
        .cloned()
        .fold(f64::INFINITY, f64::min);
    let dt = law.collision_time(0.5 * m) / steps_per_collision;
    let domain = LeesEdwardsBox::new(30.0, 30.0, 30.0, 0.0);
    Simulation::new(particles, domain, law, no_barostat(), 0.2, dt).unwrap()
}

/// Two equal particles of aspect ratio `alpha`, axes along `axis`, centres
/// `gap` apart along x (surface to surface), approaching at `speed` each.
pub fn binary_pair(alpha: f64, axis: DVec3, gap: f64, speed: f64) -> Particles {
    let shape = Spherocylinder::new(1.0, alpha, 1.0);
    let q = DQuat::from_rotation_arc(DVec3::Z, axis.normalize());
    let mut p = Particles::default();
    let c = DVec3::new(15.0, 0.0, 15.0);
    let off = DVec3::new(0.5 + 0.5 * gap, 0.0, 0.0);
    p.push(&shape, c - off, q);
    p.push(&shape, c + off, q);
    p.set_velocity(0, DVec3::new(speed, 0.0, 0.0));
    p.set_velocity(1, DVec3::new(-speed, 0.0, 0.0));
    p
}

/// Total energy: kinetic (translation + rotation) and elastic.
pub fn total_energy(sim: &Simulation) -> f64 {
    sim.kinetic_energy() + sim.rotational_energy() + sim.contacts().elastic_energy
}

/// A lasting contact with normal `y`, no normal motion, slipping at `slip`.
pub fn driven(overlap: f64, slip: DVec3) -> ContactInput {
    ContactInput {
        overlap,
        normal: DVec3::Y,
        velocity: slip,
        step_velocity: slip,
        reduced_mass: 0.5,
        effective_radius: 0.25,
        new_contact: false,
        prepaid: 0.0,
    }
}
