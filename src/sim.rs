//! The simulation state and one time step: drift, neighbor search, walls, fluid rates, kick,
//! guards (see [`crate::integrate`] for the scheme).

use crate::boundary::mirror::{image_y, MirrorWalls};
use crate::boundary::periodic::wrap;
use crate::boundary::porous::PorousLayer;
use crate::boundary::walls::{self, ImageVelocity, WallModel};
use crate::case::{Case, DtLimit};
use crate::error::{Breach, Divergence};
use crate::fiber::chains::Fibers;
use crate::fiber::pressure::{self as fiber_pressure, FiberPressure};
use crate::fluid::{eos, rates, Cohesion, FluidModel};
use crate::integrate::{self, DtControl};
use crate::neighbors::pairs::PairBands;
use crate::neighbors::CellGrid;
use crate::particles::{Kind, Particles, PermuteScratch};
use rayon::prelude::*;

/// Cells per pair-list radius in the neighbor grid (cells are half the radius tall, so that
/// the bands of [`crate::neighbors::pairs`], two cell rows, are one radius tall).
const CELL_REACH: usize = 2;

/// The skin of the pair list over h: pairs are listed within 2h + skin and the list is rebuilt
/// when two particles may have closed the skin (see [`crate::neighbors::pairs::Moved`]).
pub const SKIN_OVER_H: f64 = 0.15;

use crate::integrate::CHUNK;

/// Largest fiber segment stretch |r/r⁰ − 1| before the run stops.
const MAX_STRETCH: f64 = 0.05;

/// One row of diagnostics (see `series.csv`).
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
pub struct Sample {
    /// Time [s].
    pub t: f64,
    pub step: u64,
    /// Time step [s] for the next step.
    pub dt: f64,
    /// Body force g_x(t) [m/s²].
    pub g_x: f64,
    /// Mean u_x of the fluid particles [m/s].
    pub u_mean: f64,
    /// Largest |u| of a fluid particle [m/s].
    pub u_max: f64,
    /// Σ ½ m |u|² over fluid particles [J per m of depth].
    pub kinetic_energy: f64,
    /// max |ρ − ρ0|/ρ0 over fluid particles [-].
    pub density_error_max: f64,
    /// Force the fluid exerts on the walls [N per m of depth].
    pub wall_force_x: f64,
    pub wall_force_y: f64,
    /// Total fluid mass [kg per m of depth].
    pub fluid_mass: f64,
    /// The first fiber's state, if there is a fiber.
    pub fiber: Option<crate::fiber::chains::TipState>,
    /// The fluid force on all fibers, if there are fibers in a fluid.
    pub drag: Option<rates::Drag>,
}

/// (y, v_y) of a particle reflected back into [0, `height`] if it has left it through a
/// wall (unchanged inside; a NaN is left to the guards).
#[inline(always)]
pub fn reflect_at_walls(y: f64, vy: f64, height: f64) -> (f64, f64) {
    if y < 0.0 {
        (-y, -vy)
    } else if y > height {
        (image_y(height, y), -vy)
    } else {
        (y, vy)
    }
}

/// The bin of `y` among `bins` equal bins across [0, `height`] (clamped to the end bins).
pub fn profile_bin(y: f64, height: f64, bins: usize) -> usize {
    ((y / height * bins as f64).floor().max(0.0) as usize).min(bins - 1)
}

pub use rates::Forces;

/// Time integrals of [`Forces`] since the last sample (trapezoidal rule over the steps), so
/// that the rows of `series.csv` carry interval means, free of the aliasing of forces that
/// fluctuate faster than the sample interval.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Impulses {
    /// The forces at the end of the last step.
    pub last: Forces,
    /// ∫ F dt since the last sample [N s per m].
    pub sum: Forces,
    /// The time integrated [s].
    pub time: f64,
}

impl Impulses {
    fn add(&mut self, cur: Forces, dt: f64) {
        let (a, b) = (&self.last, &cur);
        self.sum.drag =
            self.sum
                .drag
                .combine(1.0, &a.drag.combine(0.5 * dt, &b.drag, 0.5 * dt), 1.0);
        for k in 0..2 {
            self.sum.wall[k] += 0.5 * dt * (a.wall[k] + b.wall[k]);
        }
        self.time += dt;
        self.last = cur;
    }

    /// The means since the last call (None if no time passed) and a fresh start.
    fn take(&mut self) -> Option<Forces> {
        if self.time <= 0.0 {
            return None;
        }
        let inv = 1.0 / self.time;
        let mean = Forces {
            drag: self.sum.drag.combine(inv, &rates::Drag::default(), 0.0),
            wall: [self.sum.wall[0] * inv, self.sum.wall[1] * inv],
        };
        self.sum = Forces::default();
        self.time = 0.0;
        Some(mean)
    }
}

/// Wall-clock time spent in each phase of [`Simulation::step`] since the start [s].
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize)]
pub struct PhaseTimes {
    /// Sorting by cell and listing the pairs (only on the steps that rebuild).
    pub neighbors: f64,
    /// Eq. (9), the density pass.
    pub density: f64,
    /// Eqs. (12), (13), the momentum pass (with the force diagnostics and the wall states).
    pub forces: f64,
    /// Eqs. (15)–(18), the fiber forces and constraints.
    pub fiber: f64,
    /// Kicks, drift, density and pressure update, porous layer, guards, dt.
    pub integrate: f64,
}

impl PhaseTimes {
    /// The sum of all phases [s].
    pub fn total(&self) -> f64 {
        self.neighbors + self.density + self.forces + self.fiber + self.integrate
    }
}

/// Adds the time since `*t0` to `slot` and restarts the clock.
#[inline]
fn lap(t0: &mut std::time::Instant, slot: &mut f64) {
    let now = std::time::Instant::now();
    *slot += (now - *t0).as_secs_f64();
    *t0 = now;
}

/// One bin of a velocity profile across the channel.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ProfileBin {
    /// Bin centre [m].
    pub y: f64,
    /// Mean u_x of the fluid particles in the bin [m/s] (NaN if empty).
    pub u_x: f64,
    /// Number of particles in the bin.
    pub count: usize,
    /// Mean height of the bin's particles [m] (NaN if empty).
    pub y_mean: f64,
    /// RMS of u_y of the bin's particles [m/s] (NaN if empty): the transverse agitation,
    /// zero in a laminar channel flow.
    pub v_rms: f64,
}

