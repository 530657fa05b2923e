//! Energy bookkeeping of a sheared run closes: the work of the shear stress
//! equals the collisional and sliding dissipation plus the barostat work
//! plus the change of the fluctuating energy.

use rodflow::{prepare, Config, Simulation};

fn energy(s: &Simulation) -> f64 {
    s.kinetic_energy() + s.rotational_energy() + s.contacts().elastic_energy
}

#[test]
fn shear_work_equals_dissipation() {
    let cfg = Config::from_toml("[particles]\ncount = 300\n").unwrap();
    let (mut sim, _) = prepare::compressed_packing(&cfg, |_| {}).unwrap();
    prepare::start_shear(&mut sim, &cfg);
    for _ in 0..10_000 {
        sim.step().unwrap();
    }
    let e0 = energy(&sim);
    let (mut work, mut dissipated, mut barostat) = (0.0, 0.0, 0.0);
    let dt = sim.dt();
    for _ in 0..40_000 {
        let (v0, p) = (sim.domain().volume(), sim.pressure_yy());
        sim.step().unwrap();
        let v = sim.domain().volume();
        // Power of the Lees-Edwards boundary: sigma_xy gamma_dot V.
        work += sim.stress()[0][1] * sim.domain().shear_rate * v * dt;
        dissipated += (sim.contacts().collisional_power + sim.contacts().sliding_power) * dt;
        barostat += p * (v - v0);
    }
    let de = energy(&sim) - e0;
    let residual = work - dissipated - barostat - de;
    println!("work {work:.5e} dissipated {dissipated:.5e} barostat {barostat:.5e} dE {de:.5e}");
    assert!(
        residual.abs() < 5e-3 * work,
        "residual {residual:.3e} of work {work:.3e}"
    );
    // Both dissipation channels are active at mu_p = 0.4, I = 0.1.
    assert!(sim.contacts().sliding > 0);
}
