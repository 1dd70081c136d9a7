//! The fluid pair loops: Eq. (9) (density pass) and Eqs. (12), (13) (momentum pass) over the
//! half pair list of [`crate::neighbors::pairs`].
//!
//! Every pair is evaluated once and its antisymmetric halves go to both particles (m_a a_a =
//! −m_b a_b pair by pair, so momentum is conserved to rounding). The bands of the pair list
//! make this race-free under rayon, with results that do not depend on the thread count.
//! Pairs are listed within support + skin: the kernel (and Eq. 13) is zero beyond the
//! support, so listed pairs that are farther apart contribute nothing. With mirror walls
//! ([`crate::boundary::walls`]) a particle within the support of a wall also sums over the
//! mirror images of the fluid particles near it (one-sided: an image is not a particle). The
//! momentum pass also sums the diagnostics: the fluid force on the fibers by term and on the
//! walls.

use super::batch::{self, Fields};
use super::continuity::with_density_scheme;
use super::density_term::{gain_of_a, gain_of_b, DensityTerms};
use super::momentum::with_scheme;
use super::term::{total, Pair, Side, Slot, Terms, SLOTS};
use super::FluidModel;
use crate::boundary::mirror::{image_y, MirrorWalls};
use crate::neighbors::min_image;
use crate::neighbors::pairs::{Band, PairBands, Window, IMAGE_TOP, INDEX, SPECIAL};
use crate::particles::{Kind, Particles};
use rayon::prelude::*;

/// Acceleration du/dt [m/s²] of one particle from one force evaluation.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Rate {
    pub ax: f64,
    pub ay: f64,
}

/// The velocities of the viscous term: with mirror walls every particle's own velocity, with
/// wall particles `visc_v` (the Adami wall velocities, the fluid's own).
#[inline(always)]
fn viscous_velocities<'a>(m: &FluidModel, p: &'a Particles) -> (&'a [f64], &'a [f64]) {
    if m.mirror.is_some() {
        (&p.vx, &p.vy)
    } else {
        (&p.visc_vx, &p.visc_vy)
    }
}

/// The per-particle fields of a [`Side`], all of one length.
#[derive(Clone, Copy)]
pub(super) struct SideFields<'a> {
    mass: &'a [f64],
    inv_rho: &'a [f64],
    p_over_rho2: &'a [f64],
    visc_vx: &'a [f64],
    visc_vy: &'a [f64],
    cohesion: &'a [f64],
}

impl<'a> SideFields<'a> {
    fn new(p: &'a Particles, vv: (&'a [f64], &'a [f64])) -> Self {
        let n = p.len();
        Self {
            mass: &p.mass[..n],
            inv_rho: &p.inv_rho[..n],
            p_over_rho2: &p.p_over_rho2[..n],
            visc_vx: &vv.0[..n],
            visc_vy: &vv.1[..n],
            cohesion: &p.cohesion[..n],
        }
    }

    /// The number of particles.
    #[inline(always)]
    pub(super) fn len(&self) -> usize {
        self.mass.len()
    }

    /// The same fields cut to exactly `n` (≤ their length) elements.
    #[inline(always)]
    pub(super) fn cut(self, n: usize) -> Self {
        Self {
            mass: &self.mass[..n],
            inv_rho: &self.inv_rho[..n],
            p_over_rho2: &self.p_over_rho2[..n],
            visc_vx: &self.visc_vx[..n],
            visc_vy: &self.visc_vy[..n],
            cohesion: &self.cohesion[..n],
        }
    }

    /// The mirror image of fluid particle b (at height `yb` [m]) in the wall at `wall_y` [m],
    /// by the wall rule of each of the scheme's terms ([`super::term::PairTerm::image`]).
    #[inline(always)]
    pub(super) fn image<S: Terms>(
        &self,
        terms: &S,
        b: usize,
        yb: f64,
        wall_y: f64,
        w: &MirrorWalls,
    ) -> Side {
        terms.image(&self.get(b), wall_y - yb, w)
    }

