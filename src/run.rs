//! Running a case into an output directory: the time loop, sampling, snapshots,
//! checkpoints, `run.json`; and resuming a run from its checkpoint.

use crate::case::{self, Case, CheckpointEvery, DtLimit};
use crate::error::Error;
use crate::output::checkpoint::{self, Checkpoint, RunnerState};
use crate::output::runinfo::{self, RunInfo, Status};
use crate::output::series::{FiberWriter, ProfileWriter, SeriesWriter};
use crate::output::vtk::{self, VtkSeries};
use crate::output::write_atomic;
use crate::particles::Kind;
use crate::sim::{Sample, Simulation};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Instant;

/// How to run.
#[derive(Debug, Clone)]
pub struct RunConfig {
    /// Output directory (created).
    pub out_dir: PathBuf,
    /// Worker threads in use (recorded in `run.json`).
    pub threads: usize,
    /// When set, the run finishes its step, writes a checkpoint and stops with
    /// [`Error::Interrupted`] (set from a Ctrl-C / SIGTERM handler, or by a test).
    pub interrupt: Option<Arc<AtomicBool>>,
}

impl RunConfig {
    /// A configuration without an interrupt flag.
    pub fn new(out_dir: impl Into<PathBuf>, threads: usize) -> Self {
        Self {
            out_dir: out_dir.into(),
            threads,
            interrupt: None,
        }
    }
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

impl RunReport {
    /// The short summary `fibersph run` prints on stdout: where it finished, u_mean, the
    /// drag and the fiber's ends, the output directory.
    pub fn summary(&self) -> String {
        let s = &self.last;
        let mut text = format!(
            "finished at t = {:.5} s after {} steps\n  u_mean          {:.5e} m/s\n",
            self.t, self.steps, s.u_mean
        );
        if let Some(d) = &s.drag {
            text += &format!(
                "  drag_x          {:.5e} N/m (pressure {:.5e}, viscous {:.5e}; mean over the last sample interval)\n",
                d.x, d.pressure_x, d.viscous_x
            );
        }
        if let Some(f) = &s.fiber {
            text += &format!(
                "  fiber ends      ({:.5e}, {:.5e}) m and ({:.5e}, {:.5e}) m; profile length {:.5e} m\n",
                f.end1[0], f.end1[1], f.end2[0], f.end2[1], f.profile_length
            );
        }
        text += &format!("  outputs         {}\n", self.out_dir.display());
        text
    }
}

/// Where to look after a divergence in the run directory `out_dir`: the blow-up snapshot,
/// the last snapshot, the series; for a stretched fiber, the command that goes on from the
/// last checkpoint with twice its EA (read from the run's `case.toml`). The run is
/// deterministic, so resuming it unchanged would only diverge again at the same step.
pub fn divergence_hint(out_dir: &Path, d: &crate::Divergence) -> String {
    let o = out_dir.display();
    let mut hint = format!(
        "what was written is valid: open {o}/blowup_{}.vtp (the particles around particle {}) or \
         the last snapshot in {o}/vtk/fluid.pvd; rows up to the divergence are in {o}/series.csv",
        d.step, d.particle
    );
    if let crate::error::Breach::FiberStretch { fiber, .. } = d.breach {
        let ea = std::fs::read_to_string(out_dir.join("case.toml"))
            .ok()
            .and_then(|t| case::parse_run_case(&t, "case.toml", &[]).ok())
            .filter(|c| fiber < c.fiber.len())
            .map(|c| c.fiber_ea(fiber));
        let value = ea.map_or("<a larger EA, N per m>".to_string(), |v| {
            format!("{}", 2.0 * v)
        });
        hint += &if checkpoint::exists(out_dir) {
            format!(
                "\nto go on with a stiffer fiber from the last checkpoint (the same run resumed \
                 unchanged diverges again at the same step): fibersph resume {o} --set \
                 fiber.{fiber}.ea={value}"
            )
        } else {
            format!(
                "\nno checkpoint was written before it diverged; to run it again with a stiffer \
                 fiber: fibersph run {o}/case.toml --set fiber.{fiber}.ea={value} --out NEW_DIR"
            )
        };
    }
    hint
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
    fn create(case: &Case, sim: &Simulation, dir: &Path) -> Result<Self, Error> {
        let io = |f: &str| {
            let p = dir.join(f);
            move |e| Error::io(p, e)
        };
        Ok(Writers {
            series: SeriesWriter::create(&dir.join("series.csv")).map_err(io("series.csv"))?,
            profile: match case.output.profile_bins {
                0 => None,
                b => Some((
                    ProfileWriter::create(&dir.join("profile.csv")).map_err(io("profile.csv"))?,
                    b as usize,
                )),
            },
            fluid_vtk: VtkSeries::new(&dir.join("vtk"), "fluid").map_err(io("vtk"))?,
            fiber: if sim.fibers().is_empty() {
                None
            } else {
                Some((
                    FiberWriter::create(&dir.join("fiber.csv")).map_err(io("fiber.csv"))?,
                    VtkSeries::new(&dir.join("vtk"), "fiber").map_err(io("vtk"))?,
                ))
            },
            tip_history: Vec::new(),
        })
    }

    /// The writers of a run continuing from `r`, its files cut back to what `r` had written.
    fn resume(case: &Case, sim: &Simulation, dir: &Path, r: &RunnerState) -> Result<Self, Error> {
        let io = |f: &str| {
            let p = dir.join(f);
            move |e| Error::io(p, e)
        };
        Ok(Writers {
            series: SeriesWriter::resume(&dir.join("series.csv"), r.series_rows, r.last_sample)
                .map_err(io("series.csv"))?,
            profile: match case.output.profile_bins {
                0 => None,
                b => Some((
                    ProfileWriter::resume(&dir.join("profile.csv"), r.profile_rows)
                        .map_err(io("profile.csv"))?,
                    b as usize,
                )),
            },
            fluid_vtk: VtkSeries::resume(&dir.join("vtk"), "fluid", r.fluid_vtk.clone())
                .map_err(io("vtk"))?,
            fiber: if sim.fibers().is_empty() {
                None
            } else {
                Some((
                    FiberWriter::resume(&dir.join("fiber.csv"), r.fiber_rows)
                        .map_err(io("fiber.csv"))?,
                    VtkSeries::resume(&dir.join("vtk"), "fiber", r.fiber_vtk.clone())
                        .map_err(io("vtk"))?,
                ))
            },
            tip_history: r.tip_history.clone(),
        })
    }

    fn sample(&mut self, sim: &mut Simulation, dir: &Path) -> Result<Sample, Error> {
        let mut s = sim.sample();
        // Fluid forces as means over the interval since the previous row.
        if let Some(f) = sim.take_interval_forces() {
            s.wall_force_x = f.wall[0];
            s.wall_force_y = f.wall[1];
            if s.drag.is_some() {
                s.drag = Some(f.drag);
            }
        }
        let sim = &*sim;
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
        let vorticity = sim.vorticity();
        self.fluid_vtk
            .write(
                sim.time(),
                &vtk::particles_vtp_with(
                    &sim.particles,
                    Kind::Fluid,
                    &[("vorticity", vorticity.as_slice())],
                ),
            )
            .map_err(|e| Error::io(dir.join("vtk"), e))
    }
}

/// The loop counters that a checkpoint carries besides the writers.
struct Clock {
    next_sample: f64,
    next_vtk: f64,
    next_checkpoint: f64,
    sampled_at_end: bool,
    snapped_at_end: bool,
}

fn runner_state(w: &Writers, c: &Clock) -> RunnerState {
    RunnerState {
        next_sample: c.next_sample,
        next_vtk: c.next_vtk,
        next_checkpoint: c.next_checkpoint,
        series_rows: w.series.rows(),
        profile_rows: w.profile.as_ref().map_or(0, |p| p.0.rows()),
        fiber_rows: w.fiber.as_ref().map_or(0, |f| f.0.rows()),
        fluid_vtk: w.fluid_vtk.entries().to_vec(),
        fiber_vtk: w
            .fiber
            .as_ref()
            .map_or(Vec::new(), |f| f.1.entries().to_vec()),
        last_sample: w.series.last(),
        tip_history: w.tip_history.clone(),
        sampled_at_end: c.sampled_at_end,
        snapped_at_end: c.snapped_at_end,
    }
}

/// The hash of a case that a checkpoint is tied to.
pub fn case_hash(case: &Case) -> u64 {
    checkpoint::fnv1a(case.to_toml().as_bytes())
}

fn write_checkpoint(
    case: &Case,
    sim: &Simulation,
    w: &Writers,
    c: &Clock,
    dir: &Path,
) -> Result<PathBuf, Error> {
    let ck = Checkpoint {
        fibersph_version: crate::VERSION.to_string(),
        case_hash: case_hash(case),
        sim: sim.state(),
        run: runner_state(w, c),
    };
    Ok(checkpoint::write(dir, &ck)?)
}

fn new_info(case: &Case, cfg: &RunConfig) -> RunInfo {
    let derived = case.derived();
    RunInfo {
        fibersph_version: crate::VERSION.to_string(),
        git_hash: runinfo::git_hash(),
        case: case.name.clone(),
        threads: cfg.threads,
        isa: crate::fluid::batch::Isa::detected().name().to_string(),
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
        phase_s: Default::default(),
        pair_list_builds: 0,
        peak_memory_bytes: None,
        divergence: None,
        changes: Vec::new(),
        segments: Vec::new(),
    }
}

/// Runs `case` to its end time, writing the run directory. `progress` is called after every
/// step. A diverged run writes what it has (series rows, a last snapshot, `run.json` with
/// status `diverged`) and returns [`Error::Diverged`]; an interrupted one writes a checkpoint
/// and returns [`Error::Interrupted`].
pub fn run(
    case: &Case,
    cfg: &RunConfig,
    progress: &mut dyn FnMut(&Progress),
) -> Result<RunReport, Error> {
    let dir = &cfg.out_dir;
    std::fs::create_dir_all(dir.join("vtk")).map_err(|e| Error::io(dir, e))?;
    write_atomic(&dir.join("case.toml"), case.to_toml().as_bytes())
        .map_err(|e| Error::io(dir.join("case.toml"), e))?;
    let mut info = new_info(case, cfg);
    info.segments.push(runinfo::Segment::of(&info, 0.0, 0));
    info.write(dir)
        .map_err(|e| Error::io(dir.join("run.json"), e))?;
    let derived = case.derived();
    if case.fluid.enabled && derived.mach > 0.1 {
        tracing::warn!(
            "expected Mach number {:.3} > 0.1 (velocity scale {:.3e} m/s, c = {} m/s): density errors ~ Ma² = {:.1} %; consider a larger fluid.sound_speed",
            derived.mach,
            derived.u_ref,
            case.fluid.sound_speed,
            100.0 * derived.mach * derived.mach
        );
    }
    if let Some(w) = case.pressure_offset_warning() {
        tracing::warn!("{w}");
    }
    let mut sim = Simulation::new(case);
    tracing::info!(
        n_fluid = info.n_fluid,
        n_wall = info.n_wall,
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
    let mut w = Writers::create(case, &sim, dir)?;
    let last = w.sample(&mut sim, dir)?;
    w.snapshot(&sim, dir)?;
    let vtk_every = case.output.vtk_every;
    let clock = Clock {
        next_sample: case.output.sample_every,
        next_vtk: if vtk_every > 0.0 {
            vtk_every
        } else {
            f64::INFINITY
        },
        next_checkpoint: match case.output.checkpoint_every {
            CheckpointEvery::Simulated(v) => v,
            CheckpointEvery::Wall(_) => f64::INFINITY,
        },
        sampled_at_end: true,
        snapped_at_end: true,
    };
    drive(case, cfg, sim, w, clock, info, last, progress)
}

/// How `fibersph resume` may change a run before it continues it.
#[derive(Debug, Clone, Default)]
pub struct Continuation {
    /// Case keys set from the checkpoint's time on (`KEY=VALUE`, as `--set`): keys that act
    /// from then on (`time.t_end`, the scheme's switches and coefficients, EA, output
    /// intervals). A key that would build other particles (the domain, the spacing, the
    /// density, a fiber's layout) is refused.
    pub set: Vec<String>,
    /// Continue the run in this directory into `cfg.out_dir` (a branch): its files are
    /// copied there first, and it is left as it was.
    pub from: Option<PathBuf>,
}

/// Continues the run in `cfg.out_dir` from its newest valid checkpoint (the previous one if
/// the newest is damaged). Refuses a checkpoint of another format version or of a case that
/// differs from the directory's `case.toml`.
pub fn resume(cfg: &RunConfig, progress: &mut dyn FnMut(&Progress)) -> Result<RunReport, Error> {
    resume_with(cfg, &Continuation::default(), progress)
}

/// [`resume`], after the changes of `how`: the run first copied from `how.from` into
/// `cfg.out_dir` (which must not hold a run), then the keys of `how.set` applied to its case
/// (`case.toml` rewritten, the change recorded in `run.json`'s `changes`).
pub fn resume_with(
    cfg: &RunConfig,
    how: &Continuation,
    progress: &mut dyn FnMut(&Progress),
) -> Result<RunReport, Error> {
    let dir = &cfg.out_dir;
    if let Some(from) = &how.from {
        copy_run(from, dir)?;
    }
    let case_path = dir.join("case.toml");
    let written = std::fs::read(&case_path).map_err(|e| Error::io(&case_path, e))?;
    let text = String::from_utf8_lossy(&written);
    let source_name = case_path.to_string_lossy();
    // A key whose default changed since the run started without it keeps the value the run
    // had (`case::keys::changed_defaults`).
    let older = case::older_defaults(&text);
    if !older.is_empty() {
        tracing::info!(
            "{} predates a change of default: resumed with {}",
            case_path.display(),
            older.join(", ")
        );
    }
    let case = case::parse_run_case(&text, &source_name, &[])?;
    if !checkpoint::exists(dir) {
        return Err(Error::Resume(format!(
            "{}: no checkpoint there (the run stopped before it wrote one): run its case \
             again, e.g. `fibersph run {}/case.toml --out NEW_DIR [--set KEY=VALUE]`",
            dir.display(),
            dir.display()
        )));
    }
    let (ck, path, fallback) = checkpoint::read_latest(dir)?;
    let stale = crate::output::remove_stale_temporaries(dir);
    if stale > 0 {
        tracing::info!("removed {stale} temporary file(s) left by the interrupted run");
    }
    if let Some(why) = fallback {
        tracing::warn!(
            "{why}; resuming from the previous checkpoint {}",
            path.display()
        );
    }
    // The case as the run wrote it: `case.toml` byte for byte (which also holds for a run
    // started by a version that knew fewer keys, whose defaults change nothing), or the same
    // case as this version writes it.
    if ck.case_hash != case_hash(&case) && ck.case_hash != checkpoint::fnv1a(&written) {
        return Err(Error::Resume(format!(
            "{} was written for a different case than {}: the case changed since",
            path.display(),
            case_path.display()
        )));
    }
    if ck.fibersph_version != crate::VERSION {
        return Err(Error::Resume(format!(
            "{} was written by fibersph {}, this is {}: resume with that version",
            path.display(),
            ck.fibersph_version,
            crate::VERSION
        )));
    }
    let mut changes = runinfo::recorded_changes(dir);
    let mut segments = runinfo::recorded_segments(dir);
    let (case, ck) = if how.set.is_empty() {
        (case, ck)
    } else {
        let changed = case::parse_run_case(&text, &source_name, &how.set)?;
        let before = Simulation::initial_particles(&case);
        if let Some(d) = before.layout_difference(&Simulation::initial_particles(&changed)) {
            return Err(Error::Resume(format!(
                "--set {}: the changed case builds other particles ({d}); a run continues \
                 only with keys that act from then on: start a new run for this one",
                how.set.join(" ")
            )));
        }
        // A finished run's last checkpoint comes after its end sample and snapshot, taken
        // at the last step whether or not it was a sample time: continued to a later end,
        // the run starts from the checkpoint before it (of the time loop), so that it is the
        // run a later t_end would have made.
        let extended =
            ck.sim.t + 0.5 * ck.sim.dt >= case.time.t_end && changed.time.t_end > ck.sim.t;
        let mut ck = match checkpoint::read_named(dir, "prev.ckpt") {
            Ok((prev, _)) if extended && prev.case_hash == ck.case_hash => prev,
            _ => {
                if extended {
                    tracing::warn!(
                        "no checkpoint before the end of {}: continued from the end, the last row of \
                         series.csv (the end sample) stays",
                        dir.display()
                    );
                }
                ck
            }
        };
        // A changed output interval takes effect at its next multiple after the checkpoint
        // (an interval that was 0, off, would otherwise never come due).
        let (t, was, now) = (ck.sim.t, &case.output, &changed.output);
        let next = |every: f64| {
            if every > 0.0 {
                ((t / every).floor() + 1.0) * every
            } else {
                f64::INFINITY
            }
        };
        if now.sample_every != was.sample_every {
            ck.run.next_sample = next(now.sample_every);
        }
        if now.vtk_every != was.vtk_every {
            ck.run.next_vtk = next(now.vtk_every);
        }
        if now.checkpoint_every != was.checkpoint_every {
            ck.run.next_checkpoint = match now.checkpoint_every {
                CheckpointEvery::Simulated(v) => next(v),
                CheckpointEvery::Wall(_) => f64::INFINITY,
            };
        }
        write_atomic(&case_path, changed.to_toml().as_bytes())
            .map_err(|e| Error::io(&case_path, e))?;
        tracing::info!(
            "continuing from t = {:.6e} s with {}",
            ck.sim.t,
            how.set.join(", ")
        );
        changes.push(runinfo::Change {
            t: ck.sim.t,
            step: ck.sim.step,
            set: how.set.clone(),
            from: how.from.as_ref().map(|p| p.display().to_string()),
        });
        (changed, ck)
    };
    let sim = Simulation::restore(&case, ck.sim);
    tracing::info!(
        "resuming {} at t = {:.6e} s, step {} from {}",
        dir.display(),
        sim.time(),
        sim.steps(),
        path.display()
    );
    let w = Writers::resume(&case, &sim, dir, &ck.run)?;
    let mut info = new_info(&case, cfg);
    info.changes = changes;
    let before = segments.last().and_then(|s| s.git_hash.clone());
    if let (Some(was), Some(now)) = (&before, &info.git_hash) {
        if was != now || now.ends_with("-dirty") {
            tracing::warn!(
                "{} ran to t = {:.6e} s with build {was}, this is {now}: its results from here \
                 on are this build's (run.json's `segments` records both)",
                dir.display(),
                sim.time()
            );
        }
    }
    segments.push(runinfo::Segment::of(&info, sim.time(), sim.steps()));
    info.segments = segments;
    info.steps = sim.steps();
    info.t = sim.time();
    info.write(dir)
        .map_err(|e| Error::io(dir.join("run.json"), e))?;
    let last = ck.run.last_sample.unwrap_or_default();
    let clock = Clock {
        next_sample: ck.run.next_sample,
        next_vtk: ck.run.next_vtk,
        next_checkpoint: ck.run.next_checkpoint,
        sampled_at_end: ck.run.sampled_at_end,
        snapped_at_end: ck.run.snapped_at_end,
    };
    drive(&case, cfg, sim, w, clock, info, last, progress)
}

/// Copies the run directory `from` (its files and `vtk/`) into `to`, which must not hold a
/// run yet, for a branch of it.
fn copy_run(from: &Path, to: &Path) -> Result<(), Error> {
    if !from.join("case.toml").is_file() {
        return Err(Error::Resume(format!(
            "{} holds no run (no case.toml)",
            from.display()
        )));
    }
    if to.join("case.toml").exists() {
        return Err(Error::Resume(format!(
            "{} already holds a run: branch into a new directory",
            to.display()
        )));
    }
    fn copy(from: &Path, to: &Path) -> std::io::Result<()> {
        std::fs::create_dir_all(to)?;
        for entry in std::fs::read_dir(from)? {
            let entry = entry?;
            let target = to.join(entry.file_name());
            if entry.file_type()?.is_dir() {
                copy(&entry.path(), &target)?;
            } else {
                std::fs::copy(entry.path(), target)?;
            }
        }
        Ok(())
    }
    copy(from, to).map_err(|e| Error::io(to, e))
}

/// Records in `info` what this call of the time loop did, whichever way it ended: the steps
/// and time reached, the wall time since `started`, the particle updates per second of the
/// steps since `first_step` (`n_moving` particles), the phase times, the pair-list builds,
/// the peak memory and the end time.
fn account(info: &mut RunInfo, sim: &Simulation, started: Instant, first_step: u64, n_moving: f64) {
    let wall_s = started.elapsed().as_secs_f64();
    let steps_here = (sim.steps() - first_step) as f64;
    info.steps = sim.steps();
    info.t = sim.time();
    info.wall_s = wall_s;
    if let Some(seg) = info.segments.last_mut() {
        seg.wall_s = Some(wall_s);
    }
    info.particle_updates_per_s = if wall_s > 0.0 {
        n_moving * steps_here / wall_s
    } else {
        0.0
    };
    info.phase_s = sim.phase_times();
    info.pair_list_builds = sim.pair_list_builds();
    info.peak_memory_bytes = runinfo::peak_memory_bytes();
    info.ended = Some(runinfo::now_utc());
}

#[allow(clippy::too_many_arguments)]
fn drive(
    case: &Case,
    cfg: &RunConfig,
    mut sim: Simulation,
    mut w: Writers,
    mut clock: Clock,
    mut info: RunInfo,
    mut last: Sample,
    progress: &mut dyn FnMut(&Progress),
) -> Result<RunReport, Error> {
    let dir = &cfg.out_dir;
    let t_end = case.time.t_end;
    let sample_every = case.output.sample_every;
    let vtk_every = case.output.vtk_every;
    let wall_every = case
        .output
        .checkpoint_every
        .wall_seconds()
        .and_then(Result::ok);
    let sim_every = match case.output.checkpoint_every {
        CheckpointEvery::Simulated(v) => v,
        CheckpointEvery::Wall(_) => f64::INFINITY,
    };
    let mut limit = sim.dt_limit();
    let started = Instant::now();
    let mut last_wall_checkpoint = Instant::now();
    let first_step = sim.steps();
    // Particle updates count every moving particle (fluid and fiber).
    let n_moving = (sim.particles.len() - sim.particles.count(Kind::Wall)) as f64;
    // Stop when the next step would overshoot t_end by more than half a step.
    while sim.time() + 0.5 * sim.dt() < t_end {
        let dt = sim.dt();
        if let Err(div) = sim.step() {
            let _ = w.sample(&mut sim, dir);
            let snap = w.snapshot(&sim, dir);
            let blowup = dir.join(format!("blowup_{}.vtp", div.step));
            let near = vtk::neighbourhood_vtp(
                &sim.particles,
                div.x,
                div.y,
                10.0 * case.h(),
                case.domain.length,
            );
            match write_atomic(&blowup, near.as_bytes()) {
                Ok(()) => tracing::warn!(
                    "the particles within 10h of particle {} are in {}; the last good checkpoint (if any) is in {}",
                    div.particle,
                    blowup.display(),
                    checkpoint::dir_of(dir).display()
                ),
                Err(e) => tracing::warn!("cannot write {}: {e}", blowup.display()),
            }
            info.status = Status::Diverged;
            info.divergence = Some(div.clone());
            account(&mut info, &sim, started, first_step, n_moving);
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
        clock.sampled_at_end = false;
        clock.snapped_at_end = false;
        if sim.time() >= clock.next_sample - eps {
            last = w.sample(&mut sim, dir)?;
            sample = Some(last);
            clock.sampled_at_end = true;
            while clock.next_sample <= sim.time() + eps {
                clock.next_sample += sample_every;
            }
        }
        if sim.time() >= clock.next_vtk - eps {
            w.snapshot(&sim, dir)?;
            clock.snapped_at_end = true;
            while clock.next_vtk <= sim.time() + eps {
                clock.next_vtk += vtk_every;
            }
        }
        let due_sim = sim.time() >= clock.next_checkpoint - eps;
        let due_wall =
            wall_every.is_some_and(|s| last_wall_checkpoint.elapsed().as_secs_f64() >= s);
        if due_sim || due_wall {
            while clock.next_checkpoint <= sim.time() + eps {
                clock.next_checkpoint += sim_every;
            }
            write_checkpoint(case, &sim, &w, &clock, dir)?;
            last_wall_checkpoint = Instant::now();
        }
        progress(&Progress {
            t: sim.time(),
            t_end,
            step: sim.steps(),
            dt: sim.dt(),
            dt_limit: sim.dt_limit(),
            sample,
        });
        if cfg
            .interrupt
            .as_ref()
            .is_some_and(|f| f.load(Ordering::SeqCst))
        {
            let path = write_checkpoint(case, &sim, &w, &clock, dir)?;
            info.status = Status::Interrupted;
            account(&mut info, &sim, started, first_step, n_moving);
            info.write(dir)
                .map_err(|e| Error::io(dir.join("run.json"), e))?;
            return Err(Error::Interrupted {
                t: sim.time(),
                step: sim.steps(),
                checkpoint: path,
            });
        }
    }
    if !clock.sampled_at_end {
        last = w.sample(&mut sim, dir)?;
        clock.sampled_at_end = true;
    }
    if !clock.snapped_at_end {
        w.snapshot(&sim, dir)?;
        clock.snapped_at_end = true;
    }
    write_checkpoint(case, &sim, &w, &clock, dir)?;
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
    account(&mut info, &sim, started, first_step, n_moving);
    info.write(dir)
        .map_err(|e| Error::io(dir.join("run.json"), e))?;
    let (wall_s, ups) = (info.wall_s, info.particle_updates_per_s);
    Ok(RunReport {
        out_dir: dir.clone(),
        steps: sim.steps(),
        t: sim.time(),
        wall_s,
        particle_updates_per_s: ups,
        last,
    })
}

pub use crate::analysis::modes::crossing_frequency;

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
