//! The pair terms of a band evaluated in one long loop over its flat pair list, so that the
//! compiler can vectorise them (the square root and the division of every pair, which bound
//! the per-particle loops, then run several pairs to an instruction).
//!
//! The per-particle loops of [`crate::fluid::rates`] run over the ~6 partners of one particle:
//! too short to vectorise, and every pair waits on the divider for its √ and its 1/r. Here a
//! band's pairs (a few thousand) are evaluated first, pair by pair into a buffer, by the same
//! `#[inline(always)]` functions the scalar code uses; the rates then gather the buffer in the
//! per-particle order. Each pair's value is computed by the same operations in the same order
//! (no fused multiply–add, no reassociation: the vector code is lane by lane the scalar code),
//! so the results are bit for bit those of the scalar loops, whichever instruction set runs.
//!
//! The instruction set is chosen once at run time ([`Isa::detected`]): AVX-512, AVX2 or the
//! x86-64 baseline (SSE2), and the portable code elsewhere. The binary is built for the
//! baseline, so it runs on any x86-64 machine. The density pass (Eq. 9) and its mirror images
//! run in batch form with every instruction set; the momentum pass (Eqs. 12–13) and its
//! images only with AVX-512, whose gathers make its loop pay ([`Isa::batch_momentum`]; with
//! AVX2 the compiler keeps that loop scalar, and the per-particle loop is faster). Measured
//! choices and what did not help: docs/performance.md, "Fourth stage".

use super::density_term::{gain_of_a, DensityPair, DensitySide, DensityTerms};
use super::rates::{pair_force, wall_y, SideFields};
use super::term::{total, Terms};
use super::FluidModel;
use crate::boundary::mirror::{image_y, MirrorWalls};
use crate::neighbors::min_image;
use crate::neighbors::pairs::{INDEX, SPECIAL};
use std::sync::OnceLock;

/// The instruction set the batch loops run with. Only [`Isa::detected`] and
/// [`Isa::available`] make one, so a value always names one this CPU has.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Isa(Level);

#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
#[cfg_attr(not(target_arch = "x86_64"), allow(dead_code))]
enum Level {
    /// The target's baseline (SSE2 on x86-64), or any other architecture.
    Baseline,
    /// AVX2 (4 f64 lanes).
    Avx2,
    /// AVX-512 F/VL/DQ (8 f64 lanes, masked gathers).
    Avx512,
}

impl Isa {
    /// The target's baseline: runs everywhere.
    pub const BASELINE: Isa = Isa(Level::Baseline);

    /// The best instruction set this CPU has (detected once). The environment variable
    /// `FIBERSPH_ISA=baseline|avx2|avx512` caps it (for comparisons; the results are the
    /// same); another value is warned about and caps nothing.
    pub fn detected() -> Isa {
        static ISA: OnceLock<Isa> = OnceLock::new();
        *ISA.get_or_init(|| {
            let cap = match std::env::var("FIBERSPH_ISA").as_deref() {
                Ok("baseline") => Level::Baseline,
                Ok("avx2") => Level::Avx2,
                Ok("avx512") | Err(_) => Level::Avx512,
                Ok(other) => {
                    tracing::warn!(
                        "FIBERSPH_ISA = {other:?} is not one of baseline, avx2, avx512: \
                         the best instruction set of this CPU is used"
                    );
                    Level::Avx512
                }
            };
            let best = Isa::available().into_iter().last().unwrap_or(Isa::BASELINE);
            Isa(best.0.min(cap))
        })
    }

    /// The instruction sets this CPU can run, from the baseline up.
    pub fn available() -> Vec<Isa> {
        #[allow(unused_mut)]
        let mut v = vec![Isa::BASELINE];
        #[cfg(target_arch = "x86_64")]
        {
            if is_x86_feature_detected!("avx2") {
                v.push(Isa(Level::Avx2));
            }
            if is_x86_feature_detected!("avx2")
                && is_x86_feature_detected!("avx512f")
                && is_x86_feature_detected!("avx512vl")
                && is_x86_feature_detected!("avx512dq")
            {
                v.push(Isa(Level::Avx512));
            }
        }
        v
    }