/// A running simulation.
pub struct Simulation {
    case: Case,
    /// All particles (sorted by cell; `id` is the creation index).
    pub particles: Particles,
    model: FluidModel,
    grid: CellGrid,
    dtc: DtControl,
    scratch: PermuteScratch,
    wall_buf: Vec<walls::WallState>,
    /// The gradients of the particle shifting (scratch).
    shift_buf: Vec<crate::fluid::shifting::Gradients>,
    /// The factor on each particle's shift (`shifting::shift_weights`), per step.
    shift_weight: Vec<f64>,
    /// Scratch of `shifting::shift_weights`: the fiber particles' positions.
    shift_fiber: Vec<(f64, f64)>,
    /// The volumes of the storage chunks of the volume correction (scratch).
    volume_buf: Vec<f64>,
    /// The volume the correction holds, Σ m/ρ of the SPH particles as set up [m² per m of
    /// depth].
    volume_target: f64,
    rates: Vec<rates::Rate>,
    density_rates: Vec<f64>,
    pairs: PairBands,
    band_forces: Vec<Forces>,
    /// The fluid forces on fibers and walls from the last force evaluation.
    forces_now: Forces,
    /// The total mass of the fluid particles [kg per m of depth] (constant).
    total_fluid_mass: f64,
    times: PhaseTimes,
    fibers: Fibers,
    porous: Option<PorousLayer>,
    impulses: Impulses,
    t: f64,
    step: u64,
    dt: f64,
    dt_limit: DtLimit,
}

/// The state of a simulation between two steps: what a checkpoint carries
/// ([`crate::output::checkpoint`]) and [`Simulation::restore`] continues from.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SimState {
    pub particles: Particles,
    pub t: f64,
    pub step: u64,
    pub dt: f64,
    pub dt_limit: DtLimit,
    /// Force integrals since the last sample.
    pub impulses: Impulses,
    /// The positions the pair list was built on (storage order) [m]: resuming rebuilds the
    /// same list, so the resumed run is bit-identical.
    pub pair_origin: (Vec<f64>, Vec<f64>),
    /// The pair list's shift at the checkpoint [m] ([`crate::neighbors::pairs::Moved`]);
    /// absent (zero) in checkpoints written before it existed.
    #[serde(default)]
    pub pair_shift: f64,
}

impl Simulation {
    /// Sets up the particles of a validated case at rest on the lattice (fluid at
    /// ((i+½)dx, (j+½)dx), walls on `walls.rows` rows outside y ∈ [0, H]) and evaluates the
    /// initial rates.
    pub fn new(case: &Case) -> Self {
        let (p, fibers) = Self::create_particles(case);
        Self::build(case, p, fibers)
    }

    /// The particles `case` starts from, as [`Simulation::new`] creates them (fluid lattice,
    /// wall rows, fibers; before any sort), without the rest of a simulation.
    pub fn initial_particles(case: &Case) -> Particles {
        Self::create_particles(case).0
    }

    /// The fluid lattice, the wall rows and the fibers' particles of `case`, and its fibers.
    fn create_particles(case: &Case) -> (Particles, Fibers) {
        let d = &case.domain;
        let (nx, ny) = case.fluid_lattice();
        let dx = d.dx;
        let rho0 = case.fluid.density;
        let mass = rho0 * dx * dx;
        let mut p = Particles::default();
        let (nx, ny) = if case.fluid.enabled { (nx, ny) } else { (0, 0) };
        for j in 0..ny {
            for i in 0..nx {
                let x = (i as f64 + 0.5) * dx;
                let y = (j as f64 + 0.5) * dx;
                p.push(Kind::Fluid, x, y, mass, rho0, 1.0);
            }
        }
        let wall_coh = case.cohesion.wall_factor();
        let rows = match case.walls.model {
            WallModel::Particles => case.walls.rows as usize,
            WallModel::Mirror => 0,
        };
        for k in 1..=rows {
            for i in 0..nx {
                let x = (i as f64 + 0.5) * dx;
                let off = (k as f64 - 0.5) * dx;
                p.push(Kind::Wall, x, -off, mass, rho0, wall_coh);
                p.push(Kind::Wall, x, d.height + off, mass, rho0, wall_coh);
            }
        }
        let fibers = Fibers::create(case, &mut p);
        (p, fibers)
    }

    /// Sets up a simulation from given fluid and wall particles (positions inside the domain,
    /// x in [0, L)); the case's fibers are not created.
    pub fn from_particles(case: &Case, particles: Particles) -> Self {
        Self::build(case, particles, Fibers::default())
    }

