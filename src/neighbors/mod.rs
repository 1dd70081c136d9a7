//! Neighbor search: a cell-linked list built by counting sort, periodic in x.
//!
//! Cells are `support / reach` wide (at least), so the neighbors of a particle lie in the
//! `(2·reach + 1)²` cells around its own. The particle storage is reordered by cell (row-major:
//! y-row, then x-column) every time the grid is rebuilt, so that the candidates of one row of
//! cells form one contiguous index range (two at the periodic seam). Each pair is found from
//! both sides (gather): every particle sums over its own neighbors in a fixed order, which needs
//! no atomics and gives results independent of the thread count.
//!
//! The grid serves queries; the pair loops of the fluid run over the half pair list of
//! [`pairs`], built from the grid every few steps (a Verlet list with a skin).
//!
//! Periodicity (docs/method.md §2.5): x is wrapped into [0, L_x); a candidate found through the seam
//! gets its x shifted by ±L_x, which is the minimum image since L_x ≥ 2·support is enforced.

pub mod pairs;

/// A candidate range of particle indices whose x must be shifted by `shift` [m].
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Span {
    pub(crate) start: u32,
    pub(crate) end: u32,
    pub(crate) shift: f64,
}

/// Error from [`CellGrid::sort`]: a particle outside the searchable band in y.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OutsideGrid {
    /// Index of the particle (in the current storage order).
    pub index: usize,
    /// Its y [m].
    pub y: f64,
}

/// Cell-linked list over a periodic-in-x strip `[0, L_x) × [y_min, y_max)`.
#[derive(Debug, Clone)]
pub struct CellGrid {
    length: f64,
    y_min: f64,
    ncx: usize,
    ncy: usize,
    inv_cw: f64,
    inv_ch: f64,
    reach: usize,
    support2: f64,
    cell_start: Vec<u32>,
    cell_of: Vec<u32>,
    cell_tmp: Vec<u32>,
    next: Vec<u32>,
    perm: Vec<u32>,
}

impl CellGrid {
    /// A grid for interaction radius `support` [m] on a strip of period `length` [m] in x and
    /// `[y_min, y_max)` in y, with cells at least `support / reach` wide.
    ///
    /// Panics if the period is shorter than `2·support` or fits fewer than `2·reach + 1` cells
    /// (case validation rejects such cases first, naming the key).
    pub fn new(length: f64, y_min: f64, y_max: f64, support: f64, reach: usize) -> Self {
        assert!(reach >= 1);
        let min_cell = support / reach as f64;
        let ncx = (length / min_cell).floor() as usize;
        assert!(
            ncx > 2 * reach && length >= 2.0 * support,
            "period {length} m too short for support {support} m"
        );
        let ncy = (((y_max - y_min) / min_cell).ceil() as usize).max(1);
        Self {
            length,
            y_min,
            ncx,
            ncy,
            inv_cw: ncx as f64 / length,
            inv_ch: 1.0 / min_cell,
            reach,
            support2: support * support,
            cell_start: vec![0; ncx * ncy + 1],
            cell_of: Vec::new(),
            cell_tmp: Vec::new(),
            next: Vec::new(),
            perm: Vec::new(),
        }
    }

    /// Number of cells in x and y.
    pub fn dims(&self) -> (usize, usize) {
        (self.ncx, self.ncy)
    }

    /// The square of the interaction radius [m²].
    pub fn support2(&self) -> f64 {
        self.support2
    }

    /// The first particle index (in the sorted order of the last [`CellGrid::sort`]) of cell
    /// row `row` (`row` = number of rows gives the end of the last row).
    pub fn row_start(&self, row: usize) -> usize {
        self.cell_start[row.min(self.ncy) * self.ncx] as usize
    }

    #[inline]
    fn cell_index(&self, x: f64, y: f64) -> Option<u32> {
        let cx = ((x * self.inv_cw) as usize).min(self.ncx - 1);
        let fy = (y - self.y_min) * self.inv_ch;
        if !(fy >= 0.0 && fy < self.ncy as f64) {
            return None;
        }
        Some((fy as usize * self.ncx + cx) as u32)
    }

    /// Bins particles (x already wrapped into [0, L_x)) by a stable counting sort and returns
    /// the permutation that sorts them by cell: new index i takes old index `perm[i]`. The grid
    /// then refers to the sorted order; the caller must apply the permutation to its arrays.
    pub fn sort(&mut self, x: &[f64], y: &[f64]) -> Result<&[u32], OutsideGrid> {
        use rayon::prelude::*;
        let n = x.len();
        let mut tmp = std::mem::take(&mut self.cell_tmp);
        tmp.resize(n, 0);
        let this = &*self;
        let bad = tmp
            .par_iter_mut()
            .enumerate()
            .with_min_len(4096)
            .filter_map(|(i, c)| match this.cell_index(x[i], y[i]) {
                Some(ci) => {
                    *c = ci;
                    None
                }
                None => Some(i),
            })
            .min();
        if let Some(index) = bad {
            self.cell_tmp = tmp;
            return Err(OutsideGrid { index, y: y[index] });
        }
        let cells = self.ncx * self.ncy;
        self.cell_start.clear();
        self.cell_start.resize(cells + 1, 0);
        for &c in &tmp {
            self.cell_start[c as usize + 1] += 1;
        }
        for c in 0..cells {
            self.cell_start[c + 1] += self.cell_start[c];
        }
        // Stable scatter: running insert positions start at each cell's first slot.
        self.next.clear();
        self.next.extend_from_slice(&self.cell_start[..cells]);
        self.perm.resize(n, 0);
        for (i, &c) in tmp.iter().enumerate() {
            let slot = &mut self.next[c as usize];
            self.perm[*slot as usize] = i as u32;
            *slot += 1;
        }
        self.cell_of.clear();
        self.cell_of
            .extend(self.perm.iter().map(|&old| tmp[old as usize]));
        self.cell_tmp = tmp;
        Ok(&self.perm)
    }

