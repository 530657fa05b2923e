//! The Hertz-Mindlin law (`contact.law = "hertz_mindlin"`): a binary
//! collision gives the restitution of the law's own equation of motion,
//! the same at every impact speed and phase of the onset; an elastic
//! collision keeps the energy; a driven contact sticks with Mindlin's
//! stiffness and slides at the Coulomb limit, with every joule accounted.

use crate::common::{binary_pair, driven, free_simulation, total_energy};
use glam::DVec3;
use rodflow::contact::{ContactLaw, HertzMindlin};
use std::f64::consts::PI;

/// E = 100, nu = 0.3; the time scale of the force 1e-3 between unit spheres.
fn law(e: f64, mu: f64, xt: f64) -> HertzMindlin {
    HertzMindlin::new(100.0, 0.3, e, mu, xt, false, 1.0, 1e-3)
}

/// Collide two unit spheres head on at relative speed `2 speed`, the
/// onset `gap` away; the ratio of the normal velocities after and before,
/// and the largest relative drift of the total energy while touching
/// (measured against the kinetic energy before).
fn collide(law: HertzMindlin, speed: f64, gap: f64) -> (f64, f64) {
    let mut sim = free_simulation(binary_pair(1.0, DVec3::Z, gap, speed), law, 50.0);
    let v_before = (sim.particles().vel()[0] - sim.particles().vel()[1]).x;
    let e0 = total_energy(&sim);
    let mut touched = false;
    let mut drift: f64 = 0.0;
    for _ in 0..2_000_000 {
        sim.step().unwrap();
        let touching = sim.contacts().contacts > 0;
        drift = drift.max((total_energy(&sim) - e0).abs() / e0);
        if touched && !touching {
            let v_after = (sim.particles().vel()[0] - sim.particles().vel()[1]).x;
            return (-v_after / v_before, drift);
        }
        touched |= touching;
    }
    panic!("the spheres never separated");
}

/// The restitution of `m x'' = -c1 x^(3/2) - c2 x^(1/4) x'` (the law's
/// head-on equation for unit spheres, R* = 1/4, m_eff = m/2), integrated
/// with a fine Runge-Kutta step: what the law means, independently of the
/// code's integrator.
fn restitution_of_the_equation(law: &HertzMindlin, m: f64) -> f64 {
    let m_eff = 0.5 * m;
    let secant = |x: f64| 4.0 / 3.0 * law.normal_modulus * (0.25 * x).sqrt();
    let accel = |x: f64, v: f64| {
        // x: overlap, v: its rate (positive approaching).
        let k = secant(x.max(0.0));
        let b = law.damping_factor * (m_eff * k).sqrt();
        (-k * x - b * v) / m_eff
    };
    let v0 = 1e-2;
    let (mut x, mut v) = (0.0, v0);
    // A step far below the collision time (~ the reference's t_c).
    let dt = law.collision_time(m_eff) / 20_000.0;
    while x >= 0.0 {
        let (k1x, k1v) = (v, accel(x, v));
        let (k2x, k2v) = (
            v + 0.5 * dt * k1v,
            accel(x + 0.5 * dt * k1x, v + 0.5 * dt * k1v),
        );
        let (k3x, k3v) = (
            v + 0.5 * dt * k2v,
            accel(x + 0.5 * dt * k2x, v + 0.5 * dt * k2v),
        );
        let (k4x, k4v) = (v + dt * k3v, accel(x + dt * k3x, v + dt * k3v));
        x += dt / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x);
        v += dt / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
    }
    -v / v0
}

#[test]
fn head_on_restitution_is_the_equations_at_every_speed_and_phase() {
    let m = PI / 6.0;
    for e in [0.5, 0.8] {
        let l = law(e, 0.4, 1.0);
        let expected = restitution_of_the_equation(&l, m);
        // Tsuji's damping gives close to, not exactly, the nominal e.
        assert!(
            (expected / e - 1.0).abs() < 0.1,
            "e = {e}: the equation gives {expected}"
        );
        // Relative speeds 4e-3 and 1e-2, about and above the shear's
        // gamma_dot d at I = 0.1 (3e-3): the collision is resolved by 40-50
        // steps (a faster impact is stiffer, and has fewer).
        for speed in [2e-3, 5e-3] {
            for k in 0..10 {
                let gap = 0.05 + 0.0001 * k as f64;
                let (measured, _) = collide(l, speed, gap);
                // Measured: within -0.29 % to +0.39 % of the equation's.
                assert!(
                    (measured / expected - 1.0).abs() < 7.5e-3,
                    "e = {e}, speed {speed}, gap {gap}: measured {measured}, the equation {expected}"
                );
            }
        }
    }
}

