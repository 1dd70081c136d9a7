//! The added mass of a plate across the channel (`fibersph validate added-mass`): a reference
//! for the fluid's force on a fiber, the one quantity the start-up channel cannot check.
//!
//! A rigid plate of length L stands across the middle of a channel of height H (walls at
//! y = 0 and H, periodic in x with period L_x, area A = L_x H) filled with fluid at rest, and
//! the body force g(t) starts the fluid. While the fluid has moved a small fraction of L the
//! flow is the potential flow u = U(t) ∇Φ, Φ = x + φ, with ∂Φ/∂n = 0 on the walls and on the
//! plate, U the mean velocity (momentum / ρA). Its kinetic energy is ½ ρ U² (A + J) with
//! J = ∫|∇φ|² dA; the body force does the work ρ g U A and the fixed plate none, so
//! U' = g A/(A + J). The fluid's momentum ρ U A changes by ρ g A minus the force F on the
//! plate, so
//!
//!   F = ρ J dU/dt:  the plate's added mass is m_a = ρ J [kg per m of depth].
//!
//! J is the extra length of channel that the plate's blockage is worth, times H. By the
//! symmetry about y = H/2 it is twice that of a half channel of width H/2 with a barrier of
//! height L/2 across it, whose conformal map (the Schwarz–Christoffel map of the half
//! channel with the barrier onto the plain strip) gives
//!
//!   J = −(2H²/π) ln cos(π L / (2H)),
//!
//! which tends to π L²/4 (the unbounded plate, Lamb's added mass ρ π L²/4) as L/H → 0 and
//! grows without bound as the plate closes the channel. A test checks it against a direct
//! finite-volume solve of the Laplace problem.
//!
//! The vortices that the plate's edges shed add a force of order ρ U² L, which is small while
//! the fluid has moved little (at the paper's g ≈ 0.8 m/s², 10 ms in: U = 8 mm/s, a
//! displacement of 0.04 mm, and ρ U² L ≈ 0.002 N/m against ρ J U' ≈ 0.7 N/m for L = 3.3 cm);
//! the viscous skin friction on a plate across the flow is smaller still. The comparison runs
//! over a window after the start-up's acoustic transient (the pressure field crosses H in
//! H/c ≈ 1 ms) and well before that. The porous layer (which damps u_y) is not in the theory:
//! the case must switch it off.

use crate::analysis::{AnalysisError, Table};
use crate::case::{self, Case, CaseError, Constraint};
use serde::Serialize;
use std::f64::consts::PI;
use std::path::Path;

/// J [m²] of a plate of length `length` across the middle of a channel of height `height`
/// [m] (the added mass is ρ J per m of depth); infinite when the plate closes the channel.
pub fn added_area(length: f64, height: f64) -> f64 {
    let c = (PI * length / (2.0 * height)).cos();
    if c <= 0.0 {
        return f64::INFINITY;
    }
    -(2.0 * height * height / PI) * c.ln()
}

/// The plate length [m] whose [`added_area`] is `j` [m²] in a channel of height `height`:
/// the length of plate that a measured force corresponds to.
pub fn length_of(j: f64, height: f64) -> f64 {
    let c = (-PI * j / (2.0 * height * height)).exp();
    2.0 * height / PI * c.acos()
}

/// The window of the comparison [s]: after the acoustic start-up, before the edge vortices
/// count (see the module notes).
pub const WINDOW: (f64, f64) = (2e-3, 10e-3);