    /// Whether the momentum pass runs in batch form: only with AVX-512, whose gathers make the
    /// vectorised loop pay (with AVX2 the compiler keeps it scalar, and the per-particle loop
    /// of [`crate::fluid::rates`] is faster; measured in docs/performance.md).
    pub fn batch_momentum(self) -> bool {
        self.0 == Level::Avx512
    }

    /// Name for reports: "baseline", "avx2" or "avx512".
    pub fn name(self) -> &'static str {
        match self.0 {
            Level::Baseline => "baseline",
            Level::Avx2 => "avx2",
            Level::Avx512 => "avx512",
        }
    }
}

/// Defines `fn $name(isa, args…)`, which runs `$body(args…)` compiled for the instruction set
/// `isa`: copies of the call built with AVX2 and with AVX-512 target features, into which the
/// `#[inline(always)]` loop body is inlined and vectorised, and the plain call otherwise.
macro_rules! for_isa {
    (fn $name:ident $(<$(const $c:ident: bool),+>)? = $body:ident($($arg:ident: $ty:ty),* $(,)?)) => {
        for_isa!(@ $name [$($(const $c: bool),+)?] [$($($c),+)?] $body($($arg: $ty),*));
    };
    (fn $name:ident <$t:ident: $bound:ident $(, const $c:ident: bool)*> = $body:ident($($arg:ident: $ty:ty),* $(,)?)) => {
        for_isa!(@ $name [$t: $bound $(, const $c: bool)*] [$t $(, $c)*] $body($($arg: $ty),*));
    };
    (@ $name:ident [$($g:tt)*] [$($p:tt)*] $body:ident($($arg:ident: $ty:ty),*)) => {
        #[allow(clippy::too_many_arguments)]
        fn $name<$($g)*>(isa: Isa, $($arg: $ty),*) {
            #[cfg(target_arch = "x86_64")]
            #[target_feature(enable = "avx2")]
            #[allow(clippy::too_many_arguments)]
            unsafe fn avx2<$($g)*>($($arg: $ty),*) {
                $body::<$($p)*>($($arg),*)
            }
            #[cfg(target_arch = "x86_64")]
            #[target_feature(enable = "avx512f,avx512vl,avx512dq,avx2")]
            #[allow(clippy::too_many_arguments)]
            unsafe fn avx512<$($g)*>($($arg: $ty),*) {
                $body::<$($p)*>($($arg),*)
            }
            match isa.0 {
                // SAFETY: an `Isa` names an instruction set `Isa::available` detected on
                // this CPU.
                #[cfg(target_arch = "x86_64")]
                Level::Avx2 => unsafe { avx2::<$($p)*>($($arg),*) },
                #[cfg(target_arch = "x86_64")]
                Level::Avx512 => unsafe { avx512::<$($p)*>($($arg),*) },
                _ => $body::<$($p)*>($($arg),*),
            }
        }
    };
}

/// Per-particle fields a batch loop reads.
#[derive(Clone, Copy)]
pub(super) struct Fields<'a> {
    pub x: &'a [f64],
    pub y: &'a [f64],
    pub vx: &'a [f64],
    pub vy: &'a [f64],
    pub mass: &'a [f64],
    /// ρ, read by the density diffusion only.
    pub rho: &'a [f64],
    /// 1/ρ, read by the density diffusion of the images only.
    pub inv_rho: &'a [f64],
}

/// Index i clamped into a slice of length `n` > 0: lets the compiler drop the bounds checks
/// (which would stop vectorisation); the pair list only holds valid indices, so this never
/// changes one.
#[inline(always)]
fn clamp(i: u32, n: usize) -> usize {
    (i as usize).min(n - 1)
}

