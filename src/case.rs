//! Case files: TOML with `version = 1`, every table `deny_unknown_fields`, SI units.
//!
//! Loading goes: text → TOML table → `--set key=value` overrides → typed [`Case`] →
//! [`Case::validate`]. Every error names the file (or built-in case), the key, the value and
//! the allowed range. The built-in cases live in `cases/*.toml` and are embedded in the binary.

use crate::boundary::body_force::Schedule;
use crate::boundary::walls::WallModel;
use serde::{Deserialize, Serialize};
use std::fmt;
use std::path::Path;

/// The case-file format this build reads.
pub const CASE_VERSION: u32 = 1;

/// Built-in cases: (name, one-line description, TOML text).
pub const BUILTIN: &[(&str, &str, &str)] = &[
    (
        "demo",
        "the default case: the paper's channel at dx = 2 mm under the Eq. (2) ramp, 0.2 s",
        include_str!("../cases/demo.toml"),
    ),
    (
        "poiseuille",
        "Morris et al. (1997) transient Poiseuille flow, validated against the series solution",
        include_str!("../cases/poiseuille.toml"),
    ),
    (
        "channel",
        "the paper's channel without a fiber: 0.4 m x 0.09 m, dx = 1 mm, Eq. (2) ramp",
        include_str!("../cases/channel.toml"),
    ),
];

/// A simulation case. See `fibersph cases show channel` for every key with its unit, default
/// and allowed range.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Case {
    /// Case-file format version; must be 1.
    pub version: u32,
    /// Short name, used for the default output directory.
    #[serde(default)]
    pub name: String,
    /// Free text.
    #[serde(default)]
    pub description: String,
    pub domain: Domain,
    #[serde(default)]
    pub fluid: Fluid,
    #[serde(default)]
    pub walls: Walls,
    #[serde(default)]
    pub cohesion: CohesionCase,
    #[serde(default)]
    pub body_force: BodyForce,
    pub time: Time,
    #[serde(default)]
    pub output: Output,
    #[serde(default)]
    pub guards: Guards,
}

/// Channel geometry and resolution.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Domain {
    /// Period in x [m] (the channel length). > 0, a whole number of dx, ≥ 5h.
    pub length: f64,
    /// Distance between the walls [m]. > 0, a whole number of dx.
    pub height: f64,
    /// Particle spacing dx [m]. > 0.
    pub dx: f64,
    /// Smoothing length over spacing, h/dx [-]. Default 1 (the paper). Range [0.5, 2].
    #[serde(default = "one")]
    pub h_over_dx: f64,
}

/// Fluid properties.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Fluid {
    /// Reference density ρ0 [kg/m³]. Default 1000. > 0.
    #[serde(default = "d_rho0")]
    pub density: f64,
    /// Dynamic viscosity μ [Pa s]. Default 0.004 (the paper). > 0.
    #[serde(default = "d_mu")]
    pub viscosity: f64,
    /// Speed of sound c in Eq. (11) [m/s]. Default 100 (the paper). > 0.
    #[serde(default = "d_c")]
    pub sound_speed: f64,
}

/// Solid walls at y = 0 and y = height.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Walls {
    /// Wall treatment: "mirror" (mirror-image particles, default) or "particles" (fixed wall
    /// particles with the Adami et al. 2012 boundary condition).
    #[serde(default = "d_wall_model")]
    pub model: WallModel,
    /// Rows of fixed wall particles on each side for `model = "particles"`, and the depth
    /// (in dx) of the band beyond each wall that the neighbor search covers [-]. Default 3.
    /// Range: ≥ 3 and ≥ 2h/dx, ≤ 10.
    #[serde(default = "d_rows")]
    pub rows: u32,
}

/// The interparticle force of Eq. (13).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CohesionCase {
    /// Switch Eq. (13) on or off. Default true (the paper).
    #[serde(default = "yes")]
    pub enabled: bool,
    /// s_ab [m/s²]. Default 5 (the paper). ≥ 0.
    #[serde(default = "d_s")]
    pub strength: f64,
    /// k in the range kh [-]. Default 2. Range (0, 2] (kh must lie inside the kernel support).
    #[serde(default = "d_k")]
    pub k: f64,
    /// Whether wall particles are partners of Eq. (13) for fluid particles. Default true, so
    /// that the force is balanced next to a wall as in the bulk.
    #[serde(default = "yes")]
    pub with_walls: bool,
}