/// The result of [`compare`].
#[derive(Debug, Clone, Serialize)]
pub struct AddedMassReport {
    /// Particle spacing [m].
    pub dx: f64,
    /// Plate length, channel height and length [m].
    pub length: f64,
    pub height: f64,
    pub channel_length: f64,
    /// The comparison window [s].
    pub window: (f64, f64),
    /// The fluid's mean acceleration over the window, from u_mean [m/s²].
    pub du_dt: f64,
    /// What the inviscid theory makes of the body force: g A/(A + J), mean over the window
    /// [m/s²] (the walls' friction lowers the measured one a little).
    pub du_dt_inviscid: f64,
    /// J [m²] and the added mass ρ J [kg/m].
    pub added_area: f64,
    pub added_mass: f64,
    /// The mean drag over the window [N/m]: the SPH run's and ρ J dU/dt.
    pub drag_sph: f64,
    pub drag_reference: f64,
    /// The unbounded plate's reference ρ (π L²/4) dU/dt [N/m], for scale.
    pub drag_unbounded: f64,
    /// (SPH − reference) / reference [-].
    pub rel_error: f64,
    /// The plate length whose added mass the SPH drag is [m], and its excess over L in dx.
    pub effective_length: f64,
    pub excess_over_dx: f64,
    /// The length the fiber's particles cover, N × spacing [m] (each particle carries one
    /// spacing of the plate, so the row reaches half a spacing past each end: L + spacing with
    /// the particles at the ends), the drag ρ J(N × spacing) dU/dt of a plate that long [N/m],
    /// and the SPH drag against it [-]: what is left beyond the row's extent.
    pub particle_extent: f64,
    pub drag_reference_extent: f64,
    pub rel_error_extent: f64,
    /// The window in [`SUB_WINDOWS`] consecutive parts: whether the excess holds or grows.
    pub parts: Vec<WindowPart>,
    /// Allowed |rel_error| [-].
    pub tolerance: f64,
    pub passed: bool,
    /// Per fiber particle, from `fiber.csv` (empty for a run written before its fluid
    /// columns), bottom to top.
    pub per_particle: Vec<ParticleForce>,
    /// SPH / potential − 1 at the particle nearest the midline, and over the two end
    /// particles together [-].
    pub mid_excess: Option<f64>,
    pub end_excess: Option<f64>,
}

/// Cells across the channel in the potential-flow solve of the per-particle comparison.
pub const CELLS_ACROSS: usize = 180;

/// Why a case is not the one the theory is for, if it is not: one rigid fiber across the
/// middle of the channel (angle 90°, centre at H/2), mirror or particle walls, no porous layer.
pub fn unsuitable(case: &Case) -> Option<String> {
    let [f] = case.fiber.as_slice() else {
        return Some(format!(
            "the added-mass reference is for exactly one fiber (the case has {})",
            case.fiber.len()
        ));
    };
    if f.constraint != Constraint::Rigid {
        return Some("the fiber must be held rigid (fiber.0.constraint = \"rigid\")".into());
    }
    if (f.angle - 90.0).abs() > 1e-9 {
        return Some(format!(
            "the plate must stand across the flow (fiber.0.angle = 90, not {})",
            f.angle
        ));
    }
    let h = case.domain.height;
    if (f.center[1] - 0.5 * h).abs() > 1e-9 * h {
        return Some(format!(
            "the plate must sit on the midline (fiber.0.center y = {} m, not {})",
            0.5 * h,
            f.center[1]
        ));
    }
    if case.porous.enabled {
        return Some(
            "the theory has no porous layer: switch it off (porous.enabled = false)".into(),
        );
    }
    if !case.fluid.enabled {
        return Some("the case has no fluid (fluid.enabled = false)".into());
    }
    None
}

/// The validation's own overrides, before the user's: the fiber held rigid, no porous layer,
/// to 12 ms (past [`WINDOW`]), a sample every 0.2 ms, no snapshots.
pub const OVERRIDES: [&str; 5] = [
    "fiber.0.constraint=rigid",
    "porous.enabled=false",
    "time.t_end=0.012",
    "output.sample_every=2e-4",
    "output.vtk_every=0",
];

/// The case of `fibersph validate added-mass`: `spec` with [`OVERRIDES`] and then the user's
/// `set`; refused when [`unsuitable`] or when it ends before the window.
pub fn case_for(spec: &str, set: &[String]) -> Result<Case, CaseError> {
    let mut own: Vec<String> = OVERRIDES.iter().map(|s| s.to_string()).collect();
    own.extend(set.iter().cloned());
    let loaded = case::load(spec, &own)?;
    let c = loaded.case;
    let why = unsuitable(&c).or_else(|| {
        (c.time.t_end < WINDOW.1).then(|| {
            format!(
                "time.t_end = {} s ends before the comparison window ({} – {} s)",
                c.time.t_end, WINDOW.0, WINDOW.1
            )
        })
    });
    match why {
        Some(why) => Err(CaseError::Unsuitable {
            source_name: loaded.source_name,
            why,
        }),
        None => Ok(c),
    }
}

