//! Preparation of a sheared packing (seeded, reproducible):
//!
//! 1. draw the size scale factors (uniform, mean 1, standard deviation
//!    `polydispersity`) and random orientations;
//! 2. place the rods one by one at random positions in a dilute box
//!    (`initial_volume_fraction`), rejecting overlaps;
//! 3. compress isotropically: at the constant rate `compression_rate` while
//!    the pressure is below `p_y`, then with the proportional barostat, until
//!    the pressure is within `pressure_tolerance` of `p_y` and the kinetic
//!    energy per particle below `kinetic_tolerance p_y d^3`, both averaged
//!    over windows of 20 collision times;
//! 4. switch on the shear: velocities get the mean profile `gamma_dot y x`,
//!    the barostat controls `L_y` only, and clocks restart at zero.

use crate::config::Config;
use crate::contact::ContactModel;
use crate::domain::{BoxControl, LeesEdwardsBox};
use crate::error::SimError;
use crate::geometry::closest_points;
use crate::particles::{Particles, Spherocylinder};
use crate::sim::Simulation;
use glam::{DQuat, DVec3};
use rand::{Rng, RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use serde::{Deserialize, Serialize};

/// Outcome of the compression, for the log.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Compression {
    pub steps: u64,
    pub time: f64,
    pub converged: bool,
    pub pressure: f64,
    pub volume_fraction: f64,
}

/// Uniformly distributed random rotation (Shoemake).
pub fn random_orientation(rng: &mut impl Rng) -> DQuat {
    let (u1, u2, u3): (f64, f64, f64) = (rng.random(), rng.random(), rng.random());
    let tau = std::f64::consts::TAU;
    let (a, b) = ((1.0 - u1).sqrt(), u1.sqrt());
    DQuat::from_xyzw(
        a * (tau * u2).sin(),
        a * (tau * u2).cos(),
        b * (tau * u3).sin(),
        b * (tau * u3).cos(),
    )
}

/// Random non-overlapping placement in a dilute periodic box.
pub fn place(
    config: &Config,
    rng: &mut Xoshiro256PlusPlus,
) -> Result<(Particles, LeesEdwardsBox), SimError> {
    let pc = &config.particles;
    let (lo, hi) = config.scale_range();
    let shapes: Vec<Spherocylinder> = (0..pc.count)
        .map(|_| {
            let s = if hi > lo {
                rng.random_range(lo..hi)
            } else {
                1.0
            };
            Spherocylinder::new(pc.diameter * s, pc.aspect_ratio, pc.density)
        })
        .collect();
    let volume: f64 = shapes.iter().map(|s| s.volume()).sum();
    let phi0 = config.preparation.initial_volume_fraction;
    let (ax, az) = (config.box_shape.lx_over_ly, config.box_shape.lz_over_ly);
    let ly = (volume / phi0 / (ax * az)).cbrt();
    let domain = LeesEdwardsBox::new(ax * ly, ly, az * ly, 0.0);

    // Hash grid of already placed rods, cells at least one contact distance wide.
    let reach = shapes.iter().map(|s| s.length()).fold(0.0, f64::max);
    let n = [domain.lx, domain.ly, domain.lz].map(|l| ((l / reach).floor() as usize).max(1));
    let mut cells: Vec<Vec<u32>> = vec![Vec::new(); n[0] * n[1] * n[2]];
    let cell_of = |p: DVec3| {
        let f = [
            p.x / domain.lx,
            (p.y + 0.5 * domain.ly) / domain.ly,
            p.z / domain.lz,
        ];
        let c: Vec<usize> = (0..3)
            .map(|d| ((f[d] * n[d] as f64) as usize).min(n[d] - 1))
            .collect();
        [c[0], c[1], c[2]]
    };
    let mut particles = Particles::default();
    for shape in &shapes {
        let mut placed = false;
        for _attempt in 0..10_000 {
            let pos = DVec3::new(
                rng.random_range(0.0..domain.lx),
                rng.random_range(-0.5 * domain.ly..0.5 * domain.ly),
                rng.random_range(0.0..domain.lz),
            );
            let q = random_orientation(rng);
            let e = q * DVec3::Z;
            let c = cell_of(pos);
            let mut free = true;
            'search: for dz in -1i64..=1 {
                for dy in -1i64..=1 {
                    for dx in -1i64..=1 {
                        let k = [dx, dy, dz];
                        let cc: Vec<usize> = (0..3)
                            .map(|d| (c[d] as i64 + k[d]).rem_euclid(n[d] as i64) as usize)
                            .collect();
                        for &j in &cells[(cc[2] * n[1] + cc[1]) * n[0] + cc[0]] {
                            let j = j as usize;
                            let (dr, _) = domain.minimum_image(pos - particles.pos[j]);
                            let cp = closest_points(
                                dr,
                                e,
                                shape.half_length,
                                particles.axis[j],
                                particles.half_length[j],
                            );
                            let d = cp.separation(dr, e, particles.axis[j]).length();
                            if d < shape.radius + particles.radius[j] {
                                free = false;
                                break 'search;
                            }
                        }
                    }
                }
            }
            if free {
                let k = cell_of(pos);
                cells[(k[2] * n[1] + k[1]) * n[0] + k[0]].push(particles.len() as u32);
                particles.push(shape, pos, q);
                placed = true;
                break;
            }
        }
        if !placed {
            return Err(SimError::Placement {
                count: pc.count,
                phi: phi0,
            });
        }
    }
    Ok((particles, domain))
}