/// The body force acting on every moving particle.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BodyForce {
    /// g_x(t) [m/s²]: a number, or a table `[[t, g], …]` interpolated linearly and held
    /// constant outside it. The paper's Eq. (2) is `[[0.0, 0.8], [3.0, 9.8]]`. Default 0.
    #[serde(default)]
    pub g_x: Schedule,
    /// g_y [m/s²], constant. Default 0.
    #[serde(default)]
    pub g_y: f64,
}

/// Time step setting: a fixed value [s] or `"auto"`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum DtSetting {
    Fixed(f64),
    Auto(AutoWord),
}

/// The word `auto`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum AutoWord {
    Auto,
}

/// Time integration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Time {
    /// End time [s]. > 0.
    pub t_end: f64,
    /// Time step [s] or "auto" (the smallest of the acoustic, viscous and force criteria).
    /// Default "auto". A fixed dt must not exceed the acoustic limit cfl·h/c.
    #[serde(default = "d_dt")]
    pub dt: DtSetting,
    /// Acoustic number: dt ≤ cfl·h/(c + |u|max). Default 0.25 (Morris 1997). Range (0, 1].
    #[serde(default = "d_cfl")]
    pub cfl: f64,
    /// Viscous number: dt ≤ viscous_number·h²/ν. Default 0.125. Range (0, 1].
    #[serde(default = "d_visc")]
    pub viscous_number: f64,
    /// Force number: dt ≤ force_number·√(h/|a|max). Default 0.25. Range (0, 1].
    #[serde(default = "d_cfl")]
    pub force_number: f64,
}

/// What is written and how often (intervals in simulated time).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Output {
    /// Interval between rows of `series.csv` [s]. Default 1e-3. > 0.
    #[serde(default = "d_sample")]
    pub sample_every: f64,
    /// Interval between ParaView snapshots in `vtk/` [s]; 0 writes only the first and last.
    /// Default 0.01. ≥ 0.
    #[serde(default = "d_vtk")]
    pub vtk_every: f64,
    /// Bins across the channel for `profile.csv` (binned u_x(y) at each sample); 0 = none.
    /// Default 0. Range [0, 10000].
    #[serde(default)]
    pub profile_bins: u32,
}

/// Divergence guards, checked every step.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Guards {
    /// Smallest allowed ρ/ρ0 of a fluid particle [-]. Default 0.8. Range (0, 1).
    #[serde(default = "d_rmin")]
    pub density_min: f64,
    /// Largest allowed ρ/ρ0 of a fluid particle [-]. Default 1.2. Range (1, 10].
    #[serde(default = "d_rmax")]
    pub density_max: f64,
}

fn one() -> f64 {
    1.0
}
fn yes() -> bool {
    true
}
fn d_rho0() -> f64 {
    1000.0
}
fn d_mu() -> f64 {
    0.004
}
fn d_c() -> f64 {
    100.0
}
fn d_rows() -> u32 {
    3
}
fn d_wall_model() -> WallModel {
    WallModel::Mirror
}
fn d_s() -> f64 {
    5.0
}
fn d_k() -> f64 {
    2.0
}
fn d_dt() -> DtSetting {
    DtSetting::Auto(AutoWord::Auto)
}
fn d_cfl() -> f64 {
    0.25
}
fn d_visc() -> f64 {
    0.125
}
fn d_sample() -> f64 {
    1e-3
}
fn d_vtk() -> f64 {
    0.01
}
fn d_rmin() -> f64 {
    0.8
}
fn d_rmax() -> f64 {
    1.2
}

