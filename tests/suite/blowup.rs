//! A time step too long for the stiffness is stopped with a diagnosis that
//! names the step, the particles and the likely cause, and the last good
//! checkpoint resumes with a corrected `run.dt`; a box that thins below two
//! rod lengths is foretold at the start of the shear and diagnosed with the
//! particle count that helps, not a time step, and so is an imposed volume
//! the box cannot hold.

use rodflow::error::{RunError, SimError};
use rodflow::runner::{resume, run, Options, Silent};
use rodflow::Config;

#[test]
fn a_too_long_time_step_is_diagnosed_and_the_run_resumes_with_a_shorter_one() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    // 2.5 steps per collision: accepted (with a warning); once the packing
    // is dense, its stiffest modes (about sqrt(z) times the binary
    // frequency) make velocity Verlet unstable.
    let cfg = Config::from_toml(
        "[particles]\ncount = 200\n[shear]\ninertial_number = 0.3\n\
         [run]\nstrain = 1.0\nsteps_per_collision = 2.5\n\
         [checkpoint]\nevery_steps = 100\n",
    )
    .unwrap();
    assert!(
        !cfg.warnings().is_empty(),
        "a short step must be warned about"
    );
    let err = run(&cfg, &out, &mut Silent).expect_err("must blow up");
    let text = err.to_string();
    let RunError::BlowUp {
        source, checkpoint, ..
    } = &err
    else {
        panic!("not a blow-up: {text}");
    };
    assert!(
        matches!(
            source,
            SimError::Overlap { .. } | SimError::Displacement { .. } | SimError::NonFinite { .. }
        ),
        "{text}"
    );
    assert!(text.contains("blow-up at step"), "{text}");
    assert!(
        text.contains("time step is") || text.contains("time step may"),
        "{text}"
    );
    assert!(text.contains("rodflow resume"), "{text}");
    assert!(text.contains("--set run.dt="), "{text}");
    let checkpoint = checkpoint.clone().expect("a good checkpoint");
    assert!(checkpoint.exists());

    let dt = cfg.derived().collision_time / 50.0;
    let outcome = resume(
        &out,
        &[format!("run.dt={dt}")],
        &Options::default(),
        &mut Silent,
    )
    .expect("resumes with a shorter time step");
    let sim = &outcome.simulation;
    assert!((sim.strain() - 1.0).abs() < 1e-3, "strain {}", sim.strain());
    assert_eq!(sim.dt(), dt);
    sim.check_health().unwrap();
    let mu = outcome
        .summary
        .column(rodflow::observe::Column::mu)
        .mean
        .get();
    assert!(mu > 0.2 && mu < 1.0, "mu = {mu}");
}

/// A short finished run of 150 rods in `root/run`.
fn short_finished_run(root: &std::path::Path) -> (Config, std::path::PathBuf) {
    let out = root.join("run");
    let cfg = Config::from_toml(
        "[particles]\ncount = 150\n[shear]\ninertial_number = 0.3\n[run]\nstrain = 0.2\n",
    )
    .unwrap();
    run(&cfg, &out, &mut Silent).unwrap();
    (cfg, out)
}

#[test]
fn the_state_may_not_change_on_resume() {
    let dir = tempfile::tempdir().unwrap();
    let (cfg, out) = short_finished_run(dir.path());
    let err = resume(
        &out,
        &["contact.friction=0.1".into()],
        &Options::default(),
        &mut Silent,
    )
    .expect_err("friction is part of the state");
    let text = err.to_string();
    assert!(text.contains("`contact.friction`"), "{text}");
    assert!(text.contains("part of the state"), "{text}");
    // A finished run can be extended.
    let longer = resume(
        &out,
        &["run.strain=0.3".into()],
        &Options::default(),
        &mut Silent,
    )
    .unwrap();
    assert!((longer.simulation.strain() - 0.3).abs() < 1e-3);
    // And a fresh run refuses to overwrite it.
    let err = run(&cfg, &out, &mut Silent).expect_err("directory in use");
    assert!(err.to_string().contains("already holds a run"), "{err}");
}

#[test]
fn unreadable_checkpoints_are_refused_and_the_outputs_kept() {
    let dir = tempfile::tempdir().unwrap();
    let (_, out) = short_finished_run(dir.path());
    let before = std::fs::read(out.join("timeseries.csv")).unwrap();
    for entry in std::fs::read_dir(out.join("checkpoints")).unwrap() {
        let path = entry.unwrap().path();
        let mut bytes = std::fs::read(&path).unwrap();
        let k = bytes.len() / 2;
        bytes[k] ^= 1;
        std::fs::write(&path, bytes).unwrap();
    }
    let err = resume(&out, &[], &Options::default(), &mut Silent).expect_err("nothing usable");
    let text = err.to_string();
    assert!(matches!(err, RunError::NothingToResume { .. }), "{text}");
    assert!(
        text.contains("checksum") && text.contains("--out NEW_DIR"),
        "{text}"
    );
    assert_eq!(std::fs::read(out.join("timeseries.csv")).unwrap(), before);
}

