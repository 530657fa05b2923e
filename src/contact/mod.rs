//! Contacts: the pair record with its tangential history, the contact law,
//! and the force kernel that evaluates every pair of the neighbour list.

pub mod forces;
pub mod history;
pub mod kernel;
pub mod law;
pub mod pair;

pub use forces::{compute_forces, ContactSums};
pub use kernel::Measure;
pub use law::{ContactInput, ContactLaw, ContactOutput, LinearSpringDashpot};
pub use pair::Pair;
