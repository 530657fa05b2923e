//! The trajectory is read back by the reference reader, the `gsd` Python
//! package (`.ci/run` installs it): frame count, N, box, positions,
//! orientations and shapes against the run's own final state. The same for
//! a snapshot written from a checkpoint. The last frame is the final state.

use rodflow::runner::{run, Silent};
use rodflow::{Config, Simulation};
use serde_json::Value;
use std::path::Path;
use std::process::Command;

const READER: &str = r#"
import json, sys
import gsd.hoomd
with gsd.hoomd.open(sys.argv[1], 'r') as t:
    f = t[len(t) - 1]
    print(json.dumps({
        'frames': len(t),
        'step': int(f.configuration.step),
        'N': int(f.particles.N),
        'box': [float(v) for v in f.configuration.box],
        'position': f.particles.position.astype(float).tolist(),
        'orientation': f.particles.orientation.astype(float).tolist(),
        'typeid': f.particles.typeid.astype(int).tolist(),
        'types': list(f.particles.types),
        'shapes': f.particles.type_shapes,
        'diameter': f.particles.diameter.astype(float).tolist(),
        'contacts': f.log['particles/contacts'].astype(int).tolist(),
    }))
"#;

fn read_with_gsd(path: &Path) -> Value {
    let out = Command::new("python3")
        .arg("-c")
        .arg(READER)
        .arg(path)
        .output()
        .expect("python3 must be installed");
    assert!(
        out.status.success(),
        "the gsd reader failed (install it with `python3 -m pip install gsd`):\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

fn f(v: &Value) -> f64 {
    v.as_f64().unwrap()
}

/// The frame `g` holds `sim`: positions equal up to a lattice vector of the
/// tilted box and inside it, orientations, box and tilt.
fn check_frame(g: &Value, sim: &Simulation, config: &Config) {
    let b = sim.domain();
    let n = sim.particles().len();
    assert_eq!(g["N"].as_u64().unwrap() as usize, n);
    let bx: Vec<f64> = g["box"].as_array().unwrap().iter().map(f).collect();
    let tol = 1e-5 * b.ly.max(b.lx);
    assert!((bx[0] - b.lx).abs() < tol && (bx[1] - b.ly).abs() < tol && (bx[2] - b.lz).abs() < tol);
    // Tilt: the Lees-Edwards offset modulo L_x, over L_y.
    let shift = bx[3] * b.ly - b.offset;
    assert!(
        (shift / b.lx - (shift / b.lx).round()).abs() < 1e-5,
        "xy = {}",
        bx[3]
    );
    assert!(bx[3].abs() <= 0.5 * b.lx / b.ly + 1e-6);
    for k in 0..n {
        let id = sim.particles().id()[k] as usize;
        let w: Vec<f64> = g["position"][id]
            .as_array()
            .unwrap()
            .iter()
            .map(f)
            .collect();
        let p = sim.particles().pos()[k];
        let (dx, dy, dz) = (
            w[0] - (p.x - 0.5 * b.lx),
            w[1] - p.y,
            w[2] - (p.z - 0.5 * b.lz),
        );
        assert!(
            dy.abs() < tol && dz.abs() < tol,
            "particle {id}: {w:?} vs {p}"
        );
        assert!(
            ((dx / b.lx) - (dx / b.lx).round()).abs() < 1e-5,
            "particle {id}: dx = {dx}"
        );
        assert!(
            (w[0] - bx[3] * w[1]).abs() <= 0.5 * b.lx + tol,
            "outside the tilted box"
        );
        let q = sim.particles().orient()[k];
        let o: Vec<f64> = g["orientation"][id]
            .as_array()
            .unwrap()
            .iter()
            .map(f)
            .collect();
        for (a, e) in o.iter().zip([q.w, q.x, q.y, q.z]) {
            assert!((a - e).abs() < 1e-6, "orientation of {id}: {o:?} vs {q}");
        }
        let d = f(&g["diameter"][id]);
        assert!((d - 2.0 * sim.particles().radius()[k]).abs() < 1e-6);
        // The shape of the particle's type has about its size.
        let t = g["typeid"][id].as_u64().unwrap() as usize;
        let r = f(&g["shapes"][t]["rounding_radius"]);
        let bin = config.particles.diameter * 3f64.sqrt() * config.particles.polydispersity
            / config.trajectory.size_bins as f64;
        assert!((r - sim.particles().radius()[k]).abs() <= 0.5 * bin + 1e-9);
        let h = f(&g["shapes"][t]["vertices"][1][2]);
        assert!((h / r - (config.particles.aspect_ratio - 1.0)).abs() < 1e-9);
    }
    let touching: u64 = g["contacts"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_u64().unwrap())
        .sum();
    assert_eq!(touching, 2 * sim.contacts().contacts);
}

#[test]
fn the_gsd_reader_reads_the_trajectory_and_a_snapshot() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let cfg = Config::from_toml(
        "[particles]\ncount = 200\n[shear]\ninertial_number = 0.3\n[run]\nstrain = 0.6\n\
         [trajectory]\nevery_strain = 0.1\nsize_bins = 4\n",
    )
    .unwrap();
    let outcome = run(&cfg, &out, &mut Silent).unwrap();
    let sim = &outcome.simulation;
    let g = read_with_gsd(&out.join("trajectory.gsd"));
    let frames = g["frames"].as_u64().unwrap();
    // Every trajectory_steps from the start of shear, and the final state.
    let every = cfg.derived().trajectory_steps;
    let expected = sim.step_count() / every + 1 + (sim.step_count() % every != 0) as u64;
    assert_eq!(frames, expected);
    assert!(frames >= 7);
    assert_eq!(g["step"].as_u64().unwrap(), sim.step_count());
    check_frame(&g, sim, &cfg);
    assert_eq!(g["types"].as_array().unwrap().len(), 4);
    assert_eq!(g["shapes"][0]["type"], "ConvexPolyhedron");

    // The final state itself, through `rodflow snapshot` of the last checkpoint.
    let snap = dir.path().join("final.gsd");
    let status = Command::new(env!("CARGO_BIN_EXE_rodflow"))
        .arg("snapshot")
        .arg(&out)
        .arg("--out")
        .arg(&snap)
        .output()
        .unwrap();
    assert!(
        status.status.success(),
        "{}",
        String::from_utf8_lossy(&status.stderr)
    );
    let s = read_with_gsd(&snap);
    assert_eq!(s["frames"].as_u64().unwrap(), 1);
    assert_eq!(s["step"].as_u64().unwrap(), sim.step_count());
    check_frame(&s, sim, &cfg);
}