impl Default for Fluid {
    fn default() -> Self {
        Self {
            density: d_rho0(),
            viscosity: d_mu(),
            sound_speed: d_c(),
        }
    }
}
impl Default for Walls {
    fn default() -> Self {
        Self {
            model: d_wall_model(),
            rows: d_rows(),
        }
    }
}
impl Default for CohesionCase {
    fn default() -> Self {
        Self {
            enabled: true,
            strength: d_s(),
            k: d_k(),
            with_walls: true,
        }
    }
}
impl Default for BodyForce {
    fn default() -> Self {
        Self {
            g_x: Schedule::default(),
            g_y: 0.0,
        }
    }
}
impl Default for Output {
    fn default() -> Self {
        Self {
            sample_every: d_sample(),
            vtk_every: d_vtk(),
            profile_bins: 0,
        }
    }
}
impl Default for Guards {
    fn default() -> Self {
        Self {
            density_min: d_rmin(),
            density_max: d_rmax(),
        }
    }
}

/// A case that could not be read or is not valid.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CaseError {
    /// The source could not be read.
    #[error("{source_name}: cannot read: {message}")]
    Read {
        source_name: String,
        message: String,
    },
    /// Not valid TOML, or a key of the wrong type, or an unknown key.
    #[error("{source_name}: {message}")]
    Parse {
        source_name: String,
        message: String,
    },
    /// A `--set` override that cannot be applied.
    #[error("--set {assignment}: {message}")]
    Override { assignment: String, message: String },
    /// A value out of its allowed range.
    #[error("{source_name}: key `{key}` = {value}: {allowed}")]
    Invalid {
        source_name: String,
        key: String,
        value: String,
        allowed: String,
    },
    /// No built-in case of that name and no such file.
    #[error("no case file or built-in case named '{0}' (built-in: {names})", names = builtin_names())]
    Unknown(String),
}

impl CaseError {
    /// The key the error is about, if it is about one.
    pub fn key(&self) -> Option<&str> {
        match self {
            CaseError::Invalid { key, .. } => Some(key),
            _ => None,
        }
    }
}

fn builtin_names() -> String {
    BUILTIN.iter().map(|c| c.0).collect::<Vec<_>>().join(", ")
}

/// A case with the name of where it came from (for error messages).
#[derive(Debug, Clone)]
pub struct LoadedCase {
    pub case: Case,
    /// "path/to/file.toml" or "built-in case 'NAME'".
    pub source_name: String,
}

/// The TOML text of a built-in case.
pub fn builtin(name: &str) -> Option<&'static str> {
    BUILTIN.iter().find(|c| c.0 == name).map(|c| c.2)
}

/// Loads a case from a TOML path or built-in name, applies `--set key=value` overrides and
/// validates the result.
pub fn load(spec: &str, overrides: &[String]) -> Result<LoadedCase, CaseError> {
    let path = Path::new(spec);
    let (text, source_name) = if path.is_file() {
        let text = std::fs::read_to_string(path).map_err(|e| CaseError::Read {
            source_name: spec.to_string(),
            message: e.to_string(),
        })?;
        (text, spec.to_string())
    } else if let Some(t) = builtin(spec) {
        (t.to_string(), format!("built-in case '{spec}'"))
    } else {
        return Err(CaseError::Unknown(spec.to_string()));
    };
    let case = parse(&text, &source_name, overrides)?;
    Ok(LoadedCase { case, source_name })
}

/// Parses case text (see [`load`]).
pub fn parse(text: &str, source_name: &str, overrides: &[String]) -> Result<Case, CaseError> {
    let mut table: toml::Table = text
        .parse()
        .map_err(|e: toml::de::Error| CaseError::Parse {
            source_name: source_name.to_string(),
            message: e.to_string(),
        })?;
    for o in overrides {
        apply_override(&mut table, o)?;
    }
    let case: Case = toml::Value::Table(table)
        .try_into()
        .map_err(|e: toml::de::Error| CaseError::Parse {
            source_name: source_name.to_string(),
            message: e.to_string(),
        })?;
    case.validate(source_name)?;
    Ok(case)
}

