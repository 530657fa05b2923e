//! Energy bookkeeping of a sheared run closes: the work of the shear stress
//! equals the collisional and sliding dissipation, the tangential spring
//! energy discarded by opening contacts, the barostat work and the change
//! of the fluctuating energy, at low and at high friction, for spheres and
//! rods, with tensile normal forces kept (the default) or clipped.

use rodflow::{prepare, Config, Simulation};

fn energy(s: &Simulation) -> f64 {
    s.kinetic_energy() + s.rotational_energy() + s.contacts().elastic_energy
}

/// The terms of the balance over `steps` steps (every step measured).
struct Balance {
    work: f64,
    collisional: f64,
    sliding: f64,
    opening: f64,
    barostat: f64,
    stored: f64,
    /// The barostat's work as the simulation reports it (`box_work`).
    reported_barostat: f64,
}

impl Balance {
    fn residual(&self) -> f64 {
        self.work - self.collisional - self.sliding - self.opening - self.barostat - self.stored
    }
}

fn balance(toml: &str, steps: usize) -> Balance {
    let cfg = Config::from_toml(toml).unwrap();
    let (mut sim, _) = prepare::compressed_packing(&cfg, |_| {}).unwrap();
    prepare::start_shear(&mut sim, &cfg);
    let warm: usize = std::env::var("WARMUP")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(10_000);
    for _ in 0..warm {
        sim.step().unwrap();
    }
    let e0 = energy(&sim);
    let dt = sim.dt();
    let mut b = Balance {
        work: 0.0,
        collisional: 0.0,
        sliding: 0.0,
        opening: 0.0,
        barostat: 0.0,
        stored: 0.0,
        reported_barostat: 0.0,
    };
    for _ in 0..steps {
        let (v0, p) = (sim.domain().volume(), sim.pressure_yy());
        sim.step().unwrap();
        let v = sim.domain().volume();
        let c = sim.contacts();
        // Power of the Lees-Edwards boundary: sigma_xy gamma_dot V.
        b.work += sim.stress()[0][1] * sim.domain().shear_rate * v * dt;
        b.collisional += c.collisional_power * dt;
        b.sliding += c.sliding_power * dt;
        b.opening += sim.law().released_energy(c) + c.spring_power * dt;
        b.barostat += p * (v - v0);
        b.reported_barostat += sim.box_work();
    }
    b.stored = energy(&sim) - e0;
    assert!((b.reported_barostat - b.barostat).abs() <= 1e-9 * b.barostat.abs());
    let r = b.residual();
    println!(
        "{}: work {:.5e} collisional {:.5e} sliding {:.5e} opening {:.5e} barostat {:.5e} dE {:.5e}: residual {:.2e} of the work",
        toml.replace('\n', " "),
        b.work, b.collisional, b.sliding, b.opening, b.barostat, b.stored, r / b.work
    );
    b
}

#[test]
fn shear_work_equals_dissipation() {
    let b = balance("[particles]\ncount = 300\n", 40_000);
    assert!(
        b.residual().abs() < 5e-3 * b.work,
        "residual {:.3e} of work {:.3e}",
        b.residual(),
        b.work
    );
    // Both dissipation channels are active at mu_p = 0.4, I = 0.1.
    assert!(b.sliding > 0.05 * b.work && b.collisional > 0.05 * b.work);
}

/// At mu_p = 10 a contact that opens still holds a tangential spring of up
/// to mu_p times its (tensile, damping) normal force: its energy, discarded
/// with the contact, is several percent of the work, the term the balance
/// missed before it was counted. Clipping the tensile force caps the spring
/// to zero before the contact opens (the energy then goes through the
/// Coulomb truncation, as sliding).
#[test]
fn the_balance_closes_at_high_friction_with_the_opening_contacts() {
    for alpha in [1.0, 2.0] {
        let kept = balance(
            &format!(
                "[particles]\ncount = 300\naspect_ratio = {alpha}\n[contact]\nfriction = 10.0\n"
            ),
            30_000,
        );
        assert!(
            kept.residual().abs() < 5e-3 * kept.work,
            "alpha {alpha}: residual {:.3e} of work {:.3e}",
            kept.residual(),
            kept.work
        );
        assert!(
            kept.opening > 0.01 * kept.work,
            "alpha {alpha}: the opening contacts carry {:.3e} of {:.3e}",
            kept.opening,
            kept.work
        );
        let clipped = balance(
            &format!(
                "[particles]\ncount = 300\naspect_ratio = {alpha}\n[contact]\nfriction = 10.0\nclip_tensile = true\n"
            ),
            30_000,
        );
        assert!(
            clipped.residual().abs() < 5e-3 * clipped.work,
            "alpha {alpha} clipped: residual {:.3e} of work {:.3e}",
            clipped.residual(),
            clipped.work
        );
        assert!(clipped.opening < 1e-3 * clipped.work);
    }
}

/// Hertz-Mindlin: the same terms, with its tangential dashpot in the
/// collisional term while sticking, and in the opening term the energy its
/// spring gains or loses as the stiffness follows the overlap (Mindlin's
/// spring is not conservative) and the energy a spring takes with it when
/// its contact opens. Measured: residual -0.53 % (spheres) and -0.16 %
/// (alpha 2) at mu_p = 0.4, -0.85 % at mu_p = 10 (spheres): the
/// integration error, a little larger than the linear law's (the
/// stiffness changes within a step).
#[test]
fn the_balance_closes_with_hertz_mindlin() {
    for (alpha, mu, tolerance) in [(1.0, 0.4, 1e-2), (2.0, 0.4, 1e-2), (1.0, 10.0, 2e-2)] {
        let b = balance(
            &format!(
                "[particles]\ncount = 300\naspect_ratio = {alpha}\n[contact]\nlaw = \"hertz_mindlin\"\nfriction = {mu}\n"
            ),
            30_000,
        );
        assert!(
            b.residual().abs() < tolerance * b.work,
            "alpha {alpha}, mu_p {mu}: residual {:.3e} of work {:.3e}",
            b.residual(),
            b.work
        );
        // The stiffness term is not small: -16 % of the work for spheres,
        // -2 % for alpha = 2 (without it the spheres' balance missed 13 %).
        assert!(b.opening < -0.01 * b.work, "opening term {:.3e}", b.opening);
        assert!(b.sliding > 0.02 * b.work && b.collisional > 0.02 * b.work);
    }
}
