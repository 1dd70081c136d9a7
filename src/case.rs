//! Case files: TOML with `version = 1`, every table `deny_unknown_fields`, SI units.
//!
//! Loading goes: text → TOML table → `--set key=value` overrides → typed [`Case`] →
//! [`Case::validate`]. Every error names the file (or built-in case), the key, the value and
//! the allowed range. The built-in cases live in `cases/*.toml` and are embedded in the binary.

use crate::boundary::body_force::Schedule;
use crate::boundary::walls::{ImageVelocity, WallModel};
use crate::fiber::pressure::FiberPressure;
use serde::{Deserialize, Serialize};
use std::fmt;
use std::path::Path;

pub mod keys;

/// The case-file format this build reads.
pub const CASE_VERSION: u32 = 1;

/// Built-in cases: (name, one-line description, TOML text).
pub const BUILTIN: &[(&str, &str, &str)] = &[
    (
        "demo",
        "the default case: the paper's 3.3 cm fiber in its channel at dx = 2 mm, to t = 1.5 s",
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
    (
        "cantilever",
        "clamped 4 cm fiber under a tip load alpha = P L^2/EI, damped to equilibrium, no fluid",
        include_str!("../cases/cantilever.toml"),
    ),
    (
        "vibration",
        "the paper's 5 cm fiber, midpoint fixed, vibrating freely in vacuum",
        include_str!("../cases/vibration.toml"),
    ),
    (
        "paper-rigid-2.0",
        "the paper's rigid 2.0 cm fiber (all held) in its channel, dx = 1 mm, to t = 4 s",
        include_str!("../cases/paper-rigid-2.0.toml"),
    ),
    (
        "paper-flex-3.3",
        "the paper's flexible 3.3 cm fiber (midpoint clamped), dx = 1 mm, to t = 4 s",
        include_str!("../cases/paper-flex-3.3.toml"),
    ),
    (
        "paper-flex-5.0",
        "the paper's flexible 5.0 cm fiber (midpoint clamped), dx = 1 mm, to t = 4 s",
        include_str!("../cases/paper-flex-5.0.toml"),
    ),
    (
        "paper-flex-8.0",
        "the paper's flexible 8.0 cm fiber (midpoint clamped), dx = 1 mm, to t = 4 s",
        include_str!("../cases/paper-flex-8.0.toml"),
    ),
];

/// A simulation case. Every key's unit, default, allowed range and meaning are in
/// [`keys::KEYS`] (`fibersph cases keys`, docs/case-keys.md).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Case {
    /// Case-file format version.
    /// Key `version` of [`keys::KEYS`] (default, range, meaning).
    pub version: u32,
    /// Short name, used for the default output directory.
    /// Key `name` of [`keys::KEYS`] (default, range, meaning).
    #[serde(default = "d::name")]
    pub name: String,
    /// Free text.
    /// Key `description` of [`keys::KEYS`] (default, range, meaning).
    #[serde(default = "d::description")]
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
    #[serde(default)]
    pub porous: Porous,
    pub time: Time,
    #[serde(default)]
    pub output: Output,
    #[serde(default)]
    pub guards: Guards,
    /// Fibers (EBG chains), `[[fiber]]` tables; none by default.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub fiber: Vec<FiberCase>,
    /// External loads on fibers, for validation cases.
    #[serde(default)]
    pub load: Load,
}

/// How a fiber is held (docs/method.md §2.6, §2.7).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Constraint {
    /// Nothing held.
    Free,
    /// A fixed midpoint: the centre particle for an odd count, the two central ones
    /// for an even count (which also fixes the tangent there). So with an odd count the fiber
    /// can turn about its midpoint like a pin, with an even one it cannot: which of the two a
    /// case gets depends on L/dx (docs/method.md §2.6).
    Midpoint,
    /// The midpoint and the tangent there held, whatever the count: for an odd count the
    /// centre particle held and its two neighbours tied across the rest axis (they move
    /// together normal to it, so the chord between them keeps its direction and the fiber
    /// still bends through the centre), for an even count the two central ones held (as
    /// `midpoint`). The fiber cannot turn about its midpoint at any spacing.
    MidpointClamped,
    /// The start is clamped: particles 0 and 1 held, the clamp point at their midpoint
    /// (position and tangent held there).
    ClampedStart,
    /// Every particle held (the paper's rigid 2.0 cm fiber).
    Rigid,
}

impl Constraint {
    /// Whether the fiber is held at its midpoint (pinned or clamped).
    pub fn holds_midpoint(self) -> bool {
        matches!(self, Self::Midpoint | Self::MidpointClamped)
    }
}

/// Where a fiber's row of particles ends (docs/method.md §2.9). Each particle carries one
/// spacing ds of the fiber: the fluid sees the row as a plate N ds long.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Ends {
    /// A particle at each end of L, N = L/dx + 1 (the paper's): the row covers L + ds, half a
    /// spacing past each end.
    #[default]
    AtEnds,
    /// Each particle at the middle of its L/N of the fiber, N = L/dx: the row covers L; the
    /// end particles sit ds/2 inside the ends.
    Inset,
}

/// Tension stiffness: a number [N per m of depth] or "auto".
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum Stiffness {
    Value(f64),
    Auto(AutoWord),
}

/// One fiber: a straight chain of particles at rest.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FiberCase {
    /// Length L [m].
    /// Key `fiber.N.length` of [`keys::KEYS`] (default, range, meaning).
    pub length: f64,
    /// Number of particles; `None`: the one that makes the spacing dx.
    /// Key `fiber.N.count` of [`keys::KEYS`] (default, range, meaning).
    #[serde(default)]
    pub count: Option<u32>,
    /// Position of the midpoint (of the clamp point for `clamped-start`) [m].
    /// Key `fiber.N.center` of [`keys::KEYS`] (default, range, meaning).
    pub center: [f64; 2],
    /// Direction from the first to the last particle [deg from +x].
    /// Key `fiber.N.angle` of [`keys::KEYS`] (default, range, meaning).
    #[serde(default = "d::fiber_angle")]
    pub angle: f64,
    /// Bending rigidity EI [N m² per m of depth].
    /// Key `fiber.N.ei` of [`keys::KEYS`] (default, range, meaning).
    #[serde(default = "d::fiber_ei")]
    pub ei: f64,
    /// Tension stiffness EA [N per m of depth], or "auto".
    /// Key `fiber.N.ea` of [`keys::KEYS`] (default, range, meaning).
    #[serde(default = "d::fiber_ea")]
    pub ea: Stiffness,
    /// Factor c_m on the moment of Eq. (18) [-].
    /// Key `fiber.N.c_m` of [`keys::KEYS`] (default, range, meaning).
    #[serde(default = "d::fiber_c_m")]
    pub c_m: f64,
    /// Particle mass [kg per m of depth]; `None`: ρ0·dx².
    /// Key `fiber.N.mass` of [`keys::KEYS`] (default, range, meaning).
    #[serde(default)]
    pub mass: Option<f64>,
    /// How the fiber is held.
    /// Key `fiber.N.constraint` of [`keys::KEYS`] (default, range, meaning).
    #[serde(default = "d::fiber_constraint")]
    pub constraint: Constraint,
    /// Where the row of particles ends.
    /// Key `fiber.N.ends` of [`keys::KEYS`] (default, range, meaning).
    #[serde(default = "d::fiber_ends")]
    pub ends: Ends,
    /// Velocity damping rate [1/s].
    /// Key `fiber.N.damping` of [`keys::KEYS`] (default, range, meaning).
    #[serde(default = "d::fiber_damping")]
    pub damping: f64,
    /// Initial transverse deflection amplitude [m].
    /// Key `fiber.N.initial_deflection` of [`keys::KEYS`] (default, range, meaning).
    #[serde(default = "d::fiber_initial_deflection")]
    pub initial_deflection: f64,
}

/// Where a fiber's particles start.
#[derive(Debug, Clone, PartialEq)]
pub struct FiberLayout {
    /// Particle positions in chain order [m].
    pub positions: Vec<(f64, f64)>,
    /// Which particles the constraint holds.
    pub held: Vec<bool>,
    /// Two particles (chain order) whose motion normal to the rest axis is tied: their normal
    /// accelerations are replaced by their mean, so the chord between them keeps its
    /// direction while both move freely along it and together across it (`midpoint-clamped`
    /// with an odd count: the neighbours of the held centre, so the tangent there is held
    /// and the fiber still bends through it).
    pub tied: Option<[usize; 2]>,
    /// Rest spacing [m].
    pub spacing: f64,
    /// Unit vector from the first to the last particle.
    pub axis: [f64; 2],
    /// The point the deflection is measured from (the clamp point or the midpoint) [m].
    pub origin: [f64; 2],
    /// Length from `origin` to the last particle [m] (L, or L/2 for a held midpoint).
    pub free_length: f64,
}

