//! The fluid pair loop: Eqs. (9), (12) and (13) composed for every fluid particle.
//!
//! Gather form: each fluid particle sums over its own neighbors, so the loop is race-free under
//! rayon and its result does not depend on the thread count. With mirror walls
//! ([`crate::boundary::walls`]) a fluid particle within the support of a wall also sums over
//! the mirror images of the fluid particles near it, found by a neighbor query at its own
//! mirror point.

use super::{continuity, momentum, FluidModel};
use crate::boundary::walls::MirrorWalls;
use crate::neighbors::{min_image, CellGrid};
use crate::particles::{Kind, Particles};
use rayon::prelude::*;

/// Acceleration du/dt [m/s²] of one particle from one force evaluation.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Rate {
    pub ax: f64,
    pub ay: f64,
}

/// Which neighbors a pair sum includes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Partners {
    /// All neighbors (the equations of motion).
    All,
    /// Only walls: wall particles or mirror images (the wall-force diagnostic).
    WallsOnly,
}

/// What particle a sees of a neighbour b (a real particle or a mirror image).
#[derive(Clone, Copy)]
struct Partner {
    mass: f64,
    inv_rho: f64,
    p_over_rho2: f64,
    /// Velocity in the viscous term of Eq. (12).
    visc_vx: f64,
    visc_vy: f64,
    /// Factor on Eq. (13).
    cohesion: f64,
}

/// Per-particle constants of a, computed once.
struct Own {
    vx: f64,
    vy: f64,
    inv_rho: f64,
    mass: f64,
    inv_mass: f64,
    p_over_rho2: f64,
}

/// Eq. (9) for one pair at mid-step positions: (dx, dy) = r_a − r_b at the end of the drift,
/// moved back by half a step with the pair's relative velocity.
#[inline(always)]
fn density_pair(
    m: &FluidModel,
    a: &Own,
    b: (f64, f64, f64),
    dx: f64,
    dy: f64,
    half_dt: f64,
) -> f64 {
    let (mb, bvx, bvy) = b;
    let (dux, duy) = (a.vx - bvx, a.vy - bvy);
    let (hx, hy) = (dx - half_dt * dux, dy - half_dt * duy);
    // The floor keeps the particle's own candidate (r = 0, dW/dr = 0) finite.
    let r = (hx * hx + hy * hy).max(1e-300).sqrt();
    let f = m.kernel.dw_dr(r) / r;
    continuity::density_rate(mb, dux, duy, hx, hy, f)
}

/// The acceleration of a due to b split by term: (pressure, viscous, interparticle) [m/s²].
#[inline(always)]
fn pair_parts<const COHESION: bool>(
    m: &FluidModel,
    a: &Own,
    b: &Partner,
    dx: f64,
    dy: f64,
    r2: f64,
) -> [[f64; 2]; 3] {
    let r = r2.sqrt();
    // One division for both 1/r and 1/(r² + 0.01h²).
    let reg = r2 + m.eta2;
    let inv = 1.0 / (r * reg);
    let inv_r = reg * inv;
    let f = m.kernel.dw_dr(r) * inv_r;
    // Eq. (12): pressure and viscous terms.
    let pc = momentum::pressure_coef(b.mass, a.p_over_rho2, b.p_over_rho2, f);
    let vc = momentum::viscous_coef(b.mass, 2.0 * m.mu, a.inv_rho * b.inv_rho, r2, r * inv, f);
    let pressure = [pc * dx, pc * dy];
    let viscous = [vc * (a.vx - b.visc_vx), vc * (a.vy - b.visc_vy)];
    // Eq. (13): F^I_ab / m_a.
    let mut cohesion = [0.0; 2];
    if COHESION {
        if let Some(c) = &m.cohesion {
            let cc = c.accel_coef(a.mass + b.mass, a.inv_mass, r, inv_r) * b.cohesion;
            cohesion = [cc * dx, cc * dy];
        }
    }
    [pressure, viscous, cohesion]
}

/// The acceleration of a due to b [m/s²] (Eqs. 12 and 13).
#[inline(always)]
fn pair<const COHESION: bool>(
    m: &FluidModel,
    a: &Own,
    b: &Partner,
    dx: f64,
    dy: f64,
    r2: f64,
) -> (f64, f64) {
    let [p, v, c] = pair_parts::<COHESION>(m, a, b, dx, dy, r2);
    (p[0] + v[0] + c[0], p[1] + v[1] + c[1])
}

fn own(p: &Particles, a: usize) -> Own {
    Own {
        vx: p.vx[a],
        vy: p.vy[a],
        inv_rho: p.inv_rho[a],
        mass: p.mass[a],
        inv_mass: 1.0 / p.mass[a],
        p_over_rho2: p.p_over_rho2[a],
    }
}

