//! Runs that stop on their error bar (`run.target_stderr`): past
//! `run.strain` they go on a block at a time until the standard error of
//! mu reaches the target, or stop at `run.max_strain`, and say why in
//! `summary.json`. The rule depends only on the rows, so a run killed
//! during its extension and resumed ends with the same bytes, and a
//! finished run resumed with a target goes on exactly as a run that had
//! it from the start.

use serde_json::Value;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const BIN: &str = env!("CARGO_BIN_EXE_rodflow");

const SETS: &[&str] = &[
    "particles.count=200",
    "shear.inertial_number=0.3",
    "run.strain=1.5",
    "output.block_strain=0.5",
    "checkpoint.every_steps=600",
    "checkpoint.wall_minutes=0",
];

fn rodflow(args: &[&str], sets: &[String]) -> Command {
    let mut c = Command::new(BIN);
    c.args(args).arg("--quiet");
    for s in sets {
        c.args(["--set", s]);
    }
    c.stdout(Stdio::null()).stderr(Stdio::piped());
    c
}

fn run(dir: &Path, extra: &[String]) -> String {
    let mut sets: Vec<String> = SETS.iter().map(|s| s.to_string()).collect();
    sets.extend_from_slice(extra);
    finish(rodflow(&["run", "--out", dir.to_str().unwrap()], &sets))
}

fn finish(mut c: Command) -> String {
    let out = c.output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(out.status.success(), "{stderr}");
    stderr
}

fn summary(dir: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap()
}

fn target(stderr: f64, max_strain: f64) -> Vec<String> {
    vec![
        format!("run.target_stderr={stderr}"),
        format!("run.max_strain={max_strain}"),
    ]
}

fn read(dir: &Path, file: &str) -> Vec<u8> {
    std::fs::read(dir.join(file)).unwrap()
}

#[test]
fn a_run_goes_on_until_its_error_bar_is_small_enough_and_says_why_it_stopped() {
    // Spheres: how the run goes on is the point here, not how long 200
    // rods take to align (which may exceed any max_strain this test can
    // afford; `an_extended_run_resumes_bit_for_bit` runs rods).
    let spheres = || vec!["particles.aspect_ratio=1.0".to_string()];
    let with = |extra: Vec<String>| [spheres(), extra].concat();
    let root = tempfile::tempdir().unwrap();
    let plain = root.path().join("plain");
    run(&plain, &spheres());
    let s = summary(&plain);
    assert_eq!(s["run"]["stopped"]["reason"], "strain");
    let e0 = s["mu"]["stderr"].as_f64().unwrap();
    assert!(e0 > 0.0);

    // A target below the error bar at run.strain: the run goes on.
    let goal = 0.6 * e0;
    let long = root.path().join("long");
    run(&long, &with(target(goal, 12.0)));
    let s = summary(&long);
    let stopped = &s["run"]["stopped"];
    assert_eq!(stopped["reason"], "target_stderr", "{stopped}");
    let strain = s["run"]["strain"].as_f64().unwrap();
    assert!(strain > 1.9 && strain < 12.0, "stopped at {strain}");
    // In whole blocks of 0.5 past run.strain.
    let blocks = (strain - 1.5) / 0.5;
    assert!((blocks - blocks.round()).abs() < 0.01, "{strain}");
    let err = s["mu"]["stderr"].as_f64().unwrap();
    assert!(err <= goal, "{err} > {goal}");
    assert_eq!(stopped["stderr"].as_f64(), Some(err));
    assert_eq!(stopped["quantity"], "mu");
    // The rows up to run.strain are those of the plain run.
    let (a, b) = (
        read(&plain, "timeseries.csv"),
        read(&long, "timeseries.csv"),
    );
    assert!(b.len() > a.len() && b.starts_with(&a));

    // An unreachable target stops at run.max_strain, with a warning.
    let capped = root.path().join("capped");
    let mut sets: Vec<String> = SETS.iter().map(|s| s.to_string()).collect();
    sets.extend(with(target(1e-5, 2.5)));
    let mut c = Command::new(BIN);
    c.args(["run", "--out", capped.to_str().unwrap()]);
    for s in &sets {
        c.args(["--set", s]);
    }
    let stderr = finish(c);
    assert!(
        stderr
            .contains("warning: stopped at run.max_strain = 2.50 before the standard error of mu"),
        "{stderr}"
    );
    let s = summary(&capped);
    assert_eq!(s["run"]["stopped"]["reason"], "max_strain");
    let strain = s["run"]["strain"].as_f64().unwrap();
    assert!((strain - 2.5).abs() < 1e-3, "{strain}");
}

