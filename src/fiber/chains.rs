//! The fibers of a running simulation: each chain's particles in the shared particle storage
//! (by creation id, since the storage is reordered by cell), its constraint, loads and
//! elastic constants; the accelerations of Eq. (14) without the fluid term F^D:
//!
//!   m du/dt = T + F^B + F^ext + m g − m γ u,
//!
//! with T from Eq. (15), F^B from Eqs. (16)–(18), F^ext the validation loads (`[load]`) and γ
//! the optional relaxation damping. Held particles get no acceleration.

use super::{chain_energy, chain_forces, Elasticity};
use crate::boundary::periodic::wrap;
use crate::case::{Case, Constraint};
use crate::fluid::rates::Rate;
use crate::neighbors::min_image;
use crate::neighbors::pairs::{displacement, Moved};
use crate::particles::{Kind, Particles};

/// One fiber.
#[derive(Debug, Clone)]
pub struct Chain {
    /// Creation ids of its particles, in chain order.
    pub ids: Vec<u32>,
    pub elasticity: Elasticity,
    pub constraint: Constraint,
    pub held: Vec<bool>,
    /// Two particles tied across the rest axis ([`crate::case::FiberLayout::tied`]).
    pub tied: Option<[usize; 2]>,
    /// External force on each particle [N per m of depth].
    pub load: Vec<[f64; 2]>,
    /// Relaxation damping rate γ [1/s].
    pub damping: f64,
    /// Particle mass [kg per m of depth].
    pub mass: f64,
    /// Unit vector from first to last particle at rest.
    pub axis: [f64; 2],
    /// The point deflections are measured from (clamp point or midpoint) [m].
    pub origin: [f64; 2],
    /// Length from `origin` to the last particle [m].
    pub free_length: f64,
    /// Tension + bending + external force on each particle at the last evaluation [N/m].
    pub force: Vec<[f64; 2]>,
    /// The fluid's force F^D on each particle at the last evaluation [N/m] (zero without
    /// fluid); its sum is the fiber's drag.
    pub fluid: Vec<[f64; 2]>,
    /// The elastic accelerations (T + F^B + self-contact)/m of each particle at the last
    /// evaluation [m/s²], zero on held particles and tied as the total is: the part that
    /// [`Fibers::subcycle`] advances on its own sub-steps.
    pub elastic: Vec<[f64; 2]>,
    /// [`Fibers::subcycle`]'s scratch: the positions at the start of the step (unwrapped,
    /// chain order) and the velocities at the end of its sub-steps.
    start: Vec<[f64; 2]>,
    end_velocity: Vec<[f64; 2]>,
    x: Vec<f64>,
    y: Vec<f64>,
    fx: Vec<f64>,
    fy: Vec<f64>,
}

impl Chain {
    /// [`Chain::elastic`] from the chain forces in `fx`, `fy`: divided by the mass, zero on
    /// held particles, and the tie's two particles [`tie`]d (the tie is linear, so the
    /// elastic and the other parts tied apart sum to the tied total of
    /// [`Fibers::accelerations`]).
    fn fill_elastic(&mut self) {
        // Over `held`, not `ids`: [`Fibers::subcycle`] holds the ids aside meanwhile.
        for k in 0..self.held.len() {
            self.elastic[k] = if self.held[k] {
                [0.0; 2]
            } else {
                [self.fx[k] / self.mass, self.fy[k] / self.mass]
            };
        }
        if let Some([a, b]) = self.tied {
            [self.elastic[a], self.elastic[b]] = tie(self.axis, [self.elastic[a], self.elastic[b]]);
        }
    }
}

/// The tie of two particles across the rest axis `axis`: both accelerations `pair` given the
/// mean of their components normal to the axis, the components along it kept (equal masses:
/// the pair's normal force is kept, its torque about the held centre goes to the support).
fn tie(axis: [f64; 2], pair: [[f64; 2]; 2]) -> [[f64; 2]; 2] {
    let normal = [-axis[1], axis[0]];
    let an = |e: &[f64; 2]| e[0] * normal[0] + e[1] * normal[1];
    let (na, nb) = (an(&pair[0]), an(&pair[1]));
    let mean = 0.5 * (na + nb);
    let mut out = pair;
    for (e, own) in out.iter_mut().zip([na, nb]) {
        e[0] += (mean - own) * normal[0];
        e[1] += (mean - own) * normal[1];
    }
    out
}

