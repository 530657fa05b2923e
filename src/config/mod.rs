//! The run configuration: typed sections read from TOML, every value with a
//! documented default (`rodflow config` prints them all), validated before
//! anything runs. Units: mean diameter `d`, grain density `rho` and contact
//! stiffness `k` (all 1 by default) set length, mass and time.

pub mod keys;
pub mod overrides;
pub mod template;

use serde::{Deserialize, Serialize};

use crate::error::ConfigError;
use crate::particles::shape::Spherocylinder;

/// Fewest particles a region of the local deformation (`observe::deformation`)
/// needs for its velocity gradient; the configuration warns below 1.5 times it.
pub const MIN_REGION_PARTICLES: usize = 8;

#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Config {
    pub particles: ParticlesConfig,
    pub contact: ContactConfig,
    pub shear: ShearConfig,
    #[serde(rename = "box")]
    pub box_shape: BoxConfig,
    pub neighbour: NeighbourConfig,
    pub preparation: PreparationConfig,
    pub run: RunConfig,
    pub output: OutputConfig,
    pub checkpoint: CheckpointConfig,
    pub trajectory: TrajectoryConfig,
    pub orientation: OrientationConfig,
    pub velocity: VelocityConfig,
    pub deformation: DeformationConfig,
    pub surface: SurfaceConfig,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ParticlesConfig {
    pub count: usize,
    pub aspect_ratio: f64,
    pub polydispersity: f64,
    pub diameter: f64,
    pub density: f64,
}

