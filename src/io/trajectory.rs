//! Trajectory frames in the HOOMD schema (`trajectory.gsd`), for OVITO,
//! HOOMD-blue or the `gsd` Python package.
//!
//! Conventions:
//! - particles in the order of their identity `id` (stable over the run);
//! - box `[L_x, L_y, L_z, xy, 0, 0]` with the tilt `xy = offset / L_y`,
//!   the Lees-Edwards image offset wrapped to `[-L_x/2, L_x/2)`: the
//!   sheared periodic images are exactly the images of this triclinic box.
//!   Positions are centred on the origin and wrapped into the tilted cell
//!   (`x` shifted by multiples of `L_x` only);
//! - `particles/orientation`: `(w, x, y, z)`, the rotation taking the
//!   body `z` axis to the rod axis;
//! - shapes: one particle type per bin of the size distribution
//!   (`trajectory.size_bins`, equal widths of the scale factor), each a
//!   `ConvexPolyhedron` with the two vertices `(0, 0, +-h)` and
//!   `rounding_radius = R` of the bin's central size (a sphere for
//!   `alpha = 1`); each particle's true diameter `2 R` is in
//!   `particles/diameter`, the bin error is at most half a bin width;
//! - `particles/velocity`: lab frame (mean flow included);
//!   `log/particles/velocity_fluctuation`: `v - gamma_dot y x`;
//!   `log/particles/angular_velocity`: world frame;
//!   `log/particles/contacts`: number of touching neighbours (uint32);
//! - `configuration/step`: shear step (0 at the start of shear); frames
//!   every `trajectory.every_strain` from the start of shear and one of the
//!   final state.
//!
//! Single precision, as HOOMD schema 1.4 readers expect.

use super::gsd::{Chunk, GsdWriter};
use crate::config::Config;
use crate::sim::Simulation;
use glam::DVec3;

pub const SCHEMA: &str = "hoomd";
pub const SCHEMA_VERSION: (u16, u16) = (1, 4);

/// A new, empty trajectory file.
pub fn create(path: &std::path::Path) -> std::io::Result<GsdWriter> {
    GsdWriter::create(
        path,
        &format!("rodflow {}", env!("CARGO_PKG_VERSION")),
        SCHEMA,
        SCHEMA_VERSION,
    )
}

/// Number of touching pairs of each particle (by index).
pub fn contact_numbers(sim: &Simulation) -> Vec<u32> {
    let mut z = vec![0u32; sim.particles.len()];
    for (pair, _) in sim.neighbours.pairs.touching() {
        z[pair.i as usize] += 1;
        z[pair.j as usize] += 1;
    }
    z
}

/// Bin of each size scale factor and the central scale of every bin.
fn size_bins(config: &Config, sim: &Simulation) -> (Vec<u32>, Vec<f64>) {
    let (lo, hi) = config.scale_range();
    let bins = if hi > lo {
        config.trajectory.size_bins.max(1)
    } else {
        1
    };
    let width = (hi - lo) / bins as f64;
    let r0 = 0.5 * config.particles.diameter;
    let of = |radius: f64| -> u32 {
        if bins == 1 {
            0
        } else {
            (((radius / r0 - lo) / width).floor().max(0.0) as usize).min(bins - 1) as u32
        }
    };
    let typeid = sim.particles.radius.iter().map(|&r| of(r)).collect();
    let centres = (0..bins)
        .map(|b| {
            if bins == 1 {
                0.5 * (lo + hi)
            } else {
                lo + (b as f64 + 0.5) * width
            }
        })
        .collect();
    (typeid, centres)
}