/// What a chain looks like now, relative to its rest position.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TipState {
    /// Tip displacement along the load normal (the rest axis turned −90°) over the free
    /// length [-].
    pub tip_deflection_over_length: f64,
    /// 1 − (tip − origin)·axis / free length [-].
    pub tip_shortening_over_length: f64,
    /// Angle of the last segment from the rest axis, positive toward the load normal [rad].
    pub tip_rotation: f64,
    /// Largest |r/r⁰ − 1| over the segments [-].
    pub max_stretch: f64,
    /// max y − min y over the particles [m].
    pub profile_length: f64,
    pub end1: [f64; 2],
    pub end2: [f64; 2],
}

/// All fibers of a simulation.
#[derive(Debug, Clone, Default)]
pub struct Fibers {
    pub chains: Vec<Chain>,
    /// Storage index of each creation id (valid after [`Fibers::update_slots`]).
    slot: Vec<u32>,
    length: f64,
}

impl Fibers {
    /// Appends the particles of every `[[fiber]]` of `case` to `p` and returns the fibers.
    pub fn create(case: &Case, p: &mut Particles) -> Self {
        let rho0 = case.fluid.density;
        let cohesion = case.cohesion.fiber_factor();
        let mut chains = Vec::new();
        for (i, fc) in case.fiber.iter().enumerate() {
            let layout = fc.layout(case.domain.dx);
            let mass = case.fiber_mass(i);
            let n = layout.positions.len();
            let mut ids = Vec::with_capacity(n);
            for &(x, y) in &layout.positions {
                ids.push(p.len() as u32);
                p.push(
                    Kind::Fiber,
                    x.rem_euclid(case.domain.length),
                    y,
                    mass,
                    rho0,
                    cohesion,
                );
            }
            let elasticity = case.fiber_elasticity(i);
            let ds = layout.spacing;
            let normal = [layout.axis[1], -layout.axis[0]];
            let tip = case.load.alpha * fc.ei / (layout.free_length * layout.free_length);
            let point = case.load.point_index.map(|k| {
                if k < 0 {
                    (n as i64 + k) as usize
                } else {
                    k as usize
                }
            });
            let load = (0..n)
                .map(|k| {
                    let share = if k == 0 || k == n - 1 { 0.5 * ds } else { ds };
                    let mut f = [case.load.uniform[0] * share, case.load.uniform[1] * share];
                    if k == n - 1 {
                        f[0] += tip * normal[0];
                        f[1] += tip * normal[1];
                    }
                    if point == Some(k) {
                        f[0] += case.load.point_force[0];
                        f[1] += case.load.point_force[1];
                    }
                    f
                })
                .collect();
            chains.push(Chain {
                ids,
                elasticity,
                constraint: fc.constraint,
                held: layout.held,
                tied: layout.tied,
                load,
                damping: fc.damping,
                mass,
                axis: layout.axis,
                origin: layout.origin,
                free_length: layout.free_length,
                force: vec![[0.0; 2]; n],
                fluid: vec![[0.0; 2]; n],
                elastic: vec![[0.0; 2]; n],
                start: vec![[0.0; 2]; n],
                end_velocity: vec![[0.0; 2]; n],
                x: vec![0.0; n],
                y: vec![0.0; n],
                fx: vec![0.0; n],
                fy: vec![0.0; n],
            });
        }
        Self {
            chains,
            slot: Vec::new(),
            length: case.domain.length,
        }
    }

    /// The period in x [m].
    pub fn period(&self) -> f64 {
        self.length
    }

    /// True without fibers.
    pub fn is_empty(&self) -> bool {
        self.chains.is_empty()
    }

    /// Rebuilds the id → storage index map after the storage was reordered.
    pub fn update_slots(&mut self, ids: &[u32]) {
        if self.chains.is_empty() {
            return;
        }
        self.slot.resize(ids.len(), 0);
        for (i, &id) in ids.iter().enumerate() {
            self.slot[id as usize] = i as u32;
        }
    }

