//! Every configuration key, declared once: its section and name, what it
//! means (the comment of `rodflow config` and of each run's
//! `config.toml`), the range its value must lie in (with the words the
//! error gives), and whether a resumed run may change it. The template
//! (`template.rs`), the validation (`Config::validate`) and the resume
//! rule (`runner::resumable_change`) all read [`KEYS`]; the checks that
//! relate two keys, or whose range depends on other values, are the few
//! lines after the loop in `Config::validate`.
//!
//! A new key is a field with its default (`config/mod.rs`) and a line
//! here; the test below fails when one is missing.

use super::Config;
use crate::error::ConfigError;

/// One configuration key.
pub struct Key {
    /// The TOML section and key (`run` and `strain` for `run.strain`).
    pub section: &'static str,
    pub name: &'static str,
    /// Its meaning, with units.
    pub doc: &'static str,
    /// A resumed run may change it (`rodflow resume DIR --set ...`): it
    /// changes how the run goes on, not the state it has reached.
    pub resumable: bool,
    /// The range of its value alone.
    pub range: Option<Range>,
}

/// The allowed values of one key, and how the error states them.
pub struct Range {
    pub allowed: &'static str,
    pub ok: fn(&Config) -> bool,
    pub value: fn(&Config) -> String,
}

impl Key {
    /// `section.name`.
    pub fn dotted(&self) -> String {
        format!("{}.{}", self.section, self.name)
    }

    /// The key's range check on `config`.
    pub fn check(&self, config: &Config) -> Result<(), ConfigError> {
        match &self.range {
            Some(r) if !(r.ok)(config) => Err(ConfigError::OutOfRange {
                key: self.dotted(),
                value: (r.value)(config),
                allowed: r.allowed.to_string(),
            }),
            _ => Ok(()),
        }
    }
}

/// The keys that modules outside the configuration name (sweeps' parameters,
/// fits, plots, checks): constants, so that a misspelt name does not
/// compile; `named_keys_are_declared` checks each against [`KEYS`].
pub mod name {
    pub const COUNT: &str = "particles.count";
    pub const ASPECT_RATIO: &str = "particles.aspect_ratio";
    pub const FRICTION: &str = "contact.friction";
    pub const INERTIAL_NUMBER: &str = "shear.inertial_number";
    pub const SEED: &str = "run.seed";
    pub const STRAIN: &str = "run.strain";
    /// Every constant above.
    pub const ALL: &[&str] = &[COUNT, ASPECT_RATIO, FRICTION, INERTIAL_NUMBER, SEED, STRAIN];
}

/// Whether the dotted key may change when a run is resumed.
pub fn resumable(dotted: &str) -> bool {
    KEYS.iter().any(|k| k.resumable && k.dotted() == dotted)
}

/// The dotted names of the keys a resumed run may change.
pub fn resumable_keys() -> Vec<String> {
    KEYS.iter()
        .filter(|k| k.resumable)
        .map(Key::dotted)
        .collect()
}

/// `"section" field.key [(resumable)]: "doc" [, v => condition on v, "allowed"];`
/// (`field` is the section's field of [`Config`]).
macro_rules! keys {
    ($($section:literal $field:ident . $name:ident $(($resumable:ident))? : $doc:literal
        $(, $v:ident => $ok:expr, $allowed:literal)? ;)*) => {
        /// Every key, in the order of the template.
        pub const KEYS: &[Key] = &[$(Key {
            section: $section,
            name: stringify!($name),
            doc: $doc,
            resumable: keys!(@resumable $($resumable)?),
            range: keys!(@range $field $name $(, $v => $ok, $allowed)?),
        },)*];
    };
    (@resumable) => { false };
    (@resumable resumable) => { true };
    (@range $field:ident $name:ident) => { None };
    (@range $field:ident $name:ident, $v:ident => $ok:expr, $allowed:literal) => {
        Some(Range {
            allowed: $allowed,
            ok: |c: &Config| {
                let $v = c.$field.$name;
                $ok
            },
            value: |c: &Config| c.$field.$name.to_string(),
        })
    };
}

