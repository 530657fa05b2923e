//! `rodflow bench`: the cost of a step on a fixed, steady sheared workload.
//!
//! The packing is prepared (placement, compression, `warmup` shear steps)
//! and then `steps` steps are timed with the engine's own stage timers.
//! Reported: particle-steps per second, seconds per stage, contacts and
//! pairs per particle, neighbour rebuilds, and memory per particle (the
//! engine's arrays, and the process's resident set). The same workload can
//! be written as a LAMMPS data file (spheres only) for `bench/lammps/`.

use crate::config::Config;
use crate::contact::Measure;
use crate::error::RunError;
use crate::prepare;
use crate::sim::timers::StageTimers;
use crate::sim::Simulation;
use serde::Serialize;
use std::io::Write;
use std::path::Path;
use std::time::Instant;

/// The workload.
#[derive(Clone, Debug)]
pub struct Workload {
    pub particles: usize,
    pub aspect_ratio: f64,
    pub friction: f64,
    pub inertial_number: f64,
    pub threads: usize,
    pub warmup: u64,
}

impl Workload {
    pub fn config(&self) -> Result<Config, RunError> {
        let text = format!(
            "[particles]\ncount = {}\naspect_ratio = {}\n[contact]\nfriction = {}\n\
             [shear]\ninertial_number = {}\n[run]\nthreads = {}\n",
            self.particles, self.aspect_ratio, self.friction, self.inertial_number, self.threads
        );
        Ok(Config::from_toml(&text)?)
    }

    /// The prepared, sheared packing (in the calling thread pool).
    pub fn prepare(&self) -> Result<Simulation, RunError> {
        let config = self.config()?;
        let (mut sim, _) = prepare::compressed_packing(&config, |_| {})?;
        prepare::start_shear(&mut sim, &config);
        for _ in 0..self.warmup {
            sim.step()?;
        }
        Ok(sim)
    }
}

#[derive(Clone, Debug, Serialize)]
pub struct Report {
    pub particles: usize,
    pub steps: u64,
    pub threads: usize,
    pub seconds: f64,
    pub particle_steps_per_second: f64,
    pub microseconds_per_particle_step: f64,
    pub stage_seconds: StageTimers,
    pub contacts_per_particle: f64,
    pub pairs_per_particle: f64,
    pub rebuilds: u64,
    pub engine_bytes_per_particle: f64,
    pub resident_bytes_per_particle: Option<f64>,
}

/// Time `steps` steps of `sim`, every `measure_every`-th measured in full
/// (as a run's steps are: `output.measure_every_steps`).
pub fn time(sim: &mut Simulation, steps: u64, measure_every: u64) -> Result<Report, RunError> {
    sim.timers = StageTimers::default();
    let builds = sim.neighbours.builds;
    let start = Instant::now();
    for k in 0..steps {
        sim.step_measured(if k % measure_every.max(1) == 0 {
            Measure::Full
        } else {
            Measure::Minimal
        })?;
    }
    let seconds = start.elapsed().as_secs_f64();
    let n = sim.particles.len();
    let rate = (n as u64 * steps) as f64 / seconds;
    Ok(Report {
        particles: n,
        steps,
        threads: rayon::current_num_threads(),
        seconds,
        particle_steps_per_second: rate,
        microseconds_per_particle_step: 1e6 / rate,
        stage_seconds: sim.timers,
        contacts_per_particle: sim.contacts.contacts as f64 / n as f64,
        pairs_per_particle: sim.neighbours.pairs.len() as f64 / n as f64,
        rebuilds: sim.neighbours.builds - builds,
        engine_bytes_per_particle: (sim.particles.heap_bytes() + sim.neighbours.heap_bytes())
            as f64
            / n as f64,
        resident_bytes_per_particle: resident_bytes().map(|b| b as f64 / n as f64),
    })
}

/// The resident set of this process (Linux), bytes.
pub fn resident_bytes() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmRSS:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

