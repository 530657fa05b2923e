//! Force and dissipation maps on the grain surface, in the body frame
//! (axis `+z`; the body `x` axis is arbitrary but follows the grain).
//!
//! Elements: the cylindrical belt in `rings` rings along the axis, each
//! cap in `zones` zones of equal polar angle from its tip (`0` at the tip,
//! `90` degrees at the rim), everything in `sectors` sectors of azimuth.
//! A sphere (`alpha = 1`) has no belt: its two "caps" are its hemispheres.
//!
//! Each contact puts, on both grains, the contact force on that grain
//! (rotated into its body frame) and half the power the contact
//! dissipates into the element holding the contact point. Averages are per
//! grain and per sample. The normalisations of the paper's Fig. 8:
//! force `|<F_k>| / (A_k p_y)`, dissipation
//! `N <P_k> A / (sigma_xy gamma_dot V A_k)`, with `A_k` and `A` the
//! element and total areas of a grain of the mean size; the dissipation
//! map averages to 1 over the surface when the power balance closes.

use super::observable::mergeable;
use crate::sim::Simulation;
use glam::DVec3;
use serde::{Deserialize, Serialize};
use std::f64::consts::{PI, TAU};

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Part {
    Belt,
    TopCap,
    BottomCap,
}

impl Part {
    pub fn name(self) -> &'static str {
        match self {
            Part::Belt => "belt",
            Part::TopCap => "top_cap",
            Part::BottomCap => "bottom_cap",
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SurfaceMap {
    pub rings: usize,
    pub zones: usize,
    pub sectors: usize,
    /// Sum of body-frame forces per element.
    pub force: Vec<DVec3>,
    pub power: Vec<f64>,
    pub hits: Vec<u64>,
    /// `sum over samples of N`: grain-samples.
    pub grain_samples: f64,
    /// Sum over samples of `sigma_xy gamma_dot V`.
    pub shear_power: f64,
    pub samples: u64,
}

impl SurfaceMap {
    pub fn new(rings: usize, zones: usize, sectors: usize) -> Self {
        let n = (rings + 2 * zones) * sectors;
        Self {
            rings,
            zones,
            sectors,
            force: vec![DVec3::ZERO; n],
            power: vec![0.0; n],
            hits: vec![0; n],
            grain_samples: 0.0,
            shear_power: 0.0,
            samples: 0,
        }
    }

    /// Element of a body-frame point `b` on a grain of half length `h`:
    /// rings first (from bottom to top), then top cap zones, then bottom.
    pub fn element(&self, b: DVec3, h: f64) -> usize {
        let sector =
            (((b.y.atan2(b.x) + PI) / TAU * self.sectors as f64) as usize).min(self.sectors - 1);
        let polar = |c: DVec3| (c.z.abs() / c.length().max(1e-300)).clamp(0.0, 1.0).acos();
        let zone =
            |c: DVec3| ((polar(c) / (0.5 * PI) * self.zones as f64) as usize).min(self.zones - 1);
        let band = if h > 0.0 && b.z.abs() < h {
            ((b.z + h) / (2.0 * h) * self.rings as f64) as usize
        } else if b.z >= 0.0 {
            self.rings + zone(b - DVec3::new(0.0, 0.0, h))
        } else {
            self.rings + self.zones + zone(b + DVec3::new(0.0, 0.0, h))
        };
        band.min(self.rings + 2 * self.zones - 1) * self.sectors + sector
    }

    /// Add the contacts of the current state.
    pub fn add(&mut self, sim: &Simulation) {
        let p = &sim.particles;
        for (pair, detail) in sim.neighbours.pairs.touching() {
            for (k, arm, force) in [
                (pair.i as usize, detail.arm_i, detail.force),
                (pair.j as usize, detail.arm_j, -detail.force),
            ] {
                let inv = p.orient[k].inverse();
                let e = self.element(inv * arm, p.half_length[k]);
                self.force[e] += inv * force;
                self.power[e] += 0.5 * detail.power as f64;
                self.hits[e] += 1;
            }
        }
        self.grain_samples += p.len() as f64;
        self.shear_power += sim.stress()[0][1] * sim.domain.shear_rate * sim.domain.volume();
        self.samples += 1;
    }

    pub fn merge(&mut self, other: &Self) {
        for e in 0..self.force.len() {
            self.force[e] += other.force[e];
            self.power[e] += other.power[e];
            self.hits[e] += other.hits[e];
        }
        self.grain_samples += other.grain_samples;
        self.shear_power += other.shear_power;
        self.samples += other.samples;
    }

    /// Geometry of element `e` for a grain of radius `r` and half length
    /// `h`: part, ring or zone, sector, the axial range (belt, over `d`) or
    /// polar range (caps, degrees), the azimuth range (degrees), the area.
    pub fn geometry(
        &self,
        e: usize,
        r: f64,
        h: f64,
    ) -> (Part, usize, usize, [f64; 2], [f64; 2], f64) {
        let (band, sector) = (e / self.sectors, e % self.sectors);
        let az = [
            -180.0 + 360.0 * sector as f64 / self.sectors as f64,
            -180.0 + 360.0 * (sector + 1) as f64 / self.sectors as f64,
        ];
        let s = self.sectors as f64;
        if band < self.rings {
            let z0 = -h + 2.0 * h * band as f64 / self.rings as f64;
            let z1 = -h + 2.0 * h * (band + 1) as f64 / self.rings as f64;
            (
                Part::Belt,
                band,
                sector,
                [z0, z1],
                az,
                TAU * r * (z1 - z0) / s,
            )
        } else {
            let (part, zone) = if band < self.rings + self.zones {
                (Part::TopCap, band - self.rings)
            } else {
                (Part::BottomCap, band - self.rings - self.zones)
            };
            let a0 = 0.5 * PI * zone as f64 / self.zones as f64;
            let a1 = 0.5 * PI * (zone + 1) as f64 / self.zones as f64;
            let area = TAU * r * r * (a0.cos() - a1.cos()) / s;
            (
                part,
                zone,
                sector,
                [a0.to_degrees(), a1.to_degrees()],
                az,
                area,
            )
        }
    }
}

mergeable!(SurfaceMap, |m| SurfaceMap::new(m.rings, m.zones, m.sectors));

impl crate::observe::observable::Observable for SurfaceMap {
    const FILE: &'static str = "surface_map.csv";

    fn from_config(config: &crate::config::Config) -> Option<(Self, f64)> {
        let s = &config.surface;
        s.enabled.then(|| {
            (
                SurfaceMap::new(s.belt_rings, s.cap_zones, s.sectors),
                s.every_strain,
            )
        })
    }

    fn sample(&mut self, sim: &Simulation, _: &crate::config::Config) {
        self.add(sim);
    }

    fn write(
        &self,
        dir: &std::path::Path,
        config: &crate::config::Config,
        window: serde_json::Value,
    ) -> std::io::Result<serde_json::Value> {
        write_surface(dir, self, config, window)
    }
}

fn write_surface(
    dir: &std::path::Path,
    m: &SurfaceMap,
    config: &crate::config::Config,
    window: serde_json::Value,
) -> std::io::Result<serde_json::Value> {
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
    crate::io::write_atomic(
        &dir.join("surface_map.csv"),
        &w.into_inner().expect("in memory"),
    )?;
    Ok(serde_json::json!({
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn elements_cover_the_surface_once() {
        let m = SurfaceMap::new(6, 4, 8);
        let (r, h) = (0.5, 0.5);
        let total: f64 = (0..m.force.len()).map(|e| m.geometry(e, r, h).5).sum();
        let area = TAU * r * 2.0 * h + 4.0 * PI * r * r;
        assert!((total - area).abs() < 1e-12);
        // Points land in the element whose geometry contains them.
        for (b, part) in [
            (DVec3::new(0.5, 0.0, 0.1), Part::Belt),
            (DVec3::new(0.0, 0.0, 1.0), Part::TopCap),
            (DVec3::new(0.1, 0.1, -0.95), Part::BottomCap),
        ] {
            let e = m.element(b, h);
            let (p, _, _, range, az, _) = m.geometry(e, r, h);
            assert_eq!(p, part);
            let a = b.y.atan2(b.x).to_degrees();
            assert!(a >= az[0] && a <= az[1]);
            if part == Part::Belt {
                assert!(b.z >= range[0] && b.z <= range[1]);
            }
        }
        // The tip is zone 0 of its cap, the rim the last zone.
        let tip = m.element(DVec3::new(0.0, 1e-9, 1.0), h);
        assert_eq!(m.geometry(tip, r, h).1, 0);
        let rim = m.element(DVec3::new(0.5, 0.0, 0.5 + 1e-6), h);
        assert_eq!(m.geometry(rim, r, h).0, Part::TopCap);
        assert_eq!(m.geometry(rim, r, h).1, 3);
    }
}
