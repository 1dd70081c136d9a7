//! `fibersph bench`: throughput on the reference workload (docs/performance.md): the paper's channel
//! (0.4 m × 0.09 m, dx = 1 mm, 36,000 fluid particles, 3 wall rows per side, h = dx,
//! c = 100 m/s, g_x = 1 m/s², dt = 1e-6 s) for a fixed number of steps.
//!
//! A particle update is one fluid particle advanced by one step (the count PySPH's peer
//! benchmark uses), so updates/s = 36,000 × steps / wall time.
//!
//! Any other case can be measured the same way (`fibersph bench --case paper-flex-8.0`): the
//! fiber and the porous layer are then on; the outputs of a run are not (see `run.json` of a
//! real run for its sustained rate, outputs included).

use crate::case::{self, Case, CaseError};
use crate::sim::Simulation;
use std::time::Instant;

/// The `--set` overrides that turn the built-in `channel` case into the reference workload.
/// Its scheme is the paper's (no density diffusion, as when the workload was fixed and the
/// peers were measured on it), so that its figures stay comparable across versions.
pub const REFERENCE_OVERRIDES: &[&str] = &[
    "body_force.g_x=1.0",
    "time.dt=1e-6",
    "time.t_end=1.0",
    "porous.enabled=false",
    "fluid.density_diffusion=0",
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
    /// Wall time per phase of the timed steps, per step [s].
    pub phase_per_step_s: crate::sim::PhaseTimes,
    /// Pair-list builds during the timed steps.
    pub pair_list_builds: u64,
    /// Listed pairs per particle at the end [-].
    pub pairs_per_particle: f64,
    /// Peak resident memory of the process so far [bytes] (Linux).
    pub peak_memory_bytes: Option<u64>,
}

/// Where a measurement starts: a case at rest, or the last checkpoint of a run.
#[derive(Debug, Clone)]
pub enum Start {
    /// The case's initial state (fluid at rest).
    Rest(Case),
    /// The checkpoint of run directory `dir` (its case.toml and latest checkpoint): a
    /// developed flow, with the pair-list rebuild rate and wake of a real run.
    Checkpoint(Case, Box<crate::output::checkpoint::SimState>),
}

impl Start {
    /// The state of the run in `dir`.
    pub fn from_run(dir: &std::path::Path) -> Result<Self, String> {
        let case = crate::analysis::run_case_of(dir).map_err(|e| e.to_string())?;
        let (ck, _, _) = crate::output::checkpoint::read_latest(dir).map_err(|e| e.to_string())?;
        Ok(Start::Checkpoint(case, Box::new(ck.sim)))
    }

    /// The case measured.
    pub fn case(&self) -> &Case {
        match self {
            Start::Rest(c) | Start::Checkpoint(c, _) => c,
        }
    }

    fn simulation(&self) -> Simulation {
        match self {
            Start::Rest(c) => Simulation::new(c),
            Start::Checkpoint(c, s) => Simulation::restore(c, (**s).clone()),
        }
    }
}

/// Runs `steps` steps from `start` (after `warmup` untimed steps) on a pool of `threads`
/// threads.
pub fn measure(
    start: &Start,
    steps: u64,
    warmup: u64,
    threads: usize,
) -> Result<BenchResult, String> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| e.to_string())?;
    pool.install(|| {
        crate::pool::awake(|| {
            let mut sim = start.simulation();
            for _ in 0..warmup {
                sim.step().map_err(|e| e.to_string())?;
            }
            let (times0, builds0) = (sim.phase_times(), sim.pair_list_builds());
            let t0 = Instant::now();
            for _ in 0..steps {
                sim.step().map_err(|e| e.to_string())?;
            }
            let wall_s = t0.elapsed().as_secs_f64();
            let n_fluid = sim.particles.count(crate::particles::Kind::Fluid);
            let (t1, per) = (sim.phase_times(), 1.0 / steps.max(1) as f64);
            let phase_per_step_s = crate::sim::PhaseTimes {
                neighbors: (t1.neighbors - times0.neighbors) * per,
                density: (t1.density - times0.density) * per,
                forces: (t1.forces - times0.forces) * per,
                fiber: (t1.fiber - times0.fiber) * per,
                integrate: (t1.integrate - times0.integrate) * per,
            };
            Ok(BenchResult {
                threads,
                n_fluid,
                n_total: sim.particles.len(),
                steps,
                wall_s,
                updates_per_s: n_fluid as f64 * steps as f64 / wall_s,
                phase_per_step_s,
                pair_list_builds: sim.pair_list_builds() - builds0,
                pairs_per_particle: sim.pairs_listed() as f64 / sim.particles.len() as f64,
                peak_memory_bytes: crate::output::runinfo::peak_memory_bytes(),
            })
        })
    })
}