/// The dilute placed packing with the compression barostat switched on
/// (steps 1-2), ready for [`Compressor`].
pub fn initial_packing(config: &Config) -> Result<Simulation, SimError> {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(config.run.seed);
    let (particles, domain) = place(config, &mut rng)?;
    let d = config.derived();
    let mut sim = Simulation::new(
        particles,
        domain,
        ContactModel::of(config),
        BoxControl::for_compression(config),
        config.neighbour.skin,
        d.dt,
    )?;
    sim.max_overlap = config.run.max_overlap;
    sim.max_overlap_ratio = config.run.max_overlap_ratio;
    let skin = config.neighbour.skin;
    sim.neighbours.skin_range =
        config
            .neighbour
            .adaptive_skin
            .then_some(crate::neighbour::verlet::adaptive_skin_range(
                skin,
                config.particles.aspect_ratio,
            ));
    Ok(sim)
}

/// The compression (step 3) as a resumable state machine: call
/// [`Compressor::advance`] for every step until it says done. Its
/// state is part of a checkpoint.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Compressor {
    /// Steps per averaging window (20 collision times).
    window: u64,
    /// Step at which the compression gives up.
    max_steps: u64,
    target: f64,
    pressure_tolerance: f64,
    /// Kinetic energy per particle below which the packing is at rest.
    kinetic_limit: f64,
    p_sum: f64,
    ke_sum: f64,
    in_window: u64,
}

impl Compressor {
    /// For a packing at step `step` (0 for a fresh one).
    pub fn new(config: &Config, step: u64) -> Self {
        let d = config.derived();
        let prep = &config.preparation;
        Self {
            window: ((20.0 * d.collision_time / d.dt).round() as u64).max(10),
            max_steps: step + (prep.max_time * d.inertial_time / d.dt).ceil() as u64,
            target: config.shear.pressure,
            pressure_tolerance: prep.pressure_tolerance,
            kinetic_limit: prep.kinetic_tolerance
                * config.shear.pressure
                * config.particles.diameter.powi(3),
            p_sum: 0.0,
            ke_sum: 0.0,
            in_window: 0,
        }
    }

    /// One step of the compression: the step (measured in full), then its
    /// account. `Some(report)` when the packing is ready (or `max_time` is
    /// used up); `Err` if the state is unhealthy. The one loop of the
    /// preparation, which `rodflow run`, [`compressed_packing`] and the
    /// Python bindings drive.
    pub fn advance(&mut self, sim: &mut Simulation) -> Result<Option<Compression>, SimError> {
        sim.step()?;
        self.after_step(sim)
    }

    fn after_step(&mut self, sim: &mut Simulation) -> Result<Option<Compression>, SimError> {
        let p = sim.pressure();
        if p >= self.target {
            sim.box_control.end_fast_compression();
        }
        self.p_sum += p;
        self.ke_sum += sim.kinetic_energy() + sim.rotational_energy;
        self.in_window += 1;
        if self.in_window < self.window {
            return Ok(None);
        }
        sim.check_health()?;
        let w = self.window as f64;
        let (p_mean, ke_mean) = (self.p_sum / w, self.ke_sum / w / sim.particles.len() as f64);
        (self.p_sum, self.ke_sum, self.in_window) = (0.0, 0.0, 0);
        let converged = !sim.box_control.compressing_fast()
            && (p_mean / self.target - 1.0).abs() < self.pressure_tolerance
            && ke_mean < self.kinetic_limit;
        if converged || sim.step >= self.max_steps {
            return Ok(Some(Compression {
                steps: sim.step,
                time: sim.time,
                converged,
                pressure: sim.pressure(),
                volume_fraction: sim.volume_fraction(),
            }));
        }
        Ok(None)
    }
}

/// Place, compress and return the packing ready for shear (steps 1-3),
/// calling `progress` after every averaging window.
pub fn compressed_packing(
    config: &Config,
    mut progress: impl FnMut(&Simulation),
) -> Result<(Simulation, Compression), SimError> {
    let mut sim = initial_packing(config)?;
    let mut compressor = Compressor::new(config, 0);
    loop {
        if let Some(report) = compressor.advance(&mut sim)? {
            return Ok((sim, report));
        }
        if compressor.in_window == 0 {
            progress(&sim);
        }
    }
}