    fn build(case: &Case, particles: Particles, fibers: Fibers) -> Self {
        let h = case.h();
        let support = 2.0 * h;
        let cohesion = case
            .cohesion
            .enabled
            .then(|| Cohesion::new(case.cohesion.strength, case.cohesion.k * h));
        let mut model = FluidModel::new(
            h,
            case.fluid.density,
            case.fluid.sound_speed,
            case.fluid.viscosity,
            cohesion,
        );
        model.p0 = case.fluid.pressure_offset;
        model.diffusion = crate::fluid::diffusion::coefficient(
            case.fluid.density_diffusion,
            h,
            case.fluid.sound_speed,
        );
        if case.walls.model == WallModel::Mirror {
            model.mirror = Some(MirrorWalls {
                height: case.domain.height,
                g_y: case.body_force.g_y,
                cohesion: case.cohesion.wall_factor(),
                curvature: 0.0,
            });
        }
        model.set_particles(&particles);
        let band = case.walls.rows as f64 * case.domain.dx;
        let pairs = PairBands::new(support, SKIN_OVER_H * h);
        let grid = CellGrid::new(
            case.domain.length,
            -band,
            case.domain.height + band,
            pairs.cutoff(),
            CELL_REACH,
        );
        let dtc = DtControl::new(case);
        let total_fluid_mass = (0..particles.len())
            .filter(|&i| particles.kind[i] == Kind::Fluid)
            .map(|i| particles.mass[i])
            .sum();
        let mut sim = Self {
            case: case.clone(),
            particles,
            model,
            grid,
            dtc,
            scratch: PermuteScratch::default(),
            wall_buf: Vec::new(),
            shift_buf: Vec::new(),
            shift_weight: Vec::new(),
            shift_fiber: Vec::new(),
            volume_buf: Vec::new(),
            volume_target: 0.0,
            rates: Vec::new(),
            density_rates: Vec::new(),
            pairs,
            band_forces: Vec::new(),
            forces_now: Forces::default(),
            total_fluid_mass,
            times: PhaseTimes::default(),
            fibers,
            porous: case.porous.enabled.then(|| {
                PorousLayer::new(
                    case.porous.x_start,
                    case.porous.thickness,
                    case.porous.porosity,
                    case.porous.grain_diameter,
                    case.fluid.viscosity / case.fluid.density,
                    case.domain.length,
                )
            }),
            impulses: Impulses::default(),
            t: 0.0,
            step: 0,
            dt: 0.0,
            dt_limit: DtLimit::Fixed,
        };
        sim.rebuild()
            .expect("initial particles lie inside the domain");
        let p = &mut sim.particles;
        for i in 0..p.len() {
            p.p[i] = eos::pressure(p.rho[i], sim.model.rho0, sim.model.c2, sim.model.p0);
            p.refresh_derived(i);
        }
        sim.volume_target = sim.sph_volume();
        sim.density_pass(0.0);
        let g = sim.body_force(0.0);
        sim.evaluate(g)
            .expect("an unstretched fiber at rest is within the stretch guard");
        let p = &mut sim.particles;
        let (mut v2, mut a2) = (0.0f64, 0.0f64);
        for (i, r) in sim.rates.iter().enumerate() {
            p.ax[i] = r.ax;
            p.ay[i] = r.ay;
            if p.kind[i] != Kind::Wall {
                v2 = v2.max(p.vx[i] * p.vx[i] + p.vy[i] * p.vy[i]);
                a2 = a2.max(r.ax * r.ax + r.ay * r.ay);
            }
        }
        (sim.dt, sim.dt_limit) = sim.dtc.next(v2.sqrt(), a2.sqrt());
        sim.impulses.last = sim.forces();
        sim
    }

    /// The fluid force on the fibers and on the walls now (zero without fluid).
    fn forces(&self) -> Forces {
        self.forces_now
    }

    /// The mean fluid forces on fibers and walls since the last call (None right after the
    /// start), and a fresh interval.
    pub fn take_interval_forces(&mut self) -> Option<Forces> {
        self.impulses.take()
    }

    /// The state to checkpoint.
    pub fn state(&self) -> SimState {
        SimState {
            particles: self.particles.clone(),
            t: self.t,
            step: self.step,
            dt: self.dt,
            dt_limit: self.dt_limit,
            impulses: self.impulses,
            pair_origin: {
                let (x, y) = self.pairs.origin();
                (x.to_vec(), y.to_vec())
            },
            pair_shift: self.pairs.shift(),
        }
    }

    /// A simulation of `case` continuing from `state` (which must come from the same case):
    /// the next step is bit-identical to the one the checkpointed run would have taken.
    pub fn restore(case: &Case, state: SimState) -> Self {
        let mut sim = Self::new(case);
        sim.particles = state.particles;
        sim.model.set_particles(&sim.particles);
        sim.t = state.t;
        sim.step = state.step;
        sim.dt = state.dt;
        sim.dt_limit = state.dt_limit;
        sim.impulses = state.impulses;
        sim.forces_now = state.impulses.last;
        if case.fluid.enabled {
            // The saved order was sorted by cell on the saved list origin: sorting again on
            // it is the identity, and the list built from it is the one the run had.
            let (x0, y0) = state.pair_origin;
            let same_order = x0.len() == sim.particles.len()
                && match sim.grid.sort(&x0, &y0) {
                    Ok(perm) => perm.iter().enumerate().all(|(i, &j)| j as usize == i),
                    Err(_) => false,
                };
            if same_order {
                let walls = sim.image_walls();
                sim.pairs.build(&sim.grid, &sim.particles, &x0, &y0, walls);
                sim.pairs.set_shift(state.pair_shift);
            } else {
                // A state from a build with another pair-list layout: valid, but the
                // continuation is not bit-identical to the original run.
                tracing::warn!("checkpoint from another pair-list layout: rebuilding the list");
                sim.rebuild()
                    .expect("a checkpointed state lies inside the domain");
            }
        }
        sim.fibers.update_slots(&sim.particles.id);
        sim
    }

    /// The case being run.
    pub fn case(&self) -> &Case {
        &self.case
    }
    /// Simulated time [s].
    pub fn time(&self) -> f64 {
        self.t
    }
    /// Steps done.
    pub fn steps(&self) -> u64 {
        self.step
    }
    /// The size of the next step [s].
    pub fn dt(&self) -> f64 {
        self.dt
    }
    /// The criterion that sets the next step.
    pub fn dt_limit(&self) -> DtLimit {
        self.dt_limit
    }
    /// The fluid model (kernel, constants).
    pub fn model(&self) -> &FluidModel {
        &self.model
    }
    /// Runs the pair loops with instruction set `isa` from now on (the default is the best
    /// this CPU has; the results do not depend on it).
    pub fn set_isa(&mut self, isa: crate::fluid::batch::Isa) {
        self.model.isa = isa;
    }
    /// The fibers (chain order, constraints, loads).
    pub fn fibers(&self) -> &Fibers {
        &self.fibers
    }
    /// The neighbor grid of the current particle order.
    pub fn grid(&self) -> &CellGrid {
        &self.grid
    }

    fn body_force(&self, t: f64) -> (f64, f64) {
        (self.case.body_force.g_x.at(t), self.case.body_force.g_y)
    }

    fn image_walls(&self) -> Option<MirrorWalls> {
        self.model.mirror
    }