/// Entry flag of a [`PairList`]: the partner is the image of b in the bottom wall.
const IMAGE_BOTTOM: u32 = 1 << 31;
/// Entry flag of a [`PairList`]: the partner is the image of b in the top wall.
const IMAGE_TOP: u32 = 1 << 30;
const INDEX_MASK: u32 = IMAGE_TOP - 1;

/// The partners of every fluid particle, recorded by the density pass and reused by the
/// momentum pass at the same positions (fixed stride per particle; a particle with more
/// partners than the stride falls back to the cell scan).
#[derive(Debug, Default, Clone)]
pub struct PairList {
    stride: usize,
    count: Vec<u32>,
    entries: Vec<u32>,
}

impl PairList {
    /// Room for `stride` partners per particle.
    pub fn with_stride(stride: usize) -> Self {
        Self {
            stride,
            ..Self::default()
        }
    }

    /// The stride for smoothing length over spacing `h_over_dx`: twice the lattice
    /// neighbours of a support circle, plus a margin.
    pub fn stride_for(h_over_dx: f64) -> usize {
        (2.0 * std::f64::consts::PI * (2.0 * h_over_dx).powi(2)).ceil() as usize * 2 + 8
    }

    /// Partners listed (every entry of all particles) [-]; for diagnostics.
    pub fn total(&self) -> usize {
        self.count.iter().map(|&c| c as usize).sum()
    }
}

#[inline(always)]
fn real_partner(p: &Particles, b: usize) -> Partner {
    Partner {
        mass: p.mass[b],
        inv_rho: p.inv_rho[b],
        p_over_rho2: p.p_over_rho2[b],
        visc_vx: p.visc_vx[b],
        visc_vy: p.visc_vy[b],
        cohesion: p.cohesion[b],
    }
}

/// The mirror image of fluid particle b in the wall at `wall_y`.
#[inline(always)]
fn image_partner(p: &Particles, b: usize, wall_y: f64, w: &MirrorWalls) -> Partner {
    Partner {
        mass: p.mass[b],
        inv_rho: p.inv_rho[b],
        // Hydrostatic correction for g_y: p(y') = p_b + ρ_b g_y (y' − y_b), so
        // p'/ρ_b² = p_b/ρ_b² + 2 g_y (H_wall − y_b)/ρ_b.
        p_over_rho2: p.p_over_rho2[b] + 2.0 * w.g_y * (wall_y - p.y[b]) * p.inv_rho[b],
        visc_vx: -p.vx[b],
        visc_vy: -p.vy[b],
        cohesion: w.cohesion,
    }
}

/// Calls `f(code, dx, dy, r2)` for every neighbour of fluid particle a found by the cell
/// scan: real particles (only wall particles for [`Partners::WallsOnly`]) and, with mirror
/// walls, the mirror images of the fluid particles near a wall. (dx, dy) = r_a − r_b,
/// r2 = |r_a − r_b|²; `code` is the [`PairList`] entry (index and image flag).
#[inline(always)]
fn scan_partners(
    m: &FluidModel,
    grid: &CellGrid,
    p: &Particles,
    a: usize,
    partners: Partners,
    mut f: impl FnMut(u32, f64, f64, f64),
) {
    // With mirror walls there are no wall particles: the walls are the images alone.
    if !(partners == Partners::WallsOnly && m.mirror.is_some()) {
        grid.for_each_neighbor(a, &p.x, &p.y, |b, dx, dy, r2| {
            if partners == Partners::WallsOnly && p.kind[b] != Kind::Wall {
                return;
            }
            f(b as u32, dx, dy, r2);
        });
    }
    if let Some(w) = &m.mirror {
        let (xa, ya) = (p.x[a], p.y[a]);
        let support = m.kernel.support();
        // Bottom wall y = 0: images at (x_b, −y_b); top wall y = H: at (x_b, 2H − y_b).
        for (near, wall_y, flag) in [
            (ya < support, 0.0, IMAGE_BOTTOM),
            (ya > w.height - support, w.height, IMAGE_TOP),
        ] {
            if !near {
                continue;
            }
            grid.for_each_near(xa, 2.0 * wall_y - ya, &p.x, &p.y, |b, dx, dyq, r2| {
                if p.kind[b] != Kind::Fluid {
                    return;
                }
                // r_a − r_image = (dx, −dyq) with dyq = y_query − y_b.
                f(b as u32 | flag, dx, -dyq, r2);
            });
        }
    }
}