/// The parts of the window in [`AddedMassReport::parts`].
pub const SUB_WINDOWS: usize = 4;

/// One part of the comparison window.
#[derive(Debug, Clone, Serialize)]
pub struct WindowPart {
    /// From and to [s] (rows of the series).
    pub t0: f64,
    pub t1: f64,
    /// dU/dt from u_mean [m/s²] and the mean SPH drag [N/m] over the part.
    pub du_dt: f64,
    pub drag_sph: f64,
    /// SPH / ρ J dU/dt − 1 with J of the plate's length and of the particles' extent [-].
    pub rel_error: f64,
    pub rel_error_extent: f64,
}

/// Compares the run in `dir` (its `case.toml` and `series.csv`) with the added-mass force
/// over `window` [s], held to `tolerance` (relative).
pub fn compare(
    dir: &Path,
    window: (f64, f64),
    tolerance: f64,
) -> Result<AddedMassReport, AnalysisError> {
    let case = crate::analysis::run_case_of(dir)?;
    if let Some(why) = unsuitable(&case) {
        return Err(AnalysisError::Read(dir.join("case.toml"), why));
    }
    let series = Table::read(&dir.join("series.csv"))?;
    let (t, u, drag) = (
        series.col("t")?,
        series.col("u_mean")?,
        series.col("drag_x")?,
    );
    let (ta, tb) = window;
    let err = |what: String| AnalysisError::Read(series.path.clone(), what);
    // The rows nearest the window's ends (within half a row spacing); rows are means over
    // (t[i−1], t[i]], so the window's drag is the mean of rows ia+1 ..= ib.
    let near = |target: f64| {
        let i = crate::analysis::row_near(t, target, f64::INFINITY)?;
        let spacing = if i > 0 {
            t[i] - t[i - 1]
        } else {
            t.get(1)? - t[0]
        };
        ((t[i] - target).abs() <= 0.5 * spacing + 1e-12).then_some(i)
    };
    let (Some(ia), Some(ib)) = (near(ta), near(tb)) else {
        return Err(err(format!(
            "the series does not cover the window {ta}–{tb} s (rows from {} to {} s)",
            t.first().copied().unwrap_or(0.0),
            t.last().copied().unwrap_or(0.0)
        )));
    };
    if ib < ia + 2 {
        return Err(err(format!(
            "fewer than two rows in the window {ta}–{tb} s: output.sample_every too coarse"
        )));
    }
    let (t0, t1) = (t[ia], t[ib]);
    let du_dt = (u[ib] - u[ia]) / (t1 - t0);
    let drag_sph = drag[ia + 1..=ib].iter().sum::<f64>() / (ib - ia) as f64;
    let (l, h, lx) = (case.fiber[0].length, case.domain.height, case.domain.length);
    let j = added_area(l, h);
    let rho = case.fluid.density;
    let g = &case.body_force.g_x;
    let g_mean = (g.integral(t1) - g.integral(t0)) / (t1 - t0);
    let a = lx * h;
    let drag_reference = rho * j * du_dt;
    let effective_length = length_of(drag_sph / (rho * du_dt), h);
    let rel_error = (drag_sph - drag_reference) / drag_reference;
    let layout = case.fiber[0].layout(case.domain.dx);
    let particle_extent = layout.positions.len() as f64 * layout.spacing;
    let j_extent = added_area(particle_extent, h);
    let drag_reference_extent = rho * j_extent * du_dt;
    // The window in parts: rows ia ..= ib split into SUB_WINDOWS runs of rows.
    let parts = (0..SUB_WINDOWS)
        .filter_map(|k| {
            let a = ia + (ib - ia) * k / SUB_WINDOWS;
            let b = ia + (ib - ia) * (k + 1) / SUB_WINDOWS;
            (b > a).then(|| {
                let du = (u[b] - u[a]) / (t[b] - t[a]);
                let d = drag[a + 1..=b].iter().sum::<f64>() / (b - a) as f64;
                WindowPart {
                    t0: t[a],
                    t1: t[b],
                    du_dt: du,
                    drag_sph: d,
                    rel_error: d / (rho * j * du) - 1.0,
                    rel_error_extent: d / (rho * j_extent * du) - 1.0,
                }
            })
        })
        .collect();
    let per_particle = per_particle(dir, &case, (t0, t1), rho * du_dt, j)?;
    let excess = |f: &[&ParticleForce]| {
        let (s, p) = f
            .iter()
            .fold((0.0, 0.0), |(s, p), x| (s + x.sph, p + x.potential));
        (p > 0.0).then(|| s / p - 1.0)
    };
    let mid = per_particle
        .iter()
        .min_by(|a, b| a.y.abs().total_cmp(&b.y.abs()));
    let mid_excess = mid.and_then(|m| excess(&[m]));
    let end_excess = match per_particle.as_slice() {
        [first, .., last] => excess(&[first, last]),
        _ => None,
    };
    Ok(AddedMassReport {
        dx: case.domain.dx,
        length: l,
        height: h,
        channel_length: lx,
        window: (t0, t1),
        du_dt,
        du_dt_inviscid: g_mean * a / (a + j),
        added_area: j,
        added_mass: rho * j,
        drag_sph,
        drag_reference,
        drag_unbounded: rho * PI * l * l / 4.0 * du_dt,
        rel_error,
        effective_length,
        excess_over_dx: (effective_length - l) / case.domain.dx,
        particle_extent,
        drag_reference_extent,
        rel_error_extent: drag_sph / drag_reference_extent - 1.0,
        parts,
        tolerance,
        passed: rel_error.abs() <= tolerance,
        per_particle,
        mid_excess,
        end_excess,
    })
}