    /// The permutation computed by the last [`CellGrid::sort`].
    pub fn permutation(&self) -> &[u32] {
        &self.perm
    }

    /// Fills `spans` with the candidate ranges around cell `cell`; returns how many.
    #[inline(always)]
    fn spans(&self, cell: u32, forward: bool, spans: &mut [Span; 18]) -> usize {
        let ncx = self.ncx as isize;
        let cx = (cell as usize % self.ncx) as isize;
        let cy = (cell as usize / self.ncx) as isize;
        let r = self.reach as isize;
        let lo = cx - r;
        let hi = cx + r;
        let mut k = 0;
        let row_lo = if forward { cy } else { (cy - r).max(0) };
        let row_hi = (cy + r).min(self.ncy as isize - 1);
        for row in row_lo..=row_hi {
            let base = (row * ncx) as usize;
            let mut push = |c0: isize, c1: isize, shift: f64| {
                spans[k] = Span {
                    start: self.cell_start[base + c0 as usize],
                    end: self.cell_start[base + c1 as usize + 1],
                    shift,
                };
                k += 1;
            };
            if lo < 0 {
                push(lo + ncx, ncx - 1, -self.length);
                push(0, hi, 0.0);
            } else if hi >= ncx {
                push(lo, ncx - 1, 0.0);
                push(0, hi - ncx, self.length);
            } else {
                push(lo, hi, 0.0);
            }
        }
        k
    }

    /// The candidate ranges of the later neighbors b > a of particle `a` (every index in them
    /// is > a; a range may be empty), in the order [`CellGrid::for_each_later_neighbor`]
    /// visits them; returns how many.
    #[inline(always)]
    pub(crate) fn later_spans(&self, a: usize, spans: &mut [Span; 18]) -> usize {
        let ns = self.spans(self.cell_of[a], true, spans);
        for s in &mut spans[..ns] {
            s.start = s.start.max(a as u32 + 1);
            s.end = s.end.max(s.start);
        }
        ns
    }

    /// Calls `f(b, dx, dy, r2)` for every particle b ≠ a within the support of particle a,
    /// with (dx, dy) = r_a − r_b as minimum image and r2 = dx² + dy² > 0. The order of b is
    /// fixed by the storage order (deterministic).
    #[inline(always)]
    pub fn for_each_neighbor(
        &self,
        a: usize,
        x: &[f64],
        y: &[f64],
        f: impl FnMut(usize, f64, f64, f64),
    ) {
        self.scan(self.cell_of[a], x[a], y[a], x, y, f);
    }

    /// As [`CellGrid::for_each_neighbor`], but only for b > a (each pair once, from its
    /// first particle): rows below a's hold only smaller indices and are not scanned, and
    /// the ranges start after a ([`CellGrid::later_spans`]).
    #[inline(always)]
    pub fn for_each_later_neighbor(
        &self,
        a: usize,
        x: &[f64],
        y: &[f64],
        f: impl FnMut(usize, f64, f64, f64),
    ) {
        let mut spans = [Span::default(); 18];
        let ns = self.later_spans(a, &mut spans);
        self.scan_spans(&spans[..ns], x[a], y[a], x, y, f);
    }

    /// Calls `f(b, dx, dy, r2)` for every particle b within the support of the point
    /// (xq, yq) (xq in [0, L_x)), with (dx, dy) = r_q − r_b as minimum image and r2 > 0.
    /// A point outside the band in y has no neighbors.
    #[inline(always)]
    pub fn for_each_near(
        &self,
        xq: f64,
        yq: f64,
        x: &[f64],
        y: &[f64],
        f: impl FnMut(usize, f64, f64, f64),
    ) {
        if let Some(cell) = self.cell_index(xq, yq) {
            self.scan(cell, xq, yq, x, y, f);
        }
    }

    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn scan(
        &self,
        cell: u32,
        xa: f64,
        ya: f64,
        x: &[f64],
        y: &[f64],
        f: impl FnMut(usize, f64, f64, f64),
    ) {
        let mut spans = [Span::default(); 18];
        let ns = self.spans(cell, false, &mut spans);
        self.scan_spans(&spans[..ns], xa, ya, x, y, f);
    }