    /// Storage index of particle k of chain c.
    pub fn index(&self, c: usize, k: usize) -> usize {
        self.slot[self.chains[c].ids[k] as usize] as usize
    }

    /// Chain c's positions in chain order, unwrapped across the periodic seam (continuous
    /// from the first particle) into `x`, `y`.
    fn gather(&self, c: usize, p: &Particles, x: &mut [f64], y: &mut [f64]) {
        let ch = &self.chains[c];
        for k in 0..ch.ids.len() {
            let i = self.slot[ch.ids[k] as usize] as usize;
            x[k] = if k == 0 {
                p.x[i]
            } else {
                x[k - 1] + min_image(p.x[i] - (x[k - 1]).rem_euclid(self.length), self.length)
            };
            y[k] = p.y[i];
        }
    }

    /// Adds the chain and external forces of every fiber particle to `rates` (indexed by
    /// storage, holding the fluid force and the body force `g` [m/s²] already, from which
    /// each chain's `fluid` is kept) and zeroes held particles; the velocities in `p` are
    /// those the damping sees. Returns the largest segment stretch |r/r⁰ − 1| and the storage
    /// index of its first particle.
    pub fn accelerations(
        &mut self,
        p: &Particles,
        rates: &mut [Rate],
        g: (f64, f64),
    ) -> (f64, usize) {
        let mut worst = (0.0, 0);
        for c in 0..self.chains.len() {
            let (mut x, mut y) = (
                std::mem::take(&mut self.chains[c].x),
                std::mem::take(&mut self.chains[c].y),
            );
            self.gather(c, p, &mut x, &mut y);
            let ch = &mut self.chains[c];
            chain_forces(&x, &y, &ch.elasticity, &mut ch.fx, &mut ch.fy);
            ch.fill_elastic();
            let n = ch.ids.len();
            for k in 0..n {
                let i = self.slot[ch.ids[k] as usize] as usize;
                let f = [ch.fx[k] + ch.load[k][0], ch.fy[k] + ch.load[k][1]];
                ch.force[k] = f;
                ch.fluid[k] = [ch.mass * (rates[i].ax - g.0), ch.mass * (rates[i].ay - g.1)];
                // `rates` holds the fluid force F^D/m and the body force g already.
                rates[i] = if ch.held[k] {
                    Rate::default()
                } else {
                    Rate {
                        ax: rates[i].ax + f[0] / ch.mass - ch.damping * p.vx[i],
                        ay: rates[i].ay + f[1] / ch.mass - ch.damping * p.vy[i],
                    }
                };
                if k + 1 < n {
                    let r = (x[k + 1] - x[k]).hypot(y[k + 1] - y[k]);
                    let s = (r / ch.elasticity.rest_length - 1.0).abs();
                    if s > worst.0 {
                        worst = (s, i);
                    }
                }
            }
            if let Some([a, b]) = ch.tied {
                let (ia, ib) = (
                    self.slot[ch.ids[a] as usize] as usize,
                    self.slot[ch.ids[b] as usize] as usize,
                );
                let [ta, tb] = tie(
                    ch.axis,
                    [[rates[ia].ax, rates[ia].ay], [rates[ib].ax, rates[ib].ay]],
                );
                rates[ia] = Rate {
                    ax: ta[0],
                    ay: ta[1],
                };
                rates[ib] = Rate {
                    ax: tb[0],
                    ay: tb[1],
                };
            }
            ch.x = x;
            ch.y = y;
        }
        worst
    }

    /// Calls `f(storage index, elastic acceleration)` for every fiber particle, with
    /// [`Chain::elastic`] of the last evaluation.
    pub fn for_each_elastic(&self, mut f: impl FnMut(usize, [f64; 2])) {
        for (c, ch) in self.chains.iter().enumerate() {
            for k in 0..ch.ids.len() {
                f(self.index(c, k), ch.elastic[k]);
            }
        }
    }

