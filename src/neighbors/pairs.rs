//! The half pair list: every interacting pair once, grouped in bands of cell rows so that
//! both particles of a pair can be updated in parallel without atomics (a Verlet list with a
//! skin, rebuilt when particles may have closed the skin; see [`Moved`]).
//!
//! Each pair (a, b) of real particles is listed once, with the partner b > a in the storage
//! order (sorted by cell, row-major); the pair loops of [`crate::fluid::rates`] evaluate it
//! once and add its two antisymmetric halves to a and b (Newton's third law holds pair by pair,
//! so momentum is conserved to rounding). Pairs are listed within `cutoff = support + skin` of
//! each other at build time; as long as no two particles can have approached each other by
//! more than the skin since then ([`Moved::within`]), every pair closer than the support is in
//! the list (the kernel is zero for the others).
//!
//! Bands are two cell rows (≥ cutoff) tall, so a partner b of a particle a of band k lies in
//! band k or k + 1. The loops run in two phases, even bands then odd bands, each band a task
//! that writes only into its own band and the next: the tasks of one phase touch disjoint
//! index ranges. Within a task the order is fixed, so the results do not depend on the
//! number of threads.
//!
//! Mirror images (walls at y = 0 and y = H, [`crate::boundary::walls`]) act on the particle
//! that sees them only; they are listed per particle in a second list with a flag for the wall.

use super::{min_image, CellGrid, Span};
use crate::boundary::mirror::{image_y, MirrorWalls};
use crate::particles::{Kind, Particles};
use rayon::prelude::*;

/// Image-list flag: the image is in the top wall (y = H); otherwise in the bottom wall (y = 0).
pub const IMAGE_TOP: u32 = 1 << 31;
/// Partner-list flag: the pair is not a fluid–fluid pair (a wall or fiber particle takes part;
/// its forces enter the wall-force and drag diagnostics).
pub const SPECIAL: u32 = 1 << 31;
/// Mask of the particle index in an entry.
pub const INDEX: u32 = !(1 << 31);

/// The pairs whose first particle lies in one band of the storage order.
#[derive(Debug, Default, Clone)]
pub struct Band {
    /// The band's particles: indices `start..end`.
    pub start: usize,
    pub end: usize,
    /// Where the band's partners end: the end of the next band (writes stay below it).
    pub reach: usize,
    offsets: Vec<u32>,
    partners: Vec<u32>,
    /// The first particle of each entry of `partners` (the flat form of `offsets`, so that a
    /// band's pairs can be evaluated in one long loop: [`crate::fluid::batch`]).
    firsts: Vec<u32>,
    image_offsets: Vec<u32>,
    images: Vec<u32>,
    /// The particle that sees each entry of `images` (as `firsts` for `partners`).
    image_firsts: Vec<u32>,
}

impl Band {
    /// The partners b > a of particle `a` (entries: index | [`SPECIAL`]).
    #[inline(always)]
    pub fn partners(&self, a: usize) -> &[u32] {
        &self.partners[self.pair_range(a)]
    }

    /// Where the partners of particle `a` lie among the band's pairs (indices into
    /// [`Band::pairs`]).
    #[inline(always)]
    pub fn pair_range(&self, a: usize) -> std::ops::Range<usize> {
        let k = a - self.start;
        self.offsets[k] as usize..self.offsets[k + 1] as usize
    }

    /// Where the images particle `a` sees lie among the band's images (indices into
    /// [`Band::image_pairs`]).
    #[inline(always)]
    pub fn image_range(&self, a: usize) -> std::ops::Range<usize> {
        let k = a - self.start;
        self.image_offsets[k] as usize..self.image_offsets[k + 1] as usize
    }

    /// All of the band's images, flat: the particles that see them and the image entries
    /// (index of the imaged particle | [`IMAGE_TOP`]), in the order of [`Band::images`].
    #[inline(always)]
    pub fn image_pairs(&self) -> (&[u32], &[u32]) {
        (&self.image_firsts, &self.images)
    }

    /// All of the band's pairs, flat: the first particles and the partner entries (index |
    /// [`SPECIAL`]), in the order of the particles' [`Band::partners`].
    #[inline(always)]
    pub fn pairs(&self) -> (&[u32], &[u32]) {
        (&self.firsts, &self.partners)
    }