impl FiberCase {
    /// What the constraint does to a fiber of `n` particles, in words: a `midpoint` holds
    /// a pin for an odd count and a clamp for an even one (docs/method.md §2.6).
    pub fn holding(&self, n: usize) -> &'static str {
        match self.constraint {
            Constraint::Free => "nothing held",
            Constraint::Rigid => "the whole fiber held",
            Constraint::ClampedStart => "clamped at the start (position and tangent)",
            Constraint::MidpointClamped if n % 2 == 1 => {
                "clamped at the midpoint (the centre held, its neighbours tied across the \
                 axis: position and tangent)"
            }
            Constraint::MidpointClamped => "clamped at the midpoint (position and tangent)",
            Constraint::Midpoint if n % 2 == 1 => {
                "a pin at the midpoint: the fiber can turn about it (odd count; \
                 \"midpoint-clamped\" holds the tangent too)"
            }
            Constraint::Midpoint => {
                "the midpoint between the two central particles, and so the tangent there \
                 (even count)"
            }
        }
    }

    /// Particle count: `count`, or the one that makes the spacing dx.
    pub fn particle_count(&self, dx: f64) -> usize {
        match self.count {
            Some(n) => n as usize,
            None => match (self.constraint, self.ends) {
                (Constraint::ClampedStart, _) => ((self.length / dx + 1.5).round() as usize).max(3),
                (_, Ends::Inset) => ((self.length / dx).round() as usize).max(3),
                (_, Ends::AtEnds) => ((self.length / dx + 1.0).round() as usize).max(3),
            },
        }
    }

    /// The initial layout (straight, plus the initial deflection) for spacing hint `dx`.
    pub fn layout(&self, dx: f64) -> FiberLayout {
        let n = self.particle_count(dx);
        let a = self.angle.to_radians();
        let axis = [a.cos(), a.sin()];
        let normal = [-axis[1], axis[0]];
        let (spacing, s0, origin_s, free_length) = match self.constraint {
            // Particle k at s = (k − ½) ds from the clamp point; the last at s = L.
            Constraint::ClampedStart => {
                let ds = self.length / (n as f64 - 1.5);
                (ds, -0.5 * ds, 0.0, self.length)
            }
            // Particle k at s = (k + ½) ds − L/2; the deflection from the held midpoint or
            // from the first particle.
            _ if self.ends == Ends::Inset => {
                let ds = self.length / n as f64;
                let half = 0.5 * self.length;
                let (origin, free) = if self.constraint.holds_midpoint() {
                    (0.0, half - 0.5 * ds)
                } else {
                    (-half + 0.5 * ds, self.length - ds)
                };
                (ds, -half + 0.5 * ds, origin, free)
            }
            _ => {
                let ds = self.length / (n as f64 - 1.0);
                let half = 0.5 * self.length;
                let free = if self.constraint.holds_midpoint() {
                    half
                } else {
                    self.length
                };
                let origin = if self.constraint.holds_midpoint() {
                    0.0
                } else {
                    -half
                };
                (ds, -half, origin, free)
            }
        };
        let mut held = vec![false; n];
        let mut tied = None;
        match self.constraint {
            Constraint::Free => {}
            Constraint::Rigid => held.iter_mut().for_each(|h| *h = true),
            Constraint::ClampedStart => {
                held[0] = true;
                held[1] = true;
            }
            Constraint::Midpoint => {
                if n % 2 == 1 {
                    held[n / 2] = true;
                } else {
                    held[n / 2 - 1] = true;
                    held[n / 2] = true;
                }
            }
            Constraint::MidpointClamped => {
                if n % 2 == 1 {
                    held[n / 2] = true;
                    tied = Some([n / 2 - 1, n / 2 + 1]);
                } else {
                    held[n / 2 - 1] = true;
                    held[n / 2] = true;
                }
            }
        }
        // Deflection shape of a uniformly loaded cantilever, w(ξ) = A(ξ⁴ − 4ξ³ + 6ξ²)/3,
        // ξ = distance from the held point over the free length.
        let positions = (0..n)
            .map(|k| {
                let s = s0 + k as f64 * spacing;
                let xi = ((s - origin_s).abs() / free_length).min(1.0);
                let w = match self.constraint {
                    Constraint::Midpoint | Constraint::MidpointClamped => 1.0,
                    Constraint::ClampedStart if k >= 2 => 1.0,
                    _ => 0.0,
                } * self.initial_deflection
                    * (xi.powi(4) - 4.0 * xi.powi(3) + 6.0 * xi * xi)
                    / 3.0;
                (
                    self.center[0] + s * axis[0] + w * normal[0],
                    self.center[1] + s * axis[1] + w * normal[1],
                )
            })
            .collect();
        FiberLayout {
            positions,
            held,
            tied,
            spacing,
            axis,
            origin: [
                self.center[0] + origin_s * axis[0],
                self.center[1] + origin_s * axis[1],
            ],
            free_length,
        }
    }
}

/// External loads on every fiber (validation cases).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Load {
    /// Dead tip load P = α·EI/L² [-].
    /// Key `load.alpha` of [`keys::KEYS`] (default, range, meaning).
    #[serde(default = "d::load_alpha")]
    pub alpha: f64,
    /// Uniform load [N per m of length, per m of depth].
    /// Key `load.uniform` of [`keys::KEYS`] (default, range, meaning).
    #[serde(default = "d::load_uniform")]
    pub uniform: [f64; 2],
    /// Index of the particle that carries `point_force`; `None`: no point load.
    /// Key `load.point_index` of [`keys::KEYS`] (default, range, meaning).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub point_index: Option<i64>,
    /// Force on particle `point_index` [N per m of depth].
    /// Key `load.point_force` of [`keys::KEYS`] (default, range, meaning).
    #[serde(default = "d::load_point_force")]
    pub point_force: [f64; 2],
}

/// Channel geometry and resolution.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Domain {
    /// Period in x, the channel length [m].
    /// Key `domain.length` of [`keys::KEYS`] (default, range, meaning).
    pub length: f64,
    /// Distance between the walls [m].
    /// Key `domain.height` of [`keys::KEYS`] (default, range, meaning).
    pub height: f64,
    /// Particle spacing dx [m].
    /// Key `domain.dx` of [`keys::KEYS`] (default, range, meaning).
    pub dx: f64,
    /// Smoothing length over spacing, h/dx [-].
    /// Key `domain.h_over_dx` of [`keys::KEYS`] (default, range, meaning).
    #[serde(default = "d::domain_h_over_dx")]
    pub h_over_dx: f64,
}

/// Fluid properties.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Fluid {
    /// Fill the channel with fluid particles.
    /// Key `fluid.enabled` of [`keys::KEYS`] (default, range, meaning).
    #[serde(default = "d::fluid_enabled")]
    pub enabled: bool,
    /// Reference density ρ0 [kg/m³].
    /// Key `fluid.density` of [`keys::KEYS`] (default, range, meaning).
    #[serde(default = "d::fluid_density")]
    pub density: f64,
    /// Dynamic viscosity μ [Pa s].
    /// Key `fluid.viscosity` of [`keys::KEYS`] (default, range, meaning).
    #[serde(default = "d::fluid_viscosity")]
    pub viscosity: f64,
    /// Speed of sound c of Eq. (11) [m/s].
    /// Key `fluid.sound_speed` of [`keys::KEYS`] (default, range, meaning).
    #[serde(default = "d::fluid_sound_speed")]
    pub sound_speed: f64,
    /// δ of the δ-SPH density diffusion in Eq. (9) [-].
    /// Key `fluid.density_diffusion` of [`keys::KEYS`] (default, range, meaning).
    #[serde(default = "d::fluid_density_diffusion")]
    pub density_diffusion: f64,
    /// A of the particle shifting [-].
    /// Key `fluid.shifting` of [`keys::KEYS`] (default, range, meaning).
    #[serde(default = "d::fluid_shifting")]
    pub shifting: f64,
    /// Background pressure p_b of the transport-velocity shift [Pa].
    /// Key `fluid.background_pressure` of [`keys::KEYS`] (default, range, meaning).
    #[serde(default = "d::fluid_background_pressure")]
    pub background_pressure: f64,
    /// Width of the band at each wall where the shift acts [m]; 0: everywhere.
    /// Key `fluid.shifting_band` of [`keys::KEYS`] (default, range, meaning).
    #[serde(default = "d::fluid_shifting_band")]
    pub shifting_band: f64,
    /// Distance from the fibers beyond which the band's shift also acts in the bulk [m].
    /// Key `fluid.shifting_fiber_clearance` of [`keys::KEYS`] (default, range, meaning).
    #[serde(default = "d::fluid_shifting_fiber_clearance")]
    pub shifting_fiber_clearance: f64,
    /// Uniform offset P0 of the pressure of Eq. (11) [Pa].
    /// Key `fluid.pressure_offset` of [`keys::KEYS`] (default, range, meaning).
    #[serde(default = "d::fluid_pressure_offset")]
    pub pressure_offset: f64,
    /// Hold the particles' total volume Σ m/ρ at its initial value.
    /// Key `fluid.volume_correction` of [`keys::KEYS`] (default, range, meaning).
    #[serde(default = "d::fluid_volume_correction")]
    pub volume_correction: bool,
    /// Hold the band's mean density at the rest's instead.
    /// Key `fluid.volume_correction_in_band` of [`keys::KEYS`] (default, range, meaning).
    #[serde(default = "d::fluid_volume_correction_in_band")]
    pub volume_correction_in_band: bool,
    /// Where a fiber particle's pressure in Eq. (12) comes from.
    /// Key `fluid.fiber_pressure` of [`keys::KEYS`] (default, range, meaning).
    #[serde(default = "d::fluid_fiber_pressure")]
    pub fiber_pressure: FiberPressure,
}

/// Solid walls at y = 0 and y = height.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Walls {
    /// Wall treatment.
    /// Key `walls.model` of [`keys::KEYS`] (default, range, meaning).
    #[serde(default = "d::walls_model")]
    pub model: WallModel,
    /// Accept `model = "particles"` under a flow along the walls.
    /// Key `walls.allow_sliding` of [`keys::KEYS`] (default, range, meaning).
    #[serde(default = "d::walls_allow_sliding")]
    pub allow_sliding: bool,
    /// The streamwise velocity of a mirror image in the viscous term.
    /// Key `walls.image_velocity` of [`keys::KEYS`] (default, range, meaning).
    #[serde(default = "d::walls_image_velocity")]
    pub image_velocity: ImageVelocity,
    /// Wall-particle rows per side, and the depth of the search band [dx].
    /// Key `walls.rows` of [`keys::KEYS`] (default, range, meaning).
    #[serde(default = "d::walls_rows")]
    pub rows: u32,
}

