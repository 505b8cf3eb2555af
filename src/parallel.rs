//! Where the parallel work runs.
//!
//! Every parallel kernel of a step (the neighbour search, the operators, the PPE assembly and
//! each vector operation and matrix product of the pressure solve: several hundred parallel
//! loops per step) is a rayon loop. Called from a thread outside rayon's pool, each such loop
//! is handed to the pool and the calling thread sleeps until it is done: one wake-up of a
//! worker and one of the caller per loop, and the caller's core idles meanwhile. Called from a
//! worker, the loop starts at once on that worker and the other workers steal from it.
//! [`on_workers`] moves a whole step onto a worker, so the hand-over is paid once per step.
//! Measured on the mid-impact `wedge-tilt0` benchmark (BENCHMARKS.md): the PPE solve −10 to
//! −20 ms per step. Results do not change: every reduction is ordered by row chunks, not by
//! threads.

/// Particles per rayon task in the loops between steps that stream over all particles (the
/// time step's speed scan, the health check, keeping particles inside the tank and outside
/// the bodies, placing body particles): each particle costs a few nanoseconds there, so tasks
/// must be large for the hand-over to pay.
pub const PARTICLES_PER_TASK: usize = 4096;

/// Runs `f` on a worker thread of the current rayon pool (on the calling thread if it is
/// already one) and returns its result.
pub fn on_workers<R: Send>(f: impl FnOnce() -> R + Send) -> R {
    rayon::scope(|_| f())
}