/// The pair values of the density scheme's terms ([`DensityTerms::values`]) of every pair
/// (firsts[k], partners[k]): the first term's into `out`, the second's (if the scheme has
/// two) into `q`. A pair with a fiber or wall particle in it is not a fluid pair.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn density_body<S: DensityTerms>(
    m: &FluidModel,
    terms: &S,
    f: Fields,
    firsts: &[u32],
    partners: &[u32],
    length: f64,
    half_dt: f64,
    out: &mut [f64],
    q: &mut [f64],
) {
    let n = f.x.len();
    if n == 0 {
        return;
    }
    let (x, y, vx, vy) = (&f.x[..n], &f.y[..n], &f.vx[..n], &f.vy[..n]);
    let rho = &f.rho[..n];
    let len = out.len();
    let (firsts, partners) = (&firsts[..len], &partners[..len]);
    let q = if S::N > 1 { &mut q[..len] } else { &mut q[..0] };
    for k in 0..len {
        let a = clamp(firsts[k], n);
        let b = clamp(partners[k] & INDEX, n);
        let dx = min_image(x[a] - x[b], length);
        let (dux, duy, dy) = (vx[a] - vx[b], vy[a] - vy[b], y[a] - y[b]);
        let p = DensityPair::new(&m.kernel, dux, duy, dx, dy, half_dt);
        let (sa, sb) = (DensitySide { rho: rho[a] }, DensitySide { rho: rho[b] });
        let v = terms.values(&p, &sa, &sb, partners[k] & SPECIAL == 0);
        out[k] = v[0];
        if S::N > 1 {
            q[k] = v[1];
        }
    }
}

/// The density scheme's pair values of a band's pairs into `out` and `q` (resized to their
/// number; `q` left empty for a scheme of one term), with `isa`; see [`density_body`].
#[allow(clippy::too_many_arguments)]
pub(super) fn density<S: DensityTerms>(
    isa: Isa,
    m: &FluidModel,
    terms: &S,
    f: Fields,
    pairs: (&[u32], &[u32]),
    length: f64,
    half_dt: f64,
    out: &mut Vec<f64>,
    q: &mut Vec<f64>,
) {
    let (firsts, partners) = pairs;
    assert_eq!(firsts.len(), partners.len());
    out.resize(firsts.len(), 0.0);
    if S::N > 1 {
        q.resize(firsts.len(), 0.0);
    }
    density_isa(isa, m, terms, f, firsts, partners, length, half_dt, out, q)
}

for_isa!(fn density_isa<S: DensityTerms> = density_body(
    m: &FluidModel,
    terms: &S,
    f: Fields,
    firsts: &[u32],
    partners: &[u32],
    length: f64,
    half_dt: f64,
    out: &mut [f64],
    q: &mut [f64],
));

/// Eqs. (12)–(13): the total force on the first particle of every pair, (`tx`, `ty`) [N per m
/// of depth] ([`total`] of [`pair_force`]), zero for a listed pair beyond the support (which
/// contributes nothing).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn momentum_body<S: Terms, const UNIFORM: bool>(
    m: &FluidModel,
    terms: &S,
    x: &[f64],
    y: &[f64],
    s: SideFields,
    firsts: &[u32],
    partners: &[u32],
    length: f64,
    fluid_mass: f64,
    tx: &mut [f64],
    ty: &mut [f64],
) {
    let n = s.len();
    if n == 0 {
        return;
    }
    let (x, y, s) = (&x[..n], &y[..n], s.cut(n));
    let len = tx.len();
    let (firsts, partners, ty) = (&firsts[..len], &partners[..len], &mut ty[..len]);
    let one = |k: usize| {
        momentum_pair::<S, UNIFORM>(m, terms, x, y, s, (firsts, partners), length, fluid_mass, k)
    };
    for k in 0..len {
        (tx[k], ty[k]) = one(k);
    }
}