    /// The mirror images particle `a` sees (entries: index of the imaged particle |
    /// [`IMAGE_TOP`]).
    #[inline(always)]
    pub fn images(&self, a: usize) -> &[u32] {
        &self.images[self.image_range(a)]
    }
}

/// A band's window into a per-particle array: indices from the band's start up to its reach.
pub struct Window<'a, T> {
    base: usize,
    data: &'a mut [T],
}

impl<T> Window<'_, T> {
    /// The element of partner `e` (an entry of [`Band::pairs`], flags allowed) of this
    /// window's band, without a bounds check.
    ///
    /// # Safety
    /// `e` must be a partner entry of the band this window was handed out with: the build
    /// checks that every partner lies in [start, reach) of its band, the window's range.
    #[inline(always)]
    pub unsafe fn partner_unchecked(&mut self, e: u32) -> &mut T {
        let i = (e & INDEX) as usize;
        debug_assert!(i >= self.base && i - self.base < self.data.len());
        // SAFETY: by the caller's contract, base ≤ i < base + len.
        unsafe { self.data.get_unchecked_mut(i - self.base) }
    }
}

impl<T> std::ops::Index<usize> for Window<'_, T> {
    type Output = T;
    #[inline(always)]
    fn index(&self, i: usize) -> &T {
        &self.data[i - self.base]
    }
}

impl<T> std::ops::IndexMut<usize> for Window<'_, T> {
    #[inline(always)]
    fn index_mut(&mut self, i: usize) -> &mut T {
        &mut self.data[i - self.base]
    }
}

#[derive(Clone, Copy)]
struct SharedMut<T>(*mut T);
// SAFETY: used only to hand out disjoint sub-slices to the tasks of one phase (see `sweep`).
unsafe impl<T: Send> Send for SharedMut<T> {}
unsafe impl<T: Send> Sync for SharedMut<T> {}

/// The displacement [m] from (x0, y0) to (x, y), x by minimum image over `length` [m].
#[inline(always)]
pub fn displacement(x: f64, y: f64, x0: f64, y0: f64, length: f64) -> (f64, f64) {
    (min_image(x - x0, length), y - y0)
}

/// How far the particles have moved since the list was built, by kind: enough to bound how much
/// closer any two of them can have come.
///
/// Two particles with displacements Δa and Δb are at most |Δa − Δb| closer than at the build.
/// For fluid pairs, |Δa − Δb| ≤ |Δa − s| + |Δb − s| for any common shift s: the bulk flow
/// carries whole neighbourhoods along without changing their pair distances, so with s along x
/// (the channel's flow; a mirror image of b then moves by the mirrored Δb, and
/// |mirror(Δb) − s| = |Δb − s|) the fluid bound is 2 max |Δ − s|. Wall particles do not move, so
/// a fluid–wall pair closes by at most |Δa|, a fluid–fiber pair by |Δa| + |Δf|. The list stays
/// valid while every such bound is below the skin; with s = 0 this is the usual "no particle
/// moved more than half the skin", but the shift and the static walls make it two to three
/// times less strict in a channel flow.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Moved {
    /// max over fluid particles of |Δ − (shift, 0)|² [m²].
    pub fluid_shifted2: f64,
    /// max over fluid particles of |Δ|² [m²].
    pub fluid2: f64,
    /// max over the other moving (fiber) particles of |Δ|² [m²].
    pub other2: f64,
    /// The smallest and largest Δx of the fluid particles [m]: the next shift is their midpoint.
    pub dx_min: f64,
    pub dx_max: f64,
}

impl Moved {
    /// Nothing moved (the identity of [`Moved::join`]).
    pub const NONE: Moved = Moved {
        fluid_shifted2: 0.0,
        fluid2: 0.0,
        other2: 0.0,
        dx_min: f64::INFINITY,
        dx_max: f64::NEG_INFINITY,
    };

    /// Adds a fluid particle displaced by (dx, dy) [m], with the list's current `shift` [m].
    /// A NaN displacement (a diverging particle) is skipped: the step's guards report it.
    #[inline(always)]
    pub fn add_fluid(&mut self, dx: f64, dy: f64, shift: f64) {
        let sx = dx - shift;
        self.fluid_shifted2 = self.fluid_shifted2.max(sx * sx + dy * dy);
        self.fluid2 = self.fluid2.max(dx * dx + dy * dy);
        self.dx_min = self.dx_min.min(dx);
        self.dx_max = self.dx_max.max(dx);
    }

