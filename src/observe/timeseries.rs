//! The time series: sums over the measured steps of each sampling interval
//! (every `output.measure_every_steps` and the row's own step) written as
//! one row of `timeseries.csv`.
//!
//! Interval averages (over the measured steps): the stress and what is made of
//! it, `z`, the sliding fraction, the powers and their fractions. Values at
//! the end of the interval: `Ly`, `phi`, the energies, the orientational
//! order, the contact statistics beyond `z`, the velocity fluctuations and
//! the local deformation rates.
//!
//! Definitions: `mu = sigma_xy / p_yy`, `N1/p = (sigma_xx - sigma_yy)/p_yy`,
//! `N2/p = (sigma_yy - sigma_zz)/p_yy` with `p_yy = -sigma_yy` of the same
//! interval; `I` is imposed, `I_meas` and `I_v_meas` use the measured `p_yy`
//! with the mean diameter and the volume-equivalent diameter;
//! `P_open` the tangential spring energy discarded when contacts open (per
//! unit time; see `contact::law`), `P_box` the work of the grains on the
//! box control (`p dV/dt`: the barostat takes energy out of a fluctuating
//! packing, in proportion to its gain and to the variance of `p_yy`);
//! `collisional_fraction = P_coll / (P_coll + P_slide)`;
//! `mu_coll = mu P_coll / shear_power = P_coll / (p_yy gamma_dot <V>)`
//! (`<V>` the interval's mean volume), `mu_slide` and `mu_open` likewise,
//! and `power_residual = 1 - (P_coll + P_slide + P_open + P_box) /
//! shear_power` with `shear_power = sigma_xy gamma_dot V` (per row this
//! fluctuates with the energy stored in the interval; `summary.json`'s
//! `power_balance` compares the means over the steady window);
//! `v2 = <|v*|^2> / (gamma_dot d)^2` and per component; angles in degrees
//! (see `observe::orientation`); `eps_loc`, `omega_loc` over `gamma_dot`
//! across the regions of `observe::deformation`; `q6` and `layering`, the
//! structural order of the centres (`observe::structure`).

use crate::config::Config;
use crate::observe::contacts::contact_stats;
use crate::observe::deformation::{local_rates, mean_std};
use crate::observe::orientation::orientation;
use crate::observe::structure::structure;
use crate::observe::velocity::{fluctuations_by_id, mean_square};
use crate::particles::shape::volume_equivalent_diameter;
use crate::sim::stress::{add, Tensor};
use crate::sim::Simulation;

/// Declares the time-series columns once: the [`Sample`] struct (one field
/// per column, in column order), [`COLUMNS`] (their names), [`col`]
/// (their indices in a [`Row`]) and [`Column`] (a column as a value, for
/// the summaries, sweep tables, plots and checks that address quantities
/// by name), so a row is built by name and a column is looked up by a name
/// the compiler checks: `Column::mu.name()` is `"mu"`, `Column::mu_x`
/// does not compile.
macro_rules! columns {
    ($($field:ident),* $(,)?) => {
        /// One row of the time series with its columns by name.
        #[allow(non_snake_case)]
        #[derive(Clone, Copy, Debug, Default, PartialEq)]
        pub struct Sample {
            $(pub $field: f64,)*
        }

        /// The column names, in order (the header of `timeseries.csv`).
        pub const COLUMNS: &[&str] = &[$(stringify!($field)),*];

        /// The index of each column in a [`Row`] (`row[col::mu]`).
        #[allow(non_upper_case_globals)]
        pub mod col {
            columns!(@index 0usize; $($field),*);
        }

        /// One column (a quantity of the time series and of
        /// `summary.json`): `Column::mu`, `Column::N2_over_p`.
        #[allow(non_camel_case_types)]
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
        pub enum Column {
            $($field,)*
        }

        impl Column {
            /// Every column, in order.
            pub const ALL: &'static [Column] = &[$(Column::$field),*];

            /// Its name (the header of `timeseries.csv`, the key of
            /// `summary.json`'s columns).
            pub const fn name(self) -> &'static str {
                COLUMNS[self as usize]
            }

            /// Its index in a [`Row`].
            pub const fn index(self) -> usize {
                self as usize
            }

            /// The column of a name read at run time (a config value, a
            /// file's header); `None` if there is none.
            pub fn named(name: &str) -> Option<Column> {
                Self::ALL.iter().copied().find(|c| c.name() == name)
            }
        }

        impl std::fmt::Display for Column {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str(self.name())
            }
        }

        impl Sample {
            /// The row, in column order.
            pub fn to_row(&self) -> Row {
                vec![$(self.$field),*]
            }
        }
    };
    (@index $n:expr; $first:ident $(, $rest:ident)*) => {
        pub const $first: usize = $n;
        columns!(@index $n + 1usize; $($rest),*);
    };
    (@index $n:expr;) => {};
}

