//! rodflow: discrete-element simulation of dense sheared flows of frictional
//! spherocylinders in a Lees-Edwards box under imposed normal stress.
//!
//! Module map (see `ARCHITECTURE.md`):
//! - [`geometry`]: closest points of two segments;
//! - [`particles`]: the particle arrays, mass and inertia of a spherocylinder;
//! - [`contact`]: contact law, tangential history, the force kernel;
//! - [`neighbour`]: cell grid and Verlet list;
//! - [`domain`]: the Lees-Edwards box and the barostat;
//! - [`integrate`]: translation and rotation;
//! - [`sim`]: the simulation state and the step pipeline;
//! - [`prepare`]: placement and compression;
//! - [`observe`]: stress, time series, summary;
//! - [`config`], [`runner`], [`io`], [`cli`]: configuration, driving a run, files, command line;
//! - [`bench`]: the timed workload of `rodflow bench`;
//! - [`sweep`], [`analysis`], [`plot`]: grids of runs, the mu(I) fits, the paper's figures;
//! - [`validate`]: rodflow against LAMMPS and published values (`rodflow validate`).
//!
//! Features: `cli` (default) adds the command line ([`cli`], the `rodflow`
//! binary) and `plot`; `plot` the figures ([`plot`]) and [`validate`]
//! (its report has a figure); `mpi` the MPI sweep. Without default features
//! the library is the engine alone: simulation, runs, observers, sweeps,
//! fits and file formats (the Python bindings in `python/` build it so).

pub mod analysis;
pub mod bench;
#[cfg(feature = "cli")]
pub mod cli;
pub mod config;
pub mod contact;
pub mod domain;
pub mod error;
pub mod geometry;
pub mod integrate;
pub mod io;
pub mod lanes;
pub mod neighbour;
pub mod observe;
pub mod parallel;
pub mod particles;
#[cfg(feature = "plot")]
pub mod plot;
pub mod prepare;
pub mod runner;
pub mod sim;
pub mod sweep;
#[cfg(feature = "plot")]
pub mod validate;

pub use config::Config;
pub use sim::Simulation;