    /// Fluid particle `i` of mass `mass` and Eq. (13) factor 1 (see
    /// [`FluidModel::fluid_mass`]): the fields [`SideFields::get`] gives, but for those two,
    /// which are not read.
    #[inline(always)]
    pub(super) fn fluid(&self, i: usize, mass: f64) -> Side {
        Side {
            mass,
            inv_rho: self.inv_rho[i],
            p_over_rho2: self.p_over_rho2[i],
            visc_vx: self.visc_vx[i],
            visc_vy: self.visc_vy[i],
            cohesion: 1.0,
        }
    }

    #[inline(always)]
    pub(super) fn get(&self, i: usize) -> Side {
        Side {
            mass: self.mass[i],
            inv_rho: self.inv_rho[i],
            p_over_rho2: self.p_over_rho2[i],
            visc_vx: self.visc_vx[i],
            visc_vy: self.visc_vy[i],
            cohesion: self.cohesion[i],
        }
    }
}

#[inline(always)]
pub(super) fn wall_y(code: u32, w: &MirrorWalls) -> f64 {
    if code & IMAGE_TOP != 0 {
        w.height
    } else {
        0.0
    }
}

/// The force on a due to b [N per m of depth] by the scheme's terms, by [`Slot`]; b feels
/// the opposite. (dx, dy) = r_a − r_b, r2 = |r_a − r_b|² (inside the support).
#[inline(always)]
pub(super) fn pair_force<S: Terms>(
    m: &FluidModel,
    terms: &S,
    a: &Side,
    b: &Side,
    dx: f64,
    dy: f64,
    r2: f64,
) -> [[f64; 2]; SLOTS] {
    terms.forces(&Pair::new(&m.kernel, m.eta2, a, b, dx, dy, r2), a, b)
}

/// dρ/dt of every fluid and fiber particle by Eq. (9) into `out` [kg/(m³ s)] (wall particles
/// get a value that is not used), with the current velocities and the pair geometry moved
/// back by `half_dt` [s] along them (the mid-step positions of the integrator, see
/// [`crate::integrate`]). `length` is the period in x [m].
pub fn compute_density_rates(
    m: &FluidModel,
    pairs: &PairBands,
    p: &Particles,
    length: f64,
    half_dt: f64,
    out: &mut Vec<f64>,
) {
    with_density_scheme!(m, |terms| compute_density_rates_with(
        m, terms, pairs, p, length, half_dt, out
    ));
}

/// [`compute_density_rates`] with the density scheme `terms` in place of the model's (a
/// scheme a case cannot name, e.g. a term under test).
pub fn compute_density_rates_with<S: DensityTerms>(
    m: &FluidModel,
    terms: &S,
    pairs: &PairBands,
    p: &Particles,
    length: f64,
    half_dt: f64,
    out: &mut Vec<f64>,
) {
    // The sums start from zero in the sweep itself (no fill pass).
    out.resize(p.len(), 0.0);
    // No per-band result (a vector of a zero-sized type does not allocate).
    let mut none = vec![(); pairs.len()];
    let fields = Fields {
        x: &p.x,
        y: &p.y,
        vx: &p.vx,
        vy: &p.vy,
        mass: &p.mass,
        rho: &p.rho,
        inv_rho: &p.inv_rho,
    };
    density_sweep(m, terms, pairs, fields, length, half_dt, out, &mut none);
}