columns!(
    step,
    time,
    strain,
    Ly,
    phi,
    z,
    p_yy,
    mu,
    N1_over_p,
    N2_over_p,
    I,
    I_meas,
    I_v_meas,
    kinetic_energy,
    rotational_energy,
    elastic_energy,
    P_coll,
    P_slide,
    P_open,
    P_box,
    sliding_fraction,
    sigma_xx,
    sigma_yy,
    sigma_zz,
    sigma_xy,
    sigma_yx,
    shear_power,
    collisional_fraction,
    mu_coll,
    mu_slide,
    mu_open,
    power_residual,
    S,
    theta,
    theta_arg,
    var_2theta,
    var_2phi,
    z_no_rattlers,
    rattler_fraction,
    belt_contact_fraction,
    mobilisation,
    v2,
    v2_x,
    v2_y,
    v2_z,
    eps_loc_mean,
    eps_loc_std,
    omega_loc_mean,
    omega_loc_std,
    q6,
    layering,
);

/// Columns that describe where a row is, not what was measured.
pub const CLOCK_COLUMNS: &[&str] = &[
    Column::step.name(),
    Column::time.name(),
    Column::strain.name(),
];

/// The measured column (not a clock column) of this name, as the
/// program's own string.
pub fn measured(name: &str) -> Option<&'static str> {
    COLUMNS
        .iter()
        .copied()
        .find(|c| *c == name && !CLOCK_COLUMNS.contains(c))
}

pub type Row = Vec<f64>;

#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Sampler {
    stress: Tensor,
    p_coll: f64,
    p_slide: f64,
    /// Tangential spring energy discarded by opening contacts, per `dt`.
    p_open: f64,
    /// Work of the grains on the box control, per `dt`.
    p_box: f64,
    /// `sum sigma_xy gamma_dot V`: the power of the shear stress.
    shear_power: f64,
    contacts: u64,
    sliding: u64,
    steps: u64,
}

impl Sampler {
    /// Add the current step to the interval.
    pub fn accumulate(&mut self, sim: &Simulation) {
        let stress = sim.stress();
        add(&mut self.stress, &stress);
        self.p_coll += sim.contacts.collisional_power;
        self.p_slide += sim.contacts.sliding_power;
        self.p_open += sim.law.released_energy(&sim.contacts) / sim.dt + sim.contacts.spring_power;
        self.p_box += sim.box_work / sim.dt;
        self.shear_power += stress[0][1] * sim.domain.shear_rate * sim.domain.volume();
        self.contacts += sim.contacts.contacts;
        self.sliding += sim.contacts.sliding;
        self.steps += 1;
    }