/// The force on a due to b of the k-th pair (a, b), zero beyond the support (see
/// [`momentum_body`]). With `UNIFORM` both are taken for fluid particles of mass
/// `fluid_mass` and Eq. (13) factor 1 (right for a fluid–fluid pair when
/// [`FluidModel::fluid_mass`] is set), so neither is read.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn momentum_pair<S: Terms, const UNIFORM: bool>(
    m: &FluidModel,
    terms: &S,
    x: &[f64],
    y: &[f64],
    s: SideFields,
    (firsts, partners): (&[u32], &[u32]),
    length: f64,
    fluid_mass: f64,
    k: usize,
) -> (f64, f64) {
    let n = x.len();
    let a = clamp(firsts[k], n);
    let b = clamp(partners[k] & INDEX, n);
    let dx = min_image(x[a] - x[b], length);
    let dy = y[a] - y[b];
    let r2 = dx * dx + dy * dy;
    let side = |i: usize| {
        if UNIFORM {
            s.fluid(i, fluid_mass)
        } else {
            s.get(i)
        }
    };
    let [fx, fy] = total(&pair_force(m, terms, &side(a), &side(b), dx, dy, r2));
    let inside = r2 < m.kernel.support().powi(2);
    (if inside { fx } else { 0.0 }, if inside { fy } else { 0.0 })
}

/// The force on the first particle of each of a band's fluid–fluid pairs into (`tx`, `ty`)
/// (resized to the number of pairs), with `isa`; see [`momentum_body`].
#[allow(clippy::too_many_arguments)]
pub(super) fn momentum<S: Terms>(
    isa: Isa,
    m: &FluidModel,
    terms: &S,
    x: &[f64],
    y: &[f64],
    s: SideFields,
    pairs: (&[u32], &[u32]),
    length: f64,
    tx: &mut Vec<f64>,
    ty: &mut Vec<f64>,
) {
    let (firsts, partners) = pairs;
    assert_eq!(firsts.len(), partners.len());
    tx.resize(firsts.len(), 0.0);
    ty.resize(firsts.len(), 0.0);
    // With one fluid mass, the values of the `SPECIAL` pairs come out wrong here (they are
    // taken for fluid–fluid pairs); the sums compute those pairs themselves and do not read
    // them (`MomentumSweep::band`).
    match m.fluid_mass {
        Some(mf) => {
            momentum_isa::<S, true>(isa, m, terms, x, y, s, firsts, partners, length, mf, tx, ty)
        }
        None => momentum_isa::<S, false>(
            isa, m, terms, x, y, s, firsts, partners, length, 0.0, tx, ty,
        ),
    }
}

for_isa!(fn momentum_isa<S: Terms, const UNIFORM: bool> = momentum_body(
    m: &FluidModel,
    terms: &S,
    x: &[f64],
    y: &[f64],
    s: SideFields,
    firsts: &[u32],
    partners: &[u32],
    length: f64,
    fluid_mass: f64,
    tx: &mut [f64],
    ty: &mut [f64],
));

/// dρ_a/dt from each of a band's mirror images (fluid particle b reflected in its wall) into
/// `out`: [`gain_of_a`] of the density scheme's pair values with the image's velocity
/// (u_x, −u_y), its fields by the terms' wall rules ([`DensityTerms::image`]) and its mass
/// and volume its fluid particle's. An image pair counts as a fluid pair.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn density_images_body<S: DensityTerms>(
    m: &FluidModel,
    terms: &S,
    walls: &MirrorWalls,
    f: Fields,
    firsts: &[u32],
    images: &[u32],
    length: f64,
    half_dt: f64,
    out: &mut [f64],
) {
    let n = f.x.len();
    if n == 0 {
        return;
    }
    let (x, y, vx, vy, mass) = (&f.x[..n], &f.y[..n], &f.vx[..n], &f.vy[..n], &f.mass[..n]);
    let (rho, inv_rho) = (&f.rho[..n], &f.inv_rho[..n]);
    let len = out.len();
    let (firsts, images) = (&firsts[..len], &images[..len]);
    for k in 0..len {
        let a = clamp(firsts[k], n);
        let e = images[k];
        let b = clamp(e & INDEX, n);
        let dx = min_image(x[a] - x[b], length);
        let dy = y[a] - image_y(wall_y(e, walls), y[b]);
        let p = DensityPair::new(&m.kernel, vx[a] - vx[b], vy[a] + vy[b], dx, dy, half_dt);
        let img = terms.image(&DensitySide { rho: rho[b] });
        let v = terms.values(&p, &DensitySide { rho: rho[a] }, &img, true);
        out[k] = gain_of_a(terms, &v, mass[b], inv_rho[b]);
    }
}