    /// The fibers' part of a time step `dt` with `k` sub-steps (multiple time stepping,
    /// Tuckerman et al. 1992, "r-RESPA"; docs/method.md §4): with `p.ax`, `p.ay` of the fiber
    /// particles holding the total acceleration a^n at x^n, the elastic part a_E (Eqs. 15–18
    /// and the self-contact) is recomputed at x^n and taken out, the rest a_S (the fluid force
    /// F^D/m, g, the loads, the damping) kicks ½Δt, and then k velocity-Verlet sub-steps of
    /// Δt/k advance the particles under a_E alone (recomputed after each sub-drift). `p.ax`,
    /// `p.ay` are left holding a_S^n, what the rest of the step (the predictor v* and the
    /// closing kick with a_S^{n+1}) expects; [`Fibers::for_each_elastic`] puts a_E back after
    /// it. With k = 1 this is velocity Verlet on the total force, the one-evaluation step.
    ///
    /// The density rate of the step (Eq. 9) takes each particle's velocity over the step at
    /// the mid-step geometry: v^{n+½} = (x^{n+1} − x^n)/Δt for velocity Verlet, which a
    /// sub-stepped fiber's end velocity is not. So the fiber particles are left moving at
    /// their mean velocity over the step for the density pass, and
    /// [`Fibers::restore_end_velocities`] gives them their own back after it.
    /// Returns how far the fiber particles are from `origin`, the positions the pair list was
    /// built at ([`Moved`]; nothing when `origin` is not this storage's).
    pub fn subcycle(
        &mut self,
        p: &mut Particles,
        dt: f64,
        k: u32,
        origin: (&[f64], &[f64]),
    ) -> Moved {
        let h = dt / f64::from(k);
        for c in 0..self.chains.len() {
            let (mut x, mut y) = (
                std::mem::take(&mut self.chains[c].x),
                std::mem::take(&mut self.chains[c].y),
            );
            self.gather(c, p, &mut x, &mut y);
            let slot = &self.slot;
            let length = self.length;
            let ch = &mut self.chains[c];
            // The ids out of the chain while its forces change (no copy: put back below).
            let ids = std::mem::take(&mut ch.ids);
            let n = ids.len();
            let idx = |k: usize| slot[ids[k] as usize] as usize;
            chain_forces(&x, &y, &ch.elasticity, &mut ch.fx, &mut ch.fy);
            ch.fill_elastic();
            for j in 0..n {
                ch.start[j] = [x[j], y[j]];
                let i = idx(j);
                p.ax[i] -= ch.elastic[j][0];
                p.ay[i] -= ch.elastic[j][1];
                p.vx[i] += 0.5 * dt * p.ax[i];
                p.vy[i] += 0.5 * dt * p.ay[i];
            }
            for _ in 0..k {
                for j in 0..n {
                    let i = idx(j);
                    p.vx[i] += 0.5 * h * ch.elastic[j][0];
                    p.vy[i] += 0.5 * h * ch.elastic[j][1];
                    if !ch.held[j] {
                        x[j] += h * p.vx[i];
                        y[j] += h * p.vy[i];
                        p.x[i] = wrap(x[j], length);
                        p.y[i] = y[j];
                    }
                }
                chain_forces(&x, &y, &ch.elasticity, &mut ch.fx, &mut ch.fy);
                ch.fill_elastic();
                for j in 0..n {
                    let i = idx(j);
                    p.vx[i] += 0.5 * h * ch.elastic[j][0];
                    p.vy[i] += 0.5 * h * ch.elastic[j][1];
                }
            }
            for j in 0..n {
                let i = idx(j);
                ch.end_velocity[j] = [p.vx[i], p.vy[i]];
                p.vx[i] = (x[j] - ch.start[j][0]) / dt;
                p.vy[i] = (y[j] - ch.start[j][1]) / dt;
            }
            ch.ids = ids;
            ch.x = x;
            ch.y = y;
        }
        let (x0, y0) = origin;
        let mut moved = Moved::NONE;
        if x0.len() == p.len() {
            self.for_each_elastic(|i, _| {
                let (dx, dy) = displacement(p.x[i], p.y[i], x0[i], y0[i], self.length);
                moved.add_other(dx, dy);
            });
        }
        moved
    }