#[test]
fn elastic_collision_keeps_the_energy() {
    for speed in [2e-3, 5e-3] {
        let (measured, drift) = collide(law(1.0, 0.4, 1.0), speed, 0.05);
        assert!(
            (measured - 1.0).abs() < 1e-3,
            "speed {speed}: measured {measured}"
        );
        // Kinetic plus the Hertz energy (2/5) F delta, through the contact.
        assert!(drift < 2e-3, "speed {speed}: energy drift {drift}");
    }
}

#[test]
fn stick_with_mindlin_stiffness_then_slide_at_the_coulomb_limit() {
    let (mu, overlap, dt, v): (f64, f64, f64, f64) = (0.4, 1e-3, 0.04, 2e-3);
    // No tangential dashpot: the force is the spring's alone.
    let l = law(0.5, mu, 0.0);
    let a = (0.25 * overlap).sqrt();
    let fn_el = 4.0 / 3.0 * l.normal_modulus * a * overlap;
    let kt = 8.0 * l.shear_modulus * a;
    let cap = mu * fn_el;
    let slip = DVec3::new(v, 0.0, 0.0);
    let mut input = driven(overlap, slip);
    let mut s = DVec3::ZERO;
    let (mut work, mut dissipated) = (0.0, 0.0);
    let mut slid = false;
    for step in 1..=400 {
        let before = kt * s;
        let out = l.evaluate(&input, &mut s, dt);
        // The kernel hands the law its stiffness back (`Pair::prepaid`).
        input.prepaid = out.prepay_next;
        assert_eq!(
            out.spring_power, 0.0,
            "a constant overlap makes no spring energy"
        );
        assert!((out.normal_force / fn_el - 1.0).abs() < 1e-14);
        let ft = out.force - out.normal_force * DVec3::Y;
        work += -0.5 * (before + ft).dot(slip) * dt;
        dissipated += out.sliding_power * dt;
        let stored = 0.5 * kt * s.length_squared();
        assert!(
            (work - stored - dissipated).abs() < 1e-12 * cap * v * dt * step as f64 + 1e-20,
            "energy bookkeeping at step {step}"
        );
        let elastic = kt * v * dt * step as f64;
        if elastic <= cap * (1.0 - 1e-12) {
            assert!(!out.sliding, "step {step}: slides below the limit");
            assert!(
                (ft.x + elastic).abs() < 1e-12 * cap,
                "step {step}: F_t = -k_t x slip"
            );
        } else if elastic > cap * (1.0 + 1e-12) {
            assert!(out.sliding, "step {step}: sticks above the limit");
            assert!(
                (ft.length() / cap - 1.0).abs() < 1e-12,
                "|F_t| = mu_p |F_n|"
            );
            slid = true;
        }
    }
    assert!(slid);
}

#[test]
fn without_friction_the_tangential_terms_are_zero() {
    let l = law(0.5, 0.0, 1.0);
    let mut s = DVec3::ZERO;
    let mut input = driven(1e-3, DVec3::new(0.2, 0.0, 0.1));
    for _ in 0..3 {
        let out = l.evaluate(&input, &mut s, 0.04);
        input.prepaid = out.prepay_next;
        assert_eq!(out.force.x, 0.0);
        assert_eq!(out.force.z, 0.0);
        assert_eq!(s, DVec3::ZERO, "no spring without friction");
        assert_eq!(
            (out.sliding_power, out.spring_power, out.collisional_power),
            (0.0, 0.0, 0.0)
        );
    }
}

#[test]
fn the_tangential_dashpot_is_inside_the_cap() {
    // With x_t = 1 the whole tangential force, spring and dashpot, is
    // capped; sliding books all of its work, -F_t . v_t, and steady sliding
    // dissipates mu_p |F_n| |v_t| however large the dashpot's force.
    let l = law(0.5, 0.1, 1.0);
    let mut s = DVec3::ZERO;
    let slip = DVec3::new(0.2, 0.0, 0.0);
    let mut input = driven(1e-3, slip);
    for step in 0..5 {
        let out = l.evaluate(&input, &mut s, 0.04);
        input.prepaid = out.prepay_next;
        let ft = out.force - out.normal_force * DVec3::Y;
        assert!(out.sliding);
        assert!((ft.length() / (0.1 * out.normal_force) - 1.0).abs() < 1e-12);
        assert_eq!(out.collisional_power, 0.0);
        if step > 0 {
            let steady = 0.1 * out.normal_force * slip.length();
            assert!(
                (out.sliding_power / steady - 1.0).abs() < 1e-9,
                "step {step}"
            );
        }
    }
}
