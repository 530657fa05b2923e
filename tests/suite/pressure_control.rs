//! Pressure control: in steady state the mean p_yy is at p_y (within 1%
//! or three standard errors), and the measured friction depends only weakly
//! on the barostat gain. At 500 rods a softer control (larger pressure
//! fluctuations: 21% per row at g = 0.5 against 9% at g = 2) gives a
//! friction higher by 3-5% (seeds 1 and 7); the test bounds that at 6%.

use rodflow::runner::{run, Silent};
use rodflow::Config;

/// Steady-state (mean, stderr) of `mu` and `p_yy` of a 500-rod run at I = 0.1.
fn steady(gain: f64) -> ((f64, f64), (f64, f64)) {
    let cfg = Config::from_toml(&format!(
        "[particles]\ncount = 500\n[shear]\nbarostat_gain = {gain}\n[run]\nstrain = 10\n"
    ))
    .unwrap();
    let dir = tempfile::tempdir().unwrap();
    let outcome = run(&cfg, dir.path(), &mut Silent).unwrap();
    let s = &outcome.summary;
    let get = |k: &str| {
        (
            s[k]["mean"].as_f64().unwrap(),
            s[k]["stderr"].as_f64().unwrap(),
        )
    };
    println!(
        "gain {gain}: mu = {:?}, p_yy = {:?}",
        get("mu"),
        get("p_yy")
    );
    (get("mu"), get("p_yy"))
}

#[test]
fn mean_normal_stress_is_held_at_the_target() {
    let (_, (p, err)) = steady(Config::default().shear.barostat_gain);
    let p_y = Config::default().shear.pressure;
    assert!(
        (p / p_y - 1.0).abs() < (3.0 * err / p_y).max(0.01),
        "<p_yy>/p_y = {} +- {}",
        p / p_y,
        err / p_y
    );
    assert!(err / p_y < 0.03, "error bar {}", err / p_y);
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