    /// After the density pass of a sub-stepped step: the fiber particles' velocities at the
    /// end of their sub-steps, in place of the mean velocity [`Fibers::subcycle`] left.
    pub fn restore_end_velocities(&self, p: &mut Particles) {
        for (c, ch) in self.chains.iter().enumerate() {
            for k in 0..ch.ids.len() {
                let i = self.index(c, k);
                [p.vx[i], p.vy[i]] = ch.end_velocity[k];
            }
        }
    }

    /// Kinetic and elastic energy of all fibers [J per m of depth].
    pub fn energy(&self, p: &Particles) -> (f64, f64) {
        let (mut kin, mut ela) = (0.0, 0.0);
        for c in 0..self.chains.len() {
            let ch = &self.chains[c];
            let n = ch.ids.len();
            let (mut x, mut y) = (vec![0.0; n], vec![0.0; n]);
            self.gather(c, p, &mut x, &mut y);
            ela += chain_energy(&x, &y, &ch.elasticity);
            for k in 0..n {
                let i = self.index(c, k);
                kin += 0.5 * ch.mass * (p.vx[i] * p.vx[i] + p.vy[i] * p.vy[i]);
            }
        }
        (kin, ela)
    }

    /// Positions of chain c in chain order, unwrapped across the seam.
    pub fn positions(&self, c: usize, p: &Particles) -> (Vec<f64>, Vec<f64>) {
        let n = self.chains[c].ids.len();
        let (mut x, mut y) = (vec![0.0; n], vec![0.0; n]);
        self.gather(c, p, &mut x, &mut y);
        (x, y)
    }

    /// The state of chain c relative to its rest position.
    pub fn tip_state(&self, c: usize, p: &Particles) -> TipState {
        let ch = &self.chains[c];
        let (x, y) = self.positions(c, p);
        let n = x.len();
        let u = ch.axis;
        let nl = [u[1], -u[0]];
        let d = [
            min_image(x[n - 1] - ch.origin[0], self.length),
            y[n - 1] - ch.origin[1],
        ];
        let seg = [x[n - 1] - x[n - 2], y[n - 1] - y[n - 2]];
        let mut max_stretch: f64 = 0.0;
        for k in 0..n - 1 {
            let r = (x[k + 1] - x[k]).hypot(y[k + 1] - y[k]);
            max_stretch = max_stretch.max((r / ch.elasticity.rest_length - 1.0).abs());
        }
        let (ymin, ymax) = y
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
                (a.min(v), b.max(v))
            });
        TipState {
            tip_deflection_over_length: (d[0] * nl[0] + d[1] * nl[1]) / ch.free_length,
            tip_shortening_over_length: 1.0 - (d[0] * u[0] + d[1] * u[1]) / ch.free_length,
            tip_rotation: (seg[0] * nl[0] + seg[1] * nl[1]).atan2(seg[0] * u[0] + seg[1] * u[1]),
            max_stretch,
            profile_length: ymax - ymin,
            end1: [x[0].rem_euclid(self.length), y[0]],
            end2: [x[n - 1].rem_euclid(self.length), y[n - 1]],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::tie;

    /// The tie written in the frame of its axis: each acceleration's component along the axis
    /// kept, both normal components replaced by their mean; rotated back, the pair's sum is
    /// kept. A general axis (30°) and pair, so that no component is zero by symmetry.
    #[test]
    fn tie_gives_both_the_mean_normal_and_keeps_the_axial_parts() {
        let (s, c) = 30f64.to_radians().sin_cos();
        let (a, b) = ([1.3, -0.4], [-0.7, 2.1]);
        let along = |e: [f64; 2]| e[0] * c + e[1] * s;
        let across = |e: [f64; 2]| -e[0] * s + e[1] * c;
        let mean = 0.5 * (across(a) + across(b));
        let back = |t: f64| [t * c - mean * s, t * s + mean * c];
        let [ta, tb] = tie([c, s], [a, b]);
        for (got, want) in [(ta, back(along(a))), (tb, back(along(b)))] {
            for k in 0..2 {
                assert!((got[k] - want[k]).abs() < 1e-15, "{got:?} against {want:?}");
            }
        }
        for k in 0..2 {
            assert!(
                (ta[k] + tb[k] - a[k] - b[k]).abs() < 1e-15,
                "sum {ta:?} + {tb:?}"
            );
        }
    }
}
