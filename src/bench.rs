//! `fibersph bench`: throughput on the reference workload (design.md §4): the paper's channel
//! (0.4 m × 0.09 m, dx = 1 mm, 36,000 fluid particles, 3 wall rows per side, h = dx,
//! c = 100 m/s, g_x = 1 m/s², dt = 1e-6 s) for a fixed number of steps.
//!
//! A particle update is one fluid particle advanced by one step (the count PySPH's peer
//! benchmark uses), so updates/s = 36,000 × steps / wall time.

use crate::case::{self, Case, CaseError};
use crate::sim::Simulation;
use std::time::Instant;

/// The `--set` overrides that turn the built-in `channel` case into the reference workload.
pub const REFERENCE_OVERRIDES: &[&str] = &[
    "body_force.g_x=1.0",
    "time.dt=1e-6",
    "time.t_end=1.0",
    "porous.enabled=false",
];

/// The reference workload, with further overrides.
pub fn reference_case(extra: &[String]) -> Result<Case, CaseError> {
    let mut o: Vec<String> = REFERENCE_OVERRIDES.iter().map(|s| s.to_string()).collect();
    o.extend_from_slice(extra);
    case::parse(
        case::builtin("channel").expect("built-in channel case"),
        "bench reference workload",
        &o,
    )
}

/// One measurement.
#[derive(Debug, Clone, serde::Serialize)]
pub struct BenchResult {
    pub threads: usize,
    pub n_fluid: usize,
    pub n_total: usize,
    pub steps: u64,
    pub wall_s: f64,
    /// Fluid particle updates per second.
    pub updates_per_s: f64,
}

/// Runs `steps` steps of `case` (after `warmup` untimed steps) on a pool of `threads` threads.
pub fn measure(
    case: &Case,
    steps: u64,
    warmup: u64,
    threads: usize,
) -> Result<BenchResult, String> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| e.to_string())?;
    pool.install(|| {
        let mut sim = Simulation::new(case);
        for _ in 0..warmup {
            sim.step().map_err(|e| e.to_string())?;
        }
        let t0 = Instant::now();
        for _ in 0..steps {
            sim.step().map_err(|e| e.to_string())?;
        }
        let wall_s = t0.elapsed().as_secs_f64();
        let n_fluid = sim.particles.count(crate::particles::Kind::Fluid);
        Ok(BenchResult {
            threads,
            n_fluid,
            n_total: sim.particles.len(),
            steps,
            wall_s,
            updates_per_s: n_fluid as f64 * steps as f64 / wall_s,
        })
    })
}
