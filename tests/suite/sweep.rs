//! Sweeps end to end, through the binary: a sweep interrupted (Ctrl-C,
//! then SIGKILL) and started again completes with the same `runs.csv` as an
//! uninterrupted one; a failing run is recorded and does not stop the
//! others; `rodflow fit` and `rodflow plot` on the finished sweep write
//! fits and non-empty PNG and SVG files for every figure; bad sweep files
//! are refused with the place of the bad value.
//!
//! Many workers on one directory (`cluster_*`): three worker processes,
//! one of them SIGKILLed mid-run, then a rerun, give the `runs.csv` of a
//! single process, and the claim records show no run executed by two
//! workers at once; a stale claim is taken over and its stalled owner
//! abandons the run; the job-array script for every task id; with the `mpi`
//! feature, `mpirun -np 3`, SIGTERMed and rerun.

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

const BIN: &str = env!("CARGO_BIN_EXE_rodflow");

/// 12 short runs of 100 grains: 2 shapes x 2 frictions x 3 I.
const SPEC: &str = r#"
[sweep]
jobs = 2
threads_per_run = 1

[sweep.vary]
particles.aspect_ratio = [1.0, 2.0]
contact.friction = [0.1, 1.0]
shear.inertial_number = [0.1, 0.2, 0.3]

[particles]
count = 100

[run]
strain = 1.0

[checkpoint]
every_steps = 300
wall_minutes = 0

[trajectory]
enabled = false

[deformation]
region_fraction = 0.5

[velocity]
acf_window = 0.3
"#;

fn temp() -> tempfile::TempDir {
    tempfile::tempdir().unwrap()
}

