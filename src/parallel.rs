//! Work sizes of the parallel per-particle passes, shared by the
//! integrator (`integrate/translation.rs`), the stress sums
//! (`sim/stress.rs`) and the velocity prediction (`contact/forces.rs`).
//! A low module of constants only, so that those files need not import
//! each other for them.

/// Particles per parallel task of the per-particle passes: a parallel
/// region costs some 10-30 us of wake-up and join, more than such a pass
/// over a few thousand particles, so below about twice this they run on
/// one thread (at N = 1e3 two threads were slower than one).
pub const PARTICLES_PER_TASK: usize = 4096;

/// Particles per chunk of the kinetic sums (fixed: the sums do not depend
/// on the thread count).
pub const SUM_CHUNK: usize = 1024;