    #[inline(always)]
    fn scan_spans(
        &self,
        spans: &[Span],
        xa: f64,
        ya: f64,
        x: &[f64],
        y: &[f64],
        mut f: impl FnMut(usize, f64, f64, f64),
    ) {
        for s in spans {
            let (start, end) = (s.start as usize, s.end as usize);
            let xs = &x[start..end];
            let ys = &y[start..end];
            for (j, (&xb, &yb)) in xs.iter().zip(ys).enumerate() {
                let dx = xa - (xb + s.shift);
                let dy = ya - yb;
                let r2 = dx * dx + dy * dy;
                if r2 < self.support2 && r2 > 0.0 {
                    f(start + j, dx, dy, r2);
                }
            }
        }
    }
}

/// Minimum-image x difference for period `length`.
#[inline]
pub fn min_image(dx: f64, length: f64) -> f64 {
    if dx > 0.5 * length {
        dx - length
    } else if dx < -0.5 * length {
        dx + length
    } else {
        dx
    }
}

/// All pairs (a, b), a ≠ b, within `support` by brute force with minimum image in x: the
/// reference the cell list is tested against.
pub fn brute_force_neighbors(x: &[f64], y: &[f64], length: f64, support: f64) -> Vec<Vec<usize>> {
    let s2 = support * support;
    (0..x.len())
        .map(|a| {
            (0..x.len())
                .filter(|&b| {
                    let dx = min_image(x[a] - x[b], length);
                    let dy = y[a] - y[b];
                    let r2 = dx * dx + dy * dy;
                    b != a && r2 < s2 && r2 > 0.0
                })
                .collect()
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn check(xs: Vec<f64>, ys: Vec<f64>, length: f64, support: f64, reach: usize) {
        let mut grid = CellGrid::new(length, -0.01, 0.05, support, reach);
        let perm = grid.sort(&xs, &ys).unwrap().to_vec();
        let x: Vec<f64> = perm.iter().map(|&i| xs[i as usize]).collect();
        let y: Vec<f64> = perm.iter().map(|&i| ys[i as usize]).collect();
        let reference = brute_force_neighbors(&x, &y, length, support);
        for a in 0..x.len() {
            let mut found = Vec::new();
            grid.for_each_neighbor(a, &x, &y, |b, dx, dy, r2| {
                let ex = min_image(x[a] - x[b], length);
                assert!((dx - ex).abs() < 1e-12 && (dy - (y[a] - y[b])).abs() < 1e-15);
                assert!((r2 - (dx * dx + dy * dy)).abs() < 1e-18);
                found.push(b);
            });
            found.sort_unstable();
            assert_eq!(found, reference[a], "particle {a} at ({}, {})", x[a], y[a]);
            let mut later = Vec::new();
            grid.for_each_later_neighbor(a, &x, &y, |b, _, _, _| later.push(b));
            later.sort_unstable();
            let expect: Vec<usize> = reference[a].iter().copied().filter(|&b| b > a).collect();
            assert_eq!(later, expect, "later neighbours of {a}");
            // The same set from a point query at the particle's mirror image in y = 0 finds
            // the particles near the mirror point.
            let (xq, yq) = (x[a], -y[a]);
            let mut near = Vec::new();
            grid.for_each_near(xq, yq, &x, &y, |b, _, _, _| near.push(b));
            near.sort_unstable();
            let expect: Vec<usize> = (0..x.len())
                .filter(|&b| {
                    let dx = min_image(xq - x[b], length);
                    let r2 = dx * dx + (yq - y[b]).powi(2);
                    r2 < support * support && r2 > 0.0
                })
                .collect();
            if (-0.01..0.05).contains(&yq) {
                assert_eq!(near, expect, "mirror of {a}");
            }
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]
        /// Random particles, many near the seam x = 0 / x = L_x, against brute force.
        #[test]
        fn cell_list_matches_brute_force(
            pts in prop::collection::vec((0.0f64..1.0, -0.01f64..0.0499, prop::bool::ANY), 1..300),
            support in 0.002f64..0.01,
            reach in 1usize..4,
        ) {
            let length = 0.04;
            let xs: Vec<f64> = pts.iter().map(|&(u, _, seam)| {
                if seam { (u - 0.5) * 2.0 * support } else { u * length }
            }).map(|x| x.rem_euclid(length)).map(|x| if x >= length { 0.0 } else { x }).collect();
            let ys: Vec<f64> = pts.iter().map(|p| p.1).collect();
            check(xs, ys, length, support, reach);
        }
    }

    #[test]
    fn sort_is_stable_and_groups_cells() {
        let xs = vec![0.031, 0.001, 0.0305, 0.002, 0.0399];
        let ys = vec![0.0; 5];
        let mut grid = CellGrid::new(0.04, -0.01, 0.01, 0.004, 1);
        let perm = grid.sort(&xs, &ys).unwrap().to_vec();
        assert_eq!(perm, vec![1, 3, 0, 2, 4]);
    }

    #[test]
    fn outside_band_is_reported() {
        let mut grid = CellGrid::new(0.04, 0.0, 0.01, 0.004, 1);
        let e = grid.sort(&[0.01, 0.02], &[0.005, 0.02]).unwrap_err();
        assert_eq!(e.index, 1);
    }
}
