//! Contacts: the contact law and the force kernel that evaluates every
//! pair of the neighbour list (the pair record with its tangential history
//! lives with the list: `neighbour::pair`, `neighbour::history`).

pub mod forces;
pub mod hertz;
pub mod kernel;
pub mod law;
pub mod model;
pub mod sums;

pub use crate::neighbour::pair::Pair;
pub use forces::{evaluate_forces, predict};
pub use hertz::HertzMindlin;
pub use kernel::Measure;
pub use law::{ContactInput, ContactLaw, ContactOutput, LinearSpringDashpot};
pub use model::ContactModel;
pub use sums::ContactSums;
