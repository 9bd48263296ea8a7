//! The smallest share of a parallel pass one rayon task takes.
//!
//! Every parallel pass of the toolkit sets these as its `with_min_len`. Below twice the
//! figure a pass runs on the calling thread and never touches the thread pool: a pool
//! round trip (a wake-up and a latch, several microseconds, far more when another
//! simulation in the same process keeps the pool busy) costs more than a small system's
//! whole pass. Results do not depend on them: each element of a pass is computed alone.

/// Particles per task in a pass over each particle's neighbours (a few hundred pairs
/// each: 256 particles are tens of microseconds of work).
pub const PARTICLES_PER_TASK: usize = 256;

/// Elements per task in an element-wise pass (an update of a few numbers per particle:
/// 8192 elements are a few microseconds).
pub const ELEMENTS_PER_TASK: usize = 8192;