    /// Close the interval: the row of averages, then start a new interval.
    pub fn row(&mut self, sim: &Simulation, config: &Config) -> Row {
        let k = self.steps.max(1) as f64;
        let s = self.stress.map(|r| r.map(|v| v / k));
        let p = -s[1][1];
        let n = sim.particles.len() as f64;
        let pc = &config.particles;
        let gd = sim.domain.shear_rate;
        let i_of = |d: f64| gd * d / (p / pc.density).sqrt();
        let (p_coll, p_slide, p_open, p_box, shear_power) = (
            self.p_coll / k,
            self.p_slide / k,
            self.p_open / k,
            self.p_box / k,
            self.shear_power / k,
        );
        let o = orientation(&sim.particles.axis);
        let c = contact_stats(sim);
        let v2 = mean_square(&fluctuations_by_id(&sim.particles, &sim.domain));
        let v_scale = (gd * pc.diameter).powi(2);
        let rates = local_rates(
            &sim.particles,
            &sim.domain,
            config.deformation.region_fraction,
        );
        // No region with enough particles: the rates are missing (NaN), not 0.
        let (eps_mean, eps_std, omega_mean, omega_std) = if rates.is_empty() {
            (f64::NAN, f64::NAN, f64::NAN, f64::NAN)
        } else {
            let (em, es) = mean_std(rates.iter().map(|r| r.0));
            let (wm, ws) = mean_std(rates.iter().map(|r| r.1));
            (em, es, wm, ws)
        };
        let ratio = |a: f64, b: f64| if b != 0.0 { a / b } else { f64::NAN };
        let (q6, layering) = structure(sim, pc.diameter);
        let row = Sample {
            step: sim.step as f64,
            time: sim.time,
            strain: sim.strain,
            Ly: sim.domain.ly,
            phi: sim.volume_fraction(),
            z: 2.0 * self.contacts as f64 / (n * k),
            p_yy: p,
            mu: s[0][1] / p,
            N1_over_p: (s[0][0] - s[1][1]) / p,
            N2_over_p: (s[1][1] - s[2][2]) / p,
            I: config.shear.inertial_number,
            I_meas: i_of(pc.diameter),
            I_v_meas: i_of(volume_equivalent_diameter(pc.diameter, pc.aspect_ratio)),
            kinetic_energy: sim.kinetic_energy(),
            rotational_energy: sim.rotational_energy,
            elastic_energy: sim.contacts.elastic_energy,
            P_coll: p_coll,
            P_slide: p_slide,
            P_open: p_open,
            P_box: p_box,
            sliding_fraction: ratio(self.sliding as f64, self.contacts as f64).max(0.0),
            sigma_xx: s[0][0],
            sigma_yy: s[1][1],
            sigma_zz: s[2][2],
            sigma_xy: s[0][1],
            sigma_yx: s[1][0],
            shear_power: shear_power,
            collisional_fraction: ratio(p_coll, p_coll + p_slide),
            mu_coll: s[0][1] / p * ratio(p_coll, shear_power),
            mu_slide: s[0][1] / p * ratio(p_slide, shear_power),
            mu_open: s[0][1] / p * ratio(p_open, shear_power),
            power_residual: 1.0 - ratio(p_coll + p_slide + p_open + p_box, shear_power),
            S: o.s,
            theta: o.theta_director,
            theta_arg: o.theta_arg,
            var_2theta: o.var_2theta,
            var_2phi: o.var_2phi,
            z_no_rattlers: c.z_no_rattlers,
            rattler_fraction: c.rattler_fraction,
            belt_contact_fraction: c.belt_fraction,
            mobilisation: c.mobilisation,
            v2: (v2[0] + v2[1] + v2[2]) / v_scale,
            v2_x: v2[0] / v_scale,
            v2_y: v2[1] / v_scale,
            v2_z: v2[2] / v_scale,
            eps_loc_mean: eps_mean,
            eps_loc_std: eps_std,
            omega_loc_mean: omega_mean,
            omega_loc_std: omega_std,
            q6: q6,
            layering: layering,
        }
        .to_row();
        *self = Sampler::default();
        row
    }
}