/// Applies one `key.path=value` override; the value is read as TOML (number, bool, array,
/// quoted string), falling back to a bare string.
pub fn apply_override(table: &mut toml::Table, assignment: &str) -> Result<(), CaseError> {
    let err = |m: &str| CaseError::Override {
        assignment: assignment.to_string(),
        message: m.to_string(),
    };
    let (key, raw) = assignment
        .split_once('=')
        .ok_or_else(|| err("expected key=value, e.g. time.t_end=0.2"))?;
    let key = key.trim();
    let raw = raw.trim();
    if key.is_empty() {
        return Err(err("empty key"));
    }
    let value = match format!("v = {raw}").parse::<toml::Table>() {
        Ok(mut t) => t.remove("v").expect("parsed key"),
        Err(_) => toml::Value::String(raw.to_string()),
    };
    let parts: Vec<&str> = key.split('.').collect();
    let mut cur = table;
    for (i, part) in parts[..parts.len() - 1].iter().enumerate() {
        let entry = cur
            .entry(part.to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        cur = entry
            .as_table_mut()
            .ok_or_else(|| err(&format!("`{}` is not a table", parts[..=i].join("."))))?;
    }
    cur.insert(parts[parts.len() - 1].to_string(), value);
    Ok(())
}

struct Checker<'a> {
    source_name: &'a str,
}

impl Checker<'_> {
    fn fail(&self, key: &str, value: impl fmt::Display, allowed: impl Into<String>) -> CaseError {
        CaseError::Invalid {
            source_name: self.source_name.to_string(),
            key: key.to_string(),
            value: value.to_string(),
            allowed: allowed.into(),
        }
    }
    fn positive(&self, key: &str, v: f64) -> Result<(), CaseError> {
        if v.is_finite() && v > 0.0 {
            Ok(())
        } else {
            Err(self.fail(key, v, "must be a finite number > 0"))
        }
    }
    fn within(&self, key: &str, v: f64, lo: f64, hi: f64, lo_open: bool) -> Result<(), CaseError> {
        let ok = v.is_finite() && (if lo_open { v > lo } else { v >= lo }) && v <= hi;
        if ok {
            Ok(())
        } else {
            let l = if lo_open { "(" } else { "[" };
            Err(self.fail(key, v, format!("allowed range {l}{lo}, {hi}]")))
        }
    }
}

fn whole_multiple(a: f64, dx: f64) -> bool {
    let n = a / dx;
    (n - n.round()).abs() < 1e-6 && n.round() >= 1.0
}

impl Case {
    /// Checks every value against its allowed range; errors name `source_name` and the key.
    pub fn validate(&self, source_name: &str) -> Result<(), CaseError> {
        let c = Checker { source_name };
        if self.version != CASE_VERSION {
            return Err(c.fail("version", self.version, format!("must be {CASE_VERSION}")));
        }
        let d = &self.domain;
        c.positive("domain.dx", d.dx)?;
        c.positive("domain.length", d.length)?;
        c.positive("domain.height", d.height)?;
        c.within("domain.h_over_dx", d.h_over_dx, 0.5, 2.0, false)?;
        if !whole_multiple(d.length, d.dx) {
            return Err(c.fail(
                "domain.length",
                d.length,
                format!("must be a whole number (≥ 1) of domain.dx = {}", d.dx),
            ));
        }
        if !whole_multiple(d.height, d.dx) {
            return Err(c.fail(
                "domain.height",
                d.height,
                format!("must be a whole number (≥ 1) of domain.dx = {}", d.dx),
            ));
        }
        let h = d.dx * d.h_over_dx;
        if d.length < 5.0 * h - 1e-12 * h {
            return Err(c.fail(
                "domain.length",
                d.length,
                format!(
                    "must be ≥ 5h = {} m for the periodic neighbor search",
                    5.0 * h
                ),
            ));
        }
        let f = &self.fluid;
        c.positive("fluid.density", f.density)?;
        c.positive("fluid.viscosity", f.viscosity)?;
        c.positive("fluid.sound_speed", f.sound_speed)?;
        let min_rows = 3u32.max((2.0 * d.h_over_dx - 1e-9).ceil() as u32);
        if self.walls.rows < min_rows || self.walls.rows > 10 {
            return Err(c.fail(
                "walls.rows",
                self.walls.rows,
                format!("allowed range [{min_rows}, 10] (rows·dx must cover the support 2h)"),
            ));
        }
        let co = &self.cohesion;
        c.within("cohesion.strength", co.strength, 0.0, 1e6, false)?;
        c.within("cohesion.k", co.k, 0.0, 2.0, true)?;
        if let Err(m) = self.body_force.g_x.check() {
            return Err(c.fail("body_force.g_x", format!("{:?}", self.body_force.g_x), m));
        }
        if !self.body_force.g_y.is_finite() {
            return Err(c.fail("body_force.g_y", self.body_force.g_y, "must be finite"));
        }
        let t = &self.time;
        c.positive("time.t_end", t.t_end)?;
        c.within("time.cfl", t.cfl, 0.0, 1.0, true)?;
        c.within("time.viscous_number", t.viscous_number, 0.0, 1.0, true)?;
        c.within("time.force_number", t.force_number, 0.0, 1.0, true)?;
        if let DtSetting::Fixed(dt) = t.dt {
            c.positive("time.dt", dt)?;
            let limit = t.cfl * h / f.sound_speed;
            if dt > limit * (1.0 + 1e-9) {
                return Err(c.fail(
                    "time.dt",
                    dt,
                    format!(
                        "must be ≤ the acoustic limit time.cfl·h/c = {limit:.3e} s (or \"auto\")"
                    ),
                ));
            }
        }
        let o = &self.output;
        c.positive("output.sample_every", o.sample_every)?;
        c.within("output.vtk_every", o.vtk_every, 0.0, f64::MAX, false)?;
        if o.profile_bins > 10_000 {
            return Err(c.fail(
                "output.profile_bins",
                o.profile_bins,
                "allowed range [0, 10000]",
            ));
        }
        let g = &self.guards;
        c.within("guards.density_min", g.density_min, 0.0, 1.0, true)?;
        if g.density_min >= 1.0 {
            return Err(c.fail("guards.density_min", g.density_min, "allowed range (0, 1)"));
        }
        c.within("guards.density_max", g.density_max, 1.0, 10.0, true)?;
        Ok(())
    }

