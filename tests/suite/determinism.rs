//! The same configuration and seed give byte-identical results with 1, 2,
//! 3 and 4 threads (fixed-order reductions, no atomics; one thread takes the
//! serial scatter path of the force kernel, more threads the gather), for
//! rods and for spheres.

use rodflow::contact::Measure;
use rodflow::runner::{run, Silent};
use rodflow::Config;

#[test]
fn one_to_four_threads_give_identical_timeseries() {
    for alpha in [2.0, 1.0] {
        same_for_all_threads(alpha);
    }
}

fn same_for_all_threads(alpha: f64) {
    let dir = tempfile::tempdir().unwrap();
    let mut outputs = Vec::new();
    for threads in [1, 2, 3, 4] {
        let cfg = Config::from_toml(&format!(
            "[particles]\ncount = 300\naspect_ratio = {alpha}\n[run]\nstrain = 0.5\nthreads = {threads}\n[output]\nsample_strain = 0.02\n"
        ))
        .unwrap();
        let out = dir.path().join(format!("t{threads}"));
        let outcome = run(&cfg, &out, &mut Silent).unwrap();
        let ts = std::fs::read(out.join("timeseries.csv")).unwrap();
        outputs.push((ts, outcome.simulation));
    }
    for b in &outputs[1..] {
        compare(&outputs[0], b);
    }
}

fn compare(a: &(Vec<u8>, rodflow::Simulation), b: &(Vec<u8>, rodflow::Simulation)) {
    assert!(a.0.len() > 1000);
    assert!(a.0 == b.0, "timeseries.csv differs between 1 and 2 threads");
    assert!(
        a.1.particles().pos() == b.1.particles().pos(),
        "final positions differ"
    );
    assert!(
        a.1.particles().orient() == b.1.particles().orient(),
        "final orientations differ"
    );
    assert!(
        a.1.neighbours().pairs() == b.1.neighbours().pairs(),
        "contact histories differ"
    );
}

/// The force loop's parallel path (ranges of the pair list, owned
/// particles summed in place, the others gathered) gives the bits of the
/// serial path for 2, 3 and 4 threads, for rods and spheres.
#[test]
fn parallel_force_paths_match_the_serial_one() {
    for alpha in [2.0, 1.0] {
        let sim = sheared_packing(alpha, 400, 200);
        // Long enough for rebuilds and a spatial re-sorting.
        let run = |threads| steps_of_a_copy(&sim, threads, 3000, |_| {});
        let serial = run(1);
        let builds = serial.neighbours().builds() - sim.neighbours().builds();
        assert!(builds >= 10, "{builds} rebuilds");
        for threads in [2, 3, 4] {
            let what = format!("alpha {alpha}, {threads} threads");
            assert_same_state(&run(threads), &serial, &what);
        }
    }
}

/// Fetching the pairs' data ahead (prefetch hints, on by default only in
/// systems larger than the caches) changes no bit, on the serial and the
/// parallel force path, for rods and spheres.
#[test]
fn fetching_ahead_changes_nothing() {
    for alpha in [2.0, 1.0] {
        let sim = sheared_packing(alpha, 300, 0);
        let run = |threads, from| {
            steps_of_a_copy(&sim, threads, 1000, |s| s.set_fetch_ahead_from(Some(from)))
        };
        for threads in [1, 2] {
            let (plain, ahead) = (run(threads, usize::MAX), run(threads, 0));
            let what = format!("alpha {alpha}, {threads} threads");
            assert!(plain.neighbours().builds() > sim.neighbours().builds() + 3);
            assert_same_state(&ahead, &plain, &what);
        }
    }
}

