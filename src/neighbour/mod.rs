//! Neighbour search: a cell grid aware of the Lees-Edwards images and a
//! Verlet pair list with a skin, rebuilt when any two points of two rods
//! could have come closer by more than the skin. The list's pairs carry
//! the contact history (`pair`), handed over across rebuilds (`history`).

pub mod cells;
pub mod history;
pub mod pair;
pub mod verlet;

pub use cells::CellGrid;
pub use verlet::NeighbourList;
