//! The observables of issue 4 on configurations with known answers, and a
//! short sheared run that writes every one of them.

use crate::common;

use approx::assert_relative_eq;
use glam::{DQuat, DVec3};
use rodflow::contact::LinearSpringDashpot;
use rodflow::observe::surface::{Part, SurfaceMap};
use rodflow::particles::{Particles, Spherocylinder};
use rodflow::runner::{run, Silent};
use rodflow::Config;

/// Two particles at rest, overlapping: the contact force is `k delta n`
/// and the stress `-(1/V) l F`.
#[test]
fn the_stress_of_one_pair_by_hand() {
    let shape = Spherocylinder::new(1.0, 1.0, 1.0);
    let mut p = Particles::default();
    let (a, b) = (DVec3::new(10.0, 0.3, 12.0), DVec3::new(10.6, 0.8, 12.4));
    p.push(&shape, a, DQuat::IDENTITY);
    p.push(&shape, b, DQuat::IDENTITY);
    let law = LinearSpringDashpot::new(2.0, 0.5, 0.4, false);
    let sim = common::free_simulation(p, law, 50.0);
    let l = a - b;
    let delta = 1.0 - l.length();
    assert!(delta > 0.0);
    let f = 2.0 * delta * l.normalize();
    let v = sim.domain().volume();
    let s = sim.stress();
    let (l, f) = (l.to_array(), f.to_array());
    for x in 0..3 {
        for y in 0..3 {
            assert_relative_eq!(
                s[x][y],
                -l[x] * f[y] / v,
                epsilon = 1e-15,
                max_relative = 1e-12
            );
        }
    }
    assert_eq!(sim.contacts().contacts, 1);
}

/// A rod touched in the middle of its side and one touched on its tip.
#[test]
fn surface_map_places_known_contacts() {
    let shape = Spherocylinder::new(1.0, 3.0, 1.0);
    let mut p = Particles::default();
    let c = DVec3::new(15.0, 0.0, 15.0);
    // Rod 0 along x; rod 1 along y standing on its middle;
    // rod 2 along x, tip to tip with rod 0.
    let along_x = DQuat::from_rotation_arc(DVec3::Z, DVec3::X);
    p.push(&shape, c, along_x);
    p.push(
        &shape,
        c + DVec3::new(0.0, 1.95, 0.0),
        DQuat::from_rotation_arc(DVec3::Z, DVec3::Y),
    );
    p.push(&shape, c + DVec3::new(2.9, 0.0, 0.0), along_x);
    let sim = common::free_simulation(p, LinearSpringDashpot::new(1.0, 0.5, 0.4, false), 50.0);
    assert_eq!(sim.contacts().contacts, 2);
    let mut m = SurfaceMap::new(4, 3, 8);
    m.add(&sim);
    let (r, h) = (0.5, 1.0);
    let mut seen = Vec::new();
    for e in 0..m.hits.len() {
        for _ in 0..m.hits[e] {
            let (part, band, _, _, _, _) = m.geometry(e, r, h);
            seen.push((part, band, m.force[e]));
        }
    }
    // Rod 0: its belt at the middle and its top tip; rod 1 stands on it
    // with its bottom tip; rod 2 touches rod 0 with its bottom tip.
    let belts: Vec<_> = seen.iter().filter(|s| s.0 == Part::Belt).collect();
    assert_eq!(belts.len(), 1, "{seen:?}");
    assert!(belts[0].1 == 1 || belts[0].1 == 2, "middle ring: {seen:?}");
    let tips = seen
        .iter()
        .filter(|s| s.0 != Part::Belt && s.1 == 0)
        .count();
    assert_eq!(tips, 3, "{seen:?}");
    // The force on rod 0's belt pushes it along -y in the world, which is
    // perpendicular to its body axis.
    let f = belts[0].2;
    assert!(f.z.abs() < 1e-12 * f.length() && f.length() > 0.0);
}