    /// Adds a moving non-fluid (fiber) particle displaced by (dx, dy) [m].
    #[inline(always)]
    pub fn add_other(&mut self, dx: f64, dy: f64) {
        self.other2 = self.other2.max(dx * dx + dy * dy);
    }

    /// A single fluid particle (see [`Moved::add_fluid`]).
    pub fn fluid(dx: f64, dy: f64, shift: f64) -> Moved {
        let mut m = Moved::NONE;
        m.add_fluid(dx, dy, shift);
        m
    }

    /// A single moving non-fluid particle (see [`Moved::add_other`]).
    pub fn other(dx: f64, dy: f64) -> Moved {
        let mut m = Moved::NONE;
        m.add_other(dx, dy);
        m
    }

    /// Both sets of particles. Only max and min: the result does not depend on the order.
    #[inline(always)]
    pub fn join(self, b: Moved) -> Moved {
        Moved {
            fluid_shifted2: self.fluid_shifted2.max(b.fluid_shifted2),
            fluid2: self.fluid2.max(b.fluid2),
            other2: self.other2.max(b.other2),
            dx_min: self.dx_min.min(b.dx_min),
            dx_max: self.dx_max.max(b.dx_max),
        }
    }

    /// True while no unlisted pair can have come closer than the support: every bound of the
    /// type documentation below `skin` [m].
    pub fn within(&self, skin: f64) -> bool {
        let (fs, f, o) = (
            self.fluid_shifted2.sqrt(),
            self.fluid2.sqrt(),
            self.other2.sqrt(),
        );
        2.0 * fs < skin && f + o < skin && 2.0 * o < skin
    }
}

/// The half pair list (see the module documentation).
#[derive(Debug, Clone)]
pub struct PairBands {
    /// support + skin [m].
    cutoff: f64,
    /// cutoff − support [m].
    skin: f64,
    /// The common x-displacement [m] the fluid's displacements are measured from ([`Moved`]):
    /// zero at a build, then the midpoint of the fluid's x-displacements at the last check.
    shift: f64,
    bands: Vec<Band>,
    /// Positions at the last build, in the storage order of that build [m].
    x0: Vec<f64>,
    y0: Vec<f64>,
    /// 1/m per particle [1/kg per 1/m of depth], refreshed at every build.
    pub inv_mass: Vec<f64>,
    builds: u64,
}

impl PairBands {
    /// An empty list for kernel support `support` [m] and skin `skin` [m].
    pub fn new(support: f64, skin: f64) -> Self {
        assert!(support > 0.0 && skin >= 0.0);
        Self {
            cutoff: support + skin,
            skin,
            shift: 0.0,
            bands: Vec::new(),
            x0: Vec::new(),
            y0: Vec::new(),
            inv_mass: Vec::new(),
            builds: 0,
        }
    }

    /// The list radius support + skin [m]: the grid must be built for it.
    pub fn cutoff(&self) -> f64 {
        self.cutoff
    }

    /// Number of builds so far (a diagnostic).
    pub fn builds(&self) -> u64 {
        self.builds
    }

    /// Number of bands.
    pub fn len(&self) -> usize {
        self.bands.len()
    }

    /// True before the first build.
    pub fn is_empty(&self) -> bool {
        self.bands.is_empty()
    }

    /// Pairs listed (real partners and images) [-]; for diagnostics.
    pub fn total(&self) -> usize {
        self.bands
            .iter()
            .map(|b| b.partners.len() + b.images.len())
            .sum()
    }

    /// The positions at the last build (storage order) [m], for checkpoints.
    pub fn origin(&self) -> (&[f64], &[f64]) {
        (&self.x0, &self.y0)
    }

    /// The common x-displacement [m] the fluid's displacements are measured from ([`Moved`]).
    pub fn shift(&self) -> f64 {
        self.shift
    }

    /// Sets the shift (restoring a checkpoint).
    pub fn set_shift(&mut self, shift: f64) {
        self.shift = shift;
    }