#[inline(always)]
fn wall_of(code: u32, w: &MirrorWalls) -> f64 {
    if code & IMAGE_BOTTOM != 0 {
        0.0
    } else {
        w.height
    }
}

/// The partner of a [`PairList`] entry.
#[inline(always)]
fn partner_of(m: &FluidModel, p: &Particles, code: u32) -> Partner {
    let b = (code & INDEX_MASK) as usize;
    match &m.mirror {
        Some(w) if code & (IMAGE_BOTTOM | IMAGE_TOP) != 0 => {
            image_partner(p, b, wall_of(code, w), w)
        }
        _ => real_partner(p, b),
    }
}

/// Mass and continuity velocity of the partner of a [`PairList`] entry (Eq. 9 needs no
/// more).
#[inline(always)]
fn continuity_partner_of(p: &Particles, code: u32) -> (f64, f64, f64) {
    let b = (code & INDEX_MASK) as usize;
    let vy = p.vy[b];
    let vy = if code & (IMAGE_BOTTOM | IMAGE_TOP) != 0 {
        -vy
    } else {
        vy
    };
    (p.mass[b], p.vx[b], vy)
}

/// The partner of a [`PairList`] entry of the particle at (xa, ya) and r_a − r_b.
#[inline(always)]
fn listed_partner(
    m: &FluidModel,
    length: f64,
    p: &Particles,
    xa: f64,
    ya: f64,
    code: u32,
) -> (Partner, f64, f64) {
    let b = (code & INDEX_MASK) as usize;
    let dx = min_image(xa - p.x[b], length);
    match &m.mirror {
        Some(w) if code & (IMAGE_BOTTOM | IMAGE_TOP) != 0 => {
            let wall_y = wall_of(code, w);
            let dy = ya - (2.0 * wall_y - p.y[b]);
            (image_partner(p, b, wall_y, w), dx, dy)
        }
        _ => (real_partner(p, b), dx, ya - p.y[b]),
    }
}

/// Acceleration of fluid particle `a` from its neighbors (Eqs. 12 and 13, without the body
/// force).
#[inline(always)]
pub fn fluid_particle_rate<const COHESION: bool>(
    m: &FluidModel,
    grid: &CellGrid,
    p: &Particles,
    a: usize,
    partners: Partners,
) -> Rate {
    let own = own(p, a);
    let mut acc = Rate::default();
    scan_partners(m, grid, p, a, partners, |code, dx, dy, r2| {
        let (ax, ay) = pair::<COHESION>(m, &own, &partner_of(m, p, code), dx, dy, r2);
        acc.ax += ax;
        acc.ay += ay;
    });
    acc
}

/// dρ/dt of every fluid particle by Eq. (9) into `out` [kg/(m³ s)] (zero for others), with
/// the current velocities and the pair geometry moved back by `half_dt` [s] along them (the
/// mid-step positions of the integrator, see [`crate::integrate`]). Records the partners in
/// `list` for [`compute_rates`] at the same positions.
pub fn compute_density_rates(
    m: &FluidModel,
    grid: &CellGrid,
    p: &Particles,
    half_dt: f64,
    out: &mut Vec<f64>,
    list: &mut PairList,
) {
    let n = p.len();
    let stride = list.stride;
    out.resize(n, 0.0);
    list.count.resize(n, 0);
    list.entries.resize(n * stride, 0);
    (
        out.par_iter_mut(),
        list.count.par_iter_mut(),
        list.entries.par_chunks_mut(stride),
    )
        .into_par_iter()
        .enumerate()
        .with_min_len(256)
        .for_each(|(a, (o, count, slots))| {
            *o = 0.0;
            *count = 0;
            // Fiber particles are SPH particles too (the coupling, physics.md §2.3 Proposal A).
            if p.kind[a] == Kind::Wall {
                return;
            }
            let own = own(p, a);
            let (mut d, mut k) = (0.0, 0usize);
            scan_partners(m, grid, p, a, Partners::All, |code, dx, dy, _| {
                d += density_pair(m, &own, continuity_partner_of(p, code), dx, dy, half_dt);
                if k < stride {
                    slots[k] = code;
                }
                k += 1;
            });
            *o = d;
            // More partners than slots: the momentum pass scans the cells instead.
            *count = if k <= stride { k as u32 } else { u32::MAX };
        });
}

