//! The same configuration and seed give byte-identical results with 1 and
//! 2 threads (fixed-order reductions, no atomics).

use rodflow::runner::{run, Silent};
use rodflow::Config;

#[test]
fn one_and_two_threads_give_identical_timeseries() {
    let dir = tempfile::tempdir().unwrap();
    let mut outputs = Vec::new();
    for threads in [1, 2] {
        let cfg = Config::from_toml(&format!(
            "[particles]\ncount = 300\n[run]\nstrain = 0.5\nthreads = {threads}\n[output]\nsample_strain = 0.02\n"
        ))
        .unwrap();
        let out = dir.path().join(format!("t{threads}"));
        let outcome = run(&cfg, &out, &mut Silent).unwrap();
        let ts = std::fs::read(out.join("timeseries.csv")).unwrap();
        outputs.push((ts, outcome.simulation));
    }
    let (a, b) = (&outputs[0], &outputs[1]);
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