    /// Whether the list still holds every pair within the support after the particles moved
    /// by `moved` since the build (measured with [`PairBands::shift`]); if so, the shift for
    /// the next check becomes the midpoint of the fluid's x-displacements.
    pub fn still_valid(&mut self, moved: &Moved) -> bool {
        if !moved.within(self.skin) {
            return false;
        }
        if moved.dx_min <= moved.dx_max {
            self.shift = 0.5 * (moved.dx_min + moved.dx_max);
        }
        true
    }

    /// Lists the pairs of particles `p` at positions (`x`, `y`) (the positions the grid was
    /// sorted on, in the same storage order), with the mirror images of fluid particles in
    /// `walls` for every non-wall particle near them. Wall–wall pairs are not listed.
    pub fn build(
        &mut self,
        grid: &CellGrid,
        p: &Particles,
        x: &[f64],
        y: &[f64],
        walls: Option<MirrorWalls>,
    ) {
        let n = p.len();
        let (_, rows) = grid.dims();
        let nb = rows.div_ceil(2);
        self.bands.resize_with(nb, Band::default);
        for (k, band) in self.bands.iter_mut().enumerate() {
            band.start = grid.row_start(2 * k);
            band.end = grid.row_start(2 * k + 2);
            band.reach = grid.row_start(2 * k + 4);
        }
        debug_assert_eq!(self.bands.last().map_or(0, |b| b.end), n);
        let cutoff = self.cutoff;
        let kind = &p.kind;
        let support2 = grid.support2();
        self.bands.par_iter_mut().for_each(|band| {
            let mut spans = [Span::default(); 18];
            band.offsets.clear();
            band.partners.clear();
            band.firsts.clear();
            band.image_offsets.clear();
            band.images.clear();
            band.image_firsts.clear();
            // Entries listed so far; `partners` may run ahead of it with candidates not kept.
            let mut len = 0;
            for a in band.start..band.end {
                band.offsets.push(len as u32);
                band.image_offsets.push(band.images.len() as u32);
                let wall_a = kind[a] == Kind::Wall;
                let fluid_a = kind[a] == Kind::Fluid;
                // The later neighbors of a (as `CellGrid::for_each_later_neighbor`, in its
                // order), written branch-free: every candidate is stored and the length
                // advances only for those kept (about one in four, unpredictably).
                let ns = grid.later_spans(a, &mut spans);
                let candidates: usize =
                    spans[..ns].iter().map(|s| (s.end - s.start) as usize).sum();
                if band.partners.len() < len + candidates {
                    band.partners.resize(len + candidates, 0);
                }
                let slots = &mut band.partners[..];
                let (xa, ya) = (x[a], y[a]);
                for s in &spans[..ns] {
                    let (start, end) = (s.start as usize, s.end as usize);
                    for (b, (&xb, &yb)) in
                        (start..end).zip(x[start..end].iter().zip(&y[start..end]))
                    {
                        let dx = xa - (xb + s.shift);
                        let dy = ya - yb;
                        let r2 = dx * dx + dy * dy;
                        let kb = kind[b];
                        let keep = (r2 < support2) & (r2 > 0.0) & !(wall_a & (kb == Kind::Wall));
                        let special = !(fluid_a & (kb == Kind::Fluid));
                        slots[len] = b as u32 | if special { SPECIAL } else { 0 };
                        len += keep as usize;
                    }
                }
                band.firsts.resize(len, a as u32);
                let Some(w) = walls else { continue };
                if wall_a {
                    continue;
                }
                let (xa, ya) = (x[a], y[a]);
                for (near, wall_y, flag) in [
                    (ya < cutoff, 0.0, 0),
                    (ya > w.height - cutoff, w.height, IMAGE_TOP),
                ] {
                    if !near {
                        continue;
                    }
                    let images = &mut band.images;
                    grid.for_each_near(xa, image_y(wall_y, ya), x, y, |b, _, _, _| {
                        if kind[b] == Kind::Fluid {
                            images.push(b as u32 | flag);
                        }
                    });
                }
                band.image_firsts.resize(band.images.len(), a as u32);
            }
            band.partners.truncate(len);
            band.offsets.push(len as u32);
            band.image_offsets.push(band.images.len() as u32);
            // A partner beyond the next band would break the disjointness of `sweep`, and
            // `Window::partner_unchecked` relies on every partner lying in its band's window.
            assert!(
                band.partners
                    .iter()
                    .zip(&band.firsts)
                    .all(|(&e, &a)| ((e & INDEX) as usize) < band.reach && (e & INDEX) > a),
                "pair list: a partner lies outside its band's window (bands are too thin)"
            );
        });
        self.x0.clear();
        self.x0.extend_from_slice(x);
        self.y0.clear();
        self.y0.extend_from_slice(y);
        self.inv_mass.clear();
        self.inv_mass.extend(p.mass.iter().map(|m| 1.0 / m));
        self.shift = 0.0;
        self.builds += 1;
    }