fn write_spec(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn rodflow(args: &[&str]) -> Output {
    Command::new(BIN).args(args).output().unwrap()
}

fn text(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// `rodflow sweep SPEC --out OUT --quiet`.
fn sweep_command(spec: &Path, out: &Path) -> Command {
    let mut c = Command::new(BIN);
    c.args([
        "sweep",
        spec.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    c
}

fn sweep(spec: &Path, out: &Path) -> Output {
    sweep_command(spec, out).output().unwrap()
}

/// Started with its output captured, not waited for.
fn spawn_piped(command: &mut Command) -> std::process::Child {
    command
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

/// Whether the run directory `dir` holds a checkpoint.
fn has_checkpoint(dir: &Path) -> bool {
    std::fs::read_dir(dir.join("checkpoints"))
        .map(|mut c| c.any(|f| f.is_ok_and(|f| f.path().extension().is_some_and(|x| x == "ckpt"))))
        .unwrap_or(false)
}

/// A run that is running and has written a checkpoint.
fn running_with_checkpoint(out: &Path) -> bool {
    let Ok(entries) = std::fs::read_dir(out.join("runs")) else {
        return false;
    };
    entries.filter_map(Result::ok).any(|e| {
        let d = e.path();
        !d.join("sweep_status.json").exists() && has_checkpoint(&d)
    })
}

fn done_count(out: &Path) -> usize {
    std::fs::read_to_string(out.join("runs.csv"))
        .map(|t| t.lines().filter(|l| l.contains(",done,")).count())
        .unwrap_or(0)
}

/// Start the sweep, wait until some run is part-way with a checkpoint and
/// at least `done` runs are finished, then send `signal`.
fn interrupt(spec: &Path, out: &Path, done: usize, signal: &str) -> std::process::ExitStatus {
    let mut child = sweep_command(spec, out)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let start = Instant::now();
    while !(done_count(out) >= done && running_with_checkpoint(out)) {
        assert!(
            child.try_wait().unwrap().is_none(),
            "the sweep ended before it could be interrupted"
        );
        assert!(
            start.elapsed() < Duration::from_secs(300),
            "no checkpoint appeared"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    Command::new("kill")
        .args([signal, &child.id().to_string()])
        .status()
        .unwrap();
    child.wait().unwrap()
}

#[test]
fn interrupted_sweep_ends_like_an_uninterrupted_one_and_plots() {
    let tmp = temp();
    let spec = write_spec(tmp.path(), "grid.toml", SPEC);
    let (a, b) = (tmp.path().join("a"), tmp.path().join("b"));

    let o = sweep(&spec, &a);
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        text(&o).contains("12 of 12 runs done, 0 failed"),
        "{}",
        text(&o)
    );

    // Ctrl-C: every running run checkpoints, exit code 130.
    let status = interrupt(&spec, &b, 1, "-INT");
    assert_eq!(status.code(), Some(130));
    let index = std::fs::read_to_string(b.join("runs.csv")).unwrap();
    assert!(index.contains(",interrupted,"), "{index}");
    assert!(index.contains(",pending,"), "{index}");
    // SIGKILL later on: nothing is written at the kill.
    let status = interrupt(&spec, &b, done_count(&b) + 1, "-KILL");
    use std::os::unix::process::ExitStatusExt;
    assert_eq!(status.signal(), Some(9), "{status:?}");
    let o = sweep(&spec, &b);
    assert!(o.status.success(), "{}", text(&o));

    let (x, y) = (
        std::fs::read_to_string(a.join("runs.csv")).unwrap(),
        std::fs::read_to_string(b.join("runs.csv")).unwrap(),
    );
    assert_eq!(x.lines().count(), 13);
    assert!(x == y, "runs.csv differs:\n{x}\n---\n{y}");
    // Some run was resumed from a checkpoint, not started again.
    let resumed = std::fs::read_dir(b.join("runs"))
        .unwrap()
        .filter_map(Result::ok)
        .filter(|e| {
            std::fs::read_to_string(e.path().join("log.txt"))
                .unwrap_or_default()
                .contains("resuming")
        })
        .count();
    assert!(resumed >= 1, "no run was resumed");
    // Every summary mean is there for every run.
    let header: Vec<&str> = x.lines().next().unwrap().split(',').collect();
    let mu = header.iter().position(|h| *h == "mu").unwrap();
    let mu_err = header.iter().position(|h| *h == "mu_err").unwrap();
    for line in x.lines().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        let (m, e): (f64, f64) = (f[mu].parse().unwrap(), f[mu_err].parse().unwrap());
        assert!(m > 0.05 && m < 1.5 && e > 0.0, "{line}");
    }

    // Started again when finished: nothing to do, same index.
    let o = sweep(&spec, &a);
    assert!(o.status.success());
    assert_eq!(std::fs::read_to_string(a.join("runs.csv")).unwrap(), x);

    // Fits: 4 groups x 5 quantities, each with 3 points in 0.1 <= I <= 0.3.
    let o = rodflow(&["fit", a.to_str().unwrap(), "--i-max", "0.3"]);
    assert!(o.status.success(), "{}", text(&o));
    let fits = std::fs::read_to_string(a.join("fits.csv")).unwrap();
    assert_eq!(fits.lines().count(), 21, "{fits}");
    assert!(text(&o).contains("20 of 20 fits"), "{}", text(&o));
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(a.join("fits.json")).unwrap()).unwrap();
    assert_eq!(json["fits"].as_array().unwrap().len(), 20);
    // Three points cannot determine three parameters: every fit says so.
    let free = std::fs::read_to_string(a.join("fits.csv")).unwrap();
    assert_eq!(
        free.lines()
            .filter(|l| l.contains(",false,")
                && l.contains("not determined: 3 points for 3 parameters"))
            .count(),
        20,
        "{free}"
    );
    assert!(
        text(&o).contains("20 of them not determined"),
        "{}",
        text(&o)
    );

    // beta fixed: 2 parameters per fit, dof = 1, noted.
    let o = rodflow(&["fit", a.to_str().unwrap(), "--i-max", "0.3", "--beta", "1"]);
    assert!(o.status.success(), "{}", text(&o));
    let fixed = std::fs::read_to_string(a.join("fits.csv")).unwrap();
    assert_eq!(
        fixed.lines().filter(|l| l.contains(",beta fixed")).count(),
        20,
        "{fixed}"
    );
    // 3 points, 2 parameters: one degree of freedom and a p-value in (0, 1]
    // (NaN for a fit made unweighted because its points' errors could not
    // be measured in such short runs, which says so).
    let head: Vec<&str> = fixed.lines().next().unwrap().split(',').collect();
    let (dof, pv) = (
        head.iter().position(|h| *h == "dof").unwrap(),
        head.iter().position(|h| *h == "p_value").unwrap(),
    );
    for line in fixed.lines().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        assert_eq!(f[dof], "1", "{line}");
        let p: f64 = f[pv].parse().unwrap();
        if line.contains("unweighted") {
            assert!(p.is_nan(), "{line}");
        } else {
            assert!(p > 0.0 && p <= 1.0, "{line}");
        }
    }

    // Figures: every one has data here (beta fixed: limits determined).
    let o = rodflow(&["plot", a.to_str().unwrap(), "--i-max", "0.3", "--beta", "1"]);
    assert!(o.status.success(), "{}", text(&o));
    for name in [
        "fig2_rheology",
        "fig3_orientation",
        "fig4_packing",
        "fig5_regimes",
        "fig6_velocity",
        "fig7_deformation",
        "fig8_surface_alpha1",
        "fig8_surface_alpha2",
    ] {
        let png = std::fs::read(a.join("figures").join(format!("{name}.png"))).unwrap();
        assert!(
            png.len() > 10_000 && png.starts_with(b"\x89PNG"),
            "{name}.png"
        );
        let svg = std::fs::read_to_string(a.join("figures").join(format!("{name}.svg"))).unwrap();
        assert!(svg.len() > 10_000 && svg.contains("<svg"), "{name}.svg");
        assert!(
            svg.contains("μp = 0.1") || svg.contains("α = 1"),
            "{name}.svg has no legend"
        );
    }
    // With no I in the fit range the quasistatic panels and Fig. 4 go,
    // with a message, and the rest is still drawn.
    let o = rodflow(&[
        "plot",
        a.to_str().unwrap(),
        "--i-min",
        "10",
        "--i-max",
        "20",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let t = text(&o);
    assert!(t.contains("fig4_packing: skipped"), "{t}");
    assert!(
        t.contains("quasistatic limit of μ against α\" left out"),
        "{t}"
    );
    assert!(
        t.contains("wrote") && t.contains("fig2_rheology.png"),
        "{t}"
    );
}

#[test]
fn a_failing_run_is_recorded_and_the_others_finish() {
    let tmp = temp();
    let spec = write_spec(
        tmp.path(),
        "fail.toml",
        "[sweep]\njobs = 2\n[sweep.vary]\nrun.max_overlap = [0.1, 1e-7]\n\
         [particles]\ncount = 100\n[shear]\ninertial_number = 0.3\n[run]\nstrain = 0.3\n\
         max_overlap_ratio = 0\n[trajectory]\nenabled = false\n",
    );
    let out = tmp.path().join("s");
    let o = sweep(&spec, &out);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(
        text(&o).contains("1 of 2 runs done, 1 failed"),
        "{}",
        text(&o)
    );
    let index = std::fs::read_to_string(out.join("runs.csv")).unwrap();
    let failed = index
        .lines()
        .find(|l| l.contains(",failed,"))
        .expect(&index);
    assert!(
        failed.starts_with("max_overlap0.0000001,") && failed.contains("overlap"),
        "{failed}"
    );
    assert!(
        index.lines().any(|l| l.starts_with("max_overlap0.1,done,")),
        "{index}"
    );
    // Started again: the failure is kept, not retried; --retry-failed runs it.
    let o = sweep(&spec, &out);
    assert_eq!(o.status.code(), Some(2));
    assert_eq!(
        std::fs::read_to_string(out.join("runs.csv")).unwrap(),
        index
    );
    let log = out.join("runs/max_overlap0.0000001/log.txt");
    let before = std::fs::read_to_string(&log).unwrap().len();
    let o = rodflow(&[
        "sweep",
        spec.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
        "--retry-failed",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        std::fs::read_to_string(&log).unwrap().len() > before,
        "not run again"
    );
}

#[test]
fn bad_sweep_files_point_at_the_value() {
    let tmp = temp();
    let cases = [
        (
            "[sweep]\n[sweep.vary]\ncontact.friction = [0.1, -0.5]\n",
            "run mup-0.5: `contact.friction` = -0.5 is out of range",
            "bad.toml:3:",
        ),
        (
            "[sweep]\n[sweep.vary]\nshear.inertial_number = { from = 0.0, to = 0.1, count = 3, log = true }\n",
            "a log range needs from > 0",
            "bad.toml:3:",
        ),
        (
            "[sweep]\njobs = -1\n[sweep.vary]\ncontact.friction = [0.1]\n",
            "`sweep.jobs` = -1 is out of range",
            "bad.toml:2:",
        ),
        (
            "[sweep]\n[sweep.vary]\ncontact.friction = [0.1]\n[particles]\ncount = 0\n",
            "`particles.count` = 0 is out of range",
            "bad.toml:5:",
        ),
        (
            // No --set was written: the message speaks of the key.
            "[sweep]\n[sweep.vary]\ncontact.frction = [0.1]\n",
            "run frction0.1: unknown key `contact.frction`",
            "bad.toml:3:9]",
        ),
        (
            "[sweep]\njobz = 1\n[sweep.vary]\ncontact.friction = [0.1]\n",
            "unknown key `sweep.jobz`",
            "bad.toml:2:1]",
        ),
        (
            "[sweep]\n[sweep.vary]\ncontact.friction = [0.1]\n[[sweep.where]]\nwhen = { contact.friction = 0.7 }\nrun.max_strain = 3.0\n",
            "would match no run",
            "bad.toml:5:",
        ),
        (
            "[sweep]\n[sweep.vary]\ncontact.friction = [0.1]\n[[sweep.where]]\nwhen = { contact.friction = 0.1 }\nrun.max_strian = 3.0\n",
            "unknown key `run.max_strian`",
            "bad.toml:6:5]",
        ),
        ("[particles]\ncount = 100\n", "needs a [sweep] table", ""),
    ];
    for (spec, message, place) in cases {
        let path = write_spec(tmp.path(), "bad.toml", spec);
        let o = rodflow(&[
            "sweep",
            path.to_str().unwrap(),
            "--out",
            tmp.path().join("o").to_str().unwrap(),
        ]);
        let t = text(&o);
        assert_eq!(o.status.code(), Some(1), "{spec}: {t}");
        assert!(t.contains(message), "{spec}: expected `{message}` in\n{t}");
        assert!(t.contains(place), "{spec}: expected `{place}` in\n{t}");
        assert!(!t.contains("bad --set"), "{spec}: {t}");
        assert!(!t.contains("panicked"), "{t}");
        assert!(!tmp.path().join("o").exists(), "{spec}: wrote outputs");
    }
}

#[test]
fn a_run_directory_of_another_configuration_is_not_mixed_in() {
    let tmp = temp();
    let one = SPEC.replace(
        "particles.aspect_ratio = [1.0, 2.0]\ncontact.friction = [0.1, 1.0]\nshear.inertial_number = [0.1, 0.2, 0.3]",
        "shear.inertial_number = [0.1]",
    );
    assert!(one.contains("[0.1]\n"), "{one}");
    let spec = write_spec(tmp.path(), "one.toml", &one);
    let out = tmp.path().join("s");
    assert_eq!(interrupt(&spec, &out, 0, "-INT").code(), Some(130));
    // The sweep file now asks for another packing; the run directory's
    // config.toml is gone, but its checkpoint tells.
    let changed = write_spec(
        tmp.path(),
        "one.toml",
        &one.replace("count = 100", "count = 120"),
    );
    for e in std::fs::read_dir(out.join("runs")).unwrap() {
        std::fs::remove_file(e.unwrap().path().join("config.toml")).unwrap();
    }
    let o = sweep(&changed, &out);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    let index = std::fs::read_to_string(out.join("runs.csv")).unwrap();
    assert!(
        index.contains(",failed,")
            && index.contains("another configuration")
            && index.contains("particles.count"),
        "{index}"
    );
    // Every claim was let go.
    for e in std::fs::read_dir(out.join("claims")).unwrap() {
        for c in std::fs::read_dir(e.unwrap().path()).unwrap() {
            let t = std::fs::read_to_string(c.unwrap().path()).unwrap();
            assert!(t.contains("\"released\": "), "{t}");
            assert!(!t.contains("\"released\": null"), "{t}");
        }
    }
}

/// The file `SPEC` with `shear.inertial_number` varied over `values`
/// alone, swept to the end into `dir/s`: `(sweep file, sweep directory)`.
fn finished_sweep(dir: &Path, values: &str) -> (PathBuf, PathBuf) {
    let spec = SPEC.replace(
        "particles.aspect_ratio = [1.0, 2.0]\ncontact.friction = [0.1, 1.0]\nshear.inertial_number = [0.1, 0.2, 0.3]",
        &format!("shear.inertial_number = {values}"),
    );
    let spec = write_spec(dir, "small.toml", &spec);
    let out = dir.join("s");
    assert!(sweep(&spec, &out).status.success());
    (spec, out)
}

/// A finished campaign read by a newer version whose configuration has
/// more keys: its runs' records carry the old hash (of a text without the
/// new keys) and no checkpoints (a clone), yet they are done, not started
/// again from their config.toml.
#[test]
fn finished_runs_of_an_older_version_stay_done() {
    let tmp = temp();
    let (spec, out) = finished_sweep(tmp.path(), "[0.1, 0.2]");
    let index = std::fs::read_to_string(out.join("runs.csv")).unwrap();
    for e in std::fs::read_dir(out.join("runs")).unwrap() {
        let dir = e.unwrap().path();
        // As an older version wrote them: config.toml without a key added
        // since (at its default), a record with another hash, no checkpoints.
        let config = std::fs::read_to_string(dir.join("config.toml")).unwrap();
        let older: String = config
            .lines()
            .filter(|l| !l.starts_with("target_quantity ="))
            .map(|l| format!("{l}\n"))
            .collect();
        assert_ne!(older, config);
        std::fs::write(dir.join("config.toml"), older).unwrap();
        let record = std::fs::read_to_string(dir.join("sweep_status.json")).unwrap();
        let v: serde_json::Value = serde_json::from_str(&record).unwrap();
        let hash = v["config_hash"].as_str().unwrap().to_string();
        std::fs::write(
            dir.join("sweep_status.json"),
            record.replace(&hash, "0123456789abcdef"),
        )
        .unwrap();
        std::fs::remove_dir_all(dir.join("checkpoints")).unwrap();
    }
    // The plan.json of a third version in between (its own hashes): the
    // status reads the runs as done all the same.
    let plan = std::fs::read_to_string(out.join("plan.json")).unwrap();
    let v: serde_json::Value = serde_json::from_str(&plan).unwrap();
    let mut stale = plan.clone();
    for r in v["runs"].as_array().unwrap() {
        stale = stale.replace(r["config_hash"].as_str().unwrap(), "fedcba9876543210");
    }
    assert_ne!(stale, plan);
    std::fs::write(out.join("plan.json"), stale).unwrap();
    let o = rodflow(&["sweep", out.to_str().unwrap(), "--status"]);
    assert!(text(&o).contains("2 runs: 2 done"), "{}", text(&o));
    // Every execution of a run leaves a claim file: none may be added.
    let claims = || {
        std::fs::read_dir(out.join("claims"))
            .unwrap()
            .map(|e| std::fs::read_dir(e.unwrap().path()).unwrap().count())
            .sum::<usize>()
    };
    let before = claims();
    let o = sweep(&spec, &out);
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("2 of 2 runs done"), "{}", text(&o));
    assert_eq!(claims(), before, "a finished run was run again");
    assert_eq!(
        std::fs::read_to_string(out.join("runs.csv")).unwrap(),
        index
    );
}

/// A run directory whose checkpoints a newer rodflow wrote (a format this
/// version does not read) is left as it is: not resumed, not recorded as
/// failed (an older worker on a shared directory would otherwise mark a
/// newer version's finished runs failed).
#[test]
fn runs_of_a_newer_version_are_left_alone() {
    let tmp = temp();
    let (spec, out) = finished_sweep(tmp.path(), "[0.1]");
    let dir = std::fs::read_dir(out.join("runs"))
        .unwrap()
        .next()
        .unwrap()
        .unwrap()
        .path();
    // The record of another configuration hash, and a checkpoint of a
    // future format.
    let record = std::fs::read_to_string(dir.join("sweep_status.json")).unwrap();
    let v: serde_json::Value = serde_json::from_str(&record).unwrap();
    let changed = record.replace(v["config_hash"].as_str().unwrap(), "0123456789abcdef");
    std::fs::write(dir.join("sweep_status.json"), &changed).unwrap();
    // ... and a configuration with a key this version does not know.
    let config =
        std::fs::read_to_string(dir.join("config.toml")).unwrap() + "\n[future]\nkey = 1\n";
    std::fs::write(dir.join("config.toml"), &config).unwrap();
    let (_, newest) = rodflow::io::checkpoint::list(&dir)
        .into_iter()
        .next()
        .unwrap();
    let mut bytes = std::fs::read(&newest).unwrap();
    bytes[8..12].copy_from_slice(&(rodflow::io::checkpoint::FORMAT_VERSION + 1).to_le_bytes());
    std::fs::write(&newest, &bytes).unwrap();
    let o = sweep(&spec, &out);
    let t = text(&o);
    assert!(t.contains("written by a newer rodflow"), "{t}");
    assert_eq!(
        std::fs::read_to_string(dir.join("sweep_status.json")).unwrap(),
        changed
    );
    assert_eq!(std::fs::read(&newest).unwrap(), bytes);
    assert!(!t.contains("failed:"), "{t}");
}

// ---------------------------------------------------------------------------
// Many workers on one sweep directory.

/// 6 runs of 150 grains, each a second or two.
const CLUSTER_SPEC: &str = r#"
[sweep]
jobs = 1
threads_per_run = 1

[sweep.vary]
particles.aspect_ratio = [1.0, 2.0]
shear.inertial_number = [0.1, 0.2, 0.3]

[particles]
count = 150

[run]
strain = 2.0

[checkpoint]
every_steps = 200
wall_minutes = 0

[trajectory]
enabled = false

[deformation]
region_fraction = 0.5

[velocity]
acf_window = 0.3
"#;

fn worker(spec: &Path, out: &Path, extra: &[&str]) -> std::process::Child {
    spawn_piped(sweep_command(spec, out).args(extra))
}

fn claims_of(out: &Path) -> Vec<(String, Vec<serde_json::Value>)> {
    let Ok(dirs) = std::fs::read_dir(out.join("claims")) else {
        return Vec::new();
    };
    let mut all: Vec<(String, Vec<serde_json::Value>)> = dirs
        .filter_map(Result::ok)
        .map(|d| {
            let mut gens: Vec<serde_json::Value> = std::fs::read_dir(d.path())
                .unwrap()
                .filter_map(Result::ok)
                .filter(|f| f.path().extension().is_some_and(|x| x == "json"))
                .filter_map(|f| serde_json::from_str(&std::fs::read_to_string(f.path()).ok()?).ok())
                .collect();
            gens.sort_by_key(|g| g["generation"].as_u64().unwrap());
            (d.file_name().to_string_lossy().into_owned(), gens)
        })
        .collect();
    all.sort_by(|a, b| a.0.cmp(&b.0));
    all
}

/// From the claim records: generations numbered 0, 1, ... and each one
/// starting after the previous one was released or last showed life, so
/// no run was ever executed by two workers at once. Returns the number of
/// runs that changed hands without a release (taken over).
fn check_claim_records(out: &Path) -> usize {
    let mut taken_over = 0;
    for (run, gens) in claims_of(out) {
        for (k, g) in gens.iter().enumerate() {
            assert_eq!(g["generation"].as_u64(), Some(k as u64), "{run}: {gens:?}");
        }
        for w in gens.windows(2) {
            let end = w[0]["released"]
                .as_f64()
                .unwrap_or_else(|| w[0]["heartbeat"].as_f64().unwrap());
            let since = w[1]["since"].as_f64().unwrap();
            assert!(since >= end, "{run}: overlapping claims {gens:?}");
            if w[0]["released"].is_null() {
                taken_over += 1;
            }
        }
        let last = gens.last().unwrap();
        assert!(
            last["released"].is_f64(),
            "{run}: last claim not released: {last}"
        );
    }
    taken_over
}

fn reference_index(tmp: &Path, spec: &Path) -> String {
    let reference = tmp.join("reference");
    let o = sweep(spec, &reference);
    assert!(o.status.success(), "{}", text(&o));
    std::fs::read_to_string(reference.join("runs.csv")).unwrap()
}

/// The claim of some run held by process `pid` with a checkpoint written.
fn holds_run_with_checkpoint(out: &Path, pid: u32) -> Option<String> {
    claims_of(out).into_iter().find_map(|(run, gens)| {
        let g = gens.last()?;
        let mine = g["pid"].as_u64() == Some(pid as u64) && g["released"].is_null();
        (mine && has_checkpoint(&out.join("runs").join(&run))).then_some(run)
    })
}

fn wait_until<T>(what: &str, mut f: impl FnMut() -> Option<T>) -> T {
    let start = Instant::now();
    loop {
        if let Some(x) = f() {
            return x;
        }
        assert!(
            start.elapsed() < Duration::from_secs(300),
            "timed out waiting for {what}"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

#[test]
fn cluster_three_workers_one_killed_end_like_one_process() {
    let tmp = temp();
    let spec = write_spec(tmp.path(), "grid.toml", CLUSTER_SPEC);
    let expected = reference_index(tmp.path(), &spec);
    let out = tmp.path().join("shared");
    let stale = ["--stale-after", "2"];
    let mut workers: Vec<_> = (0..3).map(|_| worker(&spec, &out, &stale)).collect();
    // Kill the first one as soon as it is part-way through a run.
    let victim = workers[0].id();
    let run = wait_until("a run part-way", || holds_run_with_checkpoint(&out, victim));
    workers[0].kill().unwrap();
    for w in &mut workers {
        let _ = w.wait().unwrap();
    }
    let index = std::fs::read_to_string(out.join("runs.csv")).unwrap();
    let line = index
        .lines()
        .find(|l| l.starts_with(&format!("{run},")))
        .unwrap();
    // Taken over by a live worker once stale, or left for the rerun.
    assert!(
        line.contains(",done,") || line.contains(",running,") || line.contains(",interrupted,"),
        "{line}"
    );
    // The rerun, once the killed worker's claim is stale, finishes it.
    std::thread::sleep(Duration::from_millis(2500));
    let o = rodflow(&[
        "sweep",
        spec.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
        "--stale-after",
        "2",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let got = std::fs::read_to_string(out.join("runs.csv")).unwrap();
    assert!(got == expected, "runs.csv differs:\n{expected}\n---\n{got}");
    assert!(
        check_claim_records(&out) >= 1,
        "the killed worker's run was not taken over"
    );
    // Its run went on from a checkpoint.
    let log = std::fs::read_to_string(out.join("runs").join(&run).join("log.txt")).unwrap();
    assert!(log.contains("resuming"), "{log}");
    // Every run was done by one of the workers.
    let pids: std::collections::BTreeSet<u64> = claims_of(&out)
        .iter()
        .flat_map(|(_, g)| g.iter().map(|c| c["pid"].as_u64().unwrap()))
        .collect();
    assert!(pids.len() >= 3, "{pids:?}");
    let status = rodflow(&["sweep", out.to_str().unwrap(), "--status"]);
    assert!(
        text(&status).contains("6 runs: 6 done, 0 running"),
        "{}",
        text(&status)
    );
}

#[test]
fn cluster_a_stale_claim_is_taken_over_and_its_stalled_owner_gives_up() {
    let tmp = temp();
    let one = CLUSTER_SPEC
        .replace("particles.aspect_ratio = [1.0, 2.0]\n", "")
        .replace("[0.1, 0.2, 0.3]", "[0.1]")
        .replace("strain = 2.0", "strain = 3.0");
    let spec = write_spec(tmp.path(), "one.toml", &one);
    let expected = reference_index(tmp.path(), &spec);
    let out = tmp.path().join("shared");
    let a = worker(&spec, &out, &["--stale-after", "8"]);
    let run = wait_until("a run part-way", || holds_run_with_checkpoint(&out, a.id()));
    // Stall A, and age its claim past the threshold.
    let kill = |sig: &str, pid: u32| {
        assert!(Command::new("kill")
            .args([sig, &pid.to_string()])
            .status()
            .unwrap()
            .success());
    };
    kill("-STOP", a.id());
    let path = out.join("claims").join(&run).join("0.json");
    let mut claim: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    claim["heartbeat"] = (claim["heartbeat"].as_f64().unwrap() - 1000.0).into();
    std::fs::write(&path, serde_json::to_string_pretty(&claim).unwrap()).unwrap();
    let status = rodflow(&[
        "sweep",
        out.to_str().unwrap(),
        "--status",
        "--stale-after",
        "8",
    ]);
    assert!(text(&status).contains("1 interrupted"), "{}", text(&status));
    // B takes the run over and finishes it.
    let o = rodflow(&[
        "sweep",
        spec.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
        "--stale-after",
        "8",
    ]);
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(
        std::fs::read_to_string(out.join("runs.csv")).unwrap(),
        expected
    );
    let gens = claims_of(&out).pop().unwrap().1;
    assert_eq!(gens.len(), 2, "{gens:?}");
    assert_ne!(gens[0]["pid"], gens[1]["pid"]);
    // A wakes up, finds its claim gone, stops without recording anything.
    kill("-CONT", a.id());
    let a = a.wait_with_output().unwrap();
    let log = std::fs::read_to_string(out.join("runs").join(&run).join("log.txt")).unwrap();
    assert!(
        log.contains("abandoned: another worker took the run over"),
        "{log}\n{}",
        text(&a)
    );
    assert_eq!(
        std::fs::read_to_string(&path).unwrap(),
        serde_json::to_string_pretty(&claim).unwrap()
    );
    assert_eq!(claims_of(&out).pop().unwrap().1.len(), 2);
    assert_eq!(
        std::fs::read_to_string(out.join("runs.csv")).unwrap(),
        expected
    );
    check_claim_records(&out);
}

#[test]
fn cluster_job_array_script_for_every_task() {
    let tmp = temp();
    let spec = write_spec(tmp.path(), "grid.toml", CLUSTER_SPEC);
    let expected = reference_index(tmp.path(), &spec);
    let out = tmp.path().join("array");
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/cluster/slurm-array.sh");
    // As Slurm sets them for `--array=1-3`: tasks 1, 2, 3 at once.
    let tasks: Vec<_> = (1..=3)
        .map(|id| {
            spawn_piped(
                Command::new("bash")
                    .arg(&script)
                    .env("SLURM_SUBMIT_DIR", tmp.path())
                    .env("SLURM_ARRAY_JOB_ID", "4242")
                    .env("SLURM_ARRAY_TASK_ID", id.to_string())
                    .env("SLURM_ARRAY_TASK_MIN", "1")
                    .env("SLURM_ARRAY_TASK_MAX", "3")
                    .env("SLURM_ARRAY_TASK_STEP", "1")
                    .env("SLURM_ARRAY_TASK_COUNT", "3")
                    .env("SWEEP", &spec)
                    .env("OUT", &out)
                    .env("RODFLOW", BIN),
            )
        })
        .collect();
    let mut shards = Vec::new();
    for t in tasks {
        let o = t.wait_with_output().unwrap();
        assert!(o.status.success(), "{}", text(&o));
        let t = text(&o);
        let shard = t
            .lines()
            .find(|l| l.contains("0-based"))
            .unwrap_or_default();
        assert!(shard.contains("from SLURM_ARRAY_TASK_*"), "{t}");
        shards.push(shard[shard.find("shard").unwrap()..].to_string());
    }
    shards.sort();
    assert!(
        shards[0].contains("shard 0 of 3") && shards[2].contains("shard 2 of 3"),
        "{shards:?}"
    );
    assert_eq!(
        std::fs::read_to_string(out.join("runs.csv")).unwrap(),
        expected
    );
    // Each run was claimed once: the shards do not overlap.
    for (run, gens) in claims_of(&out) {
        assert_eq!(gens.len(), 1, "{run}: {gens:?}");
    }
}

#[cfg(feature = "mpi")]
#[test]
fn cluster_mpirun_three_ranks_sigtermed_and_rerun() {
    let tmp = temp();
    let spec = write_spec(tmp.path(), "grid.toml", CLUSTER_SPEC);
    let expected = reference_index(tmp.path(), &spec);
    let out = tmp.path().join("mpi");
    let mpirun = |out: &Path| {
        Command::new("mpirun")
            .args([
                "--allow-run-as-root",
                "--oversubscribe",
                "-np",
                "3",
                BIN,
                "sweep",
            ])
            .args([
                spec.to_str().unwrap(),
                "--out",
                out.to_str().unwrap(),
                "--quiet",
            ])
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("mpirun (OpenMPI) on the PATH")
    };
    let job = mpirun(&out);
    // SIGTERM to the job once two ranks are part-way through runs.
    wait_until("two runs part-way", || {
        let n = claims_of(&out)
            .iter()
            .filter(|(run, g)| {
                g.last().is_some_and(|c| c["released"].is_null())
                    && has_checkpoint(&out.join("runs").join(run))
            })
            .count();
        (n >= 2).then_some(())
    });
    assert!(Command::new("kill")
        .args(["-TERM", &job.id().to_string()])
        .status()
        .unwrap()
        .success());
    let o = job.wait_with_output().unwrap();
    assert!(!o.status.success(), "{}", text(&o));
    let index = std::fs::read_to_string(out.join("runs.csv")).unwrap();
    assert!(index.contains(",interrupted,"), "{index}\n{}", text(&o));
    let o = mpirun(&out).wait_with_output().unwrap();
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(
        std::fs::read_to_string(out.join("runs.csv")).unwrap(),
        expected
    );
    assert!(text(&o).contains("6 of 6 runs done"), "{}", text(&o));
    check_claim_records(&out);
    let pids: std::collections::BTreeSet<u64> = claims_of(&out)
        .iter()
        .flat_map(|(_, g)| g.iter().map(|c| c["pid"].as_u64().unwrap()))
        .collect();
    assert!(pids.len() >= 3, "every rank ran something: {pids:?}");
}

/// `--only alpha=2` runs that slice of the grid into the one sweep
/// directory: runs.csv lists every run, the others pending; a second call
/// without `--only` finishes the rest.
#[test]
fn only_runs_a_slice_of_the_grid_into_the_same_directory() {
    let tmp = temp();
    let spec = write_spec(
        tmp.path(),
        "s.toml",
        &SPEC.replace("contact.friction = [0.1, 1.0]\n", ""),
    );
    let out = tmp.path().join("out");
    let o = rodflow(&[
        "sweep",
        spec.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--only",
        "alpha=2",
        "--dry-run",
    ]);
    let t = text(&o);
    assert!(o.status.success(), "{t}");
    assert!(t.contains("3 runs") && !t.contains("alpha1_"), "{t}");
    let o = sweep_command(&spec, &out)
        .args(["--only", "alpha=2"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    let index = std::fs::read_to_string(out.join("runs.csv")).unwrap();
    let status_of = |name: &str| {
        index
            .lines()
            .find(|l| l.starts_with(&format!("{name},")))
            .and_then(|l| l.split(',').nth(1))
            .unwrap_or("")
            .to_string()
    };
    for i in ["0.1", "0.2", "0.3"] {
        assert_eq!(status_of(&format!("alpha2_I{i}")), "done", "{index}");
        assert_eq!(status_of(&format!("alpha1_I{i}")), "pending", "{index}");
    }
    let o = rodflow(&["sweep", spec.to_str().unwrap(), "--only", "alpha=1.5"]);
    assert!(
        text(&o).contains("takes the values 1.0, 2.0"),
        "{}",
        text(&o)
    );
    let o = sweep(&spec, &out);
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(done_count(&out), 6);
}
