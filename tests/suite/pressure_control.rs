//! Box control: in steady state the mean p_yy is at p_y (within 1%
//! or three standard errors), and the measured friction depends only weakly
//! on the barostat gain. At 500 rods a softer control (larger pressure
//! fluctuations: 21% per row at g = 0.5 against 9% at g = 2) gives a
//! friction higher by 3-5% (seeds 1 and 7); the test bounds that at 6%.
//! At imposed volume (`shear.control = "volume"`) the box goes to its
//! volume fraction and stays, and at the volume a pressure-controlled run
//! reached the pressure comes out at `p_y`.

use rodflow::observe::Column;
use rodflow::runner::{run, Outcome, Silent};
use rodflow::Config;

/// A 500-rod run at I = 0.1 of 10 strain with `toml` added, in a
/// temporary directory.
fn outcome(toml: &str) -> Outcome {
    outcome_of(&format!(
        "[particles]\ncount = 500\n[run]\nstrain = 10\n{toml}"
    ))
}

/// The run of the configuration `toml`, in a temporary directory.
fn outcome_of(toml: &str) -> Outcome {
    let cfg = Config::from_toml(toml).unwrap();
    let dir = tempfile::tempdir().unwrap();
    run(&cfg, dir.path(), &mut Silent).unwrap()
}

/// Steady-state (mean, stderr) of `key` of a finished run.
fn get(o: &Outcome, key: &str) -> (f64, f64) {
    let s = &serde_json::to_value(&o.summary).unwrap();
    (
        s[key]["mean"].as_f64().unwrap(),
        s[key]["stderr"].as_f64().unwrap(),
    )
}

/// Steady-state (mean, stderr) of `mu` and `p_yy` at barostat gain `gain`.
fn steady(gain: f64) -> ((f64, f64), (f64, f64)) {
    let o = outcome(&format!("[shear]\nbarostat_gain = {gain}\n"));
    println!(
        "gain {gain}: mu = {:?}, p_yy = {:?}",
        get(&o, "mu"),
        get(&o, "p_yy")
    );
    (get(&o, "mu"), get(&o, "p_yy"))
}

/// The box goes to the imposed volume fraction at the ramp's rate (10 %
/// of L_y per unit strain: the distance from the prepared packing's, less
/// than 10 %, within one strain) and stays there exactly.
#[test]
fn imposed_volume_is_reached_and_held() {
    let phi = 0.56;
    let o = outcome_of(&format!(
        "[particles]\ncount = 300\n[shear]\ncontrol = \"volume\"\nvolume_fraction = {phi}\n[run]\nstrain = 2\n"
    ));
    let (strain, phi_col, ly) = (
        Column::strain.index(),
        Column::phi.index(),
        Column::Ly.index(),
    );
    let first = &o.rows[0];
    assert!(
        (first[phi_col] - phi).abs() > 1e-3,
        "starts at {}",
        first[phi_col]
    );
    let held: Vec<_> = o.rows.iter().filter(|r| r[strain] > 1.0).collect();
    assert!(!held.is_empty());
    for r in &held {
        assert!(
            (r[phi_col] / phi - 1.0).abs() < 1e-11,
            "phi {} at strain {}",
            r[phi_col],
            r[strain]
        );
        assert_eq!(r[ly], held[0][ly]);
    }
    // The box moved monotonically on its way: at most 10 % per strain.
    for w in o.rows.windows(2) {
        let rate = (w[1][ly] / w[0][ly]).ln().abs() / (w[1][strain] - w[0][strain]);
        assert!(rate <= 0.1 * (1.0 + 1e-9), "{rate} per strain");
    }
}

/// At the mean volume fraction of a pressure-controlled run (same packing,
/// same seed), a run at imposed volume measures p_yy = p_y and the same mu,
/// within 3 combined standard errors (plus 3 %: the two ensembles differ
/// at finite N).
#[test]
fn imposed_volume_at_the_pressure_runs_volume_gives_its_pressure() {
    let pressure = outcome("");
    let (phi, _) = get(&pressure, "phi");
    let volume = outcome(&format!(
        "[shear]\ncontrol = \"volume\"\nvolume_fraction = {phi}\n"
    ));
    let p_y = Config::default().shear.pressure;
    let (p, ep) = get(&volume, "p_yy");
    let (mu_p, e_p) = get(&pressure, "mu");
    let (mu_v, e_v) = get(&volume, "mu");
    println!("phi {phi}: pressure run mu = {mu_p} +- {e_p}; volume run p_yy/p_y = {} +- {}, mu = {mu_v} +- {e_v}", p / p_y, ep / p_y);
    assert!(
        (p / p_y - 1.0).abs() < 3.0 * ep / p_y + 0.03,
        "<p_yy>/p_y = {} +- {}",
        p / p_y,
        ep / p_y
    );
    assert!(
        (mu_v - mu_p).abs() < 3.0 * (e_p * e_p + e_v * e_v).sqrt() + 0.03 * mu_p,
        "mu {mu_v} +- {e_v} (volume) vs {mu_p} +- {e_p} (pressure)"
    );
    // No barostat work at imposed volume once the box is there.
    let (p_box, _) = get(&volume, "P_box");
    assert_eq!(p_box, 0.0);
}