    /// The pairs closer than `support` [m] at positions (`x`, `y`) that the list lacks: real
    /// pairs (but wall–wall) and, with `walls`, a non-wall particle with the mirror image of a
    /// fluid particle. Brute force over all pairs (O(N²)): a check for tests.
    #[doc(hidden)]
    pub fn missing_pairs(
        &self,
        p: &Particles,
        x: &[f64],
        y: &[f64],
        support: f64,
        length: f64,
        walls: Option<MirrorWalls>,
    ) -> Vec<(usize, usize)> {
        use std::collections::HashSet;
        let mut real = HashSet::new();
        let mut images = HashSet::new();
        for band in &self.bands {
            for a in band.start..band.end {
                for &e in band.partners(a) {
                    real.insert((a, (e & INDEX) as usize));
                }
                for &e in band.images(a) {
                    images.insert((a, e));
                }
            }
        }
        let s2 = support * support;
        let mut missing = Vec::new();
        for a in 0..p.len() {
            for b in a + 1..p.len() {
                if p.kind[a] == Kind::Wall && p.kind[b] == Kind::Wall {
                    continue;
                }
                let (dx, dy) = (min_image(x[a] - x[b], length), y[a] - y[b]);
                if dx * dx + dy * dy < s2 && !real.contains(&(a, b)) {
                    missing.push((a, b));
                }
            }
            let Some(w) = walls else { continue };
            if p.kind[a] == Kind::Wall {
                continue;
            }
            for b in 0..p.len() {
                if p.kind[b] != Kind::Fluid {
                    continue;
                }
                for (wall_y, flag) in [(0.0, 0), (w.height, IMAGE_TOP)] {
                    let dx = min_image(x[a] - x[b], length);
                    let dy = y[a] - image_y(wall_y, y[b]);
                    if dx * dx + dy * dy < s2 && !images.contains(&(a, b as u32 | flag)) {
                        missing.push((a, b));
                    }
                }
            }
        }
        missing
    }

    /// Runs `f(band, window)` for every band, in two phases (even bands, then odd bands) with
    /// the bands of a phase in parallel; `window` gives access to `out` from the band's start
    /// to its reach. `f`'s result for band k goes to `results[k]`.
    pub fn sweep<T: Send, R: Send>(
        &self,
        out: &mut [T],
        results: &mut [R],
        f: impl Fn(&Band, &mut Window<T>) -> R + Sync,
    ) {
        self.sweep_from(out, results, |_, _| {}, f);
    }

