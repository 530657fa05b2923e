//! The simulation box: Lees-Edwards periodic boundaries and the barostat on `L_y`.

pub mod barostat;
pub mod lees_edwards;

pub use barostat::{Barostat, BarostatMode};
pub use lees_edwards::LeesEdwardsBox;
