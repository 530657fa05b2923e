//! The distribution observers of the shear phase, each on its own strain
//! schedule, and their output files.
//!
//! Each observer accumulates into blocks of `output.block_strain`; at the
//! end of the run the blocks that start at or after the end of the
//! transient are summed, so the distributions cover the same steady window
//! as the means of `summary.json`. Off (`enabled = false`), an observer
//! costs one comparison per step.
//!
//! Files (written at the end, atomically), described with their units and
//! normalisation in `observables.json`:
//! - `orientation_histograms.csv`: `angle_deg, p_theta, p_phi` (pdfs per radian);
//! - `velocity_distribution.csv`: `v_over_rms, p_x, p_y, p_z`;
//! - `velocity_autocorrelation.csv`: `strain_lag, C, C_x, C_y, C_z`;
//! - `local_deformation.csv`: `rate_over_gamma_dot, p_eps, p_omega`;
//! - `surface_map.csv`: one row per surface element (see `observe::surface`).

use super::deformation::{local_rates, RateHistograms};
use super::orientation::AngleHistograms;
use super::surface::SurfaceMap;
use super::velocity::{fluctuations_by_id, Autocorrelation, VelocityHistogram};
use crate::config::Config;
use crate::io::write_atomic;
use crate::sim::Simulation;
use serde::{Deserialize, Serialize};
use serde_json::{json, Value};
use std::path::Path;

/// Sum of two accumulators of one kind.
pub trait Merge: Clone {
    fn merge_from(&mut self, other: &Self);
    /// An empty accumulator to start the next block with (it may take
    /// over state that must go on, like the autocorrelation's frames).
    fn next_block(&mut self) -> Self;
}

macro_rules! mergeable {
    ($t:ty, $new:expr) => {
        impl Merge for $t {
            fn merge_from(&mut self, other: &Self) {
                self.merge(other)
            }
            fn next_block(&mut self) -> Self {
                let f: fn(&mut $t) -> $t = $new;
                f(self)
            }
        }
    };
}

mergeable!(AngleHistograms, |h| AngleHistograms::new(h.theta.len()));
mergeable!(VelocityHistogram, |h| VelocityHistogram::new(
    h.counts[0].len(),
    h.range
));
mergeable!(Autocorrelation, |a| a.next_block_taking_frames());
mergeable!(RateHistograms, |h| RateHistograms::new(
    h.eps.len(),
    h.lo,
    h.hi
));
mergeable!(SurfaceMap, |m| SurfaceMap::new(m.rings, m.zones, m.sectors));

/// An accumulator split in blocks of strain, on its own schedule.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Blocked<T> {
    /// `(start strain, accumulator)`.
    pub blocks: Vec<(f64, T)>,
    pub every_strain: f64,
    /// Strain of the next sample.
    pub next: f64,
}

impl<T: Merge> Blocked<T> {
    fn new(first: T, every_strain: f64) -> Self {
        Self {
            blocks: vec![(0.0, first)],
            every_strain,
            next: 0.0,
        }
    }

    /// The accumulator to add a sample at `strain` to, if one is due.
    fn due(&mut self, strain: f64, block: f64) -> Option<&mut T> {
        if strain < self.next {
            return None;
        }
        self.next += self.every_strain
            * ((strain - self.next) / self.every_strain).floor().max(0.0)
            + self.every_strain;
        let start = (strain / block).floor() * block;
        let last = self.blocks.last().expect("one block").0;
        if start > last {
            let fresh = self.blocks.last_mut().unwrap().1.next_block();
            self.blocks.push((start, fresh));
        }
        Some(&mut self.blocks.last_mut().unwrap().1)
    }