/// Kill `dir`'s run once its time series has passed `strain`.
fn kill_past(mut child: std::process::Child, dir: &Path, strain: f64) {
    let started = Instant::now();
    loop {
        let last = std::fs::read_to_string(dir.join("timeseries.csv"))
            .ok()
            .and_then(|t| {
                let line = t.lines().last()?.to_string();
                line.split(',').next()?.parse::<f64>().ok()
            });
        if last.is_some_and(|s| s > strain) {
            break;
        }
        assert!(
            child.try_wait().unwrap().is_none(),
            "the run ended too early"
        );
        assert!(started.elapsed() < Duration::from_secs(120), "no progress");
        std::thread::sleep(Duration::from_millis(5));
    }
    child.kill().ok();
    child.wait().unwrap();
}

#[test]
fn an_extended_run_resumes_bit_for_bit() {
    let root = tempfile::tempdir().unwrap();
    let reference = root.path().join("reference");
    let goal = target(0.006, 12.0);
    run(&reference, &goal);
    let end = summary(&reference)["run"]["strain"].as_f64().unwrap();
    assert!(
        end > 2.5,
        "the reference stopped at {end}: no extension to interrupt"
    );

    // Killed during the extension, resumed with two threads.
    let killed = root.path().join("killed");
    let mut sets: Vec<String> = SETS.iter().map(|s| s.to_string()).collect();
    sets.extend(goal.clone());
    let child = rodflow(&["run", "--out", killed.to_str().unwrap()], &sets)
        .spawn()
        .unwrap();
    kill_past(child, &killed, 2.0);
    finish(rodflow(
        &["resume", killed.to_str().unwrap()],
        &["run.threads=2".to_string()],
    ));
    for file in ["timeseries.csv", "trajectory.gsd", "surface_map.csv"] {
        assert!(
            read(&reference, file) == read(&killed, file),
            "{file} differs after a kill during the extension"
        );
    }
    assert_eq!(summary(&killed)["mu"], summary(&reference)["mu"]);

    // A run finished at run.strain, resumed with the target: the same rows.
    let late = root.path().join("late");
    run(&late, &[]);
    finish(rodflow(&["resume", late.to_str().unwrap()], &goal));
    assert!(read(&reference, "timeseries.csv") == read(&late, "timeseries.csv"));
    assert_eq!(
        summary(&late)["run"]["stopped"],
        summary(&reference)["run"]["stopped"]
    );
}

#[test]
fn a_finished_run_whose_rows_no_longer_meet_its_stop_rule_goes_on() {
    // A run stopped on its error bar, resumed with a stop rule its rows do
    // not meet (here a window of the last 5 % only, where mu's error bar
    // is above the target; a newer version's steady window does the same
    // to a run an older one stopped too early): it shears on by blocks
    // from where it stopped, its rows those of the stopped run and more.
    let root = tempfile::tempdir().unwrap();
    let dir = root.path().join("run");
    let spheres = "particles.aspect_ratio=1.0".to_string();
    run(&dir, &[vec![spheres], target(0.05, 12.0)].concat());
    let before = summary(&dir)["run"]["strain"].as_f64().unwrap();
    assert!(before < 11.0, "stopped at {before}: nothing left to go on");
    let rows = read(&dir, "timeseries.csv");
    finish(rodflow(
        &["resume", dir.to_str().unwrap()],
        &[
            "output.transient=fixed".to_string(),
            "output.average_from=0.95".to_string(),
        ],
    ));
    let s = summary(&dir);
    let after = s["run"]["strain"].as_f64().unwrap();
    assert!(after > before + 0.4, "{before} -> {after}");
    assert!(read(&dir, "timeseries.csv").starts_with(&rows));
    assert_eq!(
        s["steady_window"]["method"], "fixed",
        "{}",
        s["steady_window"]
    );
    // Resumed again as it is, a run whose rows meet its rule stays where
    // it stopped.
    let stopped = read(&dir, "timeseries.csv");
    finish(rodflow(
        &["resume", dir.to_str().unwrap()],
        &[
            "output.transient=fixed".to_string(),
            "output.average_from=0.95".to_string(),
        ],
    ));
    assert!(read(&dir, "timeseries.csv") == stopped);
}
