//! Binary collisions give the configured coefficient of restitution, at
//! the default time step `t_c / 50` and any phase of the contact onset
//! relative to the time step.

use crate::common;

use common::{binary_pair, free_simulation};
use glam::DVec3;
use rodflow::contact::LinearSpringDashpot;

/// Run until the particles separate; return the ratio of the normal
/// velocities after and before, and the largest angular velocity seen.
fn collide(alpha: f64, axis: DVec3, e: f64, gap: f64) -> (f64, f64) {
    let law = LinearSpringDashpot::new(1.0, e, 0.4, false);
    let speed = 1e-2;
    let mut sim = free_simulation(binary_pair(alpha, axis, gap, speed), law, 50.0);
    let v_before = (sim.particles().vel()[0] - sim.particles().vel()[1]).x;
    let mut touched = false;
    let mut max_w: f64 = 0.0;
    for _ in 0..100_000 {
        sim.step().unwrap();
        let touching = sim.contacts().contacts > 0;
        max_w = max_w
            .max(sim.particles().omega()[0].length())
            .max(sim.particles().omega()[1].length());
        if touched && !touching {
            let v_after = (sim.particles().vel()[0] - sim.particles().vel()[1]).x;
            return (-v_after / v_before, max_w);
        }
        touched |= touching;
    }
    panic!("the particles never separated");
}

/// Gaps that put the contact onset at ten different phases of the step.
fn gaps() -> impl Iterator<Item = f64> {
    (0..10).map(|k| 0.05 + 0.0001 * k as f64)
}

#[test]
fn head_on_spheres_restitution() {
    for e in [0.5, 0.3, 0.8, 0.95] {
        for gap in gaps() {
            let (measured, w) = collide(1.0, DVec3::Z, e, gap);
            assert!(
                (measured / e - 1.0).abs() < 5e-3,
                "e = {e}, gap {gap}: measured {measured}"
            );
            assert_eq!(w, 0.0);
        }
    }
}

#[test]
fn broadside_rods_restitution_without_rotation() {
    for alpha in [2.0, 3.0, 5.0] {
        for axis in [DVec3::Z, DVec3::Y] {
            for gap in gaps() {
                let (measured, w) = collide(alpha, axis, 0.5, gap);
                assert!(
                    (measured / 0.5 - 1.0).abs() < 5e-3,
                    "alpha = {alpha}, gap {gap}: measured {measured}"
                );
                assert!(w < 1e-12, "alpha = {alpha}: rotation excited, |w| = {w}");
            }
        }
    }
}

#[test]
fn elastic_collision_conserves_energy() {
    for gap in gaps() {
        let (measured, _) = collide(2.0, DVec3::Z, 1.0, gap);
        assert!((measured - 1.0).abs() < 1e-3, "measured {measured}");
    }
}