/// Long rods carry more load per contact at the same pressure (alpha 8:
/// five times the mean overlap of alpha 2), so the ordinary tail of their
/// overlaps passes 0.1 of a diameter, the fixed limit that used to stop
/// this run at strain ~1.2. With the defaults it goes on, the largest
/// overlap staying within `run.max_overlap_ratio` of the step's mean; with
/// the ratio off it stops, named as before.
#[test]
fn the_load_tail_of_long_rods_is_not_a_blow_up() {
    let text = "[particles]\naspect_ratio = 8\ncount = 800\n[run]\nthreads = 1\n";
    let cfg = Config::from_toml(text).unwrap();
    let (mut sim, _) = rodflow::prepare::compressed_packing(&cfg, |_| {}).unwrap();
    rodflow::prepare::start_shear(&mut sim, &cfg);
    let start = sim.clone();
    let (mut deepest, mut ratio) = (0.0f64, 0.0f64);
    while sim.strain() < 2.0 {
        sim.step().expect("the load's tail is not a blow-up");
        let c = sim.contacts();
        if c.max_overlap > deepest {
            deepest = c.max_overlap;
            ratio = c.max_overlap / c.mean_overlap();
        }
    }
    assert!(deepest > 0.1, "the tail passes the old limit: {deepest}");
    assert!(ratio < 15.0, "and stays in its distribution: {ratio}");

    let strict = Config::from_toml(&format!("{text}max_overlap_ratio = 0\n")).unwrap();
    let mut sim = start;
    sim.set_max_overlap_ratio(strict.run.max_overlap_ratio);
    let err = loop {
        if let Err(e) = sim.step() {
            break e;
        }
        assert!(sim.strain() < 2.0, "the ratio off: 0.1 is the limit again");
    };
    let message = err.to_string();
    assert!(matches!(err, SimError::Overlap { .. }), "{message}");
    assert!(
        message.contains("more than run.max_overlap = 0.1;"),
        "{message}"
    );
}

/// Keeps the warnings a run gives.
struct Warnings(Vec<String>);
impl rodflow::runner::Monitor for Warnings {
    fn message(&mut self, level: rodflow::runner::Level, text: &str) {
        if level == rodflow::runner::Level::Warning {
            self.0.push(text.to_string());
        }
    }
}

#[test]
fn a_box_that_thins_below_two_rod_lengths_is_foretold_and_diagnosed_with_the_count_that_helps() {
    // alpha = 8, 800 grains: prepared at phi 0.38, the rods align and pack
    // denser (0.48 with 2000 grains); at imposed pressure only L_y shrinks,
    // and near phi 0.47 it is no longer wider than twice the list cutoff.
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let cfg = Config::from_toml(
        "[particles]\ncount = 800\naspect_ratio = 8.0\n[run]\nstrain = 12.0\n\
         [trajectory]\nenabled = false\n",
    )
    .unwrap();
    let mut monitor = Warnings(Vec::new());
    let err = run(&cfg, &out, &mut monitor).expect_err("the box must become too thin");
    // Foretold at the start of the shear, with the volume fraction at
    // which it happens.
    let foretold: Vec<_> = monitor
        .0
        .iter()
        .filter(|w| w.contains("becomes too thin for the neighbour search"))
        .collect();
    assert_eq!(foretold.len(), 1, "{:?}", monitor.0);
    let at: f64 = foretold[0]
        .split("rises above ")
        .nth(1)
        .and_then(|t| t.split(' ').next())
        .and_then(|t| t.parse().ok())
        .expect("the volume fraction of the failure");
    assert!((0.42..0.52).contains(&at), "{}", foretold[0]);
    // Diagnosed as what it is: no time step helps, more particles do.
    let text = err.to_string();
    let RunError::BlowUp {
        source,
        remedy,
        checkpoint,
        ..
    } = &err
    else {
        panic!("not a blow-up: {text}");
    };
    assert!(matches!(source, SimError::Neighbour(_)), "{text}");
    let rodflow::error::Remedy::MoreParticles { count } = remedy else {
        panic!("{remedy:?}: {text}");
    };
    assert!(*count > 1000, "{text}");
    assert!(
        text.contains(&format!("particles.count >= {count}")),
        "{text}"
    );
    assert!(!text.contains("run.dt"), "{text}");
    assert!(checkpoint.as_ref().is_some_and(|c| c.exists()), "{text}");
    // The start of the shear gave about the same count (the volume
    // fraction it foresaw is about the one the box failed at).
    let foreseen: f64 = foretold[0]
        .rsplit("particles.count >= ")
        .next()
        .and_then(|t| t.parse().ok())
        .expect("the count of the warning");
    let ratio = foreseen / *count as f64;
    assert!((0.9..1.1).contains(&ratio), "{} / {text}", foretold[0]);
}

#[test]
fn an_imposed_volume_the_box_cannot_hold_is_foretold_with_the_count_that_helps() {
    // alpha = 8, 800 grains, prepared at phi ~0.38: at phi 0.55 L_y would
    // be below twice the list cutoff (it is at ~0.475), at 0.40 it is not.
    let warning = |phi: f64| {
        let cfg = Config::from_toml(&format!(
            "[particles]\ncount = 800\naspect_ratio = 8.0\n\
             [shear]\ncontrol = \"volume\"\nvolume_fraction = {phi}\n"
        ))
        .unwrap();
        let (mut sim, _) = rodflow::prepare::compressed_packing(&cfg, |_| {}).unwrap();
        rodflow::prepare::start_shear(&mut sim, &cfg);
        rodflow::prepare::thinning_warning(&sim, &cfg)
    };
    let text = warning(0.55).expect("foretold");
    assert!(text.contains("the run will stop"), "{text}");
    let count: u64 = text
        .split("particles.count >= ")
        .nth(1)
        .and_then(|t| t.split(' ').next())
        .and_then(|t| t.parse().ok())
        .expect("a count");
    // At imposed volume L_x and L_z stay, L_y goes as 1/phi: the box must be
    // (0.55 / 0.475) and 10 % larger, about twice the grains (~1650).
    assert!((1400..1900).contains(&count), "{text}");
    assert_eq!(warning(0.40), None);
}
