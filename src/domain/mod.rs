//! The simulation box: Lees-Edwards periodic boundaries and what holds its
//! height (the box controls: the barostat, an imposed volume).

pub mod barostat;
pub mod box_control;
pub mod imposed_volume;
pub mod lees_edwards;

pub use barostat::Barostat;
pub use box_control::{BoxControl, Control, Sides};
pub use imposed_volume::ImposedVolume;
pub use lees_edwards::LeesEdwardsBox;
