//! Geometry of spherocylinders: the closest points of two axis segments.

pub mod segment;

pub use segment::{closest_points, contact_normal, ClosestPoints};