/// Evaluates the acceleration of every fluid particle into `out` (others get zero) over the
/// partners that [`compute_density_rates`] listed at the same positions, adding the body force
/// `g` [m/s²]. `length` is the period in x [m].
pub fn compute_rates(
    m: &FluidModel,
    grid: &CellGrid,
    p: &Particles,
    list: &PairList,
    length: f64,
    g: (f64, f64),
    out: &mut Vec<Rate>,
) {
    fn listed<const COHESION: bool>(
        m: &FluidModel,
        length: f64,
        p: &Particles,
        a: usize,
        entries: &[u32],
    ) -> Rate {
        let own = own(p, a);
        let (xa, ya) = (p.x[a], p.y[a]);
        let (mut ax, mut ay) = (0.0, 0.0);
        for &code in entries {
            let (partner, dx, dy) = listed_partner(m, length, p, xa, ya, code);
            let (fx, fy) = pair::<COHESION>(m, &own, &partner, dx, dy, dx * dx + dy * dy);
            ax += fx;
            ay += fy;
        }
        Rate { ax, ay }
    }
    out.resize(p.len(), Rate::default());
    let with_cohesion = m.cohesion.is_some();
    let stride = list.stride;
    out.par_iter_mut()
        .enumerate()
        .with_min_len(256)
        .for_each(|(a, o)| {
            if p.kind[a] == Kind::Wall {
                *o = Rate::default();
                return;
            }
            let count = list.count[a];
            let mut r = if count == u32::MAX {
                if with_cohesion {
                    fluid_particle_rate::<true>(m, grid, p, a, Partners::All)
                } else {
                    fluid_particle_rate::<false>(m, grid, p, a, Partners::All)
                }
            } else {
                let entries = &list.entries[a * stride..a * stride + count as usize];
                if with_cohesion {
                    listed::<true>(m, length, p, a, entries)
                } else {
                    listed::<false>(m, length, p, a, entries)
                }
            };
            r.ax += g.0;
            r.ay += g.1;
            *o = r;
        });
}

/// Total force [N per m of depth] that the fluid exerts on the walls: minus the sum over fluid
/// particles of m_a times their acceleration due to the walls (wall particles or mirror
/// images); each pair term is antisymmetric, so this is the walls' share of the momentum
/// balance.
pub fn wall_force(m: &FluidModel, grid: &CellGrid, p: &Particles, height: f64) -> (f64, f64) {
    let mut fx = 0.0;
    let mut fy = 0.0;
    let support = m.kernel.support();
    for a in 0..p.len() {
        // Only particles within the support of a wall have wall partners.
        if p.kind[a] != Kind::Fluid || (p.y[a] >= support && p.y[a] <= height - support) {
            continue;
        }
        let r = fluid_particle_rate::<true>(m, grid, p, a, Partners::WallsOnly);
        fx -= p.mass[a] * r.ax;
        fy -= p.mass[a] * r.ay;
    }
    (fx, fy)
}

/// The fluid force on the fibers, F^D of Eq. (14), summed over all fiber particles [N per m
/// of depth]: m_a times the acceleration of each fiber particle a due to its fluid neighbours,
/// by term.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Drag {
    pub x: f64,
    pub y: f64,
    /// The pressure part of Eq. (12).
    pub pressure_x: f64,
    /// The viscous part of Eq. (12).
    pub viscous_x: f64,
    /// The interparticle force Eq. (13).
    pub cohesion_x: f64,
}

impl Drag {
    /// a·self + b·other, term by term.
    pub fn combine(&self, a: f64, other: &Drag, b: f64) -> Drag {
        Drag {
            x: a * self.x + b * other.x,
            y: a * self.y + b * other.y,
            pressure_x: a * self.pressure_x + b * other.pressure_x,
            viscous_x: a * self.viscous_x + b * other.viscous_x,
            cohesion_x: a * self.cohesion_x + b * other.cohesion_x,
        }
    }
}

/// [`Drag`] of the fluid on every fiber particle (serial; for diagnostics).
pub fn fiber_drag(m: &FluidModel, grid: &CellGrid, p: &Particles) -> Drag {
    let mut d = Drag::default();
    for a in 0..p.len() {
        if p.kind[a] != Kind::Fiber {
            continue;
        }
        let own = own(p, a);
        grid.for_each_neighbor(a, &p.x, &p.y, |b, dx, dy, r2| {
            if p.kind[b] != Kind::Fluid {
                return;
            }
            let [pr, vi, co] = pair_parts::<true>(m, &own, &real_partner(p, b), dx, dy, r2);
            let ma = own.mass;
            d.x += ma * (pr[0] + vi[0] + co[0]);
            d.y += ma * (pr[1] + vi[1] + co[1]);
            d.pressure_x += ma * pr[0];
            d.viscous_x += ma * vi[0];
            d.cohesion_x += ma * co[0];
        });
    }
    d
}