impl Default for ParticlesConfig {
    fn default() -> Self {
        Self {
            count: 1000,
            aspect_ratio: 2.0,
            polydispersity: 0.1,
            diameter: 1.0,
            density: 1.0,
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ContactConfig {
    pub stiffness: f64,
    pub restitution: f64,
    pub friction: f64,
    pub clip_tensile: bool,
    pub law: LawKind,
    pub youngs_modulus: f64,
    pub poisson_ratio: f64,
    pub tangential_damping: f64,
}

impl Default for ContactConfig {
    fn default() -> Self {
        Self {
            stiffness: 1.0,
            restitution: 0.5,
            friction: 0.4,
            clip_tensile: false,
            law: LawKind::Linear,
            youngs_modulus: 100.0,
            poisson_ratio: 0.3,
            tangential_damping: 1.0,
        }
    }
}

/// The contact law (`contact.law`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LawKind {
    /// Linear spring-dashpot with a tangential spring of the same stiffness
    /// (the paper's): `contact.stiffness`, `contact.restitution`.
    Linear,
    /// Hertz normal force with Mindlin's tangential stiffness:
    /// `contact.youngs_modulus`, `contact.poisson_ratio`,
    /// `contact.restitution`, `contact.tangential_damping`.
    HertzMindlin,
}

impl LawKind {
    /// The `[contact]` keys only this law reads: with the other law they
    /// are left out of `config.toml` and of the hash, so that adding them
    /// changed neither for the linear runs made before.
    pub fn foreign_keys(self) -> &'static [&'static str] {
        match self {
            LawKind::Linear => &[
                "law",
                "youngs_modulus",
                "poisson_ratio",
                "tangential_damping",
            ],
            LawKind::HertzMindlin => &[],
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ShearConfig {
    pub inertial_number: f64,
    pub pressure: f64,
    pub control: ControlKind,
    pub barostat_gain: f64,
    pub volume_fraction: f64,
}

impl Default for ShearConfig {
    fn default() -> Self {
        Self {
            inertial_number: 0.1,
            pressure: 1e-3,
            control: ControlKind::Pressure,
            barostat_gain: 1.0,
            volume_fraction: 0.0,
        }
    }
}

/// What holds the box during the shear (`shear.control`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ControlKind {
    /// Imposed normal stress: the barostat adjusts `L_y` so that
    /// `<p_yy> = p_y` (the paper's).
    Pressure,
    /// Imposed volume: `L_y` goes to the volume fraction
    /// `shear.volume_fraction` (0: the prepared packing's) and stays.
    Volume,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BoxConfig {
    pub lx_over_ly: f64,
    pub lz_over_ly: f64,
}

impl Default for BoxConfig {
    fn default() -> Self {
        Self {
            lx_over_ly: 1.0,
            lz_over_ly: 1.0,
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct NeighbourConfig {
    pub skin: f64,
    pub adaptive_skin: bool,
}

impl Default for NeighbourConfig {
    fn default() -> Self {
        Self {
            skin: 0.2,
            adaptive_skin: true,
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PreparationConfig {
    pub initial_volume_fraction: f64,
    pub compression_rate: f64,
    pub pressure_tolerance: f64,
    pub kinetic_tolerance: f64,
    pub max_time: f64,
}

impl Default for PreparationConfig {
    fn default() -> Self {
        Self {
            initial_volume_fraction: 0.1,
            compression_rate: 0.05,
            pressure_tolerance: 0.02,
            kinetic_tolerance: 1e-4,
            max_time: 300.0,
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RunConfig {
    pub strain: f64,
    pub seed: u64,
    pub threads: usize,
    /// Time step; 0 means `t_c / steps_per_collision`.
    pub dt: f64,
    pub steps_per_collision: f64,
    /// Blow-up limit: largest overlap relative to the smaller diameter.
    pub max_overlap: f64,
    /// An overlap above `max_overlap` is a blow-up only if it is also more
    /// than this many times the mean overlap of the step's contacts; 0 = off.
    pub max_overlap_ratio: f64,
    /// Standard error of the steady mean of mu at which a run stops once
    /// past `strain`; 0 = off (the run ends at `strain`).
    pub target_stderr: f64,
    /// With `target_stderr`: the longest strain the run may reach.
    pub max_strain: f64,
    /// The time-series column whose error `target_stderr` is (`"mu"`).
    pub target_quantity: String,
}

impl Default for RunConfig {
    fn default() -> Self {
        Self {
            strain: 20.0,
            seed: 1,
            threads: 0,
            dt: 0.0,
            steps_per_collision: 50.0,
            max_overlap: crate::sim::DEFAULT_MAX_OVERLAP,
            max_overlap_ratio: crate::sim::DEFAULT_MAX_OVERLAP_RATIO,
            target_stderr: 0.0,
            max_strain: 100.0,
            target_quantity: "mu".into(),
        }
    }
}

/// Default of `output.measure_every_steps`: 10 steps are a fifth of a
/// collision time at the default `dt = t_c/50`, much shorter than the
/// correlation time of the stress, so the rows' error bars are those of
/// measuring every step (ARCHITECTURE.md, "Measurement on demand";
/// BENCHMARKS.md compares the default run both ways).
pub const DEFAULT_MEASURE_EVERY_STEPS: u64 = 10;

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct OutputConfig {
    pub sample_strain: f64,
    /// Steps between the measured steps (stress tensor, powers, contacts)
    /// that the time-series rows average; every row's own step is measured.
    pub measure_every_steps: u64,
    /// How the start-up transient is found.
    pub transient: Transient,
    /// With `transient = "fixed"`: fraction of the run after which averages start.
    pub average_from: f64,
    /// Strain per block of the distribution accumulators.
    pub block_strain: f64,
}

impl Default for OutputConfig {
    fn default() -> Self {
        Self {
            sample_strain: 0.01,
            measure_every_steps: DEFAULT_MEASURE_EVERY_STEPS,
            transient: Transient::Auto,
            average_from: 0.5,
            block_strain: 1.0,
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Transient {
    /// MSER-5 on the main time series (`observe::steady`).
    Auto,
    /// From `output.average_from` of the run.
    Fixed,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct OrientationConfig {
    pub enabled: bool,
    pub every_strain: f64,
    pub bins: usize,
}

impl Default for OrientationConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            every_strain: 0.05,
            bins: 36,
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct VelocityConfig {
    pub enabled: bool,
    pub every_strain: f64,
    pub bins: usize,
    /// Histogram range in units of the rms velocity fluctuation.
    pub range: f64,
    /// Longest lag of the autocorrelation, in strain.
    pub acf_window: f64,
    /// Strain between two autocorrelation frames.
    pub acf_interval: f64,
}

impl Default for VelocityConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            every_strain: 0.05,
            bins: 80,
            range: 8.0,
            acf_window: 2.0,
            acf_interval: 0.02,
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DeformationConfig {
    pub enabled: bool,
    pub every_strain: f64,
    /// Region size over the largest box side.
    pub region_fraction: f64,
    pub bins: usize,
    pub min: f64,
    pub max: f64,
}

impl Default for DeformationConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            every_strain: 0.05,
            region_fraction: 0.25,
            bins: 120,
            min: -5.0,
            max: 6.0,
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SurfaceConfig {
    pub enabled: bool,
    pub every_strain: f64,
    pub belt_rings: usize,
    pub cap_zones: usize,
    pub sectors: usize,
}

impl Default for SurfaceConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            every_strain: 0.01,
            belt_rings: 8,
            cap_zones: 6,
            sectors: 12,
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CheckpointConfig {
    /// Wall-clock minutes between checkpoints (0: off).
    pub wall_minutes: f64,
    /// Steps between checkpoints (0: off).
    pub every_steps: u64,
    /// Checkpoints kept (the newest ones).
    pub keep: usize,
}

impl Default for CheckpointConfig {
    fn default() -> Self {
        Self {
            wall_minutes: 10.0,
            every_steps: 0,
            keep: 2,
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TrajectoryConfig {
    pub enabled: bool,
    /// Strain between two frames.
    pub every_strain: f64,
    /// Particle types, one per bin of the size distribution.
    pub size_bins: usize,
}

impl Default for TrajectoryConfig {
    fn default() -> Self {
        Self {
            enabled: true,
            every_strain: 0.1,
            size_bins: 8,
        }
    }
}

/// [`Config::warnings`] warns above this expected mean overlap (of `d`).
pub const SOFT_MEAN_OVERLAP: f64 = 0.02;

/// Quantities derived from the configuration.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Derived {
    /// `gamma_dot = I sqrt(p/rho) / d`.
    pub shear_rate: f64,
    /// Inertial time `d sqrt(rho / p)`.
    pub inertial_time: f64,
    /// Binary collision time of the lightest possible pair.
    pub collision_time: f64,
    /// The contact law's stiffness scale (`k`; Hertz-Mindlin: its tangent
    /// stiffness at the reference force, `ContactModel::stiffness`).
    pub stiffness: f64,
    pub dt: f64,
    /// Steps between time-series rows.
    pub sample_steps: u64,
    /// Steps between measured steps (`output.measure_every_steps`).
    pub measure_steps: u64,
    /// Shear steps to `run.strain`.
    pub shear_steps: u64,
    /// Most shear steps the run can take: to `run.max_strain` with
    /// `run.target_stderr`, else `shear_steps`.
    pub max_shear_steps: u64,
    /// Steps between trajectory frames.
    pub trajectory_steps: u64,
}

impl Config {
    /// Parse TOML text (no overrides) and validate.
    pub fn from_toml(text: &str) -> Result<Self, ConfigError> {
        overrides::resolve(text, &[])
    }

    /// The configuration as stored in checkpoints: `run.threads` is reset to
    /// 0, since results do not depend on it.
    pub fn normalised(&self) -> Config {
        let mut c = self.clone();
        c.run.threads = 0;
        c
    }

    /// The TOML text of the configuration without the `[contact]` keys
    /// its contact law does not read ([`LawKind::foreign_keys`]).
    pub fn canonical_toml(&self) -> String {
        let text = toml::to_string(self).expect("config serialises");
        let foreign = self.contact.law.foreign_keys();
        if foreign.is_empty() {
            return text;
        }
        let mut section = "";
        let mut out = String::with_capacity(text.len());
        for line in text.lines() {
            if line.starts_with('[') {
                section = line;
            }
            let key = line.split(" = ").next().unwrap_or("");
            if !(section == "[contact]" && foreign.contains(&key)) {
                out.push_str(line);
                out.push('\n');
            }
        }
        out
    }

    /// FNV-1a hash of the normalised configuration's TOML text
    /// ([`Config::canonical_toml`]): equal for configurations that give
    /// the same run.
    pub fn hash(&self) -> u64 {
        let text = self.normalised().canonical_toml();
        text.bytes().fold(0xcbf2_9ce4_8422_2325u64, |h, b| {
            (h ^ b as u64).wrapping_mul(0x0000_0100_0000_01b3)
        })
    }

    /// Scale-factor range of the size distribution: uniform with mean 1 and
    /// standard deviation `polydispersity`.
    pub fn scale_range(&self) -> (f64, f64) {
        let w = self.particles.polydispersity * 3f64.sqrt();
        (1.0 - w, 1.0 + w)
    }

    /// The smallest particle of the distribution.
    pub fn lightest(&self) -> Spherocylinder {
        let p = &self.particles;
        Spherocylinder::new(p.diameter * self.scale_range().0, p.aspect_ratio, p.density)
    }

    /// The longest strain the run can reach: `run.max_strain` when it stops
    /// on `run.target_stderr`, else `run.strain`.
    pub fn longest_strain(&self) -> f64 {
        if self.run.target_stderr > 0.0 {
            self.run.max_strain.max(self.run.strain)
        } else {
            self.run.strain
        }
    }

    pub fn derived(&self) -> Derived {
        let p = &self.particles;
        let law = crate::contact::ContactModel::of(self);
        let m = self.lightest().mass;
        let collision_time = law.collision_time(0.5 * m);
        let dt = if self.run.dt > 0.0 {
            self.run.dt
        } else {
            collision_time / self.run.steps_per_collision
        };
        let inertial_time = p.diameter * (p.density / self.shear.pressure).sqrt();
        let shear_rate = self.shear.inertial_number / inertial_time;
        let steps_per_strain = 1.0 / (shear_rate * dt);
        Derived {
            shear_rate,
            inertial_time,
            collision_time,
            stiffness: law.stiffness(),
            dt,
            sample_steps: ((self.output.sample_strain * steps_per_strain).round() as u64).max(1),
            measure_steps: self.output.measure_every_steps,
            shear_steps: (self.run.strain * steps_per_strain).ceil() as u64,
            max_shear_steps: (self.longest_strain() * steps_per_strain).ceil() as u64,
            trajectory_steps: ((self.trajectory.every_strain * steps_per_strain).round() as u64)
                .max(1),
        }
    }

    /// Advice on accepted but unusual values (printed, not refused).
    pub fn warnings(&self) -> Vec<String> {
        let mut out = Vec::new();
        let d = self.derived();
        if d.dt > d.collision_time / 10.0 {
            out.push(format!(
                "the time step {:.4e} is t_c / {:.1}: collisions are resolved by fewer than 10 steps \
                 (the default is t_c / 50); expect inaccurate restitution or a blow-up",
                d.dt,
                d.collision_time / d.dt
            ));
        }
        // Particles per deformation region, at a typical packing fraction.
        let p = &self.particles;
        let volume = Spherocylinder::new(p.diameter, p.aspect_ratio, p.density).volume();
        let (ax, az) = (self.box_shape.lx_over_ly, self.box_shape.lz_over_ly);
        let ly = (p.count as f64 * volume / 0.6 / (ax * az)).cbrt();
        let side = self.deformation.region_fraction * ly * ax.max(az).max(1.0);
        let per_region = 0.6 * side.powi(3) / volume;
        // Warn where the regression often lacks its minimum of particles
        // (below 1.5 times it; the default, about 16 per region, does not).
        if per_region < 1.5 * MIN_REGION_PARTICLES as f64 {
            out.push(format!(
                "deformation regions (region_fraction = {}) hold only about {per_region:.0} particles: \
                 the local rates are noisy or missing; use more particles or a larger region_fraction",
                self.deformation.region_fraction
            ));
        }
        let overlap = self.expected_mean_overlap();
        if overlap > SOFT_MEAN_OVERLAP && self.shear.control == ControlKind::Pressure {
            out.push(format!(
                "at particles.aspect_ratio = {} and shear.pressure = {} (in units of k/d) the \
                 contacts' mean overlap is about {:.1} % of d (measured: 0.0015 (alpha/2)^1.5 \
                 d per 1e-3 k/d of pressure with the linear law): grains this soft are far from \
                 the rigid limit and the tail of their overlaps reaches half a diameter, a \
                 blow-up; shear.pressure = {:.1e} gives about 1 %",
                p.aspect_ratio,
                self.shear.pressure,
                100.0 * overlap,
                // The overlap goes as p (linear) or p^(2/3) (Hertz).
                match self.contact.law {
                    LawKind::Linear => self.shear.pressure * 0.01 / overlap,
                    LawKind::HertzMindlin => self.shear.pressure * (0.01 / overlap).powf(1.5),
                }
            ));
        }
        out
    }

    /// The mean overlap of the contacts, relative to `d`, that the load
    /// gives at the imposed pressure: `0.0015 (alpha/2)^1.5` per `1e-3`
    /// of `p_y d / k` (`alpha` at least 2), measured at `mu_p` 0.4 and 1,
    /// `I = 0.1` (alpha 2: 0.0011-0.0021; 8: 0.006-0.012; 15: 0.035-0.048;
    /// 20: 0.047-0.053). A rod's load grows with its volume and its
    /// packing loosens with its length, so each contact carries more.
    /// With Hertz-Mindlin: the Hertz overlap of two mean spheres under the
    /// mean force (`k` times the linear law's overlap) this implies.
    pub fn expected_mean_overlap(&self) -> f64 {
        let alpha = self.particles.aspect_ratio.max(2.0);
        let d = self.particles.diameter;
        // The mean contact force the measurement implies, k times the overlap.
        let force = 1.5 * (alpha / 2.0).powf(1.5) * self.shear.pressure * d * d;
        match crate::contact::ContactModel::of(self) {
            crate::contact::ContactModel::Linear(l) => force / (l.normal_stiffness * d),
            // The Hertz overlap of two mean spheres under that force.
            crate::contact::ContactModel::HertzMindlin(h) => h.overlap_under(force, 0.25 * d) / d,
        }
    }

    /// Check every value against its allowed range.
    pub fn validate(&self) -> Result<(), ConfigError> {
        fn check(
            ok: bool,
            key: &str,
            value: impl ToString,
            allowed: &str,
        ) -> Result<(), ConfigError> {
            if ok {
                Ok(())
            } else {
                Err(ConfigError::OutOfRange {
                    key: key.to_string(),
                    value: value.to_string(),
                    allowed: allowed.to_string(),
                })
            }
        }
        // Each key's own range (config/keys.rs), in the template's order.
        for key in keys::KEYS {
            key.check(self)?;
        }
        // What relates two keys, or depends on other values.
        let (r, s) = (&self.run, &self.shear);
        if s.inertial_number == 0.0 {
            return Err(ConfigError::OutOfRange {
                key: "shear.inertial_number".into(),
                value: "0".into(),
                allowed: "I > 0 for a shear run".into(),
            });
        }
        if r.target_stderr > 0.0 {
            check(
                r.max_strain >= r.strain && r.max_strain.is_finite(),
                "run.max_strain",
                r.max_strain,
                &format!(
                    "a finite strain >= run.strain = {} (with run.target_stderr the run goes to \
                     run.strain, then on until the standard error of mu reaches the target, at \
                     most to run.max_strain)",
                    r.strain
                ),
            )?;
        }
        if crate::observe::timeseries::measured(&r.target_quantity).is_none() {
            return Err(ConfigError::OutOfRange {
                key: "run.target_quantity".into(),
                value: format!("{:?}", r.target_quantity),
                allowed: format!(
                    "a column of timeseries.csv: {}",
                    crate::sweep::index::quantities()
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            });
        }
        if s.control == ControlKind::Pressure && s.volume_fraction != 0.0 {
            return Err(ConfigError::OutOfRange {
                key: "shear.volume_fraction".into(),
                value: s.volume_fraction.to_string(),
                allowed: "0 with shear.control = \"pressure\" (the volume fraction is imposed \
                          only with shear.control = \"volume\")"
                    .into(),
            });
        }
        let d = self.derived();
        if r.dt > 0.0 {
            check(
                r.dt <= d.collision_time / 2.0,
                "run.dt",
                r.dt,
                &format!(
                    "<= t_c / 2 = {:.4} (t_c = {:.4} is the collision time of the lightest pair; \
                     t_c / 50 is the default)",
                    d.collision_time / 2.0,
                    d.collision_time
                ),
            )?;
        }
        let v = &self.velocity;
        check(
            v.acf_window >= v.acf_interval && v.acf_window / v.acf_interval <= 10_000.0,
            "velocity.acf_window",
            v.acf_window,
            "acf_interval <= window <= 10000 acf_interval",
        )?;
        let g = &self.deformation;
        // Blame the bound that was changed (both changed: the upper one).
        let default = DeformationConfig::default();
        if g.min != default.min && g.max == default.max {
            check(
                g.min < g.max,
                "deformation.min",
                g.min,
                &format!("smaller than deformation.max = {}", g.max),
            )?;
        }
        check(
            g.max > g.min,
            "deformation.max",
            g.max,
            &format!("larger than deformation.min = {}", g.min),
        )?;
        self.check_box_size()
    }

    /// The compressed box must be wider than twice the neighbour cutoff
    /// (`2 (l_max + skin)`, `l_max` the longest rod) or the minimum image is
    /// not unique. Estimated before the run at the random close packing
    /// fraction 0.64; a packing that ends denser than that is still stopped
    /// by the neighbour list's own check, with the same advice.
    fn check_box_size(&self) -> Result<(), ConfigError> {
        const PHI_MAX: f64 = 0.64;
        let p = &self.particles;
        let mean_volume = Spherocylinder::new(p.diameter, p.aspect_ratio, p.density).volume()
            * (1.0 + 3.0 * p.polydispersity.powi(2));
        let (ax, az) = (self.box_shape.lx_over_ly, self.box_shape.lz_over_ly);
        let ly = (p.count as f64 * mean_volume / PHI_MAX / (ax * az)).cbrt();
        let side = ly * ax.min(az).min(1.0);
        let longest = p.diameter * self.scale_range().1 * p.aspect_ratio;
        let cutoff = 2.0 * (longest + self.neighbour.skin);
        if side > cutoff {
            return Ok(());
        }
        let needed = (cutoff / side).powi(3) * p.count as f64;
        Err(ConfigError::OutOfRange {
            key: "particles.count".into(),
            value: p.count.to_string(),
            allowed: format!(
                "enough particles for a box wider than two particle lengths: the narrowest side \
                 would be about {side:.2} d, not wider than twice (longest rod {longest:.2} + \
                 skin {}) = {cutoff:.2} d; use count >= {} or a box closer to cubic",
                self.neighbour.skin,
                needed.ceil() as u64 + 1
            ),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_default_does_not_warn() {
        assert_eq!(Config::default().warnings(), Vec::<String>::new());
    }

    #[test]
    fn soft_long_rods_are_warned_about_with_the_pressure_that_helps() {
        let rods = |alpha: f64, pressure: f64| {
            let mut c = Config::default();
            c.particles.aspect_ratio = alpha;
            c.particles.count = 20_000;
            c.shear.pressure = pressure;
            c.warnings()
        };
        assert!(rods(10.0, 1e-3).is_empty(), "{:?}", rods(10.0, 1e-3));
        let w = rods(15.0, 1e-3);
        assert_eq!(w.len(), 1, "{w:?}");
        assert!(
            w[0].contains("mean overlap is about 3.1 % of d"),
            "{}",
            w[0]
        );
        assert!(
            w[0].contains("shear.pressure = 3.2e-4 gives about 1 %"),
            "{}",
            w[0]
        );
        assert!(rods(15.0, 3e-4).is_empty());
        assert!(rods(20.0, 2e-4).is_empty());
    }

    #[test]
    fn default_is_valid_and_round_trips() {
        let c = Config::default();
        c.validate().unwrap();
        let text = toml::to_string(&c).unwrap();
        assert_eq!(Config::from_toml(&text).unwrap(), c);
    }

    #[test]
    fn derived_time_scales() {
        let d = Config::default().derived();
        assert!((d.inertial_time - 1000f64.sqrt()).abs() < 1e-12);
        assert!((d.shear_rate - 0.1 / 1000f64.sqrt()).abs() < 1e-15);
        assert!((d.dt - d.collision_time / 50.0).abs() < 1e-15);
    }
}