/// The median of `repeat` measurements at one thread count, with the spread.
#[derive(Debug, Clone)]
pub struct Median {
    pub case: String,
    /// The instruction set of the pair loops.
    pub isa: &'static str,
    /// The median measurement by rate.
    pub median: BenchResult,
    /// The slowest and fastest rate [updates/s].
    pub min: f64,
    pub max: f64,
    pub runs: usize,
}

/// [`measure`] `repeat` times (at least once) at each thread count in `threads`, 20 untimed
/// steps before each; `each` sees every thread count's median as it comes.
pub fn measure_all(
    start: &Start,
    steps: u64,
    threads: &[usize],
    repeat: usize,
    each: &mut dyn FnMut(&Median),
) -> Result<Vec<Median>, String> {
    let isa = crate::fluid::batch::Isa::detected().name();
    threads
        .iter()
        .map(|&t| {
            let mut runs = (0..repeat.max(1))
                .map(|_| measure(start, steps, 20, t))
                .collect::<Result<Vec<_>, _>>()?;
            runs.sort_by(|a, b| a.updates_per_s.total_cmp(&b.updates_per_s));
            let m = Median {
                case: start.case().name.clone(),
                isa,
                min: runs[0].updates_per_s,
                max: runs[runs.len() - 1].updates_per_s,
                runs: runs.len(),
                median: runs[runs.len() / 2].clone(),
            };
            each(&m);
            Ok(m)
        })
        .collect()
}

impl Median {
    /// Two lines: the rate with its spread, and the time per step of each phase.
    pub fn text(&self) -> String {
        let m = &self.median;
        let ph = &m.phase_per_step_s;
        let mem = m
            .peak_memory_bytes
            .map_or("n/a".to_string(), |b| format!("{:.1} MB", b as f64 / 1e6));
        format!(
            "fibersph-{} case={} threads={} isa={} particles={} steps={} wall_s={:.2} \
             updates_per_s={:.3e} (min {:.3e}, max {:.3e}, {} runs)\n  per step [us]: \
             neighbors {:.1} ({} builds, {:.2} pairs/particle), density {:.1}, forces {:.1}, \
             fiber {:.1}, integrate {:.1}; peak memory {mem}\n",
            crate::VERSION,
            self.case,
            m.threads,
            self.isa,
            m.n_fluid,
            m.steps,
            m.wall_s,
            m.updates_per_s,
            self.min,
            self.max,
            self.runs,
            ph.neighbors * 1e6,
            m.pair_list_builds,
            m.pairs_per_particle,
            ph.density * 1e6,
            ph.forces * 1e6,
            ph.fiber * 1e6,
            ph.integrate * 1e6,
        )
    }

    /// The record of `--json`.
    pub fn json(&self) -> serde_json::Value {
        let m = &self.median;
        serde_json::json!({
            "case": self.case, "threads": m.threads, "isa": self.isa, "particles": m.n_fluid,
            "particles_total": m.n_total, "steps": m.steps, "wall_s": m.wall_s,
            "updates_per_s": m.updates_per_s, "updates_per_s_min": self.min,
            "updates_per_s_max": self.max, "runs": self.runs, "phase_per_step_s": m.phase_per_step_s,
            "pair_list_builds": m.pair_list_builds,
            "pairs_per_particle": m.pairs_per_particle, "peak_memory_bytes": m.peak_memory_bytes,
        })
    }
}