/// The SPH fluid force on each fiber particle over the window `(t0, t1]` (mean of the
/// `fiber.csv` rows) beside the potential flow's ρ U' ∫ [Φ] dy over the particle's share of
/// the plate (half-way to its neighbours), `rho_a` = ρ U' [kg/(m² s²)], `j` the closed-form J.
fn per_particle(
    dir: &Path,
    case: &Case,
    (t0, t1): (f64, f64),
    rho_a: f64,
    j: f64,
) -> Result<Vec<ParticleForce>, AnalysisError> {
    let path = dir.join("fiber.csv");
    let table = Table::read(&path)?;
    let Some(fluid) = table.get("fluid_x") else {
        return Ok(Vec::new());
    };
    let (t, index, y) = (table.col("t")?, table.col("index")?, table.col("y")?);
    let n = index.iter().fold(0.0f64, |m, &k| m.max(k)) as usize + 1;
    let (mut sum, mut count, mut height) = (vec![0.0; n], vec![0usize; n], vec![0.0; n]);
    for r in 0..table.rows {
        let k = index[r] as usize;
        height[k] = y[r];
        if t[r] > t0 + 1e-12 && t[r] <= t1 + 1e-12 {
            sum[k] += fluid[r];
            count[k] += 1;
        }
    }
    if n < 2 || count.contains(&0) {
        return Ok(Vec::new());
    }
    let h = case.domain.height;
    let flow = PlateFlow::solve(case.fiber[0].length, h, h / CELLS_ACROSS as f64);
    Ok((0..n)
        .map(|k| {
            let lo = if k > 0 {
                0.5 * (height[k - 1] + height[k])
            } else {
                f64::MIN
            };
            let hi = if k + 1 < n {
                0.5 * (height[k] + height[k + 1])
            } else {
                f64::MAX
            };
            ParticleForce {
                y: height[k] - 0.5 * h,
                sph: sum[k] / count[k] as f64,
                potential: rho_a * flow.integral(lo, hi, j),
            }
        })
        .collect())
}

