//! A driven contact: fixed overlap, constant tangential slip velocity.
//! It sticks (F_t = k_t x slip) until |F_t| = mu_p |F_n|, then slides at
//! exactly that force; the sliding power is mu_p |F_n| |v_t|, zero while
//! sticking, and the work put into the contact equals the stored spring
//! energy plus the dissipated sliding work at every step.

use crate::common::driven;
use glam::DVec3;
use rodflow::contact::{ContactLaw, LinearSpringDashpot};

#[test]
fn stick_then_slide_at_the_coulomb_limit() {
    let (k, mu, overlap, dt, v) = (1.0, 0.4, 1e-3, 0.04, 2e-3);
    let law = LinearSpringDashpot::new(k, 0.5, mu, false);
    let slip = DVec3::new(v, 0.0, 0.0);
    let input = driven(overlap, slip);
    let cap = mu * k * overlap;
    let mut spring = DVec3::ZERO;
    let (mut work, mut dissipated) = (0.0, 0.0);
    let mut slid_at = None;
    for step in 1..=200 {
        let before = spring;
        let out = law.evaluate(&input, &mut spring, dt);
        assert_eq!(
            out.normal_force,
            k * overlap,
            "no normal velocity, no damping"
        );
        // Work done on the spring by the driver (midpoint force x displacement).
        work += -0.5 * (before + spring).dot(slip) * dt;
        dissipated += out.sliding_power * dt;
        let stored = spring.length_squared() / (2.0 * k);
        assert!(
            (work - stored - dissipated).abs() < 1e-18,
            "energy bookkeeping at step {step}"
        );
        let elastic = k * v * dt * step as f64;
        if elastic <= cap {
            assert!(!out.sliding, "step {step}: slides below the limit");
            assert!(
                (spring.x + elastic).abs() < 1e-15,
                "step {step}: F_t = -k x slip"
            );
            assert_eq!(out.sliding_power, 0.0);
        } else {
            assert!(out.sliding, "step {step}: sticks above the limit");
            assert!((spring.length() - cap).abs() < 1e-15, "|F_t| = mu_p |F_n|");
            if slid_at.is_some() {
                assert!(
                    (out.sliding_power - cap * v).abs() < 1e-15,
                    "steady sliding power"
                );
            }
            slid_at.get_or_insert(step);
        }
    }
    assert!(slid_at.is_some());
}

#[test]
fn frictionless_contact_has_no_tangential_force() {
    let law = LinearSpringDashpot::new(1.0, 0.5, 0.0, false);
    let mut spring = DVec3::ZERO;
    let slip = DVec3::new(1e-2, 0.0, 0.0);
    let input = driven(1e-3, slip);
    let out = law.evaluate(&input, &mut spring, 0.04);
    assert_eq!(out.force.x, 0.0);
    assert_eq!(spring, DVec3::ZERO);
}