#[test]
fn a_short_sheared_run_writes_every_observable() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let cfg = Config::from_toml(
        "[particles]\ncount = 300\n[shear]\ninertial_number = 0.1\n[run]\nstrain = 4.0\n\
         [velocity]\nacf_window = 0.5\n[deformation]\nregion_fraction = 0.5\n",
    )
    .unwrap();
    let outcome = run(&cfg, &out, &mut Silent).unwrap();
    let s = &serde_json::to_value(&outcome.summary).unwrap();
    // Every column has a mean; an error where the window can measure it
    // (the stress ratios always here), else null
    // with its correlation time and n_eff null too: not a small number.
    let always = ["mu", "N1_over_p", "N2_over_p"];
    for name in rodflow::observe::COLUMNS.iter().skip(3) {
        let v = &s[*name];
        assert!(v["mean"].is_number(), "{name}: {v}");
        if *name == "I" {
            continue;
        }
        match v["stderr"].as_f64() {
            Some(e) => {
                assert!(e > 0.0, "{name}: {v}");
                assert!(v["n_eff"].as_f64().unwrap() >= 1.0, "{name}: {v}");
            }
            None => {
                assert!(!always.contains(name), "{name}: {v}");
                assert!(
                    v["tau_rows"].is_null() && v["n_eff"].is_null(),
                    "{name}: {v}"
                );
            }
        }
    }
    let get = |k: &str| s[k]["mean"].as_f64().unwrap();
    let err = |k: &str| s[k]["stderr"].as_f64().unwrap();
    // Power balance within 2% in the steady state.
    let balance = &s["power_balance"];
    assert!(
        balance["residual"].as_f64().unwrap().abs() < 0.02,
        "{balance}"
    );
    let rows = &outcome.rows;
    use rodflow::observe::Column;
    let k = |c: Column| c.index();
    for r in rows {
        let p = r[k(Column::mu_coll)]
            + r[k(Column::mu_slide)]
            + r[k(Column::mu_open)]
            + r[k(Column::mu)] * r[k(Column::P_box)] / r[k(Column::shear_power)];
        assert_relative_eq!(
            p,
            r[k(Column::mu)] * (1.0 - r[k(Column::power_residual)]),
            max_relative = 1e-9
        );
    }
    // The mean local rates are the imposed ones.
    assert!((get("eps_loc_mean") - 0.5).abs() < 4.0 * err("eps_loc_mean") + 0.02);
    assert!((get("omega_loc_mean") - 0.5).abs() < 4.0 * err("omega_loc_mean") + 0.02);
    // Rods align with the flow at a small positive angle.
    assert!(
        get("S") > 0.2 && get("theta") > 0.0 && get("theta") < 45.0,
        "{s}"
    );
    assert!(get("z_no_rattlers") >= get("z"));
    let w = &s["steady_window"];
    // The window never starts after half the run; in 4 strain units 300
    // rods have not shown that their alignment settled (its correlation
    // time is not measurable in so short a run), and the summary says so.
    let from = w["from_strain"].as_f64().unwrap();
    assert!(from > 0.0 && from <= 2.05, "{w}");
    let method = w["method"].as_str().unwrap();
    assert!(method.starts_with("MSER-5"), "{w}");
    if w["cut_at_half_the_run"] == true {
        assert!(method.contains("the alignment did not settle"), "{w}");
    }

    // Every distribution file exists, and its pdfs integrate to about 1.
    let read = |f: &str| -> Vec<Vec<f64>> {
        let mut r = csv::Reader::from_path(out.join(f)).unwrap();
        r.records()
            .map(|rec| {
                rec.unwrap()
                    .iter()
                    .map(|x| x.parse().unwrap_or(f64::NAN))
                    .collect()
            })
            .collect()
    };
    let integral = |rows: &[Vec<f64>], col: usize| -> f64 {
        let dx = rows[1][0] - rows[0][0];
        rows.iter().map(|r| r[col]).sum::<f64>() * dx
    };
    let o = read("orientation_histograms.csv");
    let rad = std::f64::consts::PI / 180.0;
    assert!((integral(&o, 1) * rad - 1.0).abs() < 1e-9);
    let v = read("velocity_distribution.csv");
    for c in 1..4 {
        assert!(integral(&v, c) > 0.99 && integral(&v, c) <= 1.0 + 1e-9);
    }
    let acf = read("velocity_autocorrelation.csv");
    assert_eq!(acf[0][1], 1.0);
    assert!(acf.len() > 10 && acf.last().unwrap()[1] < acf[1][1]);
    let g = read("local_deformation.csv");
    assert!(integral(&g, 1) > 0.95);
    let m = read("surface_map.csv");
    assert_eq!(m.len(), (8 + 2 * 6) * 12);
    // The dissipation map averages to about 1 over the surface (power
    // balance), weighting by area.
    let area: f64 = m.iter().map(|r| r[8]).sum();
    let mean_power: f64 = m.iter().map(|r| r[8] * r[14]).sum::<f64>() / area;
    assert!(
        (mean_power - 1.0).abs() < 0.1,
        "area-weighted power_norm {mean_power}"
    );
    let desc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("observables.json")).unwrap())
            .unwrap();
    for f in [
        "orientation_histograms.csv",
        "velocity_distribution.csv",
        "velocity_autocorrelation.csv",
        "local_deformation.csv",
        "surface_map.csv",
    ] {
        assert!(desc[f]["columns"].is_object(), "{f} undocumented");
    }
}