/// The report as text.
pub fn table(r: &AddedMassReport) -> String {
    format!(
        "Added mass of a rigid plate across the channel (L = {l} m, H = {h} m, dx = {dx} m)\n\
         \x20 window                      {t0:.4} – {t1:.4} s\n\
         \x20 dU/dt, SPH (u_mean)         {a:.4} m/s^2   (inviscid g A/(A+J): {ai:.4})\n\
         \x20 J = -(2H^2/pi) ln cos(pi L/2H) {j:.4e} m^2  (unbounded pi L^2/4: {ju:.4e})\n\
         \x20 drag, SPH                   {fs:.4} N/m\n\
         \x20 drag, rho J dU/dt           {fr:.4} N/m   (unbounded plate: {fu:.4})\n\
         \x20 SPH / reference - 1         {e:+.2} %   (tolerance {tol:.1} %)\n\
         \x20 plate length of the SPH drag {le:.5} m = L {ex:+.2} dx\n\
         \x20 against the particles' extent N ds = {pe:.5} m: rho J dU/dt = {fe:.4} N/m, SPH {ee:+.2} %\n\
         {split}\
         {parts}\
         {res}\n",
        pe = r.particle_extent,
        fe = r.drag_reference_extent,
        ee = 100.0 * r.rel_error_extent,
        split = r
            .parts
            .iter()
            .map(|p| format!(
                "  {:.4} – {:.4} s: SPH / reference - 1 {:+.1} % (L), {:+.1} % (N ds)\n",
                p.t0,
                p.t1,
                100.0 * p.rel_error,
                100.0 * p.rel_error_extent
            ))
            .collect::<String>(),
        parts = match (r.mid_excess, r.end_excess) {
            (Some(m), Some(e)) => format!(
                "  per particle, SPH / potential - 1: {:+.1} % at the midline, {:+.1} % at the \
                 two ends ({} particles in added_mass.json)\n",
                100.0 * m,
                100.0 * e,
                r.per_particle.len()
            ),
            _ => String::new(),
        },
        l = r.length,
        h = r.height,
        dx = r.dx,
        t0 = r.window.0,
        t1 = r.window.1,
        a = r.du_dt,
        ai = r.du_dt_inviscid,
        j = r.added_area,
        ju = PI * r.length * r.length / 4.0,
        fs = r.drag_sph,
        fr = r.drag_reference,
        fu = r.drag_unbounded,
        e = 100.0 * r.rel_error,
        tol = 100.0 * r.tolerance,
        le = r.effective_length,
        ex = r.excess_over_dx,
        res = if r.passed { "passed" } else { "FAILED" },
    )
}

/// The potential flow past the plate by a finite-volume solve: Φ in the channel −X < x < X
/// (X = 2H), 0 < y < H, Φ = 0 at x = −X and 2X at x = X, ∂Φ/∂n = 0 on the walls and on both
/// faces of the plate (the cell faces on x = 0 within |y − H/2| < L/2 closed), square cells
/// of side `d`, conjugate gradients on the (symmetric, positive definite) five-point system.
/// From the flux Q through the channel J = H ΔL with ΔL = 2X (H/Q − 1), the plate's extra
/// length; the jump of Φ across the plate, scaled to a unit mean velocity (× H/Q), is the
/// potential whose time derivative is the pressure jump: the plate carries ρ U' [Φ](y) per
/// unit length. The error is first order in d (the edge singularity).
#[derive(Debug, Clone)]
pub struct PlateFlow {
    /// Cell side [m].
    pub d: f64,
    /// J from the flux [m²].
    pub j: f64,
    /// [Φ](y) [m] in the closed cells, from the bottom one up, and the height of that cell's
    /// lower face [m].
    pub jump: Vec<f64>,
    pub y_first: f64,
}