    /// Sorts the particles by cell and lists the pairs anew (without fluid there are no
    /// pairs).
    fn rebuild(&mut self) -> Result<(), Divergence> {
        match self.grid.sort(&self.particles.x, &self.particles.y) {
            Ok(perm) => {
                self.particles.permute(perm, &mut self.scratch);
                self.fibers.update_slots(&self.particles.id);
            }
            Err(e) => return Err(self.divergence(e.index, Breach::LeftDomain { y: e.y })),
        }
        if self.case.fluid.enabled {
            let walls = self.image_walls();
            let p = &self.particles;
            self.pairs.build(&self.grid, p, &p.x, &p.y, walls);
        }
        Ok(())
    }

    /// Wall-clock time per phase of the steps so far.
    pub fn phase_times(&self) -> PhaseTimes {
        self.times
    }

    /// The SPH vorticity ω_z [1/s] of every particle in storage order (zero without fluid).
    pub fn vorticity(&self) -> Vec<f64> {
        let mut w = Vec::new();
        if self.case.fluid.enabled {
            rates::compute_vorticity(
                &self.model,
                &self.pairs,
                &self.particles,
                self.case.domain.length,
                &mut w,
            );
        } else {
            w.resize(self.particles.len(), 0.0);
        }
        w
    }

    /// The pairs within the kernel support, at the current positions and half a step back
    /// along the current velocities (about where the density pass evaluates), that the pair
    /// list lacks (brute force, O(N²)): a check for tests that the rebuild criterion keeps the
    /// list complete.
    #[doc(hidden)]
    pub fn pair_list_misses(&self) -> usize {
        if !self.case.fluid.enabled {
            return 0;
        }
        let p = &self.particles;
        let (support, length) = (self.model.kernel.support(), self.case.domain.length);
        let walls = self.image_walls();
        let half = 0.5 * self.dt;
        let xm: Vec<f64> = p.x.iter().zip(&p.vx).map(|(x, v)| x - half * v).collect();
        let ym: Vec<f64> = p.y.iter().zip(&p.vy).map(|(y, v)| y - half * v).collect();
        let m = self
            .pairs
            .missing_pairs(p, &p.x, &p.y, support, length, walls);
        m.len()
            + self
                .pairs
                .missing_pairs(p, &xm, &ym, support, length, walls)
                .len()
    }

    /// Runs the two pair loops of a step (Eq. 9 density pass, Eqs. 12–13 momentum pass) at the
    /// current state without advancing it: for micro benchmarks and profiling (`benches/`).
    pub fn pair_passes(&mut self) {
        self.density_pass(0.5 * self.dt);
        self.momentum_pass(self.body_force(self.t));
    }

    /// Eq. (9) into `density_rates` with the pair geometry moved back by `half_dt` [s]
    /// (zero rates without fluid).
    fn density_pass(&mut self, half_dt: f64) {
        if self.case.fluid.enabled {
            rates::compute_density_rates(
                &self.model,
                &self.pairs,
                &self.particles,
                self.case.domain.length,
                half_dt,
                &mut self.density_rates,
            );
        } else {
            self.density_rates.clear();
            self.density_rates.resize(self.particles.len(), 0.0);
        }
    }

    /// With `walls.image_velocity = "balance"`, the images' f/ν
    /// ([`MirrorWalls::curvature`]) for the body force `g`: f = g_x − D_x/M, the acceleration
    /// of the fluid outside the wall layers, where the fibers' drag D_x (from the last force
    /// evaluation) is taken from the whole fluid of mass M by the mean pressure gradient
    /// along the channel (M du/dt = M g_x − D_x − F_walls, the walls' share being in their
    /// layers). Without fibers f = g_x, exact for the start-up channel.
    fn set_image_curvature(&mut self, g: (f64, f64)) {
        if self.case.walls.image_velocity != ImageVelocity::Balance || self.total_fluid_mass <= 0.0
        {
            return;
        }
        let nu = self.case.fluid.viscosity / self.case.fluid.density;
        let f = g.0 - self.forces_now.drag.x / self.total_fluid_mass;
        if let Some(w) = self.model.mirror.as_mut() {
            w.curvature = f / nu;
        }
    }

    /// Eqs. (12)–(13) plus the body force `g` into `rates`, and the fluid forces on fibers and
    /// walls into `forces_now` (zero rates without fluid).
    fn momentum_pass(&mut self, g: (f64, f64)) {
        if self.case.fluid.enabled {
            self.forces_now = rates::compute_rates(
                &self.model,
                &self.pairs,
                &self.particles,
                self.case.domain.length,
                g,
                &mut self.rates,
                &mut self.band_forces,
            );
        } else {
            self.rates.clear();
            self.rates
                .resize(self.particles.len(), rates::Rate::default());
        }
    }

    /// Pairs in the current pair list (real partners and images; a diagnostic).
    pub fn pairs_listed(&self) -> usize {
        self.pairs.total()
    }

    /// Number of pair-list builds so far (a diagnostic).
    pub fn pair_list_builds(&self) -> u64 {
        self.pairs.builds()
    }

    fn divergence(&self, i: usize, breach: Breach) -> Divergence {
        let p = &self.particles;
        Divergence {
            t: self.t,
            step: self.step,
            particle: p.id[i],
            kind: format!("{:?}", p.kind[i]).to_lowercase(),
            x: p.x[i],
            y: p.y[i],
            breach,
        }
    }

    /// Wall states, fluid and fiber accelerations at the current positions, into
    /// `self.rates`; fails if a fiber segment is stretched beyond 5 %.
    fn evaluate(&mut self, g: (f64, f64)) -> Result<(), Divergence> {
        let mut t0 = std::time::Instant::now();
        if self.case.walls.model == WallModel::Particles {
            walls::update_wall_states(
                &self.model,
                &self.grid,
                &mut self.particles,
                g,
                &mut self.wall_buf,
            );
        }
        if self.case.fluid.enabled && self.case.fluid.fiber_pressure == FiberPressure::Fluid {
            fiber_pressure::from_fluid(&self.model, &self.grid, &mut self.particles, g);
        }
        // With mirror walls the momentum pass takes the viscous velocities from v itself.
        self.set_image_curvature(g);
        self.momentum_pass(g);
        lap(&mut t0, &mut self.times.forces);
        if !self.fibers.is_empty() {
            let (stretch, i) = self
                .fibers
                .accelerations(&self.particles, &mut self.rates, g);
            lap(&mut t0, &mut self.times.fiber);
            if stretch > MAX_STRETCH {
                let id = self.particles.id[i];
                let fiber = self
                    .fibers
                    .chains
                    .iter()
                    .position(|c| c.ids.contains(&id))
                    .unwrap_or(0);
                return Err(self.divergence(i, Breach::FiberStretch { stretch, fiber }));
            }
        }
        Ok(())
    }

