//! The half pair list: every interacting pair once, grouped in bands of cell rows so that
//! both particles of a pair can be updated in parallel without atomics (a Verlet list with a
//! skin, rebuilt when a particle has moved half the skin).
//!
//! Each pair (a, b) of real particles is listed once, with the partner b > a in the storage
//! order (sorted by cell, row-major); the pair loops of [`crate::fluid::rates`] evaluate it
//! once and add its two antisymmetric halves to a and b (Newton's third law holds pair by pair,
//! so momentum is conserved to rounding). Pairs are listed within `cutoff = support + skin` of
//! each other at build time; since no particle has moved more than skin/2 since then, every
//! pair closer than the support is in the list (the kernel is zero for the others).
//!
//! Bands are two cell rows (≥ cutoff) tall, so a partner b of a particle a of band k lies in
//! band k or k + 1. The loops run in two phases, even bands then odd bands, each band a task
//! that writes only into its own band and the next: the tasks of one phase touch disjoint
//! index ranges. Within a task the order is fixed, so the results do not depend on the
//! number of threads.
//!
//! Mirror images (walls at y = 0 and y = H, [`crate::boundary::walls`]) act on the particle
//! that sees them only; they are listed per particle in a second list with a flag for the wall.

use super::{min_image, CellGrid};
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
    image_offsets: Vec<u32>,
    images: Vec<u32>,
}

impl Band {
    /// The partners b > a of particle `a` (entries: index | [`SPECIAL`]).
    #[inline(always)]
    pub fn partners(&self, a: usize) -> &[u32] {
        let k = a - self.start;
        &self.partners[self.offsets[k] as usize..self.offsets[k + 1] as usize]
    }

    /// The mirror images particle `a` sees (entries: index of the imaged particle |
    /// [`IMAGE_TOP`]).
    #[inline(always)]
    pub fn images(&self, a: usize) -> &[u32] {
        let k = a - self.start;
        &self.images[self.image_offsets[k] as usize..self.image_offsets[k + 1] as usize]
    }
}

/// A band's window into a per-particle array: indices from the band's start up to its reach.
pub struct Window<'a, T> {
    base: usize,
    data: &'a mut [T],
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

/// The squared distance [m²] from (x0, y0) to (x, y), x by minimum image over `length` [m].
#[inline(always)]
pub fn displacement2(x: f64, y: f64, x0: f64, y0: f64, length: f64) -> f64 {
    let dx = min_image(x - x0, length);
    let dy = y - y0;
    dx * dx + dy * dy
}

/// Mirror walls for the image list: the channel height [m].
#[derive(Debug, Clone, Copy)]
pub struct ImageWalls {
    pub height: f64,
}

/// The half pair list (see the module documentation).
#[derive(Debug, Clone)]
pub struct PairBands {
    /// support + skin [m].
    cutoff: f64,
    /// Rebuild when a particle has moved this far [m] (half the skin).
    trigger: f64,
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
            trigger: 0.5 * skin,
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

    /// The squared distance [m²] a particle may move from where it was at the last build
    /// before the list must be rebuilt.
    pub fn trigger2(&self) -> f64 {
        self.trigger * self.trigger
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
        walls: Option<ImageWalls>,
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
        self.bands.par_iter_mut().for_each(|band| {
            band.offsets.clear();
            band.partners.clear();
            band.image_offsets.clear();
            band.images.clear();
            for a in band.start..band.end {
                band.offsets.push(band.partners.len() as u32);
                band.image_offsets.push(band.images.len() as u32);
                let wall_a = kind[a] == Kind::Wall;
                let fluid_a = kind[a] == Kind::Fluid;
                let partners = &mut band.partners;
                grid.for_each_later_neighbor(a, x, y, |b, _, _, _| {
                    if wall_a && kind[b] == Kind::Wall {
                        return;
                    }
                    let special = !(fluid_a && kind[b] == Kind::Fluid);
                    partners.push(b as u32 | if special { SPECIAL } else { 0 });
                });
                debug_assert!(partners
                    .iter()
                    .all(|&e| ((e & INDEX) as usize) < band.reach));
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
                    grid.for_each_near(xa, 2.0 * wall_y - ya, x, y, |b, _, _, _| {
                        if kind[b] == Kind::Fluid {
                            images.push(b as u32 | flag);
                        }
                    });
                }
            }
            band.offsets.push(band.partners.len() as u32);
            band.image_offsets.push(band.images.len() as u32);
        });
        // A partner beyond the next band would break the disjointness of `sweep`.
        for band in &self.bands {
            assert!(
                band.partners
                    .iter()
                    .all(|&e| ((e & INDEX) as usize) < band.reach),
                "pair list: a partner lies beyond the next band (bands are too thin)"
            );
        }
        self.x0.clear();
        self.x0.extend_from_slice(x);
        self.y0.clear();
        self.y0.extend_from_slice(y);
        self.inv_mass.clear();
        self.inv_mass.extend(p.mass.iter().map(|m| 1.0 / m));
        self.builds += 1;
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
