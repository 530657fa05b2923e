//! What holds the box: the box control a simulation uses, built from the
//! configuration in one place ([`BoxControl::for_shear`] from
//! `shear.control`, [`BoxControl::for_compression`] for the preparation).
//! It has the shape of the contact laws' [`crate::contact::ContactModel`]:
//! each control is a type of its own file implementing [`Control`] (its
//! parameters and its rate), and this enum dispatches to it.
//!
//! A new box control is a type implementing [`Control`] beside
//! `barostat.rs` and `imposed_volume.rs`, a variant here with its
//! construction in [`BoxControl::for_shear`], its value of
//! `shear.control` (`ControlKind`, `config/mod.rs` and `config/keys.rs`)
//! and a checkpoint format bump.

use super::barostat::{long_rod_factor, Barostat};
use super::imposed_volume::{ImposedVolume, VOLUME_RAMP_PER_STRAIN};
use super::LeesEdwardsBox;
use crate::config::{Config, ControlKind};
use serde::{Deserialize, Serialize};

/// The box sides a control rescales, and the pressure it reads.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Sides {
    /// `L_y` alone; the pressure `p_yy = -sigma_yy`.
    Y,
    /// All three sides alike; the pressure `-tr(sigma)/3`.
    All,
}

/// One box control: which sides it moves and how fast.
pub trait Control {
    /// The sides it rescales (and so the pressure it reads).
    fn sides(&self) -> Sides;
    /// Logarithmic strain rate of those sides over the next `dt` for the
    /// measured pressure `p` and box height `ly`.
    fn strain_rate(&self, p: f64, ly: f64, dt: f64) -> f64;
}

/// The box control of a simulation.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum BoxControl {
    /// The box does not change (tests of the conservation laws, binary
    /// collisions).
    Fixed,
    /// Imposed pressure: the barostat.
    Pressure(Barostat),
    /// Imposed volume.
    Volume(ImposedVolume),
}

impl BoxControl {
    /// The barostat of a configuration on the sides `sides`, at its
    /// pressure `shear.pressure` and gain `shear.barostat_gain`.
    pub fn barostat(config: &Config, sides: Sides) -> Barostat {
        let d = config.derived();
        Barostat {
            sides,
            target: config.shear.pressure,
            gain: config.shear.barostat_gain,
            rate_scale: config.particles.diameter / (d.stiffness * d.collision_time)
                * long_rod_factor(config.particles.aspect_ratio),
            fast_compression: None,
        }
    }

    /// The compression of the preparation: all sides on the mean pressure,
    /// at `preparation.compression_rate` while it is below the target.
    pub fn for_compression(config: &Config) -> Self {
        let d = config.derived();
        BoxControl::Pressure(Barostat {
            fast_compression: Some(config.preparation.compression_rate / d.inertial_time),
            ..Self::barostat(config, Sides::All)
        })
    }

    /// The control of the shear (`shear.control`) for a packing of grains
    /// of total volume `grain_volume` in `domain`, about to be sheared.
    pub fn for_shear(config: &Config, grain_volume: f64, domain: &LeesEdwardsBox) -> Self {
        match config.shear.control {
            ControlKind::Pressure => BoxControl::Pressure(Self::barostat(config, Sides::Y)),
            ControlKind::Volume => {
                let phi = config.shear.volume_fraction;
                let target_ly = if phi > 0.0 {
                    grain_volume / (phi * domain.lx * domain.lz)
                } else {
                    domain.ly
                };
                BoxControl::Volume(ImposedVolume {
                    target_ly,
                    ramp_rate: VOLUME_RAMP_PER_STRAIN * config.derived().shear_rate,
                })
            }
        }
    }

    fn control(&self) -> Option<&dyn Control> {
        match self {
            BoxControl::Fixed => None,
            BoxControl::Pressure(b) => Some(b),
            BoxControl::Volume(v) => Some(v),
        }
    }

    /// The sides the control moves (`None`: a fixed box).
    pub fn sides(&self) -> Option<Sides> {
        self.control().map(|c| c.sides())
    }

    /// [`Control::strain_rate`] (0 for a fixed box).
    pub fn strain_rate(&self, p: f64, ly: f64, dt: f64) -> f64 {
        self.control().map_or(0.0, |c| c.strain_rate(p, ly, dt))
    }

    /// The pressure imposed (`None` unless the pressure is imposed).
    pub fn target_pressure(&self) -> Option<f64> {
        match self {
            BoxControl::Pressure(b) => Some(b.target),
            _ => None,
        }
    }

    /// Change the imposed pressure (a fixed box and an imposed volume have
    /// none: no effect on them).
    pub fn set_target_pressure(&mut self, p: f64) {
        if let BoxControl::Pressure(b) = self {
            b.target = p;
        }
    }

    /// Whether the compression's constant rate is still on.
    pub fn compressing_fast(&self) -> bool {
        matches!(self, BoxControl::Pressure(b) if b.fast_compression.is_some())
    }

    /// Switch the compression's constant rate off (the proportional law
    /// alone from now on; no effect on the other controls, which have
    /// none).
    pub fn end_fast_compression(&mut self) {
        if let BoxControl::Pressure(b) = self {
            b.fast_compression = None;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_fixed_box_does_not_move() {
        assert_eq!(BoxControl::Fixed.sides(), None);
        assert_eq!(BoxControl::Fixed.strain_rate(5.0, 10.0, 0.1), 0.0);
        assert_eq!(BoxControl::Fixed.target_pressure(), None);
    }

    #[test]
    fn each_control_is_built_from_its_configuration() {
        let mut config = Config::default();
        config.particles.count = 300;
        let domain = LeesEdwardsBox::new(10.0, 12.0, 10.0, 0.0);
        let shear = BoxControl::for_shear(&config, 500.0, &domain);
        assert_eq!(shear.sides(), Some(Sides::Y));
        assert_eq!(shear.target_pressure(), Some(config.shear.pressure));
        let mut compression = BoxControl::for_compression(&config);
        assert_eq!(compression.sides(), Some(Sides::All));
        assert!(compression.compressing_fast());
        compression.end_fast_compression();
        assert!(!compression.compressing_fast());
        config.shear.control = ControlKind::Volume;
        config.shear.volume_fraction = 0.5;
        let BoxControl::Volume(v) = BoxControl::for_shear(&config, 500.0, &domain) else {
            panic!("shear.control = volume builds an imposed volume")
        };
        assert!((v.target_ly - 500.0 / (0.5 * 100.0)).abs() < 1e-12);
        config.shear.volume_fraction = 0.0;
        let BoxControl::Volume(v) = BoxControl::for_shear(&config, 500.0, &domain) else {
            panic!()
        };
        assert_eq!(
            v.target_ly, 12.0,
            "phi = 0 holds the prepared packing's L_y"
        );
    }
}
