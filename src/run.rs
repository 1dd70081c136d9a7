//! Running a case into an output directory: the time loop, sampling, snapshots, `run.json`.

use crate::case::{Case, DtLimit};
use crate::error::Error;
use crate::output::runinfo::{self, RunInfo, Status};
use crate::output::series::{FiberWriter, ProfileWriter, SeriesWriter};
use crate::output::vtk::{self, VtkSeries};
use crate::output::write_atomic;
use crate::particles::Kind;
use crate::sim::{Sample, Simulation};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// How to run.
#[derive(Debug, Clone)]
pub struct RunConfig {
    /// Output directory (created).
    pub out_dir: PathBuf,
    /// Worker threads in use (recorded in `run.json`).
    pub threads: usize,
}

/// What the progress callback sees.
#[derive(Debug, Clone, Copy)]
pub struct Progress {
    pub t: f64,
    pub t_end: f64,
    pub step: u64,
    pub dt: f64,
    pub dt_limit: DtLimit,
    /// Set when a sample was just taken (once per output interval).
    pub sample: Option<Sample>,
}

/// What a finished run reports.
#[derive(Debug, Clone)]
pub struct RunReport {
    pub out_dir: PathBuf,
    pub steps: u64,
    pub t: f64,
    pub wall_s: f64,
    pub particle_updates_per_s: f64,
    pub last: Sample,
}

struct Writers {
    series: SeriesWriter,
    profile: Option<(ProfileWriter, usize)>,
    fluid_vtk: VtkSeries,
    fiber: Option<(FiberWriter, VtkSeries)>,
    /// (t, tip deflection / free length) of the first fiber at every sample.
    tip_history: Vec<(f64, f64)>,
}

impl Writers {
    fn sample(&mut self, sim: &Simulation, dir: &Path) -> Result<Sample, Error> {
        let s = sim.sample();
        self.series
            .write(&s)
            .map_err(|e| Error::io(dir.join("series.csv"), e))?;
        if let Some((w, bins)) = &mut self.profile {
            w.write(s.t, &sim.profile(*bins))
                .map_err(|e| Error::io(dir.join("profile.csv"), e))?;
        }
        if let Some((w, _)) = &mut self.fiber {
            w.write(s.t, sim.fibers(), &sim.particles)
                .map_err(|e| Error::io(dir.join("fiber.csv"), e))?;
        }
        if let Some(f) = &s.fiber {
            self.tip_history.push((s.t, f.tip_deflection_over_length));
        }
        Ok(s)
    }

    fn snapshot(&mut self, sim: &Simulation, dir: &Path) -> Result<PathBuf, Error> {
        if let Some((_, v)) = &mut self.fiber {
            v.write(sim.time(), &vtk::fibers_vtp(sim.fibers(), &sim.particles))
                .map_err(|e| Error::io(dir.join("vtk"), e))?;
        }
        self.fluid_vtk
            .write(sim.time(), &vtk::particles_vtp(&sim.particles, Kind::Fluid))
            .map_err(|e| Error::io(dir.join("vtk"), e))
    }
}

