//! The neighbour search under Lees-Edwards shear and pressure control finds
//! exactly the contacts an all-pairs search finds, at every step, including
//! long rods (alpha 5 and 10) in a box only a few rod lengths wide.

use rodflow::geometry::closest_points;
use rodflow::{prepare, Config, Simulation};
use std::collections::BTreeSet;

fn all_pairs_contacts(sim: &Simulation) -> BTreeSet<(u32, u32)> {
    let p = sim.particles();
    let mut out = BTreeSet::new();
    for i in 0..p.len() {
        for j in i + 1..p.len() {
            let (dr, _) = sim.domain().minimum_image(p.pos()[i] - p.pos()[j]);
            let cp = closest_points(
                dr,
                p.axis()[i],
                p.half_length()[i],
                p.axis()[j],
                p.half_length()[j],
            );
            let d = cp.separation(dr, p.axis()[i], p.axis()[j]).length();
            if d < p.radius()[i] + p.radius()[j] {
                out.insert((p.id()[i].min(p.id()[j]), p.id()[i].max(p.id()[j])));
            }
        }
    }
    out
}

fn listed_contacts(sim: &Simulation) -> BTreeSet<(u32, u32)> {
    let p = sim.particles();
    sim.neighbours()
        .pairs()
        .iter()
        .filter(|c| c.touching())
        .map(|c| {
            let (a, b) = (p.id()[c.i as usize], p.id()[c.j as usize]);
            (a.min(b), a.max(b))
        })
        .collect()
}

fn check(toml: &str, steps: usize) {
    let cfg = Config::from_toml(toml).unwrap();
    let (mut sim, _) = prepare::compressed_packing(&cfg, |_| {}).unwrap();
    prepare::start_shear(&mut sim, &cfg);
    let (builds0, ly0) = (sim.neighbours().builds(), sim.domain().ly);
    let mut crossings = 0;
    let mut skins = BTreeSet::new();
    for step in 0..steps {
        sim.step().unwrap();
        skins.insert(sim.neighbours().skin().to_bits());
        let listed = listed_contacts(&sim);
        let all = all_pairs_contacts(&sim);
        assert_eq!(
            listed, all,
            "step {step}: neighbour list and all-pairs search disagree"
        );
        // Count contacts across the sheared boundary.
        crossings += sim
            .neighbours()
            .pairs()
            .iter()
            .filter(|c| c.touching())
            .filter(|c| {
                let dy =
                    sim.particles().pos()[c.i as usize].y - sim.particles().pos()[c.j as usize].y;
                dy.abs() > 0.5 * sim.domain().ly
            })
            .count();
    }
    assert!(
        sim.neighbours().builds() > builds0 + 3,
        "the list must have been rebuilt during the test"
    );
    assert!(
        crossings > 0,
        "some contacts must cross the Lees-Edwards boundary"
    );
    assert_ne!(sim.domain().ly, ly0, "the barostat must have moved L_y");
    assert_eq!(sim.neighbours().lost_contacts(), 0);
    // The adaptive skin (the default) changed along the way.
    assert!(skins.len() > 1, "the skin did not adapt: {skins:?}");
}

#[test]
fn rods_at_high_shear_rate() {
    check(
        "[particles]\ncount = 200\naspect_ratio = 2.0\n[shear]\ninertial_number = 0.5\n",
        3000,
    );
}

#[test]
fn long_rods_in_a_narrow_box() {
    // alpha = 5 in a box about 2.2 rod lengths wide.
    check(
        "[particles]\ncount = 320\naspect_ratio = 5.0\n[shear]\ninertial_number = 0.3\n[box]\nlx_over_ly = 1.0\n",
        1500,
    );
}

#[test]
fn rods_ten_diameters_long() {
    // alpha = 10 near the smallest count its box allows (1114), where the
    // adaptive skin may grow to 0.67 d and is kept below what the box allows.
    check(
        "[particles]\ncount = 1150\naspect_ratio = 10.0\n[shear]\ninertial_number = 0.3\n",
        400,
    );
}

#[test]
fn spheres() {
    check(
        "[particles]\ncount = 200\naspect_ratio = 1.0\n[shear]\ninertial_number = 0.5\n",
        3000,
    );
}

/// A particle crossing the sheared boundary keeps its distance to a
/// neighbour on the other side continuous: it is wrapped with the offset
/// of the new time, not of the old one.
#[test]
fn crossing_the_boundary_is_continuous() {
    use glam::{DQuat, DVec3};
    use rodflow::contact::LinearSpringDashpot;
    use rodflow::domain::{BoxControl, LeesEdwardsBox};
    use rodflow::particles::{Particles, Spherocylinder};
    let (ly, gd) = (20.0, 0.05);
    let shape = Spherocylinder::new(1.0, 1.0, 1.0);
    let mut p = Particles::default();
    // A just below the top, moving up through it; B 2 d away across it.
    p.push(
        &shape,
        DVec3::new(5.0, 0.5 * ly - 0.01, 5.0),
        DQuat::IDENTITY,
    );
    p.push(
        &shape,
        DVec3::new(5.0, -0.5 * ly + 2.0, 5.0),
        DQuat::IDENTITY,
    );
    for i in 0..2 {
        let v = DVec3::new(gd * p.pos()[i].y, 0.0, 0.0);
        p.set_velocity(i, v);
    }
    let v0 = p.vel()[0] + DVec3::new(0.0, 0.01, 0.0);
    p.set_velocity(0, v0);
    let domain = LeesEdwardsBox::new(20.0, ly, 20.0, gd);
    let baro = BoxControl::Fixed;
    let law = LinearSpringDashpot::new(1.0, 0.5, 0.4, false);
    let dt = 0.05;
    let mut sim = Simulation::new(p, domain, law, baro, 0.2, dt).unwrap();
    let gap = |s: &Simulation| {
        s.domain()
            .minimum_image(s.particles().pos()[0] - s.particles().pos()[1])
            .0
    };
    let mut last = gap(&sim);
    // Constant velocities: the relative x velocity is gamma_dot dy(0).
    let dy0 = last.y;
    for _ in 0..100 {
        sim.step().unwrap();
        let now = gap(&sim);
        let expect = DVec3::new(gd * dy0 * dt, 0.01 * dt, 0.0);
        assert!(
            (now - last - expect).length() < 1e-9,
            "jump {:?}",
            now - last - expect
        );
        last = now;
    }
    assert!(
        sim.particles().pos()[0].y < 0.0,
        "particle 0 must have crossed the boundary"
    );
}