    /// Advances one time step (the scheme of [`crate::integrate`]). On a guard breach the
    /// state is left as it was found at the breach (time and step advanced) and the error
    /// names the offending particle.
    pub fn step(&mut self) -> Result<(), Divergence> {
        let mut t0 = std::time::Instant::now();
        let dt = self.dt;
        let length = self.case.domain.length;
        let (rho0, c2, p0) = (self.model.rho0, self.model.c2, self.model.p0);
        // The walls at y = 0 and H are impermeable: a fluid particle that the drift takes
        // through one is reflected back (position and normal velocity). With mirror walls a
        // wall is a symmetry plane of the particle set, and the reflected particle is the
        // image that would have entered.
        let reflect = self.case.fluid.enabled.then_some(self.case.domain.height);
        // 1. Kick to v^{n+1/2}, drift to x^{n+1}; how far the particles are from where the
        //    pair list was built.
        //    With fiber sub-steps the fibers take their own part of the step (the rest of
        //    their force kicks ½Δt around k sub-steps of the elastic force alone).
        let substeps = self.case.time.fiber_substeps;
        let subcycle = substeps > 1 && !self.fibers.is_empty();
        let mut moved = integrate::kick_drift(
            &mut self.particles,
            dt,
            length,
            reflect,
            self.pairs.origin(),
            self.pairs.shift(),
            !subcycle,
        );
        if subcycle {
            let fibers =
                self.fibers
                    .subcycle(&mut self.particles, dt, substeps, self.pairs.origin());
            moved = moved.join(fibers);
        }
        self.t += dt;
        self.step += 1;
        // Without fluid there are no pair interactions: no neighbor search, no density.
        let fluid = self.case.fluid.enabled;
        lap(&mut t0, &mut self.times.integrate);
        // A diverging (NaN) particle is left to the guards at the end of the step.
        if fluid && !self.pairs.still_valid(&moved) {
            self.rebuild()?;
        }
        lap(&mut t0, &mut self.times.neighbors);
        // 2. Density to ρ^{n+1} with v^{n+1/2} at mid-step positions (Eq. 9); then predict
        //    v* = v^{n+1/2} + ½Δt a^n for the velocity-dependent terms.
        self.density_pass(0.5 * dt);
        if subcycle {
            self.fibers.restore_end_velocities(&mut self.particles);
        }
        lap(&mut t0, &mut self.times.density);
        integrate::advance_density(&mut self.particles, &self.density_rates, dt, rho0, c2, p0);
        if self.case.fluid.volume_correction_in_band {
            self.correct_band_volume();
        } else if self.case.fluid.volume_correction {
            self.correct_volume();
        }
        // 3. Walls and accelerations a^{n+1} at (x^{n+1}, ρ^{n+1}, v*, t^{n+1}).
        let g = self.body_force(self.t);
        lap(&mut t0, &mut self.times.integrate);
        self.evaluate(g)?;
        let mut t0 = std::time::Instant::now();
        // 4. Kick: v^{n+1} = v* + ½Δt (a^{n+1} − a^n); porous damping; guards.
        let guards = integrate::Guards {
            density_min: self.case.guards.density_min * rho0,
            density_max: self.case.guards.density_max * rho0,
            rho0,
            height: self.case.domain.height,
        };
        let porous = self.porous;
        // With fiber sub-steps the fibers' elastic half-kick is done: the closing kick takes
        // the rest a_S^{n+1} alone, and a^{n+1} is whole again after it.
        if subcycle {
            let rates = &mut self.rates;
            self.fibers.for_each_elastic(|i, a| {
                rates[i].ax -= a[0];
                rates[i].ay -= a[1];
            });
        }
        let extremes = integrate::kick(
            &mut self.particles,
            &self.rates,
            dt,
            porous.as_ref(),
            guards,
        );
        if subcycle {
            let (rates, p) = (&mut self.rates, &mut self.particles);
            self.fibers.for_each_elastic(|i, a| {
                rates[i].ax += a[0];
                rates[i].ay += a[1];
                p.ax[i] += a[0];
                p.ay[i] += a[1];
            });
        }
        let integrate::Extremes { v2, a2 } = match extremes {
            Ok(e) => e,
            Err((i, breach)) => return Err(self.divergence(i, breach)),
        };
        // 5. Particle shifting (an option; off in the paper's scheme).
        let f = &self.case.fluid;
        if f.enabled && (f.shifting > 0.0 || f.background_pressure > 0.0) {
            self.shift_particles(dt);
        }
        (self.dt, self.dt_limit) = self.dtc.next(v2.sqrt(), a2.sqrt());
        if self.case.fluid.enabled {
            let cur = self.forces();
            self.impulses.add(cur, dt);
        }
        lap(&mut t0, &mut self.times.integrate);
        Ok(())
    }