/// The wall time of the paper's four cases (`fibersph paper`, one after another) at a
/// measured rate: each case's fluid particles times its estimated steps.
#[derive(Debug, Clone)]
pub struct Projection {
    /// Each case: name, fluid particles, estimated steps ([`crate::case::Derived::steps_estimate`]:
    /// dt along the freely accelerating flow, so an upper bound; a drag slows the flow).
    pub cases: Vec<(String, usize, u64)>,
    /// Σ particles × steps [-].
    pub updates: f64,
    /// The rate it is projected with [fluid particle updates/s] and the wall time [s].
    pub rate: f64,
    pub seconds: f64,
}

/// [`Projection`] of the paper's cases at `rate` [updates/s], with the `time.*` keys of the
/// overrides `set` (`--set time.cfl=0.5 --set time.fiber_substeps=2` projects the study at
/// that step; the other keys are the workload's own).
pub fn paper_projection(rate: f64, set: &[String]) -> Result<Projection, CaseError> {
    let time: Vec<String> = set
        .iter()
        .filter(|s| s.trim_start().starts_with("time."))
        .cloned()
        .collect();
    let cases = crate::paper::CASES
        .iter()
        .map(|name| {
            let d = case::load(name, &time)?.case.derived();
            Ok((name.to_string(), d.n_fluid, d.steps_estimate))
        })
        .collect::<Result<Vec<_>, CaseError>>()?;
    let updates = cases.iter().map(|c| c.1 as f64 * c.2 as f64).sum::<f64>();
    Ok(Projection {
        cases,
        updates,
        rate,
        seconds: updates / rate,
    })
}

impl Projection {
    /// One line: the cases' steps, the updates, the wall time at the rate.
    pub fn text(&self) -> String {
        let steps: Vec<String> = self
            .cases
            .iter()
            .map(|c| format!("{} {:.2e}", c.0, c.2 as f64))
            .collect();
        format!(
            "projected: the paper's four cases at dx = 1 mm (steps at most: {}) = {:.2e} particle \
             updates, {:.1} h at {:.3e} updates/s\n",
            steps.join(", "),
            self.updates,
            self.seconds / 3600.0,
            self.rate
        )
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_projection_is_the_updates_over_the_rate() {
        let p = super::paper_projection(2e7, &[]).unwrap();
        assert_eq!(p.cases.len(), 4);
        let sum: f64 = p.cases.iter().map(|c| c.1 as f64 * c.2 as f64).sum();
        assert_eq!(p.updates, sum);
        assert!((p.seconds - sum / 2e7).abs() < 1e-9 * p.seconds);
        // 36,000 fluid particles each; millions of steps to t = 4 s.
        assert!(p.cases.iter().all(|c| c.1 == 36_000 && c.2 > 1_000_000));
        assert!(p.text().contains("paper-flex-8.0"));
        // The time keys of the overrides reach the cases, the others do not (dx): at cfl 0.5
        // the fiber cuts the step back to its own limit (3.76e-6 s against 2.5e-6 s at cfl
        // 0.25: 0.61 of the steps), with two fiber sub-steps the sound speed sets it (0.50).
        let set = |v: &[&str]| -> Vec<String> { v.iter().map(|s| s.to_string()).collect() };
        let cfl = super::paper_projection(2e7, &set(&["time.cfl=0.5"])).unwrap();
        let sub = super::paper_projection(
            2e7,
            &set(&["time.cfl=0.5", "time.fiber_substeps=2", "domain.dx=2e-3"]),
        )
        .unwrap();
        for ((base, cfl), sub) in p.cases.iter().zip(&cfl.cases).zip(&sub.cases) {
            let (r1, r2) = (cfl.2 as f64 / base.2 as f64, sub.2 as f64 / base.2 as f64);
            eprintln!(
                "{}: steps × {r1:.3} at cfl 0.5, × {r2:.3} with 2 fiber sub-steps",
                base.0
            );
            assert!(r1 > 0.6 && r1 < 0.7, "{}: {r1}", base.0);
            assert!(r2 > 0.45 && r2 < 0.55, "{}: {r2}", base.0);
        }
    }
}