/// The sweep of [`compute_density_rates`] with the density scheme's terms `terms`.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn density_sweep<S: DensityTerms>(
    m: &FluidModel,
    terms: &S,
    pairs: &PairBands,
    fields: Fields,
    length: f64,
    half_dt: f64,
    out: &mut [f64],
    none: &mut [()],
) {
    let isa = m.isa;
    let zero = |_: usize, d: &mut f64| *d = 0.0;
    let (mass, inv_rho) = (fields.mass, fields.inv_rho);
    pairs.sweep_from(out, none, zero, |band: &Band, w: &mut Window<f64>| {
        BUFFER.with_borrow_mut(|buf| {
            let (c, ci, q) = (&mut buf.c, &mut buf.ci, &mut buf.q);
            batch::density(isa, m, terms, fields, band.pairs(), length, half_dt, c, q);
            if let Some(walls) = &m.mirror {
                batch::density_images(
                    isa,
                    m,
                    terms,
                    walls,
                    fields,
                    band.image_pairs(),
                    length,
                    half_dt,
                    ci,
                );
            }
            let sums = DensitySums {
                mass,
                inv_rho,
                c,
                q,
                ci,
            };
            sums.gather(terms, band, w, m.mirror.is_some())
        })
    });
}

/// A band's density-pass pair values ([`batch::density`], [`batch::density_images`]) and the
/// fields their sums read.
struct DensitySums<'a> {
    mass: &'a [f64],
    inv_rho: &'a [f64],
    /// The scheme's first and second term per pair, the images' gains.
    c: &'a [f64],
    q: &'a [f64],
    ci: &'a [f64],
}

impl DensitySums<'_> {
    /// Sums the pair values into dρ/dt of both particles of every pair by the terms' weights
    /// ([`gain_of_a`], [`gain_of_b`]: Eq. 9 a gains m_b c, b gains m_a c; δ-SPH a gains
    /// V_b q, b gains −V_a q) and the images' gains into a alone.
    #[inline(always)]
    fn gather<S: DensityTerms>(&self, terms: &S, band: &Band, w: &mut Window<f64>, images: bool) {
        let (mass, inv_rho, ci) = (self.mass, self.inv_rho, self.ci);
        let partners = band.pairs().1;
        // Cut to the pair count, so that the partner index's bounds check covers c's.
        let c = &self.c[..partners.len()];
        let q = if S::N > 1 {
            &self.q[..partners.len()]
        } else {
            &self.q[..0]
        };
        for a in band.start..band.end {
            let ma = mass[a];
            let va = ma * inv_rho[a];
            let mut d = 0.0;
            for k in band.pair_range(a) {
                let e = partners[k];
                let b = (e & INDEX) as usize;
                let v = if S::N > 1 { [c[k], q[k]] } else { [c[k], 0.0] };
                d += gain_of_a(terms, &v, mass[b], inv_rho[b]);
                // SAFETY: e is one of this band's partner entries.
                unsafe { *w.partner_unchecked(e) += gain_of_b(terms, &v, ma, va) };
            }
            if images {
                // Images: on a only.
                for k in band.image_range(a) {
                    d += ci[k];
                }
            }
            w[a] += d;
        }
    }
}

/// One band's pair values of the batch loops ([`batch`]), per thread: grown to the largest
/// band once, then reused.
#[derive(Default)]
struct Buffers {
    /// Density pass: pairs, images, the density diffusion of the pairs.
    c: Vec<f64>,
    ci: Vec<f64>,
    q: Vec<f64>,
    /// Momentum pass: pair forces, image forces (x, y).
    tx: Vec<f64>,
    ty: Vec<f64>,
    ix: Vec<f64>,
    iy: Vec<f64>,
}

thread_local! {
    static BUFFER: std::cell::RefCell<Buffers> = std::cell::RefCell::new(Buffers::default());
}