    /// Rescales the densities of the SPH particles (fluid and fiber) by one factor so that
    /// their volumes Σ m/ρ stay at their value as set up (case key `fluid.volume_correction`;
    /// mirror walls only), and updates their pressures (Eq. 11). In a closed, periodic
    /// channel the volume is fixed, so this removes only the drift of the mean density (and
    /// so of the mean pressure) that the continuity equation and the shifting leave; the
    /// density differences, and so the pressure gradients, are kept. The volume held is that
    /// of the set-up particles at ρ0, not length × height: a fiber's particles sit between the
    /// fluid's lattice columns, in addition to the fluid's, and filling length × height with
    /// them compresses the fluid by their share (0.2 % with the 3.3 cm fiber at dx = 2 mm,
    /// a mean pressure of 19 kPa, which the fiber's uneven neighbourhood turns into a drag
    /// several times that of the paper's scheme).
    fn correct_volume(&mut self) {
        let volume = self.sph_volume();
        // A diverged particle (NaN) is left to the guards.
        if volume.is_nan() || volume <= 0.0 {
            return;
        }
        let k = volume / self.volume_target;
        let (rho0, c2, p0) = (self.model.rho0, self.model.c2, self.model.p0);
        let p = &mut self.particles;
        (
            p.rho.par_chunks_mut(CHUNK),
            p.p.par_chunks_mut(CHUNK),
            p.inv_rho.par_chunks_mut(CHUNK),
            p.p_over_rho2.par_chunks_mut(CHUNK),
            p.kind.par_chunks(CHUNK),
        )
            .into_par_iter()
            .for_each(|(rho, pp, irho, por2, kind)| {
                for i in 0..rho.len() {
                    if kind[i] == Kind::Wall {
                        continue;
                    }
                    rho[i] *= k;
                    pp[i] = eos::pressure(rho[i], rho0, c2, p0);
                    irho[i] = 1.0 / rho[i];
                    por2[i] = pp[i] * irho[i] * irho[i];
                }
            });
    }

    /// Rescales the densities of the fluid particles in the shifting's wall band
    /// (`fluid.shifting_band`, where the band factor is above zero) by one factor, so that
    /// their mean specific volume 1/ρ equals that of the fluid outside the band, and updates
    /// their pressures (Eq. 11) (case key `fluid.volume_correction_in_band`). The band's rows
    /// then slide as under [`Simulation::correct_volume`], while the fluid outside the band,
    /// a fiber's neighbourhood, is left as the paper's scheme has it. Serial, in storage
    /// order (the same on any number of threads); nothing if either part is empty.
    fn correct_band_volume(&mut self) {
        let band = self.wall_band();
        let in_band = |y: f64| band.holds(y);
        let (rho0, c2, p0) = (self.model.rho0, self.model.c2, self.model.p0);
        let p = &mut self.particles;
        let (mut v_band, mut n_band, mut v_rest, mut n_rest) = (0.0, 0usize, 0.0, 0usize);
        for i in 0..p.len() {
            if p.kind[i] != Kind::Fluid {
                continue;
            }
            if in_band(p.y[i]) {
                v_band += 1.0 / p.rho[i];
                n_band += 1;
            } else {
                v_rest += 1.0 / p.rho[i];
                n_rest += 1;
            }
        }
        if n_band == 0 || n_rest == 0 {
            return;
        }
        let k = (v_band / n_band as f64) / (v_rest / n_rest as f64);
        // A diverged particle (NaN) is left to the guards.
        if !k.is_finite() {
            return;
        }
        for i in 0..p.len() {
            if p.kind[i] == Kind::Fluid && in_band(p.y[i]) {
                p.rho[i] *= k;
                p.p[i] = eos::pressure(p.rho[i], rho0, c2, p0);
                p.inv_rho[i] = 1.0 / p.rho[i];
                p.p_over_rho2[i] = p.p[i] * p.inv_rho[i] * p.inv_rho[i];
            }
        }
    }

    /// Σ m/ρ over the SPH particles (fluid and fiber) [m² per m of depth], summed over fixed
    /// chunks in storage order: the same on any number of threads.
    fn sph_volume(&mut self) -> f64 {
        let p = &self.particles;
        (
            p.mass.par_chunks(CHUNK),
            p.rho.par_chunks(CHUNK),
            p.kind.par_chunks(CHUNK),
        )
            .into_par_iter()
            .map(|(m, r, k)| {
                let mut v = 0.0;
                for i in 0..m.len() {
                    if k[i] != Kind::Wall {
                        v += m[i] / r[i];
                    }
                }
                v
            })
            .collect_into_vec(&mut self.volume_buf);
        self.volume_buf.iter().sum()
    }

    /// The wall layers where the shift acts (`fluid.shifting_band`).
    fn wall_band(&self) -> crate::fluid::shifting::WallBand {
        crate::fluid::shifting::WallBand {
            width: self.case.fluid.shifting_band,
            h: self.case.h(),
            height: self.case.domain.height,
        }
    }

    /// Moves the fluid particles by the shifting of [`crate::fluid::shifting`] for a step of
    /// `dt` [s], their density and velocity corrected to the new position (the pair list's
    /// skin check sees the move at the next drift).
    fn shift_particles(&mut self, dt: f64) {
        use crate::fluid::shifting;
        let length = self.case.domain.length;
        shifting::shift_weights(
            self.wall_band(),
            self.case.fluid.shifting_fiber_clearance,
            &self.particles,
            length,
            &mut self.shift_fiber,
            &mut self.shift_weight,
        );
        shifting::gradients(
            &self.model,
            &self.pairs,
            &self.particles,
            length,
            &self.shift_weight,
            self.case.fluid.shifting > 0.0,
            &mut self.shift_buf,
        );
        let (a, pb, h) = (
            self.case.fluid.shifting,
            self.case.fluid.background_pressure,
            self.case.h(),
        );
        let height = self.case.domain.height;
        let (grad, weight) = (&self.shift_buf, &self.shift_weight);
        let p = &mut self.particles;
        (
            &mut p.x,
            &mut p.y,
            &mut p.vx,
            &mut p.vy,
            &mut p.rho,
            &mut p.inv_rho,
            &p.kind,
        )
            .into_par_iter()
            .enumerate()
            .with_min_len(CHUNK)
            .for_each(|(i, (x, y, vx, vy, rho, inv_rho, kind))| {
                let w = weight[i];
                if *kind != Kind::Fluid || w == 0.0 {
                    return;
                }
                let g = &grad[i];
                let speed = vx.hypot(*vy);
                let ([sx, sy], fa) = shifting::shift(a, pb, h, speed, *rho, dt, [g[0], g[1]]);
                let (sx, sy) = (w * sx, w * sy);
                *x = wrap(*x + sx, length);
                // A shift never takes a particle through a wall.
                *y = (*y + sy).clamp(1e-9 * height, height * (1.0 - 1e-9));
                // The fields at the new position, to first order.
                *rho += sx * g[2] + sy * g[3];
                *inv_rho = 1.0 / *rho;
                // The velocity follows the Skillen part of the shift only.
                let (ux, uy) = (fa * sx, fa * sy);
                *vx += ux * g[4] + uy * g[5];
                *vy += ux * g[6] + uy * g[7];
            });
    }

