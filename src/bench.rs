//! The benchmark behind `mps bench`: a fixed case stepped a fixed number of times, reporting
//! per-phase milliseconds per step, PPE iterations per step and peak memory. It is a
//! measurement, not a test: nothing here fails on machine speed.

use crate::case::Case;
use crate::simulation::Simulation;
use std::time::Instant;

/// The benchmark's default case: the dam break scaled to a column 1.2 m wide and 2.4 m high at
/// l0 = 0.005 m (115 200 fluid particles, about 119 000 in all), started at rest.
pub const BENCH_CASE: &str = r#"
name = "bench-dambreak"
description = "benchmark: 1.2 m x 2.4 m water column at l0 = 0.005 m"
[particles]
l0 = 0.005
[time]
dt = 0.0005
end = 10.0
[tank]
width = 4.8
height = 2.6
[[fluid]]
x = [0.0, 1.2]
y = [0.0, 2.4]
[output]
frames = false
"#;

/// Results of one benchmark run.
#[derive(Clone, Debug, serde::Serialize)]
pub struct BenchReport {
    /// Case name.
    pub case: String,
    /// Total particles.
    pub particles: usize,
    /// Fluid particles.
    pub fluid: usize,
    /// Timed steps.
    pub steps: usize,
    /// Rayon threads.
    pub threads: usize,
    /// Per-phase ms per step, and the whole step, over the timed steps.
    pub ms_per_step: crate::simulation::PhaseMs,
    /// Median of the whole-step wall time over the timed steps (ms).
    pub median_step_ms: f64,
    /// Mean PPE iterations per timed step.
    pub ppe_iterations: f64,
    /// Peak resident memory of the process (MB), from /proc/self/status.
    pub peak_memory_mb: f64,
}

/// Peak resident set size in MB (VmHWM), or 0 where /proc is unavailable.
pub fn peak_memory_mb() -> f64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines().find(|l| l.starts_with("VmHWM:")).and_then(|l| {
                l.split_whitespace()
                    .nth(1)
                    .and_then(|v| v.parse::<f64>().ok())
            })
        })
        .map_or(0.0, |kb| kb / 1024.0)
}

/// Steps `case` `warmup` times untimed, then `steps` times timed.
pub fn run(case: Case, warmup: usize, steps: usize) -> Result<BenchReport, String> {
    let mut sim = Simulation::new(case);
    for _ in 0..warmup {
        sim.step()?;
    }
    let before = sim.stepper.timings;
    let it_before = sim.stepper.ppe_iterations_total;
    let mut step_ms = Vec::with_capacity(steps);
    for _ in 0..steps {
        let t0 = Instant::now();
        sim.step()?;
        step_ms.push(t0.elapsed().as_secs_f64() * 1e3);
    }
    let after = sim.stepper.timings;
    let n = steps.max(1) as f64;
    let ms = |a: f64, b: f64| 1e3 * (a - b) / n;
    step_ms.sort_by(|a, b| a.total_cmp(b));
    let median = if step_ms.is_empty() {
        0.0
    } else {
        step_ms[step_ms.len() / 2]
    };
    let c = sim.counts();
    Ok(BenchReport {
        case: sim.case.name.clone(),
        particles: c.total,
        fluid: c.fluid,
        steps,
        threads: rayon::current_num_threads(),
        ms_per_step: crate::simulation::PhaseMs {
            neighbors: ms(after.neighbors, before.neighbors),
            operators: ms(after.operators, before.operators),
            ppe_assembly: ms(after.assembly, before.assembly),
            ppe_solve: ms(after.solve, before.solve),
            rest: ms(after.rest, before.rest),
            total: ms(after.total(), before.total()),
        },
        median_step_ms: median,
        ppe_iterations: (sim.stepper.ppe_iterations_total - it_before) as f64 / n,
        peak_memory_mb: peak_memory_mb(),
    })
}