impl PlateFlow {
    /// Solves for a plate of length `length` across the middle of a channel of height
    /// `height` [m] with cells of side `d` [m].
    pub fn solve(length: f64, height: f64, d: f64) -> Self {
        let x_half = 2.0 * height;
        let (nx, ny) = (
            (2.0 * x_half / d).round() as usize,
            (height / d).round() as usize,
        );
        // In cell units about the midline (exact for the halves, so symmetric): a cell is
        // closed when its centre is on the plate.
        let half = 0.5 * length / d;
        let closed = |j: usize| (j as f64 + 0.5 - 0.5 * ny as f64).abs() < half - 1e-9;
        let mid = nx / 2;
        let id = |i: usize, j: usize| i * ny + j;
        // y = A x, with the Dirichlet ends as half cells (coefficient 2).
        let apply = |x: &[f64], y: &mut [f64]| {
            for i in 0..nx {
                for j in 0..ny {
                    let p = id(i, j);
                    let mut s = 0.0;
                    let mut link = |q: usize| s += x[p] - x[q];
                    if i + 1 < nx && !(i + 1 == mid && closed(j)) {
                        link(id(i + 1, j));
                    }
                    if i > 0 && !(i == mid && closed(j)) {
                        link(id(i - 1, j));
                    }
                    if j + 1 < ny {
                        link(id(i, j + 1));
                    }
                    if j > 0 {
                        link(id(i, j - 1));
                    }
                    if i == 0 || i + 1 == nx {
                        s += 2.0 * x[p];
                    }
                    y[p] = s;
                }
            }
        };
        let n = nx * ny;
        let mut b = vec![0.0; n];
        for j in 0..ny {
            b[id(nx - 1, j)] = 2.0 * 2.0 * x_half;
        }
        let x = conjugate_gradients(apply, &b);
        // The flux out through x = X (per unit gradient and cell face: 2 (2X − Φ)/d · d).
        let q: f64 = (0..ny)
            .map(|j| 2.0 * (2.0 * x_half - x[id(nx - 1, j)]))
            .sum();
        let scale = height / q;
        let rows: Vec<usize> = (0..ny).filter(|&j| closed(j)).collect();
        // ∂Φ/∂n = 0 on the faces: the cell values next to the plate are its face values to
        // second order.
        let jump = rows
            .iter()
            .map(|&j| scale * (x[id(mid, j)] - x[id(mid - 1, j)]))
            .collect();
        Self {
            d,
            j: height * 2.0 * x_half * (height / q - 1.0),
            jump,
            y_first: rows.first().map_or(0.5 * height, |&j| j as f64 * d),
        }
    }

    /// ∫ [Φ] dy over [lo, hi] (heights in the channel [m]) [m²], scaled so that its integral
    /// over the plate is `total` (the closed form's J, which removes the grid's first-order
    /// bias of the whole).
    pub fn integral(&self, lo: f64, hi: f64, total: f64) -> f64 {
        let whole: f64 = self.jump.iter().sum::<f64>() * self.d;
        let mut s = 0.0;
        for (k, v) in self.jump.iter().enumerate() {
            let (a, b) = (
                self.y_first + k as f64 * self.d,
                self.y_first + (k + 1) as f64 * self.d,
            );
            let overlap = (b.min(hi) - a.max(lo)).max(0.0);
            s += v * overlap;
        }
        s * total / whole
    }
}

/// Solves A x = b for the symmetric positive definite A that `apply` multiplies by, to
/// ‖r‖ ≤ 1e-12 ‖b‖.
fn conjugate_gradients(apply: impl Fn(&[f64], &mut [f64]), b: &[f64]) -> Vec<f64> {
    let n = b.len();
    let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
    let mut x = vec![0.0; n];
    let mut r = b.to_vec();
    let mut p = r.clone();
    let mut ap = vec![0.0; n];
    let mut rr = dot(&r, &r);
    let stop = 1e-24 * dot(b, b);
    for _ in 0..20 * n {
        if rr < stop {
            break;
        }
        apply(&p, &mut ap);
        let alpha = rr / dot(&p, &ap);
        for k in 0..n {
            x[k] += alpha * p[k];
            r[k] -= alpha * ap[k];
        }
        let rr_new = dot(&r, &r);
        for k in 0..n {
            p[k] = r[k] + rr_new / rr * p[k];
        }
        rr = rr_new;
    }
    x
}