/// Steps that measure only what the step needs (`Measure::Minimal`) move
/// the grains exactly as fully measured ones, and what they do sum (the
/// diagonals of the virial and kinetic tensor, the contact count, the
/// largest overlap) has the full steps' bits; the rest is not summed.
#[test]
fn minimal_measurement_moves_the_grains_the_same() {
    for alpha in [2.0, 1.0] {
        let sim = sheared_packing(alpha, 300, 0);
        let (mut full, mut lean) = (sim.clone(), sim);
        for k in 0..1500 {
            full.step_measured(Measure::Full).unwrap();
            let measured = k % 7 == 0;
            lean.step_measured(if measured {
                Measure::Full
            } else {
                Measure::Minimal
            })
            .unwrap();
            let (f, l) = (full.contacts(), lean.contacts());
            if measured {
                assert_eq!(f, l, "step {k}: full sums");
                // What observers read: the details of the touching pairs.
                let touching = |s: &rodflow::Simulation| {
                    let list = s.neighbours();
                    list.pairs()
                        .iter()
                        .zip(list.details())
                        .filter(|(p, _)| p.touching())
                        .map(|(p, d)| (*p, *d))
                        .collect::<Vec<_>>()
                };
                assert!(touching(&full) == touching(&lean), "step {k}: details");
                assert_eq!(full.rotational_energy(), lean.rotational_energy());
                continue;
            }
            for a in 0..3 {
                assert_eq!(f.virial[a][a], l.virial[a][a], "step {k}");
                assert_eq!(full.kinetic()[a][a], lean.kinetic()[a][a], "step {k}");
            }
            assert_eq!(l.virial[0][1], 0.0, "off-diagonal virial is not summed");
            assert_eq!(l.collisional_power, 0.0);
            assert!(f.collisional_power > 0.0);
            assert_eq!((f.contacts, f.max_overlap), (l.contacts, l.max_overlap));
        }
        assert!(
            full.particles() == lean.particles(),
            "alpha {alpha}: particles differ"
        );
        assert!(
            full.neighbours().pairs() == lean.neighbours().pairs(),
            "alpha {alpha}: pairs differ"
        );
        assert_eq!(full.domain(), lean.domain());
    }
}

/// A compressed packing of `count` grains of aspect ratio `alpha`, sheared
/// for `warm` steps (`I = 0.2`).
fn sheared_packing(alpha: f64, count: usize, warm: usize) -> rodflow::Simulation {
    let cfg = Config::from_toml(&format!(
        "[particles]\ncount = {count}\naspect_ratio = {alpha}\n[shear]\ninertial_number = 0.2\n"
    ))
    .unwrap();
    let (mut sim, _) = rodflow::prepare::compressed_packing(&cfg, |_| {}).unwrap();
    rodflow::prepare::start_shear(&mut sim, &cfg);
    for _ in 0..warm {
        sim.step().unwrap();
    }
    sim
}

/// `steps` steps of a copy of `sim` on a pool of `threads` threads, the
/// force loop split over them whatever its length, after `setup`.
fn steps_of_a_copy(
    sim: &rodflow::Simulation,
    threads: usize,
    steps: usize,
    setup: impl Fn(&mut rodflow::Simulation),
) -> rodflow::Simulation {
    let mut s = sim.clone();
    s.set_min_chunks_per_thread(Some(0));
    setup(&mut s);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        for _ in 0..steps {
            s.step().unwrap();
        }
    });
    s
}

/// The same bits in every particle array, pair record and contact sum.
fn assert_same_state(a: &rodflow::Simulation, b: &rodflow::Simulation, what: &str) {
    let (pa, pb) = (a.particles(), b.particles());
    assert!(pa.pos() == pb.pos(), "positions, {what}");
    assert!(pa.force() == pb.force(), "forces, {what}");
    assert!(pa.torque() == pb.torque(), "torques, {what}");
    assert!(pa.orient() == pb.orient(), "orientations, {what}");
    let (la, lb) = (a.neighbours(), b.neighbours());
    assert!(la.pairs() == lb.pairs(), "pairs, {what}");
    assert!(la.details() == lb.details(), "pair details, {what}");
    assert!(a.contacts() == b.contacts(), "contact sums, {what}");
}
