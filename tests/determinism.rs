//! The same configuration and seed give byte-identical results with 1, 2
//! and 3 threads (fixed-order reductions, no atomics; one thread takes the
//! serial scatter path of the force kernel, more threads the gather), for
//! rods and for spheres.

use rodflow::runner::{run, Silent};
use rodflow::Config;

#[test]
fn one_two_and_three_threads_give_identical_timeseries() {
    for alpha in [2.0, 1.0] {
        same_for_all_threads(alpha);
    }
}

fn same_for_all_threads(alpha: f64) {
    let dir = tempfile::tempdir().unwrap();
    let mut outputs = Vec::new();
    for threads in [1, 2, 3] {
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
        a.1.particles.pos == b.1.particles.pos,
        "final positions differ"
    );
    assert!(
        a.1.particles.orient == b.1.particles.orient,
        "final orientations differ"
    );
    assert!(
        a.1.neighbours.pairs == b.1.neighbours.pairs,
        "contact histories differ"
    );
}