/// The type names and HOOMD shape specifications (JSON) of the size bins.
pub fn type_shapes(config: &Config, centres: &[f64]) -> (Vec<String>, Vec<String>) {
    let d = config.particles.diameter;
    let alpha = config.particles.aspect_ratio;
    centres
        .iter()
        .enumerate()
        .map(|(k, s)| {
            let radius = 0.5 * d * s;
            let h = 0.5 * d * s * (alpha - 1.0);
            let shape = if h > 0.0 {
                format!(
                    "{{\"type\": \"ConvexPolyhedron\", \"rounding_radius\": {radius}, \
                     \"vertices\": [[0.0, 0.0, {}], [0.0, 0.0, {h}]]}}",
                    -h
                )
            } else {
                format!("{{\"type\": \"Sphere\", \"diameter\": {}}}", 2.0 * radius)
            };
            (format!("rod{k}"), shape)
        })
        .unzip()
}

/// The chunks of one frame; `first` adds the data that do not change
/// (types, shapes, diameters, moments of inertia).
pub fn frame(sim: &Simulation, config: &Config, first: bool) -> Vec<Chunk> {
    let p = &sim.particles;
    let n = p.len();
    let mut by_id = vec![0usize; n];
    for (k, &id) in p.id.iter().enumerate() {
        by_id[id as usize] = k;
    }
    let b = &sim.domain;
    let off = b.offset - b.lx * (b.offset / b.lx).round();
    let xy = off / b.ly;
    let wrapped = |x: DVec3| -> [f32; 3] {
        let mut c = DVec3::new(x.x - 0.5 * b.lx, x.y, x.z - 0.5 * b.lz);
        c.x -= b.lx * ((c.x - xy * c.y) / b.lx + 0.5).floor();
        [c.x as f32, c.y as f32, c.z as f32]
    };
    let mut chunks = vec![
        Chunk::u64("configuration/step", [sim.step]),
        Chunk::f32(
            "configuration/box",
            1,
            [b.lx, b.ly, b.lz, xy, 0.0, 0.0].map(|v| v as f32),
        ),
        Chunk::u32("particles/N", 1, [n as u32]),
        Chunk::f32(
            "particles/position",
            3,
            by_id.iter().flat_map(|&k| wrapped(p.pos[k])),
        ),
        Chunk::f32(
            "particles/orientation",
            4,
            by_id.iter().flat_map(|&k| {
                let q = p.orient[k];
                [q.w, q.x, q.y, q.z].map(|v| v as f32)
            }),
        ),
        Chunk::f32(
            "particles/velocity",
            3,
            by_id
                .iter()
                .flat_map(|&k| p.vel[k].to_array().map(|v| v as f32)),
        ),
        Chunk::f32(
            "log/particles/velocity_fluctuation",
            3,
            by_id.iter().flat_map(|&k| {
                (p.vel[k] - b.streaming_velocity(p.pos[k]))
                    .to_array()
                    .map(|v| v as f32)
            }),
        ),
        Chunk::f32(
            "log/particles/angular_velocity",
            3,
            by_id
                .iter()
                .flat_map(|&k| p.omega[k].to_array().map(|v| v as f32)),
        ),
    ];
    let z = contact_numbers(sim);
    chunks.push(Chunk::u32(
        "log/particles/contacts",
        1,
        by_id.iter().map(|&k| z[k]),
    ));
    if first {
        let (typeid, centres) = size_bins(config, sim);
        let (names, shapes) = type_shapes(config, &centres);
        chunks.push(Chunk::u8("configuration/dimensions", [3]));
        chunks.push(Chunk::strings("particles/types", &names));
        chunks.push(Chunk::strings("particles/type_shapes", &shapes));
        chunks.push(Chunk::u32(
            "particles/typeid",
            1,
            by_id.iter().map(|&k| typeid[k]),
        ));
        chunks.push(Chunk::f32(
            "particles/diameter",
            1,
            by_id.iter().map(|&k| (2.0 * p.radius[k]) as f32),
        ));
        chunks.push(Chunk::f32(
            "particles/mass",
            1,
            by_id.iter().map(|&k| p.mass[k] as f32),
        ));
        chunks.push(Chunk::f32(
            "particles/moment_inertia",
            3,
            by_id.iter().flat_map(|&k| {
                [p.inertia_perp[k], p.inertia_perp[k], p.inertia_par[k]].map(|v| v as f32)
            }),
        ));
    }
    chunks
}