/// The interparticle force of Eq. (13).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CohesionCase {
    /// Switch Eq. (13) on or off.
    /// Key `cohesion.enabled` of [`keys::KEYS`] (default, range, meaning).
    #[serde(default = "d::cohesion_enabled")]
    pub enabled: bool,
    /// s_ab of Eq. (13) [m/s²].
    /// Key `cohesion.strength` of [`keys::KEYS`] (default, range, meaning).
    #[serde(default = "d::cohesion_strength")]
    pub strength: f64,
    /// k in the range kh of Eq. (13) [-].
    /// Key `cohesion.k` of [`keys::KEYS`] (default, range, meaning).
    #[serde(default = "d::cohesion_k")]
    pub k: f64,
    /// Whether wall particles and images are partners of Eq. (13).
    /// Key `cohesion.with_walls` of [`keys::KEYS`] (default, range, meaning).
    #[serde(default = "d::cohesion_with_walls")]
    pub with_walls: bool,
    /// Whether fiber particles are partners of Eq. (13) (fluid–fiber and fiber–fiber pairs).
    /// Key `cohesion.with_fibers` of [`keys::KEYS`] (default, range, meaning).
    #[serde(default = "d::cohesion_with_fibers")]
    pub with_fibers: bool,
}

impl CohesionCase {
    /// The Eq. (13) factor of a wall particle or mirror image: 1 with `with_walls`, else 0.
    pub fn wall_factor(&self) -> f64 {
        if self.with_walls {
            1.0
        } else {
            0.0
        }
    }

    /// The Eq. (13) factor of a fiber particle: 1 with `with_fibers`, else 0.
    pub fn fiber_factor(&self) -> f64 {
        if self.with_fibers {
            1.0
        } else {
            0.0
        }
    }
}

/// The porous damping layer of Eqs. (23)–(25) (docs/method.md §2.8).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Porous {
    /// Damp u_y in the porous layer.
    /// Key `porous.enabled` of [`keys::KEYS`] (default, range, meaning).
    #[serde(default = "d::porous_enabled")]
    pub enabled: bool,
    /// Start of the layer in x [m].
    /// Key `porous.x_start` of [`keys::KEYS`] (default, range, meaning).
    #[serde(default = "d::porous_x_start")]
    pub x_start: f64,
    /// Thickness of the layer in x [m].
    /// Key `porous.thickness` of [`keys::KEYS`] (default, range, meaning).
    #[serde(default = "d::porous_thickness")]
    pub thickness: f64,
    /// Porosity n_w [-].
    /// Key `porous.porosity` of [`keys::KEYS`] (default, range, meaning).
    #[serde(default = "d::porous_porosity")]
    pub porosity: f64,
    /// Grain diameter d [m].
    /// Key `porous.grain_diameter` of [`keys::KEYS`] (default, range, meaning).
    #[serde(default = "d::porous_grain_diameter")]
    pub grain_diameter: f64,
}

/// The body force acting on every moving particle.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BodyForce {
    /// g_x(t) [m/s²]: a constant or a piecewise-linear table.
    /// Key `body_force.g_x` of [`keys::KEYS`] (default, range, meaning).
    #[serde(default = "d::body_force_g_x")]
    pub g_x: Schedule,
    /// g_y [m/s²], constant.
    /// Key `body_force.g_y` of [`keys::KEYS`] (default, range, meaning).
    #[serde(default = "d::body_force_g_y")]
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
    /// End time [s].
    /// Key `time.t_end` of [`keys::KEYS`] (default, range, meaning).
    pub t_end: f64,
    /// Time step [s] or "auto".
    /// Key `time.dt` of [`keys::KEYS`] (default, range, meaning).
    #[serde(default = "d::time_dt")]
    pub dt: DtSetting,
    /// Acoustic number [-].
    /// Key `time.cfl` of [`keys::KEYS`] (default, range, meaning).
    #[serde(default = "d::time_cfl")]
    pub cfl: f64,
    /// Viscous number [-].
    /// Key `time.viscous_number` of [`keys::KEYS`] (default, range, meaning).
    #[serde(default = "d::time_viscous_number")]
    pub viscous_number: f64,
    /// Force number [-].
    /// Key `time.force_number` of [`keys::KEYS`] (default, range, meaning).
    #[serde(default = "d::time_force_number")]
    pub force_number: f64,
    /// Fiber sub-steps per time step [-].
    /// Key `time.fiber_substeps` of [`keys::KEYS`] (default, range, meaning).
    #[serde(default = "d::time_fiber_substeps")]
    pub fiber_substeps: u32,
}

/// What is written and how often (intervals in simulated time).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Output {
    /// Interval between rows of `series.csv` [s].
    /// Key `output.sample_every` of [`keys::KEYS`] (default, range, meaning).
    #[serde(default = "d::output_sample_every")]
    pub sample_every: f64,
    /// Interval between ParaView snapshots [s]; 0: the first and last only.
    /// Key `output.vtk_every` of [`keys::KEYS`] (default, range, meaning).
    #[serde(default = "d::output_vtk_every")]
    pub vtk_every: f64,
    /// Bins across the channel for `profile.csv`; 0: none.
    /// Key `output.profile_bins` of [`keys::KEYS`] (default, range, meaning).
    #[serde(default = "d::output_profile_bins")]
    pub profile_bins: u32,
    /// Checkpoint interval: simulated [s] or wall-clock time.
    /// Key `output.checkpoint_every` of [`keys::KEYS`] (default, range, meaning).
    #[serde(default = "d::output_checkpoint_every")]
    pub checkpoint_every: CheckpointEvery,
}

/// Checkpoint interval (`output.checkpoint_every`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum CheckpointEvery {
    /// Simulated time [s].
    Simulated(f64),
    /// Wall-clock time with a unit: "90s", "10min", "2h".
    Wall(String),
}

impl CheckpointEvery {
    /// The wall-clock interval [s], if this is one.
    pub fn wall_seconds(&self) -> Option<Result<f64, String>> {
        match self {
            CheckpointEvery::Simulated(_) => None,
            CheckpointEvery::Wall(s) => {
                let s = s.trim();
                let (num, scale) = if let Some(v) = s.strip_suffix("min") {
                    (v, 60.0)
                } else if let Some(v) = s.strip_suffix('h') {
                    (v, 3600.0)
                } else if let Some(v) = s.strip_suffix('s') {
                    (v, 1.0)
                } else {
                    return Some(Err(format!("`{s}` has no unit: use s, min or h")));
                };
                Some(
                    num.trim()
                        .parse::<f64>()
                        .ok()
                        .filter(|v| v.is_finite() && *v > 0.0)
                        .map(|v| v * scale)
                        .ok_or_else(|| format!("`{s}` is not a positive duration")),
                )
            }
        }
    }
}

/// Divergence guards, checked every step.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Guards {
    /// Smallest allowed ρ/ρ0 of a fluid particle [-].
    /// Key `guards.density_min` of [`keys::KEYS`] (default, range, meaning).
    #[serde(default = "d::guards_density_min")]
    pub density_min: f64,
    /// Largest allowed ρ/ρ0 of a fluid particle [-].
    /// Key `guards.density_max` of [`keys::KEYS`] (default, range, meaning).
    #[serde(default = "d::guards_density_max")]
    pub density_max: f64,
}

/// Each key's serde default, read from [`keys::KEYS`].
mod d {
    use super::*;

    macro_rules! from_table {
        ($($f:ident: $t:ty = $key:literal;)*) => {
            $(pub(super) fn $f() -> $t {
                keys::default_of($key)
            })*
        };
    }

    from_table! {
        name: String = "name";
        description: String = "description";
        fiber_angle: f64 = "fiber.N.angle";
        fiber_ei: f64 = "fiber.N.ei";
        fiber_ea: Stiffness = "fiber.N.ea";
        fiber_c_m: f64 = "fiber.N.c_m";
        fiber_constraint: Constraint = "fiber.N.constraint";
        fiber_ends: Ends = "fiber.N.ends";
        fiber_damping: f64 = "fiber.N.damping";
        fiber_initial_deflection: f64 = "fiber.N.initial_deflection";
        load_alpha: f64 = "load.alpha";
        load_uniform: [f64; 2] = "load.uniform";
        load_point_force: [f64; 2] = "load.point_force";
        domain_h_over_dx: f64 = "domain.h_over_dx";
        fluid_enabled: bool = "fluid.enabled";
        fluid_density: f64 = "fluid.density";
        fluid_viscosity: f64 = "fluid.viscosity";
        fluid_sound_speed: f64 = "fluid.sound_speed";
        fluid_density_diffusion: f64 = "fluid.density_diffusion";
        fluid_shifting: f64 = "fluid.shifting";
        fluid_background_pressure: f64 = "fluid.background_pressure";
        fluid_shifting_band: f64 = "fluid.shifting_band";
        fluid_shifting_fiber_clearance: f64 = "fluid.shifting_fiber_clearance";
        fluid_pressure_offset: f64 = "fluid.pressure_offset";
        fluid_volume_correction: bool = "fluid.volume_correction";
        fluid_volume_correction_in_band: bool = "fluid.volume_correction_in_band";
        fluid_fiber_pressure: FiberPressure = "fluid.fiber_pressure";
        walls_model: WallModel = "walls.model";
        walls_allow_sliding: bool = "walls.allow_sliding";
        walls_image_velocity: ImageVelocity = "walls.image_velocity";
        walls_rows: u32 = "walls.rows";
        cohesion_enabled: bool = "cohesion.enabled";
        cohesion_strength: f64 = "cohesion.strength";
        cohesion_k: f64 = "cohesion.k";
        cohesion_with_walls: bool = "cohesion.with_walls";
        cohesion_with_fibers: bool = "cohesion.with_fibers";
        porous_enabled: bool = "porous.enabled";
        porous_x_start: f64 = "porous.x_start";
        porous_thickness: f64 = "porous.thickness";
        porous_porosity: f64 = "porous.porosity";
        porous_grain_diameter: f64 = "porous.grain_diameter";
        body_force_g_x: Schedule = "body_force.g_x";
        body_force_g_y: f64 = "body_force.g_y";
        time_dt: DtSetting = "time.dt";
        time_cfl: f64 = "time.cfl";
        time_viscous_number: f64 = "time.viscous_number";
        time_force_number: f64 = "time.force_number";
        time_fiber_substeps: u32 = "time.fiber_substeps";
        output_sample_every: f64 = "output.sample_every";
        output_vtk_every: f64 = "output.vtk_every";
        output_profile_bins: u32 = "output.profile_bins";
        output_checkpoint_every: CheckpointEvery = "output.checkpoint_every";
        guards_density_min: f64 = "guards.density_min";
        guards_density_max: f64 = "guards.density_max";
    }
}