/// Runs `case` to its end time, writing the run directory. `progress` is called after every
/// step. A diverged run writes what it has (series rows, a last snapshot, `run.json` with
/// status `diverged`) and returns [`Error::Diverged`].
pub fn run(
    case: &Case,
    cfg: &RunConfig,
    progress: &mut dyn FnMut(&Progress),
) -> Result<RunReport, Error> {
    let dir = &cfg.out_dir;
    std::fs::create_dir_all(dir.join("vtk")).map_err(|e| Error::io(dir, e))?;
    write_atomic(&dir.join("case.toml"), case.to_toml().as_bytes())
        .map_err(|e| Error::io(dir.join("case.toml"), e))?;
    let derived = case.derived();
    let mut info = RunInfo {
        fibersph_version: crate::VERSION.to_string(),
        git_hash: runinfo::git_hash(),
        case: case.name.clone(),
        threads: cfg.threads,
        started: runinfo::now_utc(),
        ended: None,
        status: Status::Running,
        steps: 0,
        t: 0.0,
        t_end: case.time.t_end,
        n_fluid: derived.n_fluid,
        n_wall: derived.n_wall,
        wall_s: 0.0,
        particle_updates_per_s: 0.0,
        divergence: None,
    };
    info.write(dir)
        .map_err(|e| Error::io(dir.join("run.json"), e))?;

    let mut sim = Simulation::new(case);
    tracing::info!(
        n_fluid = derived.n_fluid,
        n_wall = derived.n_wall,
        dt = sim.dt(),
        limit = sim.dt_limit().name(),
        "case '{}' set up",
        case.name
    );
    let wall_vtp = if sim.particles.count(Kind::Wall) > 0 {
        vtk::particles_vtp(&sim.particles, Kind::Wall)
    } else {
        // Mirror walls have no particles: draw the wall lines y = 0 and y = H as points.
        let mut lines = crate::particles::Particles::default();
        let (nx, _) = case.fluid_lattice();
        let rho0 = case.fluid.density;
        for y in [0.0, case.domain.height] {
            for i in 0..nx {
                let x = (i as f64 + 0.5) * case.domain.dx;
                lines.push(Kind::Wall, x, y, 0.0, rho0, 0.0);
            }
        }
        vtk::particles_vtp(&lines, Kind::Wall)
    };
    write_atomic(&dir.join("vtk").join("wall.vtp"), wall_vtp.as_bytes())
        .map_err(|e| Error::io(dir.join("vtk/wall.vtp"), e))?;
    let mut w = Writers {
        series: SeriesWriter::create(&dir.join("series.csv"))
            .map_err(|e| Error::io(dir.join("series.csv"), e))?,
        profile: match case.output.profile_bins {
            0 => None,
            b => Some((
                ProfileWriter::create(&dir.join("profile.csv"))
                    .map_err(|e| Error::io(dir.join("profile.csv"), e))?,
                b as usize,
            )),
        },
        fluid_vtk: VtkSeries::new(&dir.join("vtk"), "fluid").map_err(|e| Error::io(dir, e))?,
        fiber: if sim.fibers().is_empty() {
            None
        } else {
            Some((
                FiberWriter::create(&dir.join("fiber.csv"))
                    .map_err(|e| Error::io(dir.join("fiber.csv"), e))?,
                VtkSeries::new(&dir.join("vtk"), "fiber").map_err(|e| Error::io(dir, e))?,
            ))
        },
        tip_history: Vec::new(),
    };
    let mut last = w.sample(&sim, dir)?;
    w.snapshot(&sim, dir)?;

    let t_end = case.time.t_end;
    let sample_every = case.output.sample_every;
    let vtk_every = case.output.vtk_every;
    let mut next_sample = sample_every;
    let mut next_vtk = if vtk_every > 0.0 {
        vtk_every
    } else {
        f64::INFINITY
    };
    let mut limit = sim.dt_limit();
    let started = Instant::now();
    // Particle updates count every moving particle (fluid and fiber).
    let n_moving = (sim.particles.len() - sim.particles.count(Kind::Wall)) as f64;
    let mut sampled_at_end = true;
    let mut snapped_at_end = true;
    // Stop when the next step would overshoot t_end by more than half a step.
    while sim.time() + 0.5 * sim.dt() < t_end {
        let dt = sim.dt();
        if let Err(div) = sim.step() {
            let _ = w.sample(&sim, dir);
            let snap = w.snapshot(&sim, dir);
            info.status = Status::Diverged;
            info.divergence = Some(div.clone());
            info.steps = sim.steps();
            info.t = sim.time();
            info.wall_s = started.elapsed().as_secs_f64();
            info.ended = Some(runinfo::now_utc());
            let _ = info.write(dir);
            if let Ok(p) = snap {
                tracing::warn!("state at the divergence written to {}", p.display());
            }
            return Err(div.into());
        }
        if sim.dt_limit() != limit {
            tracing::info!(
                t = sim.time(),
                dt = sim.dt(),
                "time step now limited by the {} criterion (was {})",
                sim.dt_limit().name(),
                limit.name()
            );
            limit = sim.dt_limit();
        }
        let eps = 1e-6 * dt;
        let mut sample = None;
        sampled_at_end = false;
        snapped_at_end = false;
        if sim.time() >= next_sample - eps {
            last = w.sample(&sim, dir)?;
            sample = Some(last);
            sampled_at_end = true;
            while next_sample <= sim.time() + eps {
                next_sample += sample_every;
            }
        }
        if sim.time() >= next_vtk - eps {
            w.snapshot(&sim, dir)?;
            snapped_at_end = true;
            while next_vtk <= sim.time() + eps {
                next_vtk += vtk_every;
            }
        }
        progress(&Progress {
            t: sim.time(),
            t_end,
            step: sim.steps(),
            dt: sim.dt(),
            dt_limit: sim.dt_limit(),
            sample,
        });
    }
    if !sampled_at_end {
        last = w.sample(&sim, dir)?;
    }
    if !snapped_at_end {
        w.snapshot(&sim, dir)?;
    }
    let wall_s = started.elapsed().as_secs_f64();
    let ups = if wall_s > 0.0 {
        n_moving * sim.steps() as f64 / wall_s
    } else {
        0.0
    };
    if !sim.fibers().is_empty() {
        let summary = fiber_summary(&sim, &w.tip_history);
        write_atomic(
            &dir.join("summary.json"),
            serde_json::to_string_pretty(&summary)
                .expect("serialisable")
                .as_bytes(),
        )
        .map_err(|e| Error::io(dir.join("summary.json"), e))?;
    }
    info.status = Status::Finished;
    info.steps = sim.steps();
    info.t = sim.time();
    info.wall_s = wall_s;
    info.particle_updates_per_s = ups;
    info.ended = Some(runinfo::now_utc());
    info.write(dir)
        .map_err(|e| Error::io(dir.join("run.json"), e))?;
    Ok(RunReport {
        out_dir: dir.clone(),
        steps: sim.steps(),
        t: sim.time(),
        wall_s,
        particle_updates_per_s: ups,
        last,
    })
}

