//! Conservation laws without dissipation (e = 1, mu_p = 0, no shear):
//! total energy, linear momentum, and free rigid-body rotation.

use crate::common;

use common::{no_barostat, total_energy};
use glam::{DQuat, DVec3};
use rand::{RngExt, SeedableRng};
use rodflow::contact::LinearSpringDashpot;
use rodflow::domain::LeesEdwardsBox;
use rodflow::particles::Spherocylinder;
use rodflow::{prepare, Config, Simulation};

/// A dense random gas of rods with random velocities and spins.
fn gas(alpha: f64) -> Simulation {
    let cfg = Config::from_toml(&format!(
        "[particles]\ncount = 250\naspect_ratio = {alpha}\n[preparation]\ninitial_volume_fraction = 0.2\n"
    ))
    .unwrap();
    let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(5);
    let (mut particles, domain) = prepare::place(&cfg, &mut rng).unwrap();
    for i in 0..particles.len() {
        let r = |rng: &mut rand_xoshiro::Xoshiro256PlusPlus| {
            DVec3::new(rng.random(), rng.random(), rng.random()) - 0.5
        };
        particles.set_velocity(i, 0.02 * r(&mut rng));
        let l = 0.02 * particles.inertia_perp()[i] * r(&mut rng);
        particles.set_angular_momentum(i, l);
    }
    // Zero total momentum.
    let m: f64 = particles.mass().iter().sum();
    let p: DVec3 = (0..particles.len())
        .map(|i| particles.vel()[i] * particles.mass()[i])
        .sum();
    for i in 0..particles.len() {
        let v = particles.vel()[i] - p / m;
        particles.set_velocity(i, v);
    }
    let law = LinearSpringDashpot::new(1.0, 1.0, 0.0, false);
    let dt = cfg.derived().dt;
    Simulation::new(particles, domain, law, no_barostat(), 0.2, dt).unwrap()
}

#[test]
fn energy_and_momentum_without_dissipation() {
    for alpha in [1.0, 2.0] {
        let mut sim = gas(alpha);
        let e0 = total_energy(&sim);
        let mut max_dev: f64 = 0.0;
        let mut collisions = 0;
        for _ in 0..10_000 {
            sim.step().unwrap();
            max_dev = max_dev.max((total_energy(&sim) / e0 - 1.0).abs());
            collisions += sim.contacts().contacts;
            let p = sim.momentum();
            assert!(p.length() < 1e-14, "momentum {p:?}");
        }
        assert!(
            collisions > 10_000,
            "the gas must collide ({collisions} contact-steps)"
        );
        let drift = (total_energy(&sim) / e0 - 1.0).abs();
        assert!(
            drift < 1e-4,
            "alpha {alpha}: relative energy drift {drift:.2e}"
        );
        println!("alpha {alpha}: drift {drift:.2e}, max deviation {max_dev:.2e}");
    }
}

#[test]
fn torque_free_rod_conserves_energy_and_angular_momentum() {
    let shape = Spherocylinder::new(1.0, 3.0, 1.0);
    let mut p = rodflow::particles::Particles::default();
    p.push(
        &shape,
        DVec3::new(10.0, 0.0, 10.0),
        DQuat::from_axis_angle(DVec3::new(1.0, 0.3, 0.2).normalize(), 0.9),
    );
    p.set_angular_momentum(0, DVec3::new(0.05, -0.02, 0.04));
    p.set_velocity(0, DVec3::new(0.01, 0.0, 0.0));
    let law = LinearSpringDashpot::new(1.0, 0.5, 0.4, false);
    let domain = LeesEdwardsBox::new(20.0, 20.0, 20.0, 0.0);
    let mut sim = Simulation::new(p, domain, law, no_barostat(), 0.2, 0.05).unwrap();
    let (e0, l0) = (total_energy(&sim), sim.particles().ang_mom()[0]);
    let axis0 = sim.particles().axis()[0];
    for _ in 0..20_000 {
        sim.step().unwrap();
    }
    let e = total_energy(&sim);
    assert!((e / e0 - 1.0).abs() < 1e-12, "energy {e} vs {e0}");
    assert!((sim.particles().ang_mom()[0] - l0).length() < 1e-15);
    // The axis has precessed (the test is not trivially static).
    assert!((sim.particles().axis()[0] - axis0).length() > 0.1);
}