/// A section left out of a case file: every key at its default.
impl Default for Fluid {
    fn default() -> Self {
        keys::section_default()
    }
}
impl Default for Walls {
    fn default() -> Self {
        keys::section_default()
    }
}
impl Default for CohesionCase {
    fn default() -> Self {
        keys::section_default()
    }
}
impl Default for BodyForce {
    fn default() -> Self {
        keys::section_default()
    }
}
impl Default for Porous {
    fn default() -> Self {
        keys::section_default()
    }
}
impl Default for Output {
    fn default() -> Self {
        keys::section_default()
    }
}
impl Default for Guards {
    fn default() -> Self {
        keys::section_default()
    }
}
impl Default for Load {
    fn default() -> Self {
        keys::section_default()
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
    /// A valid case that the command asked of it cannot use (a validation of a fiber given a
    /// case without one, a flexible fiber where a rigid one is compared, ...).
    #[error("{source_name}: {why}")]
    Unsuitable { source_name: String, why: String },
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

/// The `--set` overrides that give a run's `case.toml` text the scheme it was started with:
/// `KEY=OLD` for each key whose default changed ([`keys::changed_defaults`]: a key's
/// `before`) that the text does not set: resuming never changes a run's scheme. Empty for a text
/// that names them all, or that does not parse (the parse reports that).
pub fn older_defaults(text: &str) -> Vec<String> {
    let Ok(table) = text.parse::<toml::Table>() else {
        return Vec::new();
    };
    keys::changed_defaults()
        .filter(|(key, _)| {
            let mut node = Some(&table);
            let parts: Vec<&str> = key.split('.').collect();
            for p in &parts[..parts.len() - 1] {
                node = node.and_then(|t| t.get(*p)).and_then(|v| v.as_table());
            }
            node.and_then(|t| t.get(*parts.last().unwrap())).is_none()
        })
        .map(|(key, old)| format!("{key}={old}"))
        .collect()
}

/// Parses the `case.toml` text that a run wrote, as the case that run ran: [`parse`] with
/// [`older_defaults`] before `overrides`, so that a key whose default changed since keeps
/// the value the run had. Every reader of a run's case goes through this.
pub fn parse_run_case(
    text: &str,
    source_name: &str,
    overrides: &[String],
) -> Result<Case, CaseError> {
    let mut set = older_defaults(text);
    set.extend_from_slice(overrides);
    parse(text, source_name, &set)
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
    // `fiber[0].ea` and `fiber.0.ea` both address the first [[fiber]] table.
    let key = key.replace('[', ".").replace(']', "");
    let parts: Vec<&str> = key.split('.').filter(|p| !p.is_empty()).collect();
    let mut cur = table;
    let last = parts.len() - 1;
    let mut i = 0;
    while i < last {
        let here = parts[..=i].join(".");
        let entry = cur
            .entry(parts[i].to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        // An array of tables is indexed by the next part.
        let entry = if entry.is_array() && i + 1 < last {
            let idx: usize = parts[i + 1]
                .parse()
                .map_err(|_| err(&format!("`{here}` is a list: give an index, e.g. {here}.0")))?;
            let items = entry.as_array_mut().expect("checked to be an array");
            let n = items.len();
            i += 1;
            items.get_mut(idx).ok_or_else(|| {
                err(&format!(
                    "`{here}` has {n} entries; index {idx} is out of range"
                ))
            })?
        } else {
            entry
        };
        cur = entry
            .as_table_mut()
            .ok_or_else(|| err(&format!("`{here}` is not a table")))?;
        i += 1;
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
    /// The sections are checked in the order of the case file; the first error is returned.
    pub fn validate(&self, source_name: &str) -> Result<(), CaseError> {
        let c = Checker { source_name };
        if self.version != CASE_VERSION {
            return Err(c.fail("version", self.version, format!("must be {CASE_VERSION}")));
        }
        self.check_domain(&c)?;
        self.check_fluid(&c)?;
        self.check_walls(&c)?;
        self.check_forces(&c)?;
        self.check_porous(&c)?;
        self.check_time(&c)?;
        self.check_output(&c)?;
        self.check_load(&c)?;
        self.check_fibers(&c)?;
        self.check_guards(&c)?;
        self.check_combined(&c)
    }

    /// Checks the domain: spacing, size (whole multiples of dx), lattice size, smoothing length.
    fn check_domain(&self, c: &Checker) -> Result<(), CaseError> {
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
        let cells = (d.length / d.dx) * ((d.height / d.dx) + 2.0 * f64::from(self.walls.rows));
        if cells > 2e8 {
            return Err(c.fail(
                "domain.dx",
                d.dx,
                format!("gives {cells:.3e} lattice sites (fluid and walls); at most 2e8"),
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
        Ok(())
    }

    /// Checks the fluid and its options (the background pressure against the largest time step).
    fn check_fluid(&self, c: &Checker) -> Result<(), CaseError> {
        let f = &self.fluid;
        c.positive("fluid.density", f.density)?;
        c.positive("fluid.viscosity", f.viscosity)?;
        c.positive("fluid.sound_speed", f.sound_speed)?;
        if !(0.0..=1.0).contains(&f.density_diffusion) {
            return Err(c.fail(
                "fluid.density_diffusion",
                f.density_diffusion,
                "allowed range [0, 1] (δ of δ-SPH; 0.1 is usual, 0 switches it off)",
            ));
        }
        if !(0.0..=10.0).contains(&f.shifting) {
            return Err(c.fail(
                "fluid.shifting",
                f.shifting,
                "allowed range [0, 10] (A of the particle shifting; 2 is usual, 0 switches it off)",
            ));
        }
        // The shift of one step, 2 p_b Δt²/ρ0, is a diffusion of the particle positions: it ran
        // stably at 0.5 h² (p_b = 4 ρ0 c² at the acoustic limit, the channel to t = 1.5 s) and
        // diverged at 1.25 h² (t = 0.019 s). Δt is the largest step the case takes: the fixed
        // one, or the acoustic limit at rest.
        let dt_max = match self.time.dt {
            DtSetting::Fixed(dt) => dt,
            DtSetting::Auto(_) => {
                crate::integrate::acoustic_limit(self.time.cfl, self.h(), f.sound_speed, 0.0)
            }
        };
        // (With a relative margin for rounding: 4 ρ0 c² at cfl 0.25 is allowed.)
        let pb_max = 0.25 * f.density * self.h().powi(2) / (dt_max * dt_max) * (1.0 + 1e-9);
        if dt_max.is_finite() && dt_max > 0.0 && !(0.0..=pb_max).contains(&f.background_pressure) {
            return Err(c.fail(
                "fluid.background_pressure",
                f.background_pressure,
                format!(
                    "allowed range [0, {pb_max:.3e}] Pa at this time step (Δt = {dt_max:.3e} s: the \
                     shift 2 p_b Δt²/ρ0 of one step at most 0.5 h²); ρ0 c² = {:.3e} is usual, \
                     0 switches it off",
                    f.density * f.sound_speed * f.sound_speed
                ),
            ));
        }
        let half = 0.5 * self.domain.height;
        if !(0.0..=half).contains(&f.shifting_band) {
            return Err(c.fail(
                "fluid.shifting_band",
                f.shifting_band,
                format!(
                    "allowed range [0, height/2 = {half}] m: the width of the band next to each \
                     wall where the shifting acts, 0 for everywhere"
                ),
            ));
        }
        let clearance = f.shifting_fiber_clearance;
        let h = self.h();
        if clearance != 0.0 && !(clearance >= 2.0 * h && clearance <= half) {
            return Err(c.fail(
                "fluid.shifting_fiber_clearance",
                clearance,
                format!(
                    "allowed: 0 (off) or [2h = {:.3e}, height/2 = {half}] m, the distance from \
                     every fiber particle beyond which the shift acts in the bulk",
                    2.0 * h
                ),
            ));
        }
        if clearance > 0.0 && f.shifting_band <= 0.0 {
            return Err(c.fail(
                "fluid.shifting_fiber_clearance",
                clearance,
                "allowed only with fluid.shifting_band > 0 (without a band the shift acts \
                 everywhere already)",
            ));
        }
        let p0_max = f.density * f.sound_speed * f.sound_speed;
        if !(0.0..=p0_max).contains(&f.pressure_offset) {
            return Err(c.fail(
                "fluid.pressure_offset",
                f.pressure_offset,
                format!(
                    "allowed range [0, ρ0 c² = {p0_max:.3e}] Pa (the equation of state's own \
                     scale; Adami et al. 2013 use ρ0 c²), 0 switches it off"
                ),
            ));
        }
        if f.volume_correction && self.walls.model != WallModel::Mirror {
            return Err(c.fail(
                "fluid.volume_correction",
                f.volume_correction,
                "allowed only with walls.model = \"mirror\" (built and measured with mirror walls only)",
            ));
        }
        if f.volume_correction_in_band && !(f.volume_correction && f.shifting_band > 0.0) {
            return Err(c.fail(
                "fluid.volume_correction_in_band",
                f.volume_correction_in_band,
                "allowed only with fluid.volume_correction = true and fluid.shifting_band > 0 \
                 (it holds the band's mean density at the rest's)",
            ));
        }
        Ok(())
    }

    /// Checks the walls.
    fn check_walls(&self, c: &Checker) -> Result<(), CaseError> {
        let d = &self.domain;
        let min_rows = 3u32.max((2.0 * d.h_over_dx - 1e-9).ceil() as u32);
        if self.walls.rows < min_rows || self.walls.rows > 10 {
            return Err(c.fail(
                "walls.rows",
                self.walls.rows,
                format!("allowed range [{min_rows}, 10] (rows·dx must cover the support 2h)"),
            ));
        }
        let driven = match &self.body_force.g_x {
            Schedule::Constant(g) => *g != 0.0,
            Schedule::Table(points) => points.iter().any(|p| p[1] != 0.0),
        };
        if self.walls.model == WallModel::Particles
            && self.walls.image_velocity != ImageVelocity::Mirror
        {
            return Err(c.fail(
                "walls.image_velocity",
                "\"balance\"",
                "an image velocity of the mirror walls: needs walls.model = \"mirror\" \
                 (allowed with \"particles\": \"mirror\", the default)",
            ));
        }
        if self.walls.model == WallModel::Particles
            && self.fluid.enabled
            && driven
            && !self.walls.allow_sliding
        {
            return Err(c.fail(
                "walls.model",
                "\"particles\"",
                "refused for a fluid driven along the walls (body_force.g_x not zero): a fluid \
                 row sliding over the fixed wall particles feels a corrugated wall, and the \
                 paper's channel at dx = 2 mm diverges at t = 0.216 s (h = dx) or takes a wall \
                 force 10-30 times the laminar one in the first 0.1 s (h = 1.3 dx); use \
                 \"mirror\" (allowed: \"mirror\"; \"particles\" at rest, or with \
                 walls.allow_sliding = true for tests of the code)",
            ));
        }
        Ok(())
    }

    /// Checks Eq. (13) and the body force (Eq. 2).
    fn check_forces(&self, c: &Checker) -> Result<(), CaseError> {
        let co = &self.cohesion;
        c.within("cohesion.strength", co.strength, 0.0, 1e6, false)?;
        c.within("cohesion.k", co.k, 0.0, 2.0, true)?;
        if let Err(m) = self.body_force.g_x.check() {
            return Err(c.fail("body_force.g_x", format!("{:?}", self.body_force.g_x), m));
        }
        if !self.body_force.g_y.is_finite() {
            return Err(c.fail("body_force.g_y", self.body_force.g_y, "must be finite"));
        }
        Ok(())
    }

    /// Checks the porous layer (its values must be numbers also when it is off).
    fn check_porous(&self, c: &Checker) -> Result<(), CaseError> {
        let d = &self.domain;
        let po = &self.porous;
        if po.enabled {
            c.within("porous.x_start", po.x_start, 0.0, d.length, false)?;
            if po.x_start >= d.length {
                return Err(c.fail(
                    "porous.x_start",
                    po.x_start,
                    format!("allowed range [0, {})", d.length),
                ));
            }
            c.within("porous.thickness", po.thickness, 0.0, d.length, true)?;
            c.within("porous.porosity", po.porosity, 0.0, 1.0, true)?;
            if po.porosity >= 1.0 {
                return Err(c.fail("porous.porosity", po.porosity, "allowed range (0, 1)"));
            }
            c.positive("porous.grain_diameter", po.grain_diameter)?;
        } else {
            // Off, its values are not used, but they are kept (and written back) as given:
            // they must at least be numbers.
            for (key, v) in [
                ("porous.x_start", po.x_start),
                ("porous.thickness", po.thickness),
                ("porous.porosity", po.porosity),
                ("porous.grain_diameter", po.grain_diameter),
            ] {
                if !v.is_finite() {
                    return Err(c.fail(
                        key,
                        v,
                        "must be finite (also with porous.enabled = false)",
                    ));
                }
            }
        }
        Ok(())
    }

    /// Checks the time keys (a fixed dt within the acoustic limit).
    fn check_time(&self, c: &Checker) -> Result<(), CaseError> {
        let f = &self.fluid;
        let h = self.h();
        let t = &self.time;
        c.positive("time.t_end", t.t_end)?;
        c.within("time.cfl", t.cfl, 0.0, 1.0, true)?;
        c.within("time.viscous_number", t.viscous_number, 0.0, 1.0, true)?;
        c.within("time.force_number", t.force_number, 0.0, 1.0, true)?;
        if !(1..=64).contains(&t.fiber_substeps) {
            return Err(c.fail(
                "time.fiber_substeps",
                t.fiber_substeps,
                "allowed range [1, 64] (a whole number of fiber sub-steps per time step)",
            ));
        }
        if let DtSetting::Fixed(dt) = t.dt {
            c.positive("time.dt", dt)?;
            let limit = crate::integrate::acoustic_limit(t.cfl, h, f.sound_speed, 0.0);
            if f.enabled && dt > limit * (1.0 + 1e-9) {
                return Err(c.fail(
                    "time.dt",
                    dt,
                    format!(
                        "must be ≤ the acoustic limit time.cfl·h/c = {limit:.3e} s (or \"auto\")"
                    ),
                ));
            }
        }
        Ok(())
    }

    /// Checks the output keys.
    fn check_output(&self, c: &Checker) -> Result<(), CaseError> {
        let o = &self.output;
        c.positive("output.sample_every", o.sample_every)?;
        c.within("output.vtk_every", o.vtk_every, 0.0, f64::MAX, false)?;
        match &o.checkpoint_every {
            CheckpointEvery::Simulated(v) => c.positive("output.checkpoint_every", *v)?,
            w => {
                if let Some(Err(m)) = w.wall_seconds() {
                    return Err(c.fail("output.checkpoint_every", format!("{w:?}"), m));
                }
            }
        }
        if o.profile_bins > 10_000 {
            return Err(c.fail(
                "output.profile_bins",
                o.profile_bins,
                "allowed range [0, 10000]",
            ));
        }
        Ok(())
    }

    /// Checks that the domain is not empty, and the validation loads.
    fn check_load(&self, c: &Checker) -> Result<(), CaseError> {
        let d = &self.domain;
        if !self.fluid.enabled && self.fiber.is_empty() {
            return Err(c.fail(
                "fluid.enabled",
                false,
                "the domain is empty: enable the fluid or add a [[fiber]]",
            ));
        }
        c.within("load.alpha", self.load.alpha, 0.0, 1000.0, false)?;
        if self.load.point_force.iter().any(|v| !v.is_finite()) {
            return Err(c.fail(
                "load.point_force",
                format!("{:?}", self.load.point_force),
                "must be finite",
            ));
        }
        if let Some(k) = self.load.point_index {
            for (i, fc) in self.fiber.iter().enumerate() {
                let n = fc.particle_count(d.dx) as i64;
                if !(-n..n).contains(&k) {
                    return Err(c.fail(
                        "load.point_index",
                        k,
                        format!(
                            "fiber {i} has {n} particles: allowed range [-{n}, {}]",
                            n - 1
                        ),
                    ));
                }
            }
        }
        if self.load.uniform.iter().any(|v| !v.is_finite()) {
            return Err(c.fail(
                "load.uniform",
                format!("{:?}", self.load.uniform),
                "must be finite",
            ));
        }
        Ok(())
    }

    /// Checks each fiber: its keys, its particle count and spacing, where it lies.
    fn check_fibers(&self, c: &Checker) -> Result<(), CaseError> {
        let d = &self.domain;
        let band = self.walls.rows as f64 * d.dx;
        for (i, fc) in self.fiber.iter().enumerate() {
            let key = |k: &str| format!("fiber[{i}].{k}");
            c.positive(&key("length"), fc.length)?;
            if let Some(n) = fc.count {
                if !(3..=100_000).contains(&n) {
                    return Err(c.fail(&key("count"), n, "allowed range [3, 100000]"));
                }
            }
            c.within(&key("angle"), fc.angle, -360.0, 360.0, false)?;
            c.within(&key("ei"), fc.ei, 0.0, f64::MAX, false)?;
            if let Stiffness::Value(ea) = fc.ea {
                c.positive(&key("ea"), ea)?;
            }
            c.within(&key("c_m"), fc.c_m, 0.5, 4.0, false)?;
            if let Some(m) = fc.mass {
                c.positive(&key("mass"), m)?;
            }
            c.within(&key("damping"), fc.damping, 0.0, f64::MAX, false)?;
            if fc.ends == Ends::Inset && fc.constraint == Constraint::ClampedStart {
                return Err(c.fail(
                    &key("ends"),
                    "\"inset\"",
                    "\"at-ends\" with constraint = \"clamped-start\" (its clamp point sets the layout)",
                ));
            }
            let n = fc.particle_count(d.dx);
            if n > 100_000 {
                return Err(c.fail(
                    &key("length"),
                    fc.length,
                    format!("gives {n} particles at dx = {}; at most 100000", d.dx),
                ));
            }
            let layout = fc.layout(d.dx);
            let free = layout.free_length;
            if !fc.initial_deflection.is_finite() || fc.initial_deflection.abs() > 0.1 * free {
                return Err(c.fail(
                    &key("initial_deflection"),
                    fc.initial_deflection,
                    format!(
                        "must be at most 0.1 × the free length = {:.4e} m in size",
                        0.1 * free
                    ),
                ));
            }
            if !fc.center.iter().all(|v| v.is_finite()) {
                return Err(c.fail(&key("center"), format!("{:?}", fc.center), "must be finite"));
            }
            if (layout.spacing / d.dx - 1.0).abs() > 0.05 {
                return Err(c.fail(
                    &key("count"),
                    layout.positions.len(),
                    format!(
                        "gives a particle spacing of {:.4e} m; it must be domain.dx = {:.4e} m \
                         within 5 % (leave count out to get it)",
                        layout.spacing, d.dx
                    ),
                ));
            }
            // In a fluid the fiber must lie between the walls; in vacuum inside the band.
            let (lo, hi) = if self.fluid.enabled {
                (0.0, d.height)
            } else {
                (-band, d.height + band)
            };
            if let Some((x, y)) = layout.positions.iter().find(|p| !(p.1 > lo && p.1 < hi)) {
                return Err(c.fail(
                    &key("center"),
                    format!("{:?}", fc.center),
                    format!(
                        "a particle at ({x:.4e}, {y:.4e}) m lies outside the domain band \
                         y ∈ ({lo:.4e}, {hi:.4e}) m"
                    ),
                ));
            }
            // Fiber particles are SPH particles among the fluid's (docs/method.md §2.9): one on
            // (or next to) a fluid lattice point ((i+½)dx, (j+½)dx) would overlap a fluid
            // particle. The built-in cases put the fiber between two lattice columns.
            if self.fluid.enabled {
                let off = |v: f64| {
                    let f = v / d.dx - 0.5;
                    (f - f.round()).abs() * d.dx
                };
                if let Some((x, y)) = layout
                    .positions
                    .iter()
                    .find(|q| off(q.0).hypot(off(q.1)) < 0.25 * d.dx)
                {
                    return Err(c.fail(
                        &key("center"),
                        format!("{:?}", fc.center),
                        format!(
                            "a fiber particle at ({x:.4e}, {y:.4e}) m lies within 0.25 dx of \
                             a fluid particle (fluid sits at ((i+½)dx, (j+½)dx)); put the \
                             fiber between lattice columns, e.g. x = i·dx"
                        ),
                    ));
                }
            }
        }
        Ok(())
    }

    /// Checks the guards.
    fn check_guards(&self, c: &Checker) -> Result<(), CaseError> {
        let g = &self.guards;
        c.within("guards.density_min", g.density_min, 0.0, 1.0, true)?;
        if g.density_min >= 1.0 {
            return Err(c.fail("guards.density_min", g.density_min, "allowed range (0, 1)"));
        }
        c.within("guards.density_max", g.density_max, 1.0, 10.0, true)?;
        Ok(())
    }

    /// Checks what the keys give together: the Mach number, a fixed dt within the fiber limit, a finite positive time step.
    fn check_combined(&self, c: &Checker) -> Result<(), CaseError> {
        if self.fluid.enabled {
            let u = self.derived().u_ref;
            if u > self.fluid.sound_speed {
                return Err(c.fail(
                    "fluid.sound_speed",
                    self.fluid.sound_speed,
                    format!(
                        "must be at least 10 × the expected largest velocity ({u:.3e} m/s, \
                         the free acceleration ∫g dt or the laminar centreline speed) to keep \
                         density errors ~ Ma² small; below 1 × (Mach > 1) it is refused, \
                         between 1 × and 10 × `fibersph check` and `run` warn"
                    ),
                ));
            }
        }
        if let DtSetting::Fixed(dt) = self.time.dt {
            let limit = self.fiber_step_limit();
            if dt > limit * (1.0 + 1e-9) {
                return Err(c.fail(
                    "time.dt",
                    dt,
                    format!("must be ≤ the fiber limit {limit:.3e} s (half the tension and bending stability limits, times time.fiber_substeps = {}), or \"auto\"", self.time.fiber_substeps),
                ));
            }
        }
        // Every value within its range can still combine into a step that is no step (a
        // density of 1e-308 makes ν = μ/ρ overflow the viscous limit to 0).
        let d = self.derived();
        if !(d.dt > 0.0 && d.dt.is_finite()) {
            let (a, v, f, b) = (d.dt_acoustic, d.dt_viscous, d.dt_force, d.dt_fiber);
            return Err(c.fail(
                "time.dt",
                d.dt,
                format!(
                    "the time step must be a finite positive time; the limits are acoustic \
                     {a:.3e}, viscous {v:.3e}, force {f:.3e}, fiber {b:.3e} s: check the keys \
                     they come from (docs/method.md §4)"
                ),
            ));
        }
        Ok(())
    }

    /// The largest tension a fiber is expected to carry [N per m of depth], for EA = "auto":
    /// the largest of half the body force on the whole fluid (carried as drag at the held
    /// point, docs/method.md §4), the tip and uniform loads, the body force on the fiber, and
    /// EI/L² (so that a fiber in vacuum is nearly inextensible against its bending forces).
    /// The body force is its largest over the whole schedule, not only up to `time.t_end`:
    /// the same case stopped earlier has the same fiber (docs/fluid-fidelity.md, "EA =
    /// \"auto\" depends on t_end").
    pub fn expected_tension(&self, i: usize) -> f64 {
        let fc = &self.fiber[i];
        let g_max = self
            .body_force
            .g_x
            .max_abs_ever()
            .hypot(self.body_force.g_y);
        let layout = fc.layout(self.domain.dx);
        let mass = self.fiber_mass(i) * layout.positions.len() as f64;
        let fluid = if self.fluid.enabled {
            0.5 * self.fluid.density * self.domain.length * self.domain.height * g_max
        } else {
            0.0
        };
        let loads = self.load.alpha * fc.ei / (fc.length * fc.length)
            + self.load.uniform[0].hypot(self.load.uniform[1]) * fc.length;
        let floor = if fc.ei > 0.0 {
            fc.ei / (fc.length * fc.length)
        } else {
            1e-9
        };
        fluid.max(loads).max(mass * g_max).max(floor)
    }

    /// EA of fiber i [N per m of depth] (resolving "auto" as 100 × the expected tension).
    pub fn fiber_ea(&self, i: usize) -> f64 {
        match self.fiber[i].ea {
            Stiffness::Value(v) => v,
            Stiffness::Auto(_) => 100.0 * self.expected_tension(i),
        }
    }

    /// What `fibersph check` says of the case beside "valid": particles, spacing and
    /// smoothing length, mass, ν, velocity scale, Re, Mach, the time-step limits and the
    /// binding one, the step estimate, each fiber's numbers, and any warnings.
    pub fn check_text(&self) -> String {
        use std::fmt::Write as _;
        let mut text = String::new();
        macro_rules! out {
            ($($a:tt)*) => {{
                let _ = writeln!(text, $($a)*);
            }};
        }
        let c = self;
        let d = c.derived();
        out!("  particles        {} fluid + {} wall", d.n_fluid, d.n_wall);
        out!(
            "  dx, h            {:.4e} m, {:.4e} m (support {:.4e} m)",
            c.domain.dx,
            d.h,
            2.0 * d.h
        );
        out!("  particle mass    {:.4e} kg per m of depth", d.mass);
        out!("  nu               {:.4e} m^2/s", d.nu);
        out!(
            "  velocity scale   {:.4e} m/s (min of free acceleration and laminar centreline)",
            d.u_ref
        );
        out!("  Re = U H / nu    {:.4e}", d.reynolds);
        out!("  Mach = U / c     {:.4e}", d.mach);
        let limit = |v: f64| {
            if v.is_finite() {
                format!("{v:.4e} s")
            } else {
                "none".to_string()
            }
        };
        let fiber = if self.time.fiber_substeps > 1 {
            format!(
                "{} ({} sub-steps)",
                limit(d.dt_fiber),
                self.time.fiber_substeps
            )
        } else {
            limit(d.dt_fiber)
        };
        out!(
            "  dt limits        acoustic {}, viscous {}, force {}, fiber {fiber}",
            limit(d.dt_acoustic),
            limit(d.dt_viscous),
            limit(d.dt_force)
        );
        out!("  dt               {:.4e} s ({})", d.dt, d.binding.name());
        out!(
            "  steps            about {} (dt along the freely accelerating flow; a drag slows it: fewer)",
            d.steps_estimate
        );
        for (i, f) in d.fibers.iter().enumerate() {
            out!(
                "  fiber {i}          {} particles, spacing {:.4e} m, EI {:.4e} J m, EA {:.4e} N",
                f.particles,
                f.spacing,
                f.ei,
                f.ea
            );
            out!(
                "                   expected tension {:.4e} N/m, stretch {:.3e}; dt limits tension {:.4e} s, bending {:.4e} s",
                f.expected_tension, f.expected_stretch, f.dt_tension, f.dt_bending
            );
            let held = if f.held.len() == f.particles {
                "all".to_string()
            } else {
                format!("{:?}", f.held)
            };
            out!("                   held {held}: {}", f.holding);
        }
        if d.mach > 0.1 {
            out!(
                "  warning: Mach {:.3} > 0.1: density errors ~ Ma^2 = {:.1} %; raise fluid.sound_speed",
                d.mach,
                100.0 * d.mach * d.mach
            );
        }
        if let Some(w) = c.pressure_offset_warning() {
            out!("  warning: {w}");
        }
        text
    }

    /// The warning that `fluid.pressure_offset` > 0 earns: the square lattice at rest is
    /// unstable under a uniform positive pressure (docs/fluid-fidelity.md).
    pub fn pressure_offset_warning(&self) -> Option<String> {
        (self.fluid.enabled && self.fluid.pressure_offset > 0.0).then(|| {
            format!(
                "fluid.pressure_offset = {} Pa is experimental: under a uniform positive pressure \
                 the particle lattice rearranges by itself (the 40 mm channel at rest: 1e3 Pa \
                 grows rounding noise 1e5-fold in 50 ms, 1e4 Pa stirs it to 0.26 m/s in 22 ms)",
                self.fluid.pressure_offset
            )
        })
    }

    /// Particle mass of fiber i [kg per m of depth].
    pub fn fiber_mass(&self, i: usize) -> f64 {
        self.fiber[i]
            .mass
            .unwrap_or(self.fluid.density * self.domain.dx * self.domain.dx)
    }

    /// The elastic constants of fiber i.
    pub fn fiber_elasticity(&self, i: usize) -> crate::fiber::Elasticity {
        let fc = &self.fiber[i];
        crate::fiber::Elasticity {
            ea: self.fiber_ea(i),
            ei: fc.ei,
            c_m: fc.c_m,
            rest_length: fc.layout(self.domain.dx).spacing,
            rest_angle: 0.0,
        }
    }

    /// The time-step limit from the fibers [s]: half the smaller of the tension and bending
    /// stability limits of velocity Verlet (∞ without fibers). A rigid fiber (every particle
    /// held) has no elastic motion but keeps its limit: without fluid it is what sets the step.
    pub fn fiber_dt_limit(&self) -> f64 {
        (0..self.fiber.len())
            .map(|i| {
                let (t, b) = crate::fiber::stable_dt(&self.fiber_elasticity(i), self.fiber_mass(i));
                0.5 * t.min(b)
            })
            .fold(f64::INFINITY, f64::min)
    }

    /// The time-step limit the fibers set on the whole step [s]: [`Case::fiber_dt_limit`]
    /// times `time.fiber_substeps` (each fiber sub-step within the fiber's own limit).
    pub fn fiber_step_limit(&self) -> f64 {
        self.fiber_dt_limit() * f64::from(self.time.fiber_substeps)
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
        // The limits as the run's controller computes them, at the velocity scale and the
        // largest body force.
        let dtc = crate::integrate::DtControl::new(self);
        let (acoustic, viscous, force, fiber_dt) = dtc.limits(u_ref, g_max);
        let (dt, binding) = dtc.next(u_ref, g_max);
        let fibers = (0..self.fiber.len())
            .map(|i| {
                let layout = self.fiber[i].layout(self.domain.dx);
                let ea = self.fiber_ea(i);
                let (dt_tension, dt_bending) =
                    crate::fiber::stable_dt(&self.fiber_elasticity(i), self.fiber_mass(i));
                DerivedFiber {
                    particles: layout.positions.len(),
                    spacing: layout.spacing,
                    ei: self.fiber[i].ei,
                    ea,
                    expected_tension: self.expected_tension(i),
                    expected_stretch: self.expected_tension(i) / ea,
                    dt_tension,
                    dt_bending,
                    held: (0..layout.held.len()).filter(|&k| layout.held[k]).collect(),
                    holding: self.fiber[i].holding(layout.held.len()),
                }
            })
            .collect();
        let fluid_on = usize::from(self.fluid.enabled);
        // Steps: the time step along the run with the flow accelerating freely, u(t) = ∫g dt
        // (capped at the laminar centreline velocity); a drag slows the flow, and so a run
        // takes fewer (paper-flex-8.0 at dx = 1 mm: 1.75 M estimated, about 1.7 M taken;
        // at the end speed throughout it was 2.01 M).
        let steps_estimate = match self.time.dt {
            DtSetting::Fixed(dt) => (self.time.t_end / dt).ceil() as u64,
            DtSetting::Auto(_) => {
                let n = 2000;
                let span = self.time.t_end / n as f64;
                let g = &self.body_force.g_x;
                let (mut u, mut steps) = (0.0f64, 0.0);
                for i in 0..n {
                    let (t0, t1) = (i as f64 * span, (i + 1) as f64 * span);
                    let du = 0.5 * (g.at(t0) + g.at(t1)) * span;
                    let u_mid = (u + 0.5 * du).abs().min(laminar);
                    steps += span / dtc.next(u_mid, g_max).0;
                    u += du;
                }
                steps.ceil() as u64
            }
        };
        Derived {
            n_fluid: nx * ny * fluid_on,
            n_wall: match self.walls.model {
                WallModel::Particles => 2 * nx * self.walls.rows as usize * fluid_on,
                WallModel::Mirror => 0,
            },
            fibers,
            dt_fiber: fiber_dt,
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
            steps_estimate,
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
    /// Half the fiber tension and bending stability limits.
    Fiber,
}

impl DtLimit {
    /// The smallest of the limits and which one it is.
    pub fn pick(acoustic: f64, viscous: f64, force: f64, fiber: f64) -> (f64, DtLimit) {
        let mut best = (acoustic, DtLimit::Acoustic);
        for (v, l) in [
            (viscous, DtLimit::Viscous),
            (force, DtLimit::Force),
            (fiber, DtLimit::Fiber),
        ] {
            if v < best.0 {
                best = (v, l);
            }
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
            DtLimit::Fiber => "fiber",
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
    /// Steps to t_end with the time step along a freely accelerating flow (an upper bound
    /// where a drag slows the flow) [-].
    pub steps_estimate: u64,
    /// Half the smallest fiber stability limit [s] (∞ without fibers).
    pub dt_fiber: f64,
    pub fibers: Vec<DerivedFiber>,
}

/// Derived quantities of one fiber.
#[derive(Debug, Clone, Serialize)]
pub struct DerivedFiber {
    pub particles: usize,
    /// Rest spacing [m].
    pub spacing: f64,
    /// [N m² per m].
    pub ei: f64,
    /// [N per m], resolved.
    pub ea: f64,
    /// The tension EA = "auto" is sized for [N per m].
    pub expected_tension: f64,
    /// expected_tension / EA [-].
    pub expected_stretch: f64,
    /// √(m r⁰/EA) [s].
    pub dt_tension: f64,
    /// 2/ω_max of the zig-zag bending mode [s].
    pub dt_bending: f64,
    /// Indices of the held particles (chain order).
    pub held: Vec<usize>,
    /// How the held particles hold the fiber, in words (e.g. a pin or a clamp).
    pub holding: &'static str,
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

    /// A case text without a key whose default changed gets the value earlier versions ran
    /// with; one that sets it (every built-in case, every `case.toml` a run writes now) gets
    /// nothing, and a missing key does not mean a missing section.
    #[test]
    fn older_defaults_fill_only_the_keys_a_text_lacks() {
        for (name, _, text) in BUILTIN {
            let c = parse(text, name, &[]).unwrap();
            assert!(older_defaults(&c.to_toml()).is_empty(), "{name}");
            // A case with fluid names its scheme (the fiber-only ones need not).
            if c.fluid.enabled {
                assert!(older_defaults(text).is_empty(), "{name}");
            }
        }
        let old = vec!["fluid.density_diffusion=0.0".to_string()];
        assert_eq!(older_defaults("version = 1\n"), old);
        assert_eq!(older_defaults("[fluid]\nviscosity = 0.004\n"), old);
        assert!(older_defaults("[fluid]\ndensity_diffusion = 0.1\n").is_empty());
        // The new default and the old value differ (else the table entry is pointless).
        assert_eq!(Fluid::default().density_diffusion, 0.1);
        // Something that does not parse gets nothing (the parse reports it).
        assert!(older_defaults("[fluid").is_empty());
    }

    /// `time.fiber_substeps` is a whole number in [1, 64]; with k sub-steps the fibers limit
    /// the step at k × their own limit: a fixed dt between the two is refused with k = 1 and
    /// taken with k = 2, and the 8.0 cm case at cfl 0.5 is set by the fiber with k = 1 and by
    /// the sound speed with k = 2.
    #[test]
    fn fiber_substeps_scale_the_fibers_limit() {
        let paper = |set: &[&str]| {
            let set: Vec<String> = set.iter().map(|s| s.to_string()).collect();
            parse(builtin("paper-flex-8.0").unwrap(), "paper-flex-8.0", &set)
        };
        let one = paper(&[]).unwrap();
        let limit = one.fiber_dt_limit();
        assert_eq!(one.time.fiber_substeps, 1);
        assert_eq!(one.fiber_step_limit(), limit);
        for bad in ["0", "65"] {
            let e = paper(&[&format!("time.fiber_substeps={bad}")])
                .unwrap_err()
                .to_string();
            assert!(
                e.contains("time.fiber_substeps") && e.contains("[1, 64]"),
                "{e}"
            );
        }
        // cfl 0.9: a fixed dt of 1.5 × the fiber limit within the acoustic one.
        let dt = format!("time.dt={:e}", 1.5 * limit);
        let e = paper(&[&dt, "time.cfl=0.9"]).unwrap_err().to_string();
        assert!(e.contains("time.dt") && e.contains("fiber limit"), "{e}");
        let two = paper(&[&dt, "time.cfl=0.9", "time.fiber_substeps=2"]).unwrap();
        assert_eq!(two.fiber_step_limit(), 2.0 * limit);
        let cfl = |k: &str| {
            paper(&["time.cfl=0.5", &format!("time.fiber_substeps={k}")])
                .unwrap()
                .derived()
                .binding
        };
        assert_eq!(cfl("1"), DtLimit::Fiber);
        assert_eq!(cfl("2"), DtLimit::Acoustic);
    }

    /// EA = "auto" of a paper case is 100 × half the largest body force (9.8 m/s², reached at
    /// 3 s) on the whole fluid: 1.764e4 N whether the run stops at 0.3 s, 1.3 s or 4 s, and the
    /// same from a constant force; a fixed EA is kept.
    #[test]
    fn auto_ea_does_not_depend_on_when_the_run_stops() {
        let text = builtin("paper-flex-3.3").unwrap();
        for t_end in ["0.3", "1.3", "4"] {
            let c = parse(text, "p", &[format!("time.t_end={t_end}")]).unwrap();
            let ea = c.fiber_ea(0);
            assert!((ea - 1.764e4).abs() < 1e-6, "t_end {t_end}: {ea}");
        }
        let constant = parse(text, "p", &["body_force.g_x=3.8".into()]).unwrap();
        let expect = 100.0 * 0.5 * 1000.0 * 0.4 * 0.09 * 3.8;
        assert!((constant.fiber_ea(0) - expect).abs() < 1e-6);
        let fixed = parse(text, "p", &["fiber.0.ea=3060".into()]).unwrap();
        assert_eq!(fixed.fiber_ea(0), 3060.0);
    }

    /// The step estimate of a paper case is the acoustic limit integrated along the free
    /// acceleration: (c T + ∫u dt)/(cfl h) with u = 0.8 t + 1.5 t² to 3 s, then + 9.8 m/s²
    /// (∫u dt = 37.9 m over 4 s): 1,751,600 steps at dx = 1 mm; a fixed dt gives T/dt.
    #[test]
    fn step_estimate_follows_the_accelerating_flow() {
        let c = parse(builtin("paper-flex-8.0").unwrap(), "paper-flex-8.0", &[]).unwrap();
        let exact = (100.0 * 4.0 + 37.9) / (0.25 * 1e-3);
        let est = c.derived().steps_estimate as f64;
        assert!((est / exact - 1.0).abs() < 1e-5, "{est} against {exact}");
        let fixed = parse(
            builtin("paper-flex-8.0").unwrap(),
            "paper-flex-8.0",
            &["time.dt=1e-6".to_string()],
        )
        .unwrap();
        assert_eq!(fixed.derived().steps_estimate, 4_000_000);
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
        // The wall band of the shifting: at most half the channel (0.045 m here).
        assert!(parse(text, "channel", &["fluid.shifting_band=0.045".into()]).is_ok());
        let e = parse(text, "channel", &["fluid.shifting_band=0.046".into()]).unwrap_err();
        assert_eq!(e.key(), Some("fluid.shifting_band"), "{e}");
        assert!(e.to_string().contains("0.045"), "{e}");
        // The correction in the band needs the correction and a band.
        let band = |extra: &[&str]| {
            let mut o: Vec<String> = vec!["fluid.volume_correction_in_band=true".into()];
            o.extend(extra.iter().map(|s| s.to_string()));
            parse(text, "channel", &o)
        };
        for extra in [
            &["fluid.volume_correction=true"][..],
            &["fluid.shifting_band=5e-3"][..],
        ] {
            let e = band(extra).unwrap_err();
            assert_eq!(e.key(), Some("fluid.volume_correction_in_band"), "{e}");
        }
        assert!(band(&["fluid.volume_correction=true", "fluid.shifting_band=5e-3"]).is_ok());
        let cant = builtin("cantilever").unwrap();
        let c = parse(
            cant,
            "cantilever",
            &["fiber.0.c_m=1".into(), "fiber[0].damping=5".into()],
        )
        .unwrap();
        assert_eq!((c.fiber[0].c_m, c.fiber[0].damping), (1.0, 5.0));
        assert!(parse(cant, "cantilever", &["fiber.3.c_m=1".into()]).is_err());
        let e = parse(text, "channel", &["time.typo=1".into()]).unwrap_err();
        assert!(e.to_string().contains("typo"), "{e}");
        assert!(parse(text, "channel", &["nokey".into()]).is_err());
    }

    #[test]
    fn fiber_layouts_hold_the_right_particles() {
        let base = builtin("vibration").unwrap();
        // The paper's 3.3 cm fiber: 34 particles, the two central ones held (docs/method.md §2.6).
        let c = parse(base, "v", &["fiber.0.length=0.033".into()]).unwrap();
        let l = c.fiber[0].layout(c.domain.dx);
        assert_eq!(l.positions.len(), 34);
        let held: Vec<usize> = (0..34).filter(|&k| l.held[k]).collect();
        assert_eq!(held, vec![16, 17]);
        assert!((l.spacing - 1e-3).abs() < 1e-15);
        // 5 cm: 51 particles, the centre one (25) held.
        let l = parse(base, "v", &[]).unwrap().fiber[0].layout(1e-3);
        assert_eq!(l.positions.len(), 51);
        assert_eq!((0..51).filter(|&k| l.held[k]).collect::<Vec<_>>(), vec![25]);
        // Clamped at the midpoint: the centre held and its neighbours tied for 51, the two
        // central ones held for 34.
        for (len, n, want, tied) in [
            (0.05, 51, vec![25], Some([24, 26])),
            (0.033, 34, vec![16, 17], None),
        ] {
            let c = parse(
                base,
                "v",
                &[
                    format!("fiber.0.length={len}"),
                    "fiber.0.constraint=midpoint-clamped".into(),
                ],
            )
            .unwrap();
            let lc = c.fiber[0].layout(1e-3);
            assert_eq!(lc.positions.len(), n);
            assert_eq!((0..n).filter(|&k| lc.held[k]).collect::<Vec<_>>(), want);
            assert_eq!(lc.tied, tied);
            assert_eq!((lc.origin, lc.free_length), {
                let pin = parse(base, "v", &[format!("fiber.0.length={len}")]).unwrap();
                let lp = pin.fiber[0].layout(1e-3);
                (lp.origin, lp.free_length)
            });
        }
        // Symmetric initial deflection, zero at the held particle.
        let dx0 = l.positions[25].0 - 0.1;
        assert!(dx0.abs() < 1e-15);
        assert!((l.positions[0].0 - l.positions[50].0).abs() < 1e-15);
        assert!(
            (l.positions[50].0 - 0.1 + 2.5e-4).abs() < 1e-12,
            "{:?}",
            l.positions[50]
        );
        // Clamped start: particles 0 and 1 held, half a spacing either side of the clamp point.
        let c = parse(builtin("cantilever").unwrap(), "c", &[]).unwrap();
        let l = c.fiber[0].layout(c.domain.dx);
        assert_eq!(l.positions.len(), 42);
        assert!(l.held[0] && l.held[1] && !l.held[2]);
        assert!((l.positions[0].0 + l.positions[1].0 - 2.0 * 0.05).abs() < 1e-15);
        assert!((l.positions[41].0 - 0.0905).abs() < 1e-12);
        assert!((l.spacing - 1e-3).abs() < 1e-15);
    }

    #[test]
    fn an_inset_row_covers_the_length_and_is_refused_with_a_clamp() {
        let base = builtin("vibration").unwrap();
        let set = |more: &[&str]| -> Vec<String> {
            ["fiber.0.length=0.033", "fiber.0.ends=inset"]
                .iter()
                .chain(more)
                .map(|s| s.to_string())
                .collect()
        };
        // 33 particles at 1 mm, the first and last half a spacing inside the ends: N ds = L.
        let c = parse(base, "v", &set(&[])).unwrap();
        let (f, dx) = (&c.fiber[0], c.domain.dx);
        let l = f.layout(dx);
        assert_eq!(l.positions.len(), 33);
        assert!((l.spacing - 1e-3).abs() < 1e-15);
        assert!((l.positions.len() as f64 * l.spacing - 0.033).abs() < 1e-15);
        let y = |k: usize| l.positions[k].1 - f.center[1];
        assert!((y(0) + 0.016).abs() < 1e-15 && (y(32) - 0.016).abs() < 1e-15);
        // The centre particle (16) held; the free length from it to the last particle.
        assert_eq!((0..33).filter(|&k| l.held[k]).collect::<Vec<_>>(), vec![16]);
        assert!((l.free_length - 0.016).abs() < 1e-15);
        // The paper's layout of the same fiber: 34 particles covering 34 mm.
        let at_ends = parse(base, "v", &["fiber.0.length=0.033".into()]).unwrap();
        let l = at_ends.fiber[0].layout(dx);
        assert!((l.positions.len() as f64 * l.spacing - 0.034).abs() < 1e-15);
        // A clamped start sets its own layout: refused, naming the key.
        let e = parse(base, "v", &set(&["fiber.0.constraint=clamped-start"])).unwrap_err();
        assert_eq!(e.key(), Some("fiber[0].ends"), "{e}");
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
        .unwrap_err();
        assert_eq!(c.key(), Some("walls.model"), "{c}");
        let c = parse(
            builtin("channel").unwrap(),
            "channel",
            &[
                "walls.model=particles".into(),
                "walls.allow_sliding=true".into(),
            ],
        )
        .unwrap();
        assert_eq!(c.derived().n_wall, 2_400);
        assert!((d.mass - 1e-3).abs() < 1e-15);
        assert_eq!(d.binding, DtLimit::Acoustic);
    }
}