/// Dominant frequency [Hz] of a sampled signal from its crossings of the mean (linearly
/// interpolated), or None with fewer than three crossings.
pub fn crossing_frequency(samples: &[(f64, f64)]) -> Option<f64> {
    if samples.len() < 3 {
        return None;
    }
    let mean = samples.iter().map(|s| s.1).sum::<f64>() / samples.len() as f64;
    let mut crossings = Vec::new();
    for w in samples.windows(2) {
        let (a, b) = (w[0].1 - mean, w[1].1 - mean);
        if a == 0.0 || a * b < 0.0 {
            crossings.push(w[0].0 + (w[1].0 - w[0].0) * a / (a - b));
        }
    }
    if crossings.len() < 3 {
        return None;
    }
    let span = crossings[crossings.len() - 1] - crossings[0];
    Some((crossings.len() - 1) as f64 / (2.0 * span))
}

/// `summary.json` of a run with fibers: the first fiber's tip state at the top level (for the
/// validation cases), every fiber's under `fibers`, and the frequency of the first fiber's tip
/// deflection over the run.
fn fiber_summary(sim: &Simulation, tip_history: &[(f64, f64)]) -> serde_json::Value {
    let states: Vec<_> = (0..sim.fibers().chains.len())
        .map(|c| sim.fibers().tip_state(c, &sim.particles))
        .collect();
    let first = states[0];
    serde_json::json!({
        "t": sim.time(),
        "tip_deflection_over_length": first.tip_deflection_over_length,
        "tip_shortening_over_length": first.tip_shortening_over_length,
        "tip_rotation": first.tip_rotation,
        "max_stretch": first.max_stretch,
        "tip_frequency_hz": crossing_frequency(tip_history),
        "fibers": states,
    })
}