    /// [`PairBands::sweep`], with `init(i, &mut out[i])` run on every element first: by the
    /// phase-0 task whose window holds it, before that task's `f` (the windows of the even
    /// bands cover all particles, and nothing else writes there before), so the start values
    /// cost no pass of their own.
    pub fn sweep_from<T: Send, R: Send>(
        &self,
        out: &mut [T],
        results: &mut [R],
        init: impl Fn(usize, &mut T) + Sync,
        f: impl Fn(&Band, &mut Window<T>) -> R + Sync,
    ) {
        let nb = self.bands.len();
        assert!(results.len() >= nb);
        assert!(self.bands.last().map_or(0, |b| b.end) <= out.len());
        let data = SharedMut(out.as_mut_ptr());
        let res = SharedMut(results.as_mut_ptr());
        for phase in 0..2 {
            (phase..nb).into_par_iter().step_by(2).for_each(|k| {
                let band = &self.bands[k];
                let (data, res) = (&data, &res);
                // SAFETY: band k's window is [start_k, reach_k) = [start_k, end_{k+1}); in one
                // phase k steps by 2, so the windows are disjoint (end_{k+1} = start_{k+2}),
                // and each result slot is written by one task. Both lie inside the slices
                // (checked above), which outlive the phase.
                let slice = unsafe {
                    std::slice::from_raw_parts_mut(data.0.add(band.start), band.reach - band.start)
                };
                if phase == 0 {
                    for (k, v) in slice.iter_mut().enumerate() {
                        init(band.start + k, v);
                    }
                }
                let mut window = Window {
                    base: band.start,
                    data: slice,
                };
                let r = f(band, &mut window);
                unsafe { *res.0.add(k) = r };
            });
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::neighbors::brute_force_neighbors;
    use proptest::prelude::*;

    fn cloud(pts: &[(f64, f64)]) -> Particles {
        let mut p = Particles::default();
        for &(x, y) in pts {
            p.push(Kind::Fluid, x, y, 1.0, 1000.0, 1.0);
        }
        p
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(48))]
        /// Every pair within the cutoff is listed exactly once, with the larger index as
        /// partner, and writes stay inside the band's window.
        #[test]
        fn half_list_has_every_pair_once(
            pts in prop::collection::vec((0.0f64..0.04, 0.0f64..0.02), 1..300),
            skin in 0.0f64..0.002,
        ) {
            let (length, support) = (0.04, 0.004);
            let mut pairs = PairBands::new(support, skin);
            let mut grid = CellGrid::new(length, 0.0, 0.02, pairs.cutoff(), 2);
            let xs: Vec<f64> = pts.iter().map(|q| q.0).collect();
            let ys: Vec<f64> = pts.iter().map(|q| q.1).collect();
            let perm = grid.sort(&xs, &ys).unwrap().to_vec();
            let p0 = cloud(&pts);
            let mut p = cloud(&pts);
            for (i, &old) in perm.iter().enumerate() {
                p.x[i] = p0.x[old as usize];
                p.y[i] = p0.y[old as usize];
            }
            pairs.build(&grid, &p, &p.x, &p.y, None);
            let reference = brute_force_neighbors(&p.x, &p.y, length, pairs.cutoff());
            let mut listed = vec![Vec::new(); p.len()];
            for band in &pairs.bands {
                for a in band.start..band.end {
                    for &e in band.partners(a) {
                        let b = (e & INDEX) as usize;
                        prop_assert!(b > a && b < band.reach);
                        listed[a].push(b);
                        listed[b].push(a);
                    }
                }
            }
            for (a, l) in listed.iter_mut().enumerate() {
                l.sort_unstable();
                prop_assert_eq!(&*l, &reference[a]);
            }
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(256))]
        /// While `Moved::within` holds, no pair that was beyond the cutoff at the build (real
        /// pairs of any kinds but wall–wall, and fluid particles with the mirror images of fluid
        /// particles in y = 0) has come inside the support: the list is complete.
        #[test]
        fn moved_within_skin_keeps_the_list_complete(
            pts in prop::collection::vec(
                (0.0f64..0.012, 0.0f64..0.006, 0u8..3, -1.0f64..1.0, -1.0f64..1.0), 2..80),
            bulk in -0.0012f64..0.0012,
            spread in 0.0f64..0.001,
            offset in -0.0004f64..0.0004,
        ) {
            let (support, skin) = (0.004, 0.001);
            let shift = bulk + offset;
            let kind = |k: u8| match k { 0 => Kind::Fluid, 1 => Kind::Wall, _ => Kind::Fiber };
            // Fluid moves with the bulk plus a spread, fibers by the spread, walls not at all.
            let disp: Vec<(f64, f64)> = pts
                .iter()
                .map(|&(_, _, k, ex, ey)| match kind(k) {
                    Kind::Fluid => (bulk + spread * ex, spread * ey),
                    Kind::Wall => (0.0, 0.0),
                    Kind::Fiber => (spread * ex, spread * ey),
                })
                .collect();
            let moved_by = |disp: &[(f64, f64)], shift: f64| {
                pts.iter().zip(disp).fold(Moved::NONE, |m, (q, &(dx, dy))| {
                    m.join(match kind(q.2) {
                        Kind::Fluid => Moved::fluid(dx, dy, shift),
                        Kind::Wall => Moved::NONE,
                        Kind::Fiber => Moved::other(dx, dy),
                    })
                })
            };
            // Scale the motion to the largest that `within` accepts (found by bisection on
            // `within` itself): the hardest case for the claim.
            let scaled = |k: f64| -> Vec<(f64, f64)> {
                disp.iter().map(|d| (d.0 * k, d.1 * k)).collect()
            };
            let (mut lo, mut hi) = (0.0, 1e3);
            for _ in 0..80 {
                let mid = 0.5 * (lo + hi);
                if moved_by(&scaled(mid), shift * mid).within(skin) {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            prop_assume!(lo < 1e3);
            let disp = scaled(lo);
            let dist = |a: (f64, f64), b: (f64, f64)| (a.0 - b.0).hypot(a.1 - b.1);
            for (i, a) in pts.iter().enumerate() {
                for (j, b) in pts.iter().enumerate() {
                    let (ka, kb) = (kind(a.2), kind(b.2));
                    let (a0, b0) = ((a.0, a.1), (b.0, b.1));
                    let a1 = (a.0 + disp[i].0, a.1 + disp[i].1);
                    let b1 = (b.0 + disp[j].0, b.1 + disp[j].1);
                    if i != j && !(ka == Kind::Wall && kb == Kind::Wall) {
                        prop_assert!(dist(a0, b0) <= support + skin || dist(a1, b1) > support);
                    }
                    if ka != Kind::Wall && kb == Kind::Fluid {
                        let (m0, m1) = ((b0.0, -b0.1), (b1.0, -b1.1));
                        prop_assert!(dist(a0, m0) <= support + skin || dist(a1, m1) > support);
                    }
                }
            }
        }
    }

    #[test]
    fn moved_shift_and_walls_loosen_the_criterion() {
        let skin = 1.0;
        // A uniform drift of 0.9 skins: fluid pairs keep their distances, but a fluid–wall
        // pair may have closed by 0.9: still valid.
        let bulk = Moved::fluid(0.9, 0.0, 0.9).join(Moved::fluid(0.9, 0.0, 0.9));
        assert!(bulk.within(skin));
        // Two fluid particles 0.6 skins each either side of the shift may have closed by 1.2.
        assert!(!Moved::fluid(0.6, 0.0, 0.0)
            .join(Moved::fluid(-0.6, 0.0, 0.0))
            .within(skin));
        // Without the shift the fluid bound is 1.8 skins: stale.
        assert!(!Moved::fluid(0.9, 0.0, 0.0).within(skin));
        // Past a whole skin a fluid particle may have reached a wall particle.
        assert!(!Moved::fluid(1.01, 0.0, 1.01).within(skin));
        // A fiber particle moving 0.3 towards fluid moving 0.8.
        assert!(!Moved::fluid(0.8, 0.0, 0.8)
            .join(Moved::other(-0.3, 0.0))
            .within(skin));
        // The next shift is the midpoint of the fluid's x-displacements.
        let mut pairs = PairBands::new(4.0, skin);
        let m = Moved::fluid(0.2, 0.0, 0.0).join(Moved::fluid(0.4, 0.0, 0.0));
        assert!(pairs.still_valid(&m));
        assert!((pairs.shift() - 0.3).abs() < 1e-15);
    }

    #[test]
    fn sweep_windows_are_disjoint_and_cover_all() {
        let pts: Vec<(f64, f64)> = (0..2000)
            .map(|i| ((i % 40) as f64 * 1e-3 + 5e-4, (i / 40) as f64 * 1e-3 + 5e-4))
            .collect();
        let p = cloud(&pts);
        let mut pairs = PairBands::new(2e-3, 2e-4);
        let mut grid = CellGrid::new(0.04, 0.0, 0.05, pairs.cutoff(), 2);
        grid.sort(&p.x, &p.y).unwrap();
        pairs.build(&grid, &p, &p.x, &p.y, None);
        // Each particle counts its pairs from both sides: the sum is twice the pair count.
        let mut count = vec![0u32; p.len()];
        let mut per_band = vec![0usize; pairs.len()];
        pairs.sweep(&mut count, &mut per_band, |band, w| {
            let mut n = 0;
            for a in band.start..band.end {
                for &e in band.partners(a) {
                    w[a] += 1;
                    w[(e & INDEX) as usize] += 1;
                    n += 1;
                }
            }
            n
        });
        let total: usize = per_band.iter().sum();
        assert_eq!(total, pairs.total());
        assert_eq!(count.iter().map(|&c| c as usize).sum::<usize>(), 2 * total);
        // An interior lattice particle has 12 lattice neighbours within 2.2 spacings (√5 > 2.2).
        assert_eq!(count[20 * 40 + 20], 12);
    }
}