    /// Diagnostics of the current state (serial, in storage order: deterministic).
    pub fn sample(&self) -> Sample {
        let p = &self.particles;
        let rho0 = self.model.rho0;
        let (mut mass, mut ke, mut umax2, mut derr, mut n) = (0.0, 0.0, 0.0f64, 0.0f64, 0usize);
        let mut usum = 0.0;
        for i in 0..p.len() {
            if p.kind[i] != Kind::Fluid {
                continue;
            }
            let u2 = p.vx[i] * p.vx[i] + p.vy[i] * p.vy[i];
            mass += p.mass[i];
            usum += p.vx[i];
            ke += 0.5 * p.mass[i] * u2;
            umax2 = umax2.max(u2);
            derr = derr.max((p.rho[i] - rho0).abs() / rho0);
            n += 1;
        }
        let [wfx, wfy] = self.forces_now.wall;
        Sample {
            t: self.t,
            step: self.step,
            dt: self.dt,
            g_x: self.body_force(self.t).0,
            u_mean: if n > 0 { usum / n as f64 } else { 0.0 },
            u_max: umax2.sqrt(),
            kinetic_energy: ke,
            density_error_max: derr,
            wall_force_x: wfx,
            wall_force_y: wfy,
            fluid_mass: mass,
            fiber: (!self.fibers.is_empty()).then(|| self.fibers.tip_state(0, p)),
            drag: (!self.fibers.is_empty() && self.case.fluid.enabled)
                .then_some(self.forces_now.drag),
        }
    }