keys! {
    "particles" particles.count: "number of spherocylinders",
        v => v >= 2, "an integer >= 2";
    "particles" particles.aspect_ratio: "alpha = l / d, total length over diameter; 1 is a sphere",
        v => (1.0..=50.0).contains(&v), "1 <= alpha <= 50 (1 is a sphere)";
    "particles" particles.polydispersity: "standard deviation of the size scale factor (uniform distribution, mean 1)",
        v => v >= 0.0 && v * 3f64.sqrt() < 0.95, "0 <= sigma < 0.548 (the uniform size distribution on [1 - sqrt(3) sigma, 1 + sqrt(3) sigma] must stay positive)";
    "particles" particles.diameter: "mean diameter d (the length unit)",
        v => v > 0.0 && v.is_finite(), "a finite positive number";
    "particles" particles.density: "grain density rho (the mass unit)",
        v => v > 0.0 && v.is_finite(), "a finite positive number";
    "contact" contact.stiffness: "normal and tangential spring stiffness k (sets the time unit)",
        v => v > 0.0 && v.is_finite(), "a finite positive number";
    "contact" contact.restitution: "coefficient of restitution e of a head-on binary collision, 0 < e <= 1",
        v => v > 0.0 && v <= 1.0, "0 < e <= 1";
    "contact" contact.friction: "interparticle (Coulomb) friction coefficient mu_p",
        v => v >= 0.0 && v.is_finite(), "mu_p >= 0";
    "contact" contact.clip_tensile: "clip a tensile normal force to zero (the paper does not)";
    "contact" contact.law: "the contact law: \"linear\" (spring-dashpot, stiffness k; the paper's) or \"hertz_mindlin\" (Hertz normal force, Mindlin tangential stiffness, from youngs_modulus and poisson_ratio)";
    "contact" contact.youngs_modulus: "with law = \"hertz_mindlin\": the grains' Young's modulus E, in units of k/d (the default 100 gives, at p_y = 1e-3, mean overlaps of about 0.1 % of d, as the linear law)",
        v => v > 0.0 && v.is_finite(), "a finite positive number (in units of k/d)";
    "contact" contact.poisson_ratio: "with law = \"hertz_mindlin\": the grains' Poisson ratio nu",
        v => v > -1.0 && v <= 0.5, "-1 < nu <= 0.5";
    "contact" contact.tangential_damping: "with law = \"hertz_mindlin\": the tangential dashpot's coefficient over the normal one's (LAMMPS's x_t of tangential mindlin)",
        v => v >= 0.0 && v.is_finite(), "x_t >= 0";
    "shear" shear.inertial_number: "imposed I = gamma_dot d / sqrt(p_y / rho)",
        v => (0.0..=10.0).contains(&v), "0 <= I <= 10";
    "shear" shear.pressure: "imposed normal stress p_y = -sigma_yy, in units of k/d",
        v => v > 0.0 && v.is_finite(), "a finite positive number (in units of k/d)";
    "shear" shear.control: "what holds the box during the shear: \"pressure\" (the barostat keeps <p_yy> = p_y; the paper's) or \"volume\" (L_y fixed at shear.volume_fraction)";
    "shear" shear.barostat_gain: "g in d ln(L_y)/dt = g f (p_yy - p_y) d / (k t_c), f = max(1, alpha/3)^2",
        v => v > 0.0 && v <= 10.0, "0 < g <= 10";
    "shear" shear.volume_fraction: "with control = \"volume\": the volume fraction held (L_y goes there at 10 % per unit strain, then stays); 0 = the prepared packing's",
        v => (0.0..1.0).contains(&v), "0 (the prepared packing's) <= phi < 1";
    "box" box_shape.lx_over_ly: "initial L_x / L_y of the box",
        v => v > 0.1 && v < 10.0, "0.1 < Lx/Ly < 10";
    "box" box_shape.lz_over_ly: "initial L_z / L_y of the box",
        v => v > 0.1 && v < 10.0, "0.1 < Lz/Ly < 10";
    "neighbour" neighbour.skin: "Verlet skin added to the contact distance, in units of d (the largest, if adaptive)",
        v => v > 0.0 && v <= 5.0, "0 < skin <= 5 (in units of d)";
    "neighbour" neighbour.adaptive_skin: "let the skin follow the motion (0.02 d to skin, to skin alpha/3 for rods longer than alpha = 3) for a rebuild every ~50 steps";
    "preparation" preparation.initial_volume_fraction: "volume fraction of the random dilute placement",
        v => v > 0.0 && v <= 0.25, "0 < phi_0 <= 0.25 (random sequential placement jams above)";
    "preparation" preparation.compression_rate: "compression rate of the dilute gas, in units of sqrt(p_y/rho)/d",
        v => v > 0.0 && v <= 1.0, "0 < rate <= 1 (in units of sqrt(p/rho)/d)";
    "preparation" preparation.pressure_tolerance: "relative pressure error at which the compressed packing counts as stable",
        v => v > 0.0 && v < 1.0, "0 < tolerance < 1";
    "preparation" preparation.kinetic_tolerance: "kinetic energy per particle, in units of p_y d^3, below which it counts as stable",
        v => v > 0.0, "a positive number";
    "preparation" preparation.max_time: "longest compression, in inertial times d sqrt(rho/p_y)",
        v => v > 0.0, "a positive number (in inertial times)";
    "run" run.strain (resumable): "total shear strain gamma_dot t of the run",
        v => v > 0.0 && v.is_finite(), "a finite positive number";
    "run" run.seed: "random seed of the preparation";
    "run" run.threads (resumable): "worker threads, 0 = all cores (results do not depend on it)",
        v => v <= 4096, "0 (all cores) or a thread count";
    "run" run.dt (resumable): "time step; 0 = automatic, t_c / steps_per_collision",
        v => v >= 0.0 && v.is_finite(), "0 (automatic: t_c / steps_per_collision) or a positive time step";
    "run" run.steps_per_collision (resumable): "time steps per binary collision time t_c of the lightest pair",
        v => v >= 2.0 && v.is_finite(), ">= 2 (50 is the default; below 10 collisions are poorly resolved)";
    "run" run.max_overlap (resumable): "blow-up limit: largest overlap relative to the smaller diameter of the pair",
        v => v > 0.0 && v <= 1.0, "0 < fraction <= 1 of the smaller diameter";
    "run" run.max_overlap_ratio (resumable): "an overlap above run.max_overlap stops the run only if it is also this many times the mean overlap of the step's contacts (an outlier, not the tail of the load; half a diameter always does); 0 = run.max_overlap alone",
        v => v == 0.0 || (v >= 2.0 && v.is_finite()), "0 (run.max_overlap alone) or a ratio >= 2 (30 is the default)";
    "run" run.target_stderr (resumable): "0 = off; else past run.strain go on, a block_strain at a time, until mu's steady standard error is this small",
        v => v >= 0.0 && v.is_finite(), "0 (off: the run ends at run.strain) or a positive standard error of mu (e.g. 0.005)";
    "run" run.max_strain (resumable): "with target_stderr: the longest strain the run may reach";
    "run" run.target_quantity (resumable): "with target_stderr: the time-series column whose standard error it is (rods also wait for theta and S to settle)";
    "output" output.sample_strain (resumable): "strain between two rows of timeseries.csv (each row averages over its interval)",
        v => v > 0.0, "a positive strain interval";
    "output" output.measure_every_steps (resumable): "steps between the measured steps (stress, powers, contacts) that a row averages; 1 = every step",
        v => (1..=100_000).contains(&v), "1 (every step) <= steps <= 100000; 10 is the default";
    "output" output.transient (resumable): "end of the start-up transient: \"auto\" (MSER-5 on mu, p_yy, phi, z; rods: then until S and theta settle and the window does not start inside a relaxation of mu, S, theta) or \"fixed\" (average_from)";
    "output" output.average_from (resumable): "with transient = \"fixed\": fraction of the run after which summary.json averages",
        v => (0.0..1.0).contains(&v), "0 <= fraction < 1 of the run";
    "output" output.block_strain: "strain per block of the distributions; blocks after the transient are summed",
        v => v > 0.0 && v.is_finite(), "a positive strain";
    "checkpoint" checkpoint.wall_minutes (resumable): "wall-clock minutes between checkpoints, 0 = off (one is always written at the start of shear and at the end)",
        v => v >= 0.0 && v.is_finite(), "0 (off) or a positive number of minutes";
    "checkpoint" checkpoint.every_steps (resumable): "time steps between checkpoints, 0 = off";
    "checkpoint" checkpoint.keep (resumable): "number of newest checkpoints kept in checkpoints/",
        v => (1..=1000).contains(&v), "1 <= keep <= 1000";
    "trajectory" trajectory.enabled: "write trajectory.gsd (HOOMD schema, opens in OVITO)";
    "trajectory" trajectory.every_strain (resumable): "strain between two trajectory frames",
        v => v > 0.0 && v.is_finite(), "a positive strain interval (set trajectory.enabled = false for no trajectory)";
    "trajectory" trajectory.size_bins: "particle types in the trajectory: one per bin of the size distribution",
        v => (1..=256).contains(&v), "1 <= bins <= 256";
    "orientation" orientation.enabled: "write orientation_histograms.csv (theta and phi)";
    "orientation" orientation.every_strain: "strain between two histogram samples",
        v => v > 0.0 && v.is_finite(), "a positive strain interval (switch the observer off with enabled = false)";
    "orientation" orientation.bins: "bins over [-90, 90) degrees",
        v => (1..=10_000).contains(&v), "1 <= n <= 10000";
    "velocity" velocity.enabled: "write velocity_distribution.csv and velocity_autocorrelation.csv";
    "velocity" velocity.every_strain: "strain between two distribution samples",
        v => v > 0.0 && v.is_finite(), "a positive strain interval (switch the observer off with enabled = false)";
    "velocity" velocity.bins: "bins of the distribution of v*/rms",
        v => (1..=10_000).contains(&v), "1 <= n <= 10000";
    "velocity" velocity.range: "the distribution spans -range..range rms",
        v => v > 0.0 && v.is_finite(), "a finite positive number of rms";
    "velocity" velocity.acf_window: "longest lag of the autocorrelation, in strain gamma_dot t";
    "velocity" velocity.acf_interval: "strain between two autocorrelation frames (the lag resolution)",
        v => v > 0.0 && v.is_finite(), "a positive strain interval (switch the observer off with enabled = false)";
    "deformation" deformation.enabled: "write local_deformation.csv";
    "deformation" deformation.every_strain: "strain between two distribution samples",
        v => v > 0.0 && v.is_finite(), "a positive strain interval (switch the observer off with enabled = false)";
    "deformation" deformation.region_fraction: "region size over the largest box side (the paper: 1/4)",
        v => v > 0.0 && v <= 1.0, "0 < fraction <= 1 of the largest box side";
    "deformation" deformation.bins: "bins of the distributions",
        v => (1..=10_000).contains(&v), "1 <= n <= 10000";
    "deformation" deformation.min: "lower end of the distributions, in units of gamma_dot",
        v => v.is_finite(), "a finite number";
    "deformation" deformation.max: "upper end of the distributions, in units of gamma_dot",
        v => v.is_finite(), "a finite number";
    "surface" surface.enabled: "write surface_map.csv (force and dissipation on the grain surface)";
    "surface" surface.every_strain: "strain between two samples of the contacts",
        v => v > 0.0 && v.is_finite(), "a positive strain interval (switch the observer off with enabled = false)";
    "surface" surface.belt_rings: "rings of the cylindrical belt along the axis",
        v => (1..=10_000).contains(&v), "1 <= n <= 10000";
    "surface" surface.cap_zones: "zones of equal polar angle on each cap",
        v => (1..=10_000).contains(&v), "1 <= n <= 10000";
    "surface" surface.sectors: "sectors of azimuth around the axis",
        v => (1..=10_000).contains(&v), "1 <= n <= 10000";
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_value_is_declared_once_in_template_order() {
        let table = toml::Table::try_from(Config::default()).unwrap();
        let mut in_config: Vec<String> = Vec::new();
        for (section, values) in &table {
            for key in values.as_table().unwrap().keys() {
                in_config.push(format!("{section}.{key}"));
            }
        }
        let mut declared: Vec<String> = KEYS.iter().map(Key::dotted).collect();
        let n = declared.len();
        declared.sort();
        declared.dedup();
        assert_eq!(declared.len(), n, "a key declared twice");
        in_config.sort();
        assert_eq!(
            declared, in_config,
            "KEYS must declare every configuration value"
        );
    }

    #[test]
    fn named_keys_are_declared() {
        for n in name::ALL {
            assert!(KEYS.iter().any(|k| k.dotted() == *n), "{n} is not a key");
        }
    }

    #[test]
    fn the_default_is_in_range_and_ranges_name_their_key() {
        let c = Config::default();
        for k in KEYS {
            k.check(&c).unwrap();
        }
        let mut bad = Config::default();
        bad.contact.friction = -1.0;
        let e = KEYS
            .iter()
            .find(|k| k.dotted() == "contact.friction")
            .unwrap()
            .check(&bad)
            .unwrap_err();
        assert_eq!(
            e.to_string(),
            "`contact.friction` = -1 is out of range: allowed is mu_p >= 0"
        );
        assert!(resumable("run.strain") && !resumable("contact.friction"));
    }
}