#[test]
fn mean_normal_stress_is_held_at_the_target() {
    let (_, (p, err)) = steady(Config::default().shear.barostat_gain);
    let p_y = Config::default().shear.pressure;
    // The window's mean is p_y plus the window's change of ln L_y over
    // g (d / k t_c) T: a box still compacting or dilating a little sits
    // off p_y by about 1 % in 500 rods over 8 strain; its error bar, from
    // the fluctuations, is the bound.
    assert!(
        (p / p_y - 1.0).abs() < (3.0 * err / p_y).max(0.01),
        "<p_yy>/p_y = {} +- {}",
        p / p_y,
        err / p_y
    );
    assert!(err / p_y < 0.05, "error bar {}", err / p_y);
}

#[test]
fn friction_does_not_depend_on_the_gain() {
    let g = Config::default().shear.barostat_gain;
    let ((mu_a, ea), _) = steady(0.5 * g);
    let ((mu_b, eb), _) = steady(2.0 * g);
    assert!(mu_a > 0.3 && mu_b > 0.3, "mu = {mu_a}, {mu_b}");
    let relative = (mu_a - mu_b).abs() / (0.5 * (mu_a + mu_b));
    assert!(
        relative < 0.06 + 3.0 * (ea * ea + eb * eb).sqrt() / mu_b,
        "mu = {mu_a} +- {ea} (g/2) vs {mu_b} +- {eb} (2g)"
    );
}

/// The barostat's step response (a measurement, not a check: run with
/// `cargo test --release --test suite -- --ignored --nocapture step_response`).
/// Measured (2026-12-16, gain 1): monotone rise, 0.12 of the new level
/// after 1 collision time, 0.39 after 4, 0.68 after 10, 0.93 after 20
/// (63% after 9-15 t_c, about 0.05-0.09 strain at I = 0.1); beyond ~30 t_c
/// the two copies have decorrelated and the difference is noise (+-30% of
/// the level), so a small overshoot there cannot be told from it. No
/// oscillation on the barostat's own time scale.
/// From 4 sheared states of 400 rods at I = 0.1, the same state is run
/// twice, once with p_y raised by 20%; the difference of ln L_y between
/// the two (which removes most of the common fluctuation) shows how the
/// box answers: its time constant, and whether it overshoots the new level.
#[test]
#[ignore = "measurement: prints the barostat's step response"]
fn step_response() {
    let cfg =
        Config::from_toml("[particles]\ncount = 400\n[shear]\ninertial_number = 0.1\n").unwrap();
    let (mut sim, _) = rodflow::prepare::compressed_packing(&cfg, |_| {}).unwrap();
    rodflow::prepare::start_shear(&mut sim, &cfg);
    let d = cfg.derived();
    let steps_per_strain = (1.0 / (d.shear_rate * d.dt)).round() as usize;
    for _ in 0..steps_per_strain {
        sim.step().unwrap();
    }
    let steps = 8000;
    let mut mean = vec![0.0; steps];
    let starts = 4;
    for _ in 0..starts {
        for _ in 0..steps_per_strain / 2 {
            sim.step().unwrap();
        }
        let (mut a, mut b) = (sim.clone(), sim.clone());
        let target = 1.2 * b.box_control().target_pressure().unwrap();
        b.set_target_pressure(target);
        for m in mean.iter_mut() {
            a.step().unwrap();
            b.step().unwrap();
            *m += (b.domain().ly.ln() - a.domain().ly.ln()) / starts as f64;
        }
    }
    let tail = 5 * steps / 8;
    let level = mean[tail..].iter().sum::<f64>() / (steps - tail) as f64;
    let t63 = mean
        .iter()
        .position(|&x| x / level >= 1.0 - (-1.0f64).exp());
    let peak = mean
        .iter()
        .cloned()
        .fold(0.0, |m: f64, x| if x.abs() > m.abs() { x } else { m });
    let tc_steps = d.collision_time / d.dt;
    println!(
        "p_y +20%: ln L_y moves by {level:.5} (new level, mean of the last 3/8); \
         63% reached after {:?} steps = {:.1} collision times = {:.4} strain; \
         the largest excursion is {:.0}% of the new level",
        t63,
        t63.map_or(f64::NAN, |s| s as f64 / tc_steps),
        t63.map_or(f64::NAN, |s| s as f64 / steps_per_strain as f64),
        100.0 * peak / level
    );
    for k in [
        1, 10, 50, 100, 200, 500, 1000, 1500, 2000, 3000, 4000, 6000, 7999,
    ] {
        println!(
            "  step {k:5} ({:6.2} t_c): {:.3} of the new level",
            k as f64 / tc_steps,
            mean[k] / level
        );
    }
}