    /// The effective case as TOML, every default filled in.
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("a case always serialises")
    }

    /// Smoothing length h [m].
    pub fn h(&self) -> f64 {
        self.domain.dx * self.domain.h_over_dx
    }

    /// Fluid lattice size (columns, rows).
    pub fn fluid_lattice(&self) -> (usize, usize) {
        let d = &self.domain;
        (
            (d.length / d.dx).round() as usize,
            (d.height / d.dx).round() as usize,
        )
    }

    /// Quantities derived from the case, for `fibersph check` and the run log.
    pub fn derived(&self) -> Derived {
        let (nx, ny) = self.fluid_lattice();
        let h = self.h();
        let nu = self.fluid.viscosity / self.fluid.density;
        let c = self.fluid.sound_speed;
        let g_max = self
            .body_force
            .g_x
            .max_abs(self.time.t_end)
            .hypot(self.body_force.g_y);
        // Velocity scale: the smaller of free acceleration over the run and the laminar
        // (Poiseuille) centreline velocity under the largest force.
        let free = self.body_force.g_x.integral(self.time.t_end).abs();
        let laminar = g_max * self.domain.height.powi(2) / (8.0 * nu);
        let u_ref = free.min(laminar);
        let acoustic = self.time.cfl * h / (c + u_ref);
        let viscous = self.time.viscous_number * h * h / nu;
        let force = if g_max > 0.0 {
            self.time.force_number * (h / g_max).sqrt()
        } else {
            f64::INFINITY
        };
        let (dt, binding) = match self.time.dt {
            DtSetting::Fixed(dt) => (dt, DtLimit::Fixed),
            DtSetting::Auto(_) => DtLimit::pick(acoustic, viscous, force),
        };
        Derived {
            n_fluid: nx * ny,
            n_wall: match self.walls.model {
                WallModel::Particles => 2 * nx * self.walls.rows as usize,
                WallModel::Mirror => 0,
            },
            h,
            mass: self.fluid.density * self.domain.dx * self.domain.dx,
            nu,
            u_ref,
            reynolds: u_ref * self.domain.height / nu,
            mach: u_ref / c,
            dt_acoustic: acoustic,
            dt_viscous: viscous,
            dt_force: force,
            dt,
            binding,
            steps_estimate: (self.time.t_end / dt).ceil() as u64,
        }
    }
}