/// The force on one fiber particle: the SPH fluid force over the window and the potential
/// flow's on the particle's share of the plate [N/m].
#[derive(Debug, Clone, Serialize)]
pub struct ParticleForce {
    /// Height above the channel's midline [m].
    pub y: f64,
    pub sph: f64,
    pub potential: f64,
}

#[cfg(test)]
mod tests {
    use super::*;

    fn j_direct(length: f64, height: f64, d: f64) -> f64 {
        PlateFlow::solve(length, height, d).j
    }

    #[test]
    fn the_closed_form_matches_a_direct_laplace_solve() {
        // The edge singularity makes the error first order in d: extrapolate from two grids.
        let h = 0.09;
        for length in [0.02, 0.036] {
            let coarse = j_direct(length, h, h / 90.0);
            let fine = j_direct(length, h, h / 180.0);
            let extrapolated = 2.0 * fine - coarse;
            let exact = added_area(length, h);
            let rel = (extrapolated - exact) / exact;
            assert!(
                rel.abs() < 2e-3,
                "L = {length}: direct {coarse:.5e} / {fine:.5e} → {extrapolated:.5e}, closed form \
                 {exact:.5e} ({:+.3} %)",
                100.0 * rel
            );
            // And the grid error is first order towards the closed form: halving d halves it.
            let halving = (coarse - exact) / (fine - exact);
            assert!(
                (1.7..2.3).contains(&halving),
                "L = {length}: error ratio {halving}"
            );
        }
    }

    /// The jump across the plate integrates to the J of the flux (the plate's force equals the
    /// fluid's momentum change), is symmetric about the midline, largest there and falls
    /// towards the edges; the scaled segments add up to the total.
    #[test]
    fn the_jump_across_the_plate_carries_the_whole_force() {
        let (l, h) = (0.033, 0.09);
        // (Cells of 0.5 mm: the plate's edges fall on cell faces.)
        let flow = PlateFlow::solve(l, h, h / 180.0);
        let whole = flow.jump.iter().sum::<f64>() * flow.d;
        assert!(
            (whole / flow.j - 1.0).abs() < 2e-3,
            "{whole} against {}",
            flow.j
        );
        let n = flow.jump.len();
        assert_eq!(n, (l / flow.d).round() as usize);
        for k in 0..n / 2 {
            // (To the solver's convergence, ‖r‖ ≤ 1e-12 ‖b‖.)
            let asym = (flow.jump[k] - flow.jump[n - 1 - k]).abs() / flow.jump[k];
            assert!(asym < 1e-6, "asymmetric by {asym} at {k}");
            assert!(
                flow.jump[k] < flow.jump[k + 1],
                "not rising towards the middle at {k}"
            );
        }
        let total = added_area(l, h);
        let halves = flow.integral(0.0, 0.5 * h, total) + flow.integral(0.5 * h, h, total);
        assert!((halves / total - 1.0).abs() < 1e-12);
        // The unbounded plate's jump is 2 sqrt(b² − y²): with blockage the middle is higher.
        assert!(flow.jump[n / 2] > 2.0 * (0.5 * l));
    }

    #[test]
    fn limits_and_inverse() {
        let h = 0.09;
        // A short plate: Lamb's unbounded added area π L²/4, to O((L/H)²).
        let l = 1e-3;
        let j = added_area(l, h);
        assert!((j / (PI * l * l / 4.0) - 1.0).abs() < 1e-3, "{j}");
        // Blockage raises it: 6 % at L/H = 0.37.
        assert!(added_area(0.033, h) > 1.05 * PI * 0.033f64.powi(2) / 4.0);
        assert_eq!(added_area(h, h), f64::INFINITY);
        for l in [0.005, 0.02, 0.033, 0.08] {
            assert!((length_of(added_area(l, h), h) - l).abs() < 1e-12, "{l}");
        }
    }
}
