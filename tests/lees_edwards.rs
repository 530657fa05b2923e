//! The neighbour search under Lees-Edwards shear and pressure control finds
//! exactly the contacts an all-pairs search finds, at every step, including
//! long rods in a box only a few rod lengths wide.

use rodflow::geometry::closest_points;
use rodflow::{prepare, Config, Simulation};
use std::collections::BTreeSet;

fn all_pairs_contacts(sim: &Simulation) -> BTreeSet<(u32, u32)> {
    let p = &sim.particles;
    let mut out = BTreeSet::new();
    for i in 0..p.len() {
        for j in i + 1..p.len() {
            let (dr, _) = sim.domain.minimum_image(p.pos[i] - p.pos[j]);
            let cp = closest_points(dr, p.axis[i], p.half_length[i], p.axis[j], p.half_length[j]);
            let d = cp.separation(dr, p.axis[i], p.axis[j]).length();
            if d < p.radius[i] + p.radius[j] {
                out.insert((p.id[i].min(p.id[j]), p.id[i].max(p.id[j])));
            }
        }
    }
    out
}

fn listed_contacts(sim: &Simulation) -> BTreeSet<(u32, u32)> {
    let p = &sim.particles;
    sim.neighbours
        .pairs
        .iter()
        .filter(|c| c.touching())
        .map(|c| {
            let (a, b) = (p.id[c.i as usize], p.id[c.j as usize]);
            (a.min(b), a.max(b))
        })
        .collect()
}

fn check(toml: &str, steps: usize) {
    let cfg = Config::from_toml(toml).unwrap();
    let (mut sim, _) = prepare::compressed_packing(&cfg, |_| {}).unwrap();
    prepare::start_shear(&mut sim, &cfg);
    let (builds0, ly0) = (sim.neighbours.builds, sim.domain.ly);
    let mut crossings = 0;
    for step in 0..steps {
        sim.step().unwrap();
        let listed = listed_contacts(&sim);
        let all = all_pairs_contacts(&sim);
        assert_eq!(
            listed, all,
            "step {step}: neighbour list and all-pairs search disagree"
        );
        // Count contacts across the sheared boundary.
        crossings += sim
            .neighbours
            .pairs
            .iter()
            .filter(|c| c.touching())
            .filter(|c| {
                let dy = sim.particles.pos[c.i as usize].y - sim.particles.pos[c.j as usize].y;
                dy.abs() > 0.5 * sim.domain.ly
            })
            .count();
    }
    assert!(
        sim.neighbours.builds > builds0 + 3,
        "the list must have been rebuilt during the test"
    );
    assert!(
        crossings > 0,
        "some contacts must cross the Lees-Edwards boundary"
    );
    assert_ne!(sim.domain.ly, ly0, "the barostat must have moved L_y");
    assert_eq!(sim.neighbours.lost_contacts, 0);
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
        "[particles]\ncount = 300\naspect_ratio = 5.0\n[shear]\ninertial_number = 0.3\n[box]\nlx_over_ly = 1.0\n",
        1500,
    );
}

#[test]
fn spheres() {
    check(
        "[particles]\ncount = 200\naspect_ratio = 1.0\n[shear]\ninertial_number = 0.5\n",
        3000,
    );
}