/// The SPH vorticity ω_z = ∂v/∂x − ∂u/∂y [1/s] of every particle into `out` (zero for walls):
/// ω_a = Σ_b (m_b/ρ_b) [(v_b − v_a) ∂W_ab/∂x_a − (u_b − u_a) ∂W_ab/∂y_a], over the same pairs
/// as the fluid, with mirror images (no-slip velocity −u) at mirror walls. A diagnostic for the
/// output (the paper's Figs. 13–15 show the vortices); it does not enter the dynamics.
pub fn compute_vorticity(
    m: &FluidModel,
    pairs: &PairBands,
    p: &Particles,
    length: f64,
    out: &mut Vec<f64>,
) {
    out.clear();
    out.resize(p.len(), 0.0);
    let mut none = vec![(); pairs.len()];
    let (x, y, vx, vy) = (&p.x, &p.y, &p.vx, &p.vy);
    let volume = |i: usize| p.mass[i] * p.inv_rho[i];
    pairs.sweep(out, &mut none, |band: &Band, w: &mut Window<f64>| {
        for a in band.start..band.end {
            let mut acc = 0.0;
            for &e in band.partners(a) {
                let b = (e & INDEX) as usize;
                let dx = min_image(x[a] - x[b], length);
                let dy = y[a] - y[b];
                let r = (dx * dx + dy * dy).max(1e-300).sqrt();
                let f = m.kernel.dw_dr(r) / r;
                // The bracket is the same for a and for b (both factors change sign).
                let c = ((vy[b] - vy[a]) * dx - (vx[b] - vx[a]) * dy) * f;
                acc += volume(b) * c;
                w[b] += volume(a) * c;
            }
            if let Some(walls) = &m.mirror {
                for &e in band.images(a) {
                    let b = (e & INDEX) as usize;
                    let dx = min_image(x[a] - x[b], length);
                    let dy = y[a] - image_y(wall_y(e, walls), y[b]);
                    let r = (dx * dx + dy * dy).max(1e-300).sqrt();
                    let f = m.kernel.dw_dr(r) / r;
                    acc += volume(b) * ((-vy[b] - vy[a]) * dx - (-vx[b] - vx[a]) * dy) * f;
                }
            }
            w[a] += acc;
        }
    });
    for (o, k) in out.iter_mut().zip(&p.kind) {
        if *k == Kind::Wall {
            *o = 0.0;
        }
    }
}

/// The forces whose time averages `series.csv` reports: the fluid force on the fibers and on
/// the walls [N per m of depth].
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Forces {
    pub drag: Drag,
    pub wall: [f64; 2],
}

impl Forces {
    fn add(&mut self, o: &Forces) {
        self.drag = self.drag.combine(1.0, &o.drag, 1.0);
        self.wall[0] += o.wall[0];
        self.wall[1] += o.wall[1];
    }
}

/// A pair with a wall or fiber particle in it: the force on a is `f` (by term); its share of
/// the diagnostics goes to `forces`.
#[cold]
fn special_pair(kind_a: Kind, kind_b: Kind, f: &[[f64; 2]; SLOTS], forces: &mut Forces) {
    let t = total(f);
    // The force on a drag or wall particle from a fluid particle: + for a, − for b.
    let sign = match (kind_a, kind_b) {
        (Kind::Fiber, Kind::Fluid) | (Kind::Wall, Kind::Fluid) => 1.0,
        (Kind::Fluid, Kind::Fiber) | (Kind::Fluid, Kind::Wall) => -1.0,
        _ => return,
    };
    if kind_a == Kind::Wall || kind_b == Kind::Wall {
        forces.wall[0] += sign * t[0];
        forces.wall[1] += sign * t[1];
    } else {
        let d = &mut forces.drag;
        d.x += sign * t[0];
        d.y += sign * t[1];
        d.pressure_x += sign * f[Slot::Pressure as usize][0];
        d.viscous_x += sign * f[Slot::Viscous as usize][0];
        d.cohesion_x += sign * f[Slot::Interparticle as usize][0];
    }
}

/// What the momentum pass reads, shared by its scalar and its batch form.
struct MomentumSweep<'a, S> {
    m: &'a FluidModel,
    /// The scheme's terms ([`super::momentum`]).
    terms: &'a S,
    p: &'a Particles,
    sides: SideFields<'a>,
    /// 1/m per particle (the pair list's copy).
    inv_mass: &'a [f64],
    length: f64,
    support2: f64,
}