/// The LAMMPS variables of the same model: `dt`, `erate` (shear rate),
/// `kn` (= `kt`), `gamman` (normal damping per effective mass of the mean
/// pair: LAMMPS damps with `m_eff gamma_n v_n`, rodflow with `b v_n`,
/// `b = c sqrt(m_eff)`), `xmu`, `pyy`, `pdamp` (barostat time).
pub fn write_lammps_parameters(
    sim: &Simulation,
    config: &Config,
    path: &Path,
) -> std::io::Result<()> {
    let d = config.derived();
    let crate::contact::ContactModel::Linear(law) = &sim.law else {
        return Err(std::io::Error::other(
            "the LAMMPS input of `rodflow bench` is the linear law's (contact.law = \"linear\")",
        ));
    };
    let pc = &config.particles;
    let m = pc.density * std::f64::consts::PI / 6.0 * pc.diameter.powi(3);
    let m_eff = 0.5 * m;
    let gamma_n = law.damping_per_sqrt_mass / m_eff.sqrt();
    let mut out = std::fs::File::create(path)?;
    writeln!(out, "variable dt equal {}", sim.dt)?;
    writeln!(out, "variable erate equal {}", d.shear_rate)?;
    writeln!(out, "variable kn equal {}", law.normal_stiffness)?;
    writeln!(out, "variable kt equal {}", law.tangential_stiffness)?;
    writeln!(out, "variable gamman equal {gamma_n}")?;
    writeln!(out, "variable xmu equal {}", law.friction)?;
    writeln!(out, "variable pyy equal {}", config.shear.pressure)?;
    writeln!(out, "variable pdamp equal {}", 10.0 * d.collision_time)?;
    // The configured skin, not the adapted one of the moment: LAMMPS keeps
    // its skin fixed, and this is the one it was compared with before.
    writeln!(out, "variable skin equal {}", config.neighbour.skin)
}

/// Write a sphere packing as a LAMMPS data file (`atom_style sphere`,
/// triclinic box with the Lees-Edwards tilt; `id type diameter density x
/// y z`, then velocities and angular velocities).
pub fn write_lammps_data(sim: &Simulation, density: f64, path: &Path) -> std::io::Result<()> {
    let p = &sim.particles;
    let b = &sim.domain;
    assert!(
        p.half_length.iter().all(|h| *h == 0.0),
        "LAMMPS export is for spheres (aspect ratio 1)"
    );
    let off = b.offset - b.lx * (b.offset / b.lx).round();
    let mut out = std::io::BufWriter::new(std::fs::File::create(path)?);
    writeln!(out, "rodflow sheared sphere packing\n")?;
    writeln!(out, "{} atoms\n1 atom types\n", p.len())?;
    writeln!(out, "0 {} xlo xhi", b.lx)?;
    writeln!(out, "{} {} ylo yhi", -0.5 * b.ly, 0.5 * b.ly)?;
    writeln!(out, "0 {} zlo zhi", b.lz)?;
    writeln!(out, "{off} 0 0 xy xz yz\n")?;
    writeln!(out, "Atoms # sphere\n")?;
    let xy = off / b.ly;
    for k in 0..p.len() {
        let x = p.pos[k];
        // Into the tilted cell: x - xy (y - ylo) in [0, Lx).
        let mut xx = x.x;
        let s = xx - xy * (x.y + 0.5 * b.ly);
        xx -= b.lx * (s / b.lx).floor();
        writeln!(
            out,
            "{} 1 {} {} {} {} {}",
            k + 1,
            2.0 * p.radius[k],
            density,
            xx,
            x.y,
            x.z
        )?;
    }
    writeln!(out, "\nVelocities\n")?;
    for k in 0..p.len() {
        let (v, w) = (p.vel[k], p.omega[k]);
        writeln!(
            out,
            "{} {} {} {} {} {} {}",
            k + 1,
            v.x,
            v.y,
            v.z,
            w.x,
            w.y,
            w.z
        )?;
    }
    out.flush()
}
