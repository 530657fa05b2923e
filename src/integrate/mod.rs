//! Time integration: velocity Verlet for the centres, and for the
//! orientations a splitting into torque kicks of the angular momentum and
//! the exact torque-free motion of a symmetric top.
//!
//! One step of `dt`: kick `(v, L)` by `dt/2` with the old forces, drift
//! `(x, q)` by `dt`, (box control, neighbours, new forces), kick by `dt/2`.

pub mod rotation;
pub mod translation;

pub use rotation::free_rotation;
pub use translation::{first_half, second_kick_measured, FirstHalf, Moved};