impl<S: Terms> MomentumSweep<'_, S> {
    /// The force on a due to b ([`total`] of [`pair_force`]), zero beyond the support.
    #[inline(always)]
    fn direct(&self, a: usize, b: usize) -> [f64; 2] {
        let (x, y) = (&self.p.x, &self.p.y);
        let dx = min_image(x[a] - x[b], self.length);
        let dy = y[a] - y[b];
        let r2 = dx * dx + dy * dy;
        if r2 >= self.support2 {
            return [0.0; 2];
        }
        let (sa, sb) = (self.sides.get(a), self.sides.get(b));
        total(&pair_force(self.m, self.terms, &sa, &sb, dx, dy, r2))
    }

    /// The force on a due to the mirror image `e` (an image-list entry) of a fluid particle.
    #[inline(always)]
    fn direct_image(&self, a: usize, e: u32) -> [f64; 2] {
        let Some(walls) = &self.m.mirror else {
            return [0.0; 2];
        };
        batch::image_force(
            self.m,
            self.terms,
            walls,
            &self.p.x,
            &self.p.y,
            self.sides,
            a,
            e,
            self.length,
        )
    }

    /// One band of the momentum pass, the force of its k-th pair (a, b) on a given by
    /// `pair(k, a, b)` and of its k-th image (entry e, seen by a) by `image(k, a, e)` (from
    /// the batch buffers, or computed here): sums both halves of every pair and the images in
    /// a fixed order, adds the diagnostics of the special pairs, and returns those. A special
    /// pair's force is computed here with its diagnostics; `pair` is not asked for it.
    #[inline(always)]
    fn band(
        &self,
        band: &Band,
        w: &mut Window<Rate>,
        pair: impl Fn(usize, usize, usize) -> [f64; 2],
        image: impl Fn(usize, usize, u32) -> [f64; 2],
    ) -> Forces {
        let (m, terms, p, sides) = (self.m, self.terms, self.p, self.sides);
        let (length, support2) = (self.length, self.support2);
        let (x, y, kind, inv_mass) = (&p.x, &p.y, &p.kind, self.inv_mass);
        let mut forces = Forces::default();
        let partners = band.pairs().1;
        for a in band.start..band.end {
            let sa = sides.get(a);
            let (xa, ya, inv_ma) = (x[a], y[a], inv_mass[a]);
            let (mut fx, mut fy) = (0.0, 0.0);
            for k in band.pair_range(a) {
                let e = partners[k];
                let b = (e & INDEX) as usize;
                let [tx, ty] = if e & SPECIAL != 0 {
                    // Computed here, once, with the diagnostics that need it by term.
                    let dx = min_image(xa - x[b], length);
                    let dy = ya - y[b];
                    let r2 = dx * dx + dy * dy;
                    if r2 < support2 {
                        let parts = pair_force(m, terms, &sa, &sides.get(b), dx, dy, r2);
                        special_pair(kind[a], kind[b], &parts, &mut forces);
                        total(&parts)
                    } else {
                        [0.0; 2]
                    }
                } else {
                    pair(k, a, b)
                };
                fx += tx;
                fy += ty;
                // SAFETY: e is one of this band's partner entries.
                let rb = unsafe { w.partner_unchecked(e) };
                rb.ax -= tx * inv_mass[b];
                rb.ay -= ty * inv_mass[b];
            }
            if m.mirror.is_some() {
                let (mut ix, mut iy) = (0.0, 0.0);
                let images = band.image_pairs().1;
                for k in band.image_range(a) {
                    let [tx, ty] = image(k, a, images[k]);
                    ix += tx;
                    iy += ty;
                }
                fx += ix;
                fy += iy;
                // The walls feel the opposite of what their images do to the fluid.
                if kind[a] == Kind::Fluid {
                    forces.wall[0] -= ix;
                    forces.wall[1] -= iy;
                }
            }
            let ra = &mut w[a];
            ra.ax += fx * inv_ma;
            ra.ay += fy * inv_ma;
        }
        forces
    }
}

