//! Restart equality. A run killed with SIGKILL at random moments and
//! resumed each time (alternating 2 and 1 threads) ends with the same bytes
//! as an uninterrupted one-thread run: final checkpoint, `timeseries.csv`
//! and `trajectory.gsd`. A truncated or bit-flipped newest checkpoint is
//! skipped with a warning and the older one is used, with the same result.

use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::Duration;

const BIN: &str = env!("CARGO_BIN_EXE_rodflow");

/// A short run with frequent checkpoints and frames.
const SETS: &[&str] = &[
    "particles.count=200",
    "shear.inertial_number=0.3",
    "run.strain=1.5",
    "checkpoint.every_steps=600",
    "checkpoint.wall_minutes=0",
    "trajectory.every_strain=0.05",
];

fn command(args: &[&str], threads: usize) -> Command {
    let mut c = Command::new(BIN);
    c.args(args).arg("--quiet");
    for s in SETS {
        if args[0] == "run" {
            c.args(["--set", s]);
        }
    }
    c.args(["--set", &format!("run.threads={threads}")]);
    c.stdout(Stdio::null()).stderr(Stdio::piped());
    c
}

fn finish(mut c: Command) -> String {
    let out = c.output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(out.status.success(), "{stderr}");
    stderr
}

/// Let `child` run for `ms`, then SIGKILL it; `true` if it was still running.
fn kill_after(mut child: Child, ms: u64) -> bool {
    std::thread::sleep(Duration::from_millis(ms));
    let running = child.try_wait().unwrap().is_none();
    child.kill().ok();
    child.wait().unwrap();
    running
}

fn newest_checkpoint(dir: &Path) -> PathBuf {
    let mut all: Vec<PathBuf> = std::fs::read_dir(dir.join("checkpoints"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "ckpt"))
        .collect();
    all.sort();
    all.pop().expect("a checkpoint")
}

fn assert_same_run(a: &Path, b: &Path) {
    for file in [
        "timeseries.csv",
        "trajectory.gsd",
        "orientation_histograms.csv",
        "velocity_distribution.csv",
        "velocity_autocorrelation.csv",
        "local_deformation.csv",
        "surface_map.csv",
    ] {
        let (x, y) = (
            std::fs::read(a.join(file)).unwrap(),
            std::fs::read(b.join(file)).unwrap(),
        );
        assert!(x.len() > 500, "{file} too short");
        assert!(
            x == y,
            "{file} differs between {} and {}",
            a.display(),
            b.display()
        );
    }
    let (ca, cb) = (newest_checkpoint(a), newest_checkpoint(b));
    assert_eq!(ca.file_name(), cb.file_name());
    assert!(
        std::fs::read(&ca).unwrap() == std::fs::read(&cb).unwrap(),
        "final checkpoints differ"
    );
}

#[test]
fn killed_and_resumed_runs_are_byte_identical_to_an_uninterrupted_one() {
    let root = tempfile::tempdir().unwrap();
    let reference = root.path().join("reference");
    let r = reference.to_str().unwrap();
    let started = std::time::Instant::now();
    finish(command(&["run", "--out", r], 1));
    let full_ms = started.elapsed().as_millis() as u64;

    let mut rng = Xoshiro256PlusPlus::seed_from_u64(2024);
    let killed = root.path().join("killed");
    let k = killed.to_str().unwrap();
    // The first kill comes after config.toml is surely written.
    let mut kills = 0;
    let first = command(&["run", "--out", k], 2).spawn().unwrap();
    kills += kill_after(first, 200 + rng.random_range(0..full_ms / 3)) as u32;
    for attempt in 0..5 {
        let threads = 1 + (attempt % 2);
        let child = command(&["resume", k], threads).spawn().unwrap();
        if !kill_after(child, rng.random_range(full_ms / 8..full_ms / 3)) {
            break;
        }
        kills += 1;
    }
    finish(command(&["resume", k], 2));
    assert!(kills >= 3, "only {kills} kills hit a running process");
    assert_same_run(&reference, &killed);
}

fn newest_name(dir: &Path) -> String {
    std::fs::read_dir(dir.join("checkpoints"))
        .into_iter()
        .flatten()
        .filter_map(|e| e.ok()?.file_name().into_string().ok())
        .filter(|n| n.ends_with(".ckpt"))
        .max()
        .unwrap_or_default()
}

/// Kill `child` once it has written a checkpoint newer than `after`;
/// returns its stderr.
fn kill_after_checkpoint(mut child: Child, dir: &Path, after: &str) -> String {
    let started = std::time::Instant::now();
    while newest_name(dir).as_str() <= after {
        assert!(
            child.try_wait().unwrap().is_none(),
            "the run ended too early"
        );
        assert!(started.elapsed() < Duration::from_secs(60), "no checkpoint");
        std::thread::sleep(Duration::from_millis(10));
    }
    child.kill().ok();
    let out = child.wait_with_output().unwrap();
    String::from_utf8_lossy(&out.stderr).into_owned()
}

#[test]
fn a_corrupt_newest_checkpoint_is_skipped() {
    let root = tempfile::tempdir().unwrap();
    let reference = root.path().join("reference");
    finish(command(&["run", "--out", reference.to_str().unwrap()], 2));

    let run = root.path().join("corrupted");
    let d = run.to_str().unwrap();
    // Stop after a few checkpoints, then cut the newest one in half.
    let child = command(&["run", "--out", d], 1).spawn().unwrap();
    kill_after_checkpoint(child, &run, "000000003000");
    let newest = newest_checkpoint(&run);
    let bytes = std::fs::read(&newest).unwrap();
    std::fs::write(&newest, &bytes[..bytes.len() / 2]).unwrap();

    // Resume from the older one, stop after a new checkpoint, flip a bit.
    let before = newest_name(&run);
    let child = command(&["resume", d], 2).spawn().unwrap();
    let stderr = kill_after_checkpoint(child, &run, &before);
    assert!(
        stderr.contains("skipping checkpoint") && stderr.contains("truncated"),
        "{stderr}"
    );
    let newest = newest_checkpoint(&run);
    let mut bytes = std::fs::read(&newest).unwrap();
    let k = bytes.len() - 100;
    bytes[k] ^= 0x04;
    std::fs::write(&newest, &bytes).unwrap();
    let stderr = finish(command(&["resume", d], 1));
    assert!(
        stderr.contains("skipping checkpoint") && stderr.contains("checksum"),
        "{stderr}"
    );
    assert_same_run(&reference, &run);
}