    /// Mean u_x, mean height and RMS u_y of fluid particles in `bins` equal bins across
    /// y ∈ [0, H].
    pub fn profile(&self, bins: usize) -> Vec<ProfileBin> {
        let hgt = self.case.domain.height;
        // Per bin: Σu_x, Σy, Σu_y², count.
        let mut sum = vec![[0.0; 3]; bins];
        let mut cnt = vec![0usize; bins];
        let p = &self.particles;
        for i in 0..p.len() {
            if p.kind[i] != Kind::Fluid {
                continue;
            }
            let b = profile_bin(p.y[i], hgt, bins);
            sum[b][0] += p.vx[i];
            sum[b][1] += p.y[i];
            sum[b][2] += p.vy[i] * p.vy[i];
            cnt[b] += 1;
        }
        (0..bins)
            .map(|b| {
                let n = cnt[b] as f64;
                let mean = |s: f64| if cnt[b] > 0 { s / n } else { f64::NAN };
                ProfileBin {
                    y: (b as f64 + 0.5) * hgt / bins as f64,
                    u_x: mean(sum[b][0]),
                    count: cnt[b],
                    y_mean: mean(sum[b][1]),
                    v_rms: mean(sum[b][2]).sqrt(),
                }
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::{reflect_at_walls, Simulation};

    /// The vibration case (no fluid) with `set`: its simulation.
    fn vibration(set: &[&str]) -> Simulation {
        let set: Vec<String> = set.iter().map(|s| s.to_string()).collect();
        let case = crate::case::parse(
            crate::case::builtin("vibration").unwrap(),
            "vibration",
            &set,
        )
        .unwrap();
        Simulation::new(&case)
    }

    /// `cohesion.with_fibers`: Eq. (13) between the fluid and a fiber. The demo's fiber at rest
    /// in its channel, 0.3 mm off the midline between two lattice columns (so that the sum
    /// over its fluid neighbours is not zero by symmetry), the forces of one momentum pass at
    /// the set-up positions. Without the key the drag's Eq. (13) part is exactly zero; with
    /// it, that part is the sum of Eq. (13) over the fiber's fluid neighbours written out here
    /// (reached 1.2e-15 relative; tolerance 1e-12), and the pressure and viscous parts do not
    /// change (bit for bit).
    #[test]
    fn cohesion_with_fibers_is_eq13_between_fluid_and_fiber() {
        let case = |with: bool| {
            let set: Vec<String> = [
                "body_force.g_x=0".to_string(),
                "fiber.0.center=[0.1003,0.045]".to_string(),
                format!("cohesion.with_fibers={with}"),
            ]
            .to_vec();
            crate::case::parse(crate::case::builtin("demo").unwrap(), "demo", &set).unwrap()
        };
        let forces = |with: bool| {
            let mut sim = Simulation::new(&case(with));
            sim.momentum_pass((0.0, 0.0));
            (sim.forces(), sim)
        };
        let (off, _) = forces(false);
        let (on, sim) = forces(true);
        assert_eq!(
            off.drag.cohesion_x, 0.0,
            "no Eq. (13) on the fiber by default"
        );
        assert_eq!(on.drag.pressure_x, off.drag.pressure_x);
        assert_eq!(on.drag.viscous_x, off.drag.viscous_x);

        let c = &sim.case;
        let (kh, s) = (c.cohesion.k * c.h(), c.cohesion.strength);
        let p = &sim.particles;
        let mut want = [0.0f64; 2];
        for a in (0..p.len()).filter(|&i| p.kind[i] == crate::particles::Kind::Fiber) {
            for b in (0..p.len()).filter(|&i| p.kind[i] == crate::particles::Kind::Fluid) {
                let (dx, dy) = (p.x[a] - p.x[b], p.y[a] - p.y[b]);
                let r = dx.hypot(dy);
                if r <= kh {
                    let f = s
                        * 0.5
                        * (p.mass[a] + p.mass[b])
                        * (1.5 * std::f64::consts::PI * r / kh).cos()
                        / r;
                    want[0] += f * dx;
                    want[1] += f * dy;
                }
            }
        }
        eprintln!(
            "Eq. (13) on the fiber: {:e} N/m along x (written out: {:e}); drag_y {:e} against {:e} without",
            on.drag.cohesion_x, want[0], on.drag.y, off.drag.y
        );
        assert!(
            want[0].abs() > 1e-6,
            "the sum is not zero by symmetry: {}",
            want[0]
        );
        assert!((on.drag.cohesion_x - want[0]).abs() <= 1e-12 * want[0].abs());
        assert!((on.drag.x - off.drag.x - want[0]).abs() <= 1e-12 * want[0].abs());
        assert!((on.drag.y - off.drag.y - want[1]).abs() <= 1e-12 * want[0].abs());
    }

    /// The largest difference in position [m] and velocity [m/s] over the particles.
    fn apart(a: &Simulation, b: &Simulation) -> (f64, f64) {
        let (p, q) = (&a.particles, &b.particles);
        let mut d: (f64, f64) = (0.0, 0.0);
        for i in 0..p.len() {
            d.0 =
                d.0.max((p.x[i] - q.x[i]).abs())
                    .max((p.y[i] - q.y[i]).abs());
            d.1 =
                d.1.max((p.vx[i] - q.vx[i]).abs())
                    .max((p.vy[i] - q.vy[i]).abs());
        }
        d
    }

    /// Fiber sub-steps against what they must reproduce exactly. Without a force besides the
    /// chain's, k sub-steps of Δt/k are k velocity-Verlet steps of Δt/k: the vibrating fiber
    /// with k = 4 at Δt = 1.6e-5 s and with k = 1 at 4e-6 s are at the same positions and
    /// velocities after 0.8 ms (reached: equal positions, 1.4e-17 m/s; the fiber moves by
    /// 5.2e-6 m over it; tolerance 1e-14 m, 1e-10 m/s; sub-kicks of 0.4 h instead of ½h are
    /// 1e-6 m off). Under a uniform load a free fiber's centre moves as ½ (F/M) t² and its
    /// momentum as F t whatever the chain does inside, which velocity Verlet keeps exactly,
    /// and so must the split (the half-kicks of the rest around the sub-steps): reached
    /// 2e-16 relative with k = 3, tolerance 1e-12; a whole-Δt kick of the rest gives 50 %.
    #[test]
    fn fiber_substeps_are_velocity_verlet_steps_of_the_chain() {
        // The pin (51 particles, the centre held) and the clamp on a fiber at 60° (its
        // neighbours tied too: the tie's mean of the normal components applies to the elastic
        // part on its own; off the axes, so that a wrong normal is seen).
        for held in [
            "fiber.0.constraint=midpoint",
            "fiber.0.constraint=midpoint-clamped",
        ] {
            let mut one = vibration(&["time.dt=4e-6", held, "fiber.0.angle=60"]);
            let mut four = vibration(&[
                "time.dt=1.6e-5",
                "time.fiber_substeps=4",
                held,
                "fiber.0.angle=60",
            ]);
            let start = one.particles.clone();
            for _ in 0..50 {
                for _ in 0..4 {
                    one.step().unwrap();
                }
                four.step().unwrap();
            }
            let (dx, dv) = apart(&one, &four);
            let moved = (0..start.len())
                .map(|i| {
                    (one.particles.y[i] - start.y[i]).abs()
                        + (one.particles.x[i] - start.x[i]).abs()
                })
                .fold(0.0, f64::max);
            eprintln!(
                "{held}: k = 4 against k = 1 at Δt/4: {dx:.1e} m, {dv:.1e} m/s; moved {moved:.1e} m"
            );
            assert!(moved > 1e-6, "the fiber moves: {moved}");
            assert!(
                dx < 1e-14 && dv < 1e-10,
                "{held}: k = 4 against k = 1 at Δt/4: {dx} m, {dv} m/s"
            );
        }

        // A uniform load on a free fiber: its centre of mass moves as ½ (F/M) t², its
        // momentum grows as F t, whatever the chain does inside.
        let set = [
            "fiber.0.constraint=free",
            "load.uniform=[0.5,-2.0]",
            "time.dt=1.2e-5",
            "time.fiber_substeps=3",
        ];
        let mut pushed = vibration(&set);
        let fibers = pushed.fibers();
        let ch = &fibers.chains[0];
        let (m, n) = (ch.mass, ch.ids.len());
        let force: [f64; 2] = ch
            .load
            .iter()
            .fold([0.0; 2], |a, f| [a[0] + f[0], a[1] + f[1]]);
        let cm = |s: &Simulation| {
            let p = &s.particles;
            let c = (0..p.len()).fold([0.0; 4], |a, i| {
                [
                    a[0] + p.x[i],
                    a[1] + p.y[i],
                    a[2] + m * p.vx[i],
                    a[3] + m * p.vy[i],
                ]
            });
            [c[0] / n as f64, c[1] / n as f64, c[2], c[3]]
        };
        let c0 = cm(&pushed);
        for _ in 0..100 {
            pushed.step().unwrap();
        }
        let (t, c) = (pushed.time(), cm(&pushed));
        let mass = m * n as f64;
        let want = [
            c0[0] + 0.5 * force[0] / mass * t * t,
            c0[1] + 0.5 * force[1] / mass * t * t,
            force[0] * t,
            force[1] * t,
        ];
        assert!(
            (c[0] - c0[0]).abs() > 1e-9 && force[1] < 0.0,
            "the load moves the fiber: {c:?} from {c0:?}"
        );
        eprintln!("centre and momentum {c:?}, exact {want:?}");
        for k in 0..4 {
            assert!(
                (c[k] - want[k]).abs() < 1e-12 * (1.0 + want[k].abs()),
                "with 3 fiber sub-steps, centre and momentum {c:?}, exact {want:?}"
            );
        }
    }

    #[test]
    fn walls_reflect_a_crossing_particle() {
        let h = 0.09;
        assert_eq!(
            reflect_at_walls(0.01, -1.0, h),
            (0.01, -1.0),
            "inside: unchanged"
        );
        assert_eq!(
            reflect_at_walls(-1e-7, -2.0, h),
            (1e-7, 2.0),
            "through the bottom"
        );
        let (y, v) = reflect_at_walls(h + 1e-6, 0.5, h);
        assert!(
            (y - (h - 1e-6)).abs() < 1e-15 && v == -0.5,
            "through the top"
        );
        assert!(
            reflect_at_walls(f64::NAN, 1.0, h).0.is_nan(),
            "NaN left to the guards"
        );
    }
}