/// The densest a sheared packing is taken to become: random close packing
/// of spheres, and for rods at most [`DENSIFICATION`] times their prepared
/// volume fraction.
pub const SAFE_VOLUME_FRACTION: f64 = 0.64;

/// How much denser than prepared a packing of long rods may shear:
/// measured at most 1.26 (alpha = 8, mu_p = 0.4, I = 0.1: 0.38 -> 0.48;
/// 1.05-1.20 at alpha 5-20 in validation/long-rods/, at most 1.06 at
/// alpha <= 3 in the paper's grid), with room for slower and less
/// frictional flows.
pub const DENSIFICATION: f64 = 1.5;

/// The volume fraction a box prepared at `prepared` should stay wide
/// enough for: [`DENSIFICATION`] times it, at most [`SAFE_VOLUME_FRACTION`].
pub fn safe_volume_fraction(prepared: f64) -> f64 {
    (DENSIFICATION * prepared).min(SAFE_VOLUME_FRACTION)
}

/// At imposed pressure only `L_y` moves: rods that align pack denser than
/// they were prepared (at alpha = 8, 0.38 prepared, beyond 0.47 sheared),
/// and the box thins until its side is no longer wider than twice the
/// list cutoff. The warning, at the start of the shear, when that happens
/// below [`safe_volume_fraction`] of the prepared one: the volume fraction at which the run
/// would stop, and the particle count that is safe up to it (every side
/// scales as `count^(1/3)` at a given volume fraction). At imposed volume
/// the box goes to a known `L_y`: the warning when that is too thin (the
/// run will stop on the way), with the count that makes it 10 % wider
/// than needed.
pub fn thinning_warning(sim: &Simulation, config: &Config) -> Option<String> {
    let smallest_skin = sim
        .neighbours
        .skin_range
        .map_or(sim.neighbours.skin(), |r| r.0);
    let cutoff = sim.particles.max_contact_distance() + smallest_skin;
    let phi = sim.volume_fraction();
    let n = sim.particles.len();
    if let BoxControl::Volume(v) = &sim.box_control {
        if v.target_ly > 2.0 * cutoff {
            return None;
        }
        let target_phi = phi * sim.domain.ly / v.target_ly;
        return Some(format!(
            "at shear.volume_fraction = {target_phi:.3} the box's L_y becomes {:.2} d, not \
             wider than twice the longest contact distance plus the smallest skin \
             ({cutoff:.2} d): the run will stop when the box gets there; use \
             particles.count >= {} (or a lower shear.volume_fraction)",
            v.target_ly,
            count_for_width(n, v.target_ly, 2.0 * cutoff)
        ));
    }
    if config.shear.control != crate::config::ControlKind::Pressure {
        return None;
    }
    let at_failure = phi * sim.domain.ly / (2.0 * cutoff);
    let safe_phi = safe_volume_fraction(phi);
    if at_failure >= safe_phi {
        return None;
    }
    let safe = safe_count(n, at_failure, safe_phi);
    Some(format!(
        "with {n} particles the box becomes too thin for the neighbour search if the volume \
         fraction rises above {at_failure:.3} during the shear (L_y = {:.2} d now, at phi = \
         {phi:.3}; it must stay wider than twice the longest contact distance plus the \
         smallest skin, {cutoff:.2} d): the run would stop there. Long rods pack denser as \
         they align (measured: up to 1.26 times the prepared volume fraction), and at \
         imposed pressure only L_y shrinks; to be safe up to phi = {safe_phi:.3} ({} times \
         the prepared, at most {SAFE_VOLUME_FRACTION}) use particles.count >= {safe}",
        sim.domain.ly, DENSIFICATION
    ))
}

/// The particle count at which a box that thins too much at volume
/// fraction `at_failure` with `n` particles stays wide enough up to
/// `safe` (every side scales as `count^(1/3)` at a given volume
/// fraction).
pub fn safe_count(n: usize, at_failure: f64, safe: f64) -> u64 {
    (n as f64 * (safe / at_failure).powi(3)).ceil() as u64
}

/// The particle count at which a box side of `length` with `n` particles
/// becomes 10 % wider than `needed` at the same volume fraction and shape.
pub fn count_for_width(n: usize, length: f64, needed: f64) -> u64 {
    (n as f64 * (1.1 * needed / length).powi(3)).ceil() as u64
}

/// Turn a compressed packing into a sheared one (step 4).
pub fn start_shear(sim: &mut Simulation, config: &Config) {
    let d = config.derived();
    sim.domain.shear_rate = d.shear_rate;
    sim.domain.offset = 0.0;
    sim.box_control = BoxControl::for_shear(config, sim.particles.total_volume(), &sim.domain);
    for (x, v) in sim.particles.pos.iter().zip(sim.particles.vel.iter_mut()) {
        v.x += d.shear_rate * x.y;
    }
    sim.step = 0;
    sim.time = 0.0;
    sim.strain = 0.0;
    sim.timers = Default::default();
    // Refresh the kinetic stress for the new mean flow.
    sim.refresh_measurement();
}