/// dρ/dt from the mirror images of a band ([`density_images_body`]) into `out` (resized to
/// their number), with `isa`.
#[allow(clippy::too_many_arguments)]
pub(super) fn density_images<S: DensityTerms>(
    isa: Isa,
    m: &FluidModel,
    terms: &S,
    walls: &MirrorWalls,
    f: Fields,
    images: (&[u32], &[u32]),
    length: f64,
    half_dt: f64,
    out: &mut Vec<f64>,
) {
    let (firsts, images) = images;
    assert_eq!(firsts.len(), images.len());
    out.resize(firsts.len(), 0.0);
    density_images_isa(
        isa, m, terms, walls, f, firsts, images, length, half_dt, out,
    )
}

for_isa!(fn density_images_isa<S: DensityTerms> = density_images_body(
    m: &FluidModel,
    terms: &S,
    walls: &MirrorWalls,
    f: Fields,
    firsts: &[u32],
    images: &[u32],
    length: f64,
    half_dt: f64,
    out: &mut [f64],
));

/// The force on a [N per m of depth] ([`total`] of [`pair_force`]) due to the mirror image
/// `e` (an image-list entry: index | [`crate::neighbors::pairs::IMAGE_TOP`]) of a fluid
/// particle, for the scalar and the batch loops alike.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(super) fn image_force<S: Terms>(
    m: &FluidModel,
    terms: &S,
    walls: &MirrorWalls,
    x: &[f64],
    y: &[f64],
    s: SideFields,
    a: usize,
    e: u32,
    length: f64,
) -> [f64; 2] {
    let n = s.len();
    let (x, y, s) = (&x[..n], &y[..n], s.cut(n));
    let a = a.min(n - 1);
    let b = clamp(e & INDEX, n);
    let wy = wall_y(e, walls);
    let dx = min_image(x[a] - x[b], length);
    let dy = y[a] - image_y(wy, y[b]);
    let img = s.image(terms, b, y[b], wy, walls);
    total(&pair_force(
        m,
        terms,
        &s.get(a),
        &img,
        dx,
        dy,
        dx * dx + dy * dy,
    ))
}

/// [`image_force`] of every image pair of a band.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn momentum_images_body<S: Terms>(
    m: &FluidModel,
    terms: &S,
    walls: &MirrorWalls,
    x: &[f64],
    y: &[f64],
    s: SideFields,
    (firsts, images): (&[u32], &[u32]),
    length: f64,
    tx: &mut [f64],
    ty: &mut [f64],
) {
    let n = s.len();
    if n == 0 {
        return;
    }
    let len = tx.len();
    let (firsts, images, ty) = (&firsts[..len], &images[..len], &mut ty[..len]);
    for k in 0..len {
        let [fx, fy] = image_force(
            m,
            terms,
            walls,
            x,
            y,
            s,
            firsts[k] as usize,
            images[k],
            length,
        );
        tx[k] = fx;
        ty[k] = fy;
    }
}

/// The image forces of a band into (`tx`, `ty`) (resized to their number), with `isa`.
#[allow(clippy::too_many_arguments)]
pub(super) fn momentum_images<S: Terms>(
    isa: Isa,
    m: &FluidModel,
    terms: &S,
    walls: &MirrorWalls,
    x: &[f64],
    y: &[f64],
    s: SideFields,
    images: (&[u32], &[u32]),
    length: f64,
    tx: &mut Vec<f64>,
    ty: &mut Vec<f64>,
) {
    assert_eq!(images.0.len(), images.1.len());
    tx.resize(images.0.len(), 0.0);
    ty.resize(images.0.len(), 0.0);
    momentum_images_isa::<S>(isa, m, terms, walls, x, y, s, images, length, tx, ty)
}

for_isa!(fn momentum_images_isa<S: Terms> = momentum_images_body(
    m: &FluidModel,
    terms: &S,
    walls: &MirrorWalls,
    x: &[f64],
    y: &[f64],
    s: SideFields,
    images: (&[u32], &[u32]),
    length: f64,
    tx: &mut [f64],
    ty: &mut [f64],
));