/// Which criterion sets the time step.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum DtLimit {
    /// Fixed by the case (`time.dt`).
    Fixed,
    /// cfl·h/(c + |u|max).
    Acoustic,
    /// viscous_number·h²/ν.
    Viscous,
    /// force_number·√(h/|a|max).
    Force,
}

impl DtLimit {
    /// The smallest of three limits and which one it is.
    pub fn pick(acoustic: f64, viscous: f64, force: f64) -> (f64, DtLimit) {
        let mut best = (acoustic, DtLimit::Acoustic);
        if viscous < best.0 {
            best = (viscous, DtLimit::Viscous);
        }
        if force < best.0 {
            best = (force, DtLimit::Force);
        }
        best
    }

    /// Lower-case name.
    pub fn name(self) -> &'static str {
        match self {
            DtLimit::Fixed => "fixed",
            DtLimit::Acoustic => "acoustic",
            DtLimit::Viscous => "viscous",
            DtLimit::Force => "force",
        }
    }
}

/// Derived quantities of a case (estimates where stated).
#[derive(Debug, Clone, Serialize)]
pub struct Derived {
    pub n_fluid: usize,
    pub n_wall: usize,
    /// Smoothing length [m].
    pub h: f64,
    /// Particle mass ρ0·dx² [kg per m of depth].
    pub mass: f64,
    /// Kinematic viscosity [m²/s].
    pub nu: f64,
    /// Velocity scale estimate [m/s]: min(∫g dt, g_max H²/(8ν)).
    pub u_ref: f64,
    /// u_ref·H/ν [-].
    pub reynolds: f64,
    /// u_ref/c [-].
    pub mach: f64,
    pub dt_acoustic: f64,
    pub dt_viscous: f64,
    pub dt_force: f64,
    /// The time step at the start (auto: the smallest limit at u_ref and g_max) [s].
    pub dt: f64,
    pub binding: DtLimit,
    pub steps_estimate: u64,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn builtins_parse_and_validate() {
        for (name, _, text) in BUILTIN {
            let c = parse(text, name, &[]).unwrap_or_else(|e| panic!("{name}: {e}"));
            // The effective case round-trips.
            let again = parse(&c.to_toml(), name, &[]).unwrap();
            assert_eq!(c, again, "{name}");
        }
    }

    #[test]
    fn overrides_apply_and_validate() {
        let text = builtin("channel").unwrap();
        let c = parse(
            text,
            "channel",
            &[
                "time.t_end=0.5".into(),
                "time.dt=1e-6".into(),
                "body_force.g_x=2".into(),
            ],
        )
        .unwrap();
        assert_eq!(c.time.t_end, 0.5);
        assert_eq!(c.time.dt, DtSetting::Fixed(1e-6));
        assert_eq!(c.body_force.g_x, Schedule::Constant(2.0));
        let e = parse(text, "channel", &["domain.dx=-1".into()]).unwrap_err();
        assert_eq!(e.key(), Some("domain.dx"), "{e}");
        assert!(e.to_string().contains("channel"));
        let e = parse(text, "channel", &["time.dt=1e-3".into()]).unwrap_err();
        assert_eq!(e.key(), Some("time.dt"), "{e}");
        let e = parse(text, "channel", &["time.typo=1".into()]).unwrap_err();
        assert!(e.to_string().contains("typo"), "{e}");
        assert!(parse(text, "channel", &["nokey".into()]).is_err());
    }

    #[test]
    fn paper_channel_derived() {
        let c = parse(builtin("channel").unwrap(), "channel", &[]).unwrap();
        let d = c.derived();
        assert_eq!(d.n_fluid, 36_000);
        assert_eq!(d.n_wall, 0);
        let c = parse(
            builtin("channel").unwrap(),
            "channel",
            &["walls.model=particles".into()],
        )
        .unwrap();
        assert_eq!(c.derived().n_wall, 2_400);
        assert!((d.mass - 1e-3).abs() < 1e-15);
        assert_eq!(d.binding, DtLimit::Acoustic);
    }
}