    /// Sum of the blocks starting at or after `from` (the last block if
    /// none does), with the strain window and number of blocks.
    fn total(&self, from: f64) -> (T, f64, usize) {
        let eps = 1e-9 * self.every_strain;
        let mut chosen = self.blocks.iter().filter(|b| b.0 >= from - eps);
        let (start, mut sum, mut n) = match chosen.next() {
            Some(b) => (b.0, b.1.clone(), 1),
            None => {
                let b = self.blocks.last().expect("one block");
                (b.0, b.1.clone(), 1)
            }
        };
        for b in chosen {
            sum.merge_from(&b.1);
            n += 1;
        }
        (sum, start, n)
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Observers {
    pub block_strain: f64,
    pub orientation: Option<Blocked<AngleHistograms>>,
    pub velocity: Option<Blocked<VelocityHistogram>>,
    pub autocorrelation: Option<Blocked<Autocorrelation>>,
    pub deformation: Option<Blocked<RateHistograms>>,
    pub surface: Option<Blocked<SurfaceMap>>,
    region_fraction: f64,
}

impl Observers {
    pub fn new(config: &Config) -> Self {
        let (o, v, g, s) = (
            &config.orientation,
            &config.velocity,
            &config.deformation,
            &config.surface,
        );
        let lags = (v.acf_window / v.acf_interval).round() as usize + 1;
        Self {
            block_strain: config.output.block_strain,
            orientation: o
                .enabled
                .then(|| Blocked::new(AngleHistograms::new(o.bins), o.every_strain)),
            velocity: v
                .enabled
                .then(|| Blocked::new(VelocityHistogram::new(v.bins, v.range), v.every_strain)),
            autocorrelation: v
                .enabled
                .then(|| Blocked::new(Autocorrelation::new(v.acf_interval, lags), v.acf_interval)),
            deformation: g
                .enabled
                .then(|| Blocked::new(RateHistograms::new(g.bins, g.min, g.max), g.every_strain)),
            surface: s.enabled.then(|| {
                Blocked::new(
                    SurfaceMap::new(s.belt_rings, s.cap_zones, s.sectors),
                    s.every_strain,
                )
            }),
            region_fraction: g.region_fraction,
        }
    }

    /// Sample whatever is due at the current strain (every shear step).
    pub fn observe(&mut self, sim: &Simulation) {
        let (strain, block) = (sim.strain, self.block_strain);
        if let Some(h) = self.orientation.as_mut().and_then(|b| b.due(strain, block)) {
            h.add(&sim.particles.axis);
        }
        if let Some(h) = self.velocity.as_mut().and_then(|b| b.due(strain, block)) {
            h.add(&fluctuations_by_id(&sim.particles, &sim.domain));
        }
        if let Some(a) = self
            .autocorrelation
            .as_mut()
            .and_then(|b| b.due(strain, block))
        {
            a.add(fluctuations_by_id(&sim.particles, &sim.domain));
        }
        if let Some(h) = self.deformation.as_mut().and_then(|b| b.due(strain, block)) {
            h.add(&local_rates(
                &sim.particles,
                &sim.domain,
                self.region_fraction,
            ));
        }
        if let Some(m) = self.surface.as_mut().and_then(|b| b.due(strain, block)) {
            m.add(sim);
        }
    }

    /// Write the distribution files over the blocks from strain `from` and
    /// return their description (also written as `observables.json`).
    pub fn write(&self, dir: &Path, from: f64, config: &Config) -> std::io::Result<Value> {
        let mut files = serde_json::Map::new();
        let window = |start: f64, n: usize| json!({"from_strain": start, "blocks": n, "block_strain": self.block_strain});
        if let Some(b) = &self.orientation {
            let (h, start, n) = b.total(from);
            write_csv(
                &dir.join("orientation_histograms.csv"),
                &["angle_deg", "p_theta", "p_phi"],
                &h.table(),
            )?;
            files.insert("orientation_histograms.csv".into(), json!({
                "columns": {
                    "angle_deg": "bin centre, degrees in [-90, 90)",
                    "p_theta": "pdf of the in-plane angle theta = atan2(e_y, e_x) mod pi, per radian",
                    "p_phi": "pdf of the out-of-plane angle phi = atan2(e_z, e_x) mod pi, per radian",
                },
                "samples": h.theta.iter().sum::<u64>(),
                "window": window(start, n),
            }));
        }
        if let Some(b) = &self.velocity {
            let (h, start, n) = b.total(from);
            write_csv(
                &dir.join("velocity_distribution.csv"),
                &["v_over_rms", "p_x", "p_y", "p_z"],
                &h.table(),
            )?;
            files.insert("velocity_distribution.csv".into(), json!({
                "columns": {
                    "v_over_rms": "bin centre of v*_a / rms(v*_a), the rms of the same sample",
                    "p_x": "pdf of the x (flow) component", "p_y": "pdf of the y (gradient) component", "p_z": "pdf of the z (vorticity) component",
                },
                "outside_range": h.outside,
                "window": window(start, n),
            }));
        }
        if let Some(b) = &self.autocorrelation {
            let (a, start, n) = b.total(from);
            write_csv(
                &dir.join("velocity_autocorrelation.csv"),
                &["strain_lag", "C", "C_x", "C_y", "C_z"],
                &a.table(),
            )?;
            files.insert("velocity_autocorrelation.csv".into(), json!({
                "columns": {
                    "strain_lag": "lag gamma_dot tau",
                    "C": "<v*(t).v*(t+tau)> / <v*(t).v*(t)> over particles and time origins",
                    "C_x": "the same for the x component", "C_y": "y component", "C_z": "z component",
                },
                "window": window(start, n),
            }));
        }
        if let Some(b) = &self.deformation {
            let (h, start, n) = b.total(from);
            write_csv(
                &dir.join("local_deformation.csv"),
                &["rate_over_gamma_dot", "p_eps", "p_omega"],
                &h.table(),
            )?;
            files.insert(
                "local_deformation.csv".into(),
                json!({
                    "columns": {
                        "rate_over_gamma_dot": "bin centre, in units of gamma_dot",
                        "p_eps": "pdf of the local pure shear rate (G_xy + G_yx)/2 / gamma_dot",
                        "p_omega": "pdf of the local angular velocity (G_xy - G_yx)/2 / gamma_dot",
                    },
                    "region_fraction": self.region_fraction,
                    "regions_sampled": h.eps.iter().sum::<u64>() + h.outside[0],
                    "outside_range": h.outside,
                    "window": window(start, n),
                }),
            );
        }
        if let Some(b) = &self.surface {
            let (m, start, n) = b.total(from);
            files.insert(
                "surface_map.csv".into(),
                write_surface(dir, &m, config, window(start, n))?,
            );
        }
        let description = Value::Object(files);
        let mut text = serde_json::to_string_pretty(&description).expect("json");
        text.push('\n');
        write_atomic(&dir.join("observables.json"), text.as_bytes())?;
        Ok(description)
    }
}

fn write_surface(
    dir: &Path,
    m: &SurfaceMap,
    config: &Config,
    window: Value,
) -> std::io::Result<Value> {
    let pc = &config.particles;
    let (r, h) = (
        0.5 * pc.diameter,
        0.5 * pc.diameter * (pc.aspect_ratio - 1.0),
    );
    let area = std::f64::consts::TAU * r * 2.0 * h + 4.0 * std::f64::consts::PI * r * r;
    let grains = m.grain_samples.max(1.0);
    let n = pc.count as f64;
    let p_y = config.shear.pressure;
    let shear_power = m.shear_power / m.samples.max(1) as f64;
    let mut rows = Vec::new();
    let mut text_rows = Vec::new();
    for e in 0..m.force.len() {
        let (part, band, sector, range, az, a_k) = m.geometry(e, r, h);
        let f = m.force[e] / grains;
        let power = m.power[e] / grains;
        // Elements of zero area (the belt of a sphere) get 0.
        let (force_norm, power_norm) = if a_k > 0.0 {
            (
                f.length() / (a_k * p_y),
                n * power * area / (shear_power * a_k),
            )
        } else {
            (0.0, 0.0)
        };
        rows.push((part, band, sector));
        text_rows.push(vec![
            e as f64,
            band as f64,
            sector as f64,
            range[0],
            range[1],
            az[0],
            az[1],
            a_k,
            m.hits[e] as f64 / grains,
            f.x,
            f.y,
            f.z,
            force_norm,
            power_norm,
        ]);
    }
    let header = [
        "element",
        "part",
        "band",
        "sector",
        "range_min",
        "range_max",
        "azimuth_min_deg",
        "azimuth_max_deg",
        "area",
        "contacts_per_grain",
        "force_x",
        "force_y",
        "force_z",
        "force_norm",
        "power_norm",
    ];
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(header).expect("in memory");
    for ((part, _, _), v) in rows.iter().zip(&text_rows) {
        let mut rec: Vec<String> = vec![format!("{}", v[0] as usize), part.name().to_string()];
        rec.extend(v[1..3].iter().map(|x| format!("{}", *x as usize)));
        rec.extend(v[3..].iter().map(|x| x.to_string()));
        w.write_record(&rec).expect("in memory");
    }
    write_atomic(
        &dir.join("surface_map.csv"),
        &w.into_inner().expect("in memory"),
    )?;
    Ok(json!({
        "columns": {
            "element": "element index",
            "part": "belt, top_cap (+z end of the body axis) or bottom_cap",
            "band": "belt: ring from the bottom; caps: zone from the tip",
            "sector": "azimuth sector around the body axis",
            "range_min": "belt: axial coordinate (d); caps: polar angle from the tip (degrees)",
            "range_max": "upper end of the same",
            "azimuth_min_deg": "azimuth of the body frame, degrees",
            "azimuth_max_deg": "upper end of the same",
            "area": "element area A_k of a grain of the mean size (d^2)",
            "contacts_per_grain": "contacts on the element per grain and sample",
            "force_x": "body-frame x of <F_k>, the mean force on the element per grain and sample (k d)",
            "force_y": "body-frame y of <F_k>",
            "force_z": "body-frame z (along the axis) of <F_k>",
            "force_norm": "|<F_k>| / (A_k p_y) (the paper's Fig. 8, first columns)",
            "power_norm": "N <P_k> A / (sigma_xy gamma_dot V A_k) (Fig. 8, second columns; averages to 1 over the surface)",
        },
        "samples": m.samples,
        "grain_area": area,
        "p_y": p_y,
        "mean_shear_power": shear_power,
        "window": window,
    }))
}

fn write_csv<const K: usize>(
    path: &Path,
    header: &[&str],
    rows: &[[f64; K]],
) -> std::io::Result<()> {
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(header).expect("in memory");
    for r in rows {
        w.write_record(r.iter().map(|v| v.to_string()))
            .expect("in memory");
    }
    write_atomic(path, &w.into_inner().expect("in memory"))
}