/// Evaluates the acceleration of every fluid and fiber particle into `out` (walls get zero)
/// by Eqs. (12) and (13), adding the body force `g` [m/s²]; `length` is the period in x [m].
/// Returns the fluid force on the fibers (by term) and on the walls at these positions;
/// `scratch` holds one slot per band. The terms are the scheme of `m`
/// (`with_scheme!` of [`super::momentum`]).
pub fn compute_rates(
    m: &FluidModel,
    pairs: &PairBands,
    p: &Particles,
    length: f64,
    g: (f64, f64),
    out: &mut Vec<Rate>,
    scratch: &mut Vec<Forces>,
) -> Forces {
    with_scheme!(m, |terms| compute_rates_with(
        m, terms, pairs, p, length, g, out, scratch
    ))
}

/// [`compute_rates`] with the terms `terms` in place of the scheme of `m` (whose kernel,
/// regularisation, walls and instruction set it uses): how a term is tried before it has a
/// case key, and how the tests compose schemes.
#[allow(clippy::too_many_arguments)]
pub fn compute_rates_with<S: Terms>(
    m: &FluidModel,
    terms: &S,
    pairs: &PairBands,
    p: &Particles,
    length: f64,
    g: (f64, f64),
    out: &mut Vec<Rate>,
    scratch: &mut Vec<Forces>,
) -> Forces {
    out.resize(p.len(), Rate::default());
    scratch.clear();
    scratch.resize(pairs.len(), Forces::default());
    let kind = &p.kind;
    let vv = viscous_velocities(m, p);
    let sides = SideFields::new(p, vv);
    let isa = m.isa;
    let support2 = m.kernel.support().powi(2);
    // The sums start from the body force (zero for walls).
    let start = |i: usize, r: &mut Rate| {
        *r = if kind[i] == Kind::Wall {
            Rate::default()
        } else {
            Rate { ax: g.0, ay: g.1 }
        };
    };
    let ctx = MomentumSweep {
        m,
        terms,
        p,
        sides,
        inv_mass: &pairs.inv_mass,
        length,
        support2,
    };
    pairs.sweep_from(out, scratch, start, |band: &Band, w: &mut Window<Rate>| {
        if isa.batch_momentum() {
            BUFFER.with_borrow_mut(|buf| {
                let Buffers { tx, ty, ix, iy, .. } = buf;
                let (x, y) = (&p.x, &p.y);
                let pl = band.pairs();
                batch::momentum(isa, m, terms, x, y, sides, pl, length, tx, ty);
                if let Some(walls) = &m.mirror {
                    let images = band.image_pairs();
                    batch::momentum_images(
                        isa, m, terms, walls, x, y, sides, images, length, ix, iy,
                    );
                }
                // Cut to the pair count, so that the partner index's bounds check
                // covers the buffer's too.
                let n = band.pairs().1.len();
                let (tx, ty) = (&tx[..n], &ty[..n]);
                ctx.band(band, w, |k, _, _| [tx[k], ty[k]], |k, _, _| [ix[k], iy[k]])
            })
        } else {
            ctx.band(
                band,
                w,
                |_, a, b| ctx.direct(a, b),
                |_, a, e| ctx.direct_image(a, e),
            )
        }
    });
    // Wall particles (fixed) gathered their pair reactions: they have no acceleration.
    if m.mirror.is_none() {
        out.par_iter_mut()
            .zip(p.kind.par_iter())
            .with_min_len(4096)
            .for_each(|(r, k)| {
                if *k == Kind::Wall {
                    *r = Rate::default();
                }
            });
    }
    let mut sum = Forces::default();
    for f in scratch.iter() {
        sum.add(f);
    }
    sum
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
