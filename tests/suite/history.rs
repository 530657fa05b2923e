//! The tangential contact history is keyed by particle identity: it
//! survives neighbour-list rebuilds and a re-sorting of the particle arrays.

use rodflow::{prepare, Config, Simulation};

fn sheared() -> Simulation {
    let cfg = Config::from_toml("[particles]\ncount = 200\n").unwrap();
    let (mut sim, _) = prepare::compressed_packing(&cfg, |_| {}).unwrap();
    prepare::start_shear(&mut sim, &cfg);
    for _ in 0..2000 {
        sim.step().unwrap();
    }
    sim
}

#[test]
fn reordering_particles_keeps_springs_and_dynamics() {
    let mut a = sheared();
    let n = a.particles().len();
    let springs = |s: &Simulation| {
        let mut v: Vec<(u64, [f64; 3])> = s
            .neighbours()
            .pairs()
            .iter()
            .zip(s.neighbours().details())
            .filter(|(p, _)| p.touching())
            .map(|(p, d)| (d.key, p.spring.to_array()))
            .collect();
        v.sort_by_key(|x| x.0);
        v
    };
    let mut b = a.clone();
    // Reverse, then interleave: a thorough shuffle.
    let order: Vec<usize> = (0..n)
        .map(|k| if k % 2 == 0 { n - 1 - k / 2 } else { k / 2 })
        .collect();
    b.reorder(&order).unwrap();
    assert_eq!(springs(&a), springs(&b));
    assert!(
        springs(&a).iter().any(|(_, s)| s != &[0.0; 3]),
        "some springs must be loaded"
    );
    a.rebuild_neighbours().unwrap();
    // Only the order of floating-point sums differs (pairs are listed in
    // particle-index order): rounding-level differences, which the chaotic
    // dynamics amplify by about e every 20 steps, so compare soon.
    for _ in 0..100 {
        a.step().unwrap();
        b.step().unwrap();
    }
    let by_id = |s: &Simulation| {
        let mut v = vec![glam::DVec3::ZERO; n];
        for k in 0..n {
            v[s.particles().id()[k] as usize] = s.particles().pos()[k];
        }
        v
    };
    let (pa, pb) = (by_id(&a), by_id(&b));
    let worst = pa
        .iter()
        .zip(&pb)
        .map(|(x, y)| (*x - *y).length())
        .fold(0.0, f64::max);
    assert!(worst < 1e-9, "positions differ by {worst}");
    assert_eq!(a.neighbours().lost_contacts(), 0);
    assert_eq!(b.neighbours().lost_contacts(), 0);
}
