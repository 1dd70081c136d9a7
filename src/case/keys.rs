//! The case keys: one table, the single source of every key's unit, default, allowed range
//! and meaning.
//!
//! The typed [`Case`](super::Case) takes its defaults from here (each `#[serde(default = …)]`
//! function and each section's `Default` reads [`KEYS`]); `fibersph cases keys` prints the
//! table, `docs/case-keys.md` is its Markdown form (a test keeps the file equal to
//! [`markdown`]), the case fuzz test draws its keys from it, and [`changed_defaults`] (the
//! values older runs are resumed with) comes from each key's `before`. Tests in
//! `case::tests` hold the table to the code: its keys are exactly the keys a case has, its
//! defaults are what a case without the key gets, and each range it states as numbers is
//! the one the validation enforces.
//!
//! Keys of a `[[fiber]]` table are written `fiber.N.KEY`: N is the fiber's index, 0 for the
//! first (`--set fiber.0.ei=1e-3`).

use serde::de::DeserializeOwned;
use std::fmt;

/// One case key.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Key {
    /// Dotted name, `section.key` (`fiber.N.key` for a fiber's).
    pub name: &'static str,
    /// SI unit, "-" for a dimensionless number or a word.
    pub unit: &'static str,
    /// What a case without the key gets.
    pub default: KeyDefault,
    /// The values the validation accepts.
    pub range: Range,
    /// What the key does, with its sources.
    pub doc: &'static str,
    /// The value runs started before the current default ran with, for a key whose default
    /// changed: a run's `case.toml` that lacks the key is resumed with it (`None`: the
    /// default never changed).
    pub before: Option<&'static str>,
}

/// A key's default.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum KeyDefault {
    /// This TOML value.
    Value(&'static str),
    /// None: the key must be given.
    Required,
    /// Computed from other keys when left out, as described.
    Derived(&'static str),
}

/// The values a key accepts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Range {
    /// A finite number > 0.
    Positive,
    /// A finite number ≥ 0.
    NonNegative,
    /// A finite number in [lo, hi].
    Closed(f64, f64),
    /// A finite number in (lo, hi].
    LeftOpen(f64, f64),
    /// A finite number in (lo, hi).
    Open(f64, f64),
    /// true or false.
    Bool,
    /// One of these words.
    Words(&'static [&'static str]),
    /// Free text.
    Text,
    /// A range that depends on other keys, in words (the validation checks it with them).
    Depends(&'static str),
}

impl fmt::Display for Range {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Range::Positive => write!(f, "> 0"),
            Range::NonNegative => write!(f, "≥ 0"),
            Range::Closed(lo, hi) => write!(f, "[{lo}, {hi}]"),
            Range::LeftOpen(lo, hi) => write!(f, "({lo}, {hi}]"),
            Range::Open(lo, hi) => write!(f, "({lo}, {hi})"),
            Range::Bool => write!(f, "true or false"),
            Range::Words(w) => {
                let quoted: Vec<String> = w.iter().map(|w| format!("\"{w}\"")).collect();
                write!(f, "{}", quoted.join(", "))
            }
            Range::Text => write!(f, "any text"),
            Range::Depends(s) => write!(f, "{s}"),
        }
    }
}

impl fmt::Display for KeyDefault {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            KeyDefault::Value(v) => write!(f, "{v}"),
            KeyDefault::Required => write!(f, "required"),
            KeyDefault::Derived(s) => write!(f, "{s}"),
        }
    }
}

const fn key(
    name: &'static str,
    unit: &'static str,
    default: KeyDefault,
    range: Range,
    doc: &'static str,
) -> Key {
    Key {
        name,
        unit,
        default,
        range,
        doc,
        before: None,
    }
}

use KeyDefault::{Derived, Required, Value};
use Range::*;

/// Every case key, in the order of a case file.
pub const KEYS: &[Key] = &[
    key("version", "-", Required, Depends("1"), "Case-file format version (this build reads 1)."),
    key("name", "-", Value("\"\""), Text, "Short name, used for the default output directory."),
    key("description", "-", Value("\"\""), Text, "Free text."),
    // [domain]
    key(
        "domain.length",
        "m",
        Required,
        Depends("> 0, a whole number of dx, ≥ 5h"),
        "Period in x: the channel's length.",
    ),
    key(
        "domain.height",
        "m",
        Required,
        Depends("> 0, a whole number of dx"),
        "Distance between the walls at y = 0 and y = height.",
    ),
    key(
        "domain.dx",
        "m",
        Required,
        Depends("> 0, at most 2e8 lattice sites (fluid and wall rows)"),
        "Particle spacing dx: the fluid starts on the lattice ((i+½)dx, (j+½)dx).",
    ),
    key(
        "domain.h_over_dx",
        "-",
        Value("1.0"),
        Closed(0.5, 2.0),
        "Smoothing length over spacing, h/dx; 1 is the paper's.",
    ),
    // [fluid]
    key(
        "fluid.enabled",
        "-",
        Value("true"),
        Bool,
        "Fill the channel with fluid particles; false runs fibers in vacuum.",
    ),
    key("fluid.density", "kg/m³", Value("1000.0"), Positive, "Reference density ρ0."),
    key(
        "fluid.viscosity",
        "Pa s",
        Value("0.004"),
        Positive,
        "Dynamic viscosity μ (the paper's value).",
    ),
    key(
        "fluid.sound_speed",
        "m/s",
        Value("100.0"),
        Depends("> 0; at least the expected largest velocity (10 × is advised: `fibersph check` warns below it)"),
        "Speed of sound c in the equation of state, Eq. (11) (the paper's value).",
    ),
    Key {
        before: Some("0.0"),
        ..key(
            "fluid.density_diffusion",
            "-",
            Value("0.1"),
            Closed(0.0, 1.0),
            "δ of the density diffusion (δ-SPH, Molteni & Colagrossi 2009) added to Eq. (9); \
             0 = off, the paper's scheme, which diverges past u_mean ≈ 2.1 m/s in the 8.0 cm \
             case at dx = 1 mm (docs/fluid-fidelity.md).",
        )
    },
    key(
        "fluid.shifting",
        "-",
        Value("0.0"),
        Closed(0.0, 10.0),
        "A of the particle shifting (Lind et al. 2012, Skillen et al. 2013): fluid particles \
         move by −A h |u| Δt ∇C after every step; 0 = off (the paper's scheme).",
    ),
    key(
        "fluid.background_pressure",
        "Pa",
        Value("0.0"),
        Depends(
            "[0, ρ0 h²/(4 Δt²)], Δt the fixed step or the acoustic limit at rest (4 ρ0 c² = 4e7 Pa \
             in the paper's channel at the default cfl)",
        ),
        "Background pressure p_b of the transport-velocity correction (Adami, Hu & Adams \
         2013): fluid particles move by −2 p_b Δt²/ρ ∇C after every step, which keeps them \
         ordered without entering the momentum; 0 = off (the paper's scheme). ρ0 c² is Adami \
         et al.'s value.",
    ),
    key(
        "fluid.shifting_band",
        "m",
        Value("0.0"),
        Depends("[0, domain.height/2]"),
        "Width of the band next to each wall where the shifting (`shifting`, \
         `background_pressure`) acts: full within this distance of a wall, falling linearly to \
         zero over the next 2h, nothing beyond; 0 = everywhere. A band keeps the shift in the \
         sheared layers at the walls and out of a fiber's neighbourhood \
         (docs/fluid-fidelity.md).",
    ),
    key(
        "fluid.shifting_fiber_clearance",
        "m",
        Value("0.0"),
        Depends("0, or [2h, domain.height/2] with fluid.shifting_band > 0"),
        "With a `shifting_band`: the shift acts in the bulk too, everywhere farther than this \
         distance from every fiber particle (rising linearly to full over the next 2h), so \
         that the wake is kept in order while a fiber's neighbourhood keeps the paper's scheme; \
         `volume_correction_in_band` still holds the wall band alone. 0 = off (the band only).",
    ),
    key(
        "fluid.pressure_offset",
        "Pa",
        Value("0.0"),
        Depends("[0, ρ0 c²] (1e7 Pa in the paper's channel)"),
        "Uniform offset P0 added to the pressure of Eq. (11), P = c²(ρ − ρ0) + P0: it enters \
         the momentum equation (unlike `background_pressure`). A uniform pressure moves nothing \
         in the continuum; in SPH it does, both ways: the one-step drag of a disordered flow \
         moves with it, and the square lattice at rest is unstable under it (measured in \
         docs/fluid-fidelity.md; a warning says so). Experimental; 0 = the paper's scheme.",
    ),
    key(
        "fluid.volume_correction",
        "-",
        Value("false"),
        Depends("true or false; true with walls.model = \"mirror\" only"),
        "Rescale the densities after every step so that the particles' volumes Σ m/ρ stay at \
         their value as set up (a closed, periodic channel with mirror walls; the fluid fills \
         length × height, a fiber's particles add theirs): the mean pressure cannot drift. \
         false is the paper's scheme.",
    ),
    key(
        "fluid.volume_correction_in_band",
        "-",
        Value("false"),
        Depends("true or false; true with volume_correction = true and shifting_band > 0 only"),
        "With `volume_correction` and a `shifting_band`: instead of the whole fluid's volume, \
         hold the mean density of the fluid in the band (where the shift acts) at that of the \
         fluid outside it, so that the band's rows slide while the rest keeps the paper's \
         scheme, its mean-density drift included (the drift that the whole-fluid correction \
         removes takes 58 % off a fiber's drag after 50 ms; docs/fluid-fidelity.md).",
    ),
    key(
        "fluid.fiber_pressure",
        "-",
        Value("\"fluid\""),
        Words(&["fluid", "continuity"]),
        "Where a fiber particle's pressure in Eq. (12) comes from: \"fluid\" (the fluid's \
         around it, extrapolated as for an Adami wall particle) or \"continuity\" (its own \
         density by Eq. 9); `src/fiber/pressure.rs` says why the default is \"fluid\".",
    ),
    // [walls]
    key(
        "walls.model",
        "-",
        Value("\"mirror\""),
        Depends(
            "\"mirror\", \"particles\"; \"particles\" only at rest (body_force.g_x = 0) or with \
             walls.allow_sliding = true",
        ),
        "Wall treatment: \"mirror\" (mirror-image particles) or \"particles\" (fixed wall \
         particles with the Adami et al. 2012 boundary condition). A fluid row sliding over the \
         fixed lattice feels a corrugated wall, and the paper's channel diverges with \
         \"particles\" (README, docs/fluid-fidelity.md), so it is refused for a driven fluid.",
    ),
    key(
        "walls.allow_sliding",
        "-",
        Value("false"),
        Bool,
        "Accept `model = \"particles\"` under a flow along the walls, knowing that its wall \
         force is not physical there (for tests of the code paths, not for results).",
    ),
    key(
        "walls.image_velocity",
        "-",
        Value("\"mirror\""),
        Depends("\"mirror\", \"balance\"; \"balance\" with walls.model = \"mirror\" only"),
        "The streamwise velocity of a mirror image in the viscous term: \"mirror\" (−u, the \
         paper's no-slip mirror) or \"balance\" (−u − (f/ν) d², d the distance from the wall \
         and f the outer flow's acceleration along it: the velocity profile continued through \
         the wall with the wall's momentum balance ν u_yy = −f; src/boundary/walls.rs).",
    ),
    key(
        "walls.rows",
        "-",
        Value("3"),
        Depends("a whole number in [max(3, 2h/dx), 10]"),
        "Rows of fixed wall particles on each side for `model = \"particles\"`, and the depth \
         (in dx) of the band beyond each wall that the neighbor search covers.",
    ),
    // [cohesion]
    key(
        "cohesion.enabled",
        "-",
        Value("true"),
        Bool,
        "Switch the interparticle force of Eq. (13) on (the paper) or off.",
    ),
    key(
        "cohesion.strength",
        "m/s²",
        Value("5.0"),
        Closed(0.0, 1e6),
        "s_ab of Eq. (13) (the paper's value).",
    ),
    key(
        "cohesion.k",
        "-",
        Value("2.0"),
        LeftOpen(0.0, 2.0),
        "k in the range kh of Eq. (13): kh must lie inside the kernel's support 2h.",
    ),
    key(
        "cohesion.with_walls",
        "-",
        Value("true"),
        Bool,
        "Whether wall particles and mirror images are partners of Eq. (13) for fluid \
         particles, so that the force is balanced next to a wall as in the bulk.",
    ),
    key(
        "cohesion.with_fibers",
        "-",
        Value("false"),
        Bool,
        "Whether fiber particles are partners of Eq. (13) too (fluid–fiber and fiber–fiber \
         pairs: the paper's \"particle a due to particle b\" of any kind, which would hold the \
         fluid to the fiber); false: between fluid particles and with the walls only.",
    ),
    // [body_force]
    key(
        "body_force.g_x",
        "m/s²",
        Value("0.0"),
        Depends("a finite number, or a table [[t, g], …] with t strictly increasing"),
        "g_x(t): a number, or a table `[[t, g], …]` interpolated linearly and held constant \
         outside it. The paper's Eq. (2) is `[[0.0, 0.8], [3.0, 9.8]]`.",
    ),
    key(
        "body_force.g_y",
        "m/s²",
        Value("0.0"),
        Depends("a finite number"),
        "g_y, constant in time.",
    ),
    // [porous]
    key(
        "porous.enabled",
        "-",
        Value("false"),
        Bool,
        "Damp u_y of the fluid in the porous layer of Eqs. (23)–(25) (docs/method.md §2.8); \
         the built-in paper channels switch it on. Off, the layer's keys must still be finite \
         numbers.",
    ),
    key(
        "porous.x_start",
        "m",
        Value("0.0"),
        Depends("[0, domain.length)"),
        "Start of the layer in x; 0 is the inlet, just downstream of the periodic seam.",
    ),
    key(
        "porous.thickness",
        "m",
        Value("0.05"),
        Depends("(0, domain.length]"),
        "Thickness of the layer in x.",
    ),
    key("porous.porosity", "-", Value("0.9"), Open(0.0, 1.0), "Porosity n_w (the paper's)."),
    key(
        "porous.grain_diameter",
        "m",
        Value("0.001"),
        Positive,
        "Grain diameter d (the paper's).",
    ),
    // [time]
    key("time.t_end", "s", Required, Positive, "End time of the run."),
    key(
        "time.dt",
        "s",
        Value("\"auto\""),
        Depends("\"auto\", or a number > 0 and ≤ the acoustic limit cfl·h/c and the fiber limit"),
        "Time step: \"auto\" (the smallest of the acoustic, viscous, force and fiber limits, \
         every step; docs/method.md §4) or a fixed value.",
    ),
    key(
        "time.cfl",
        "-",
        Value("0.25"),
        LeftOpen(0.0, 1.0),
        "Acoustic number: dt ≤ cfl·h/(c + |u|max) (0.25 is Morris et al. 1997's).",
    ),
    key(
        "time.viscous_number",
        "-",
        Value("0.125"),
        LeftOpen(0.0, 1.0),
        "Viscous number: dt ≤ viscous_number·h²/ν.",
    ),
    key(
        "time.force_number",
        "-",
        Value("0.25"),
        LeftOpen(0.0, 1.0),
        "Force number: dt ≤ force_number·√(h/|a|max).",
    ),
    key(
        "time.fiber_substeps",
        "-",
        Value("1"),
        Depends("a whole number in [1, 64]"),
        "Fiber sub-steps k per time step: the EBG forces (Eqs. 15–18 and the self-contact) \
         advanced k times per step with the fluid force held (multiple time stepping), so that \
         the fiber limits the step only at k × its own limit; 1 = one force evaluation per step, \
         the paper's scheme.",
    ),
    // [output]
    key(
        "output.sample_every",
        "s",
        Value("0.001"),
        Positive,
        "Interval between rows of `series.csv` and `fiber.csv`, in simulated time.",
    ),
    key(
        "output.vtk_every",
        "s",
        Value("0.01"),
        NonNegative,
        "Interval between ParaView snapshots in `vtk/`, in simulated time; 0 writes only the \
         first and the last.",
    ),
    key(
        "output.profile_bins",
        "-",
        Value("0"),
        Depends("a whole number in [0, 10000]"),
        "Bins across the channel for `profile.csv` (the binned u_x(y) at each sample); 0 = \
         none.",
    ),
    key(
        "output.checkpoint_every",
        "s",
        Value("\"10min\""),
        Depends("a number > 0 (simulated time), or a duration with a unit: \"90s\", \"10min\", \"2h\""),
        "Checkpoint interval: a number is simulated time; a string with a unit is wall-clock \
         time. A checkpoint is also written at the end and when the run is interrupted \
         (Ctrl-C, SIGTERM).",
    ),
    // [guards]
    key(
        "guards.density_min",
        "-",
        Value("0.8"),
        Open(0.0, 1.0),
        "Smallest allowed ρ/ρ0 of a fluid particle, checked every step: below it the run stops \
         as diverged, naming the time, the step and the particle.",
    ),
    key(
        "guards.density_max",
        "-",
        Value("1.2"),
        LeftOpen(1.0, 10.0),
        "Largest allowed ρ/ρ0 of a fluid particle, checked every step.",
    ),
    // [[fiber]]
    key(
        "fiber.N.length",
        "m",
        Required,
        Depends("> 0, at most 100000 particles at dx"),
        "Length L: first to last particle, or clamp point to last particle for \
         `clamped-start`; with `ends = \"inset\"` the length the row covers.",
    ),
    key(
        "fiber.N.count",
        "-",
        Derived(
            "L/dx + 1 (L/dx + 1.5 for clamped-start, L/dx for ends = \"inset\"), rounded, at \
             least 3",
        ),
        Depends("a whole number in [3, 100000] that gives a spacing within 5 % of dx"),
        "Number of particles; left out, the one that makes the spacing dx.",
    ),
    key(
        "fiber.N.center",
        "m",
        Required,
        Depends(
            "[x, y] with every particle inside the channel (inside the wall band in vacuum), \
             none within 0.25 dx of a fluid lattice point",
        ),
        "Position of the fiber's midpoint (for `clamped-start`: of the clamp point). The \
         built-in cases put the fiber between two lattice columns, x = i·dx.",
    ),
    key(
        "fiber.N.angle",
        "deg",
        Value("90.0"),
        Closed(-360.0, 360.0),
        "Direction of the fiber from its first to its last particle, from +x; 90 is across \
         the channel (the paper's).",
    ),
    key(
        "fiber.N.ei",
        "N m²/m",
        Value("0.0028"),
        NonNegative,
        "Bending rigidity EI per m of depth (J m/m; the paper's value).",
    ),
    key(
        "fiber.N.ea",
        "N/m",
        Value("\"auto\""),
        Depends("> 0, or \"auto\""),
        "Tension stiffness EA per m of depth, or \"auto\": 100 times the largest expected \
         tension (the paper's rule; `fibersph check` prints it).",
    ),
    key(
        "fiber.N.c_m",
        "-",
        Value("2.0"),
        Closed(0.5, 4.0),
        "Factor on the moment of Eq. (18): 2 makes `ei` the physical rigidity; 1 is Eq. (18) \
         as printed, under which the fiber bends as if its rigidity were EI/2 \
         (docs/method.md).",
    ),
    key(
        "fiber.N.mass",
        "kg/m",
        Derived("ρ0·dx² (the fluid's: \"same density\")"),
        Positive,
        "Mass of each particle per m of depth.",
    ),
    key(
        "fiber.N.constraint",
        "-",
        Value("\"midpoint\""),
        Words(&["midpoint", "midpoint-clamped", "clamped-start", "rigid", "free"]),
        "How the fiber is held: \"midpoint\" (a pin at the centre particle for an odd count, \
         the two central particles held for an even one), \"midpoint-clamped\" (the midpoint \
         and its tangent, any count; the paper cases'), \"clamped-start\" (particles 0 and 1), \
         \"rigid\" (every particle) or \"free\" (docs/method.md §2.6).",
    ),
    key(
        "fiber.N.ends",
        "-",
        Value("\"at-ends\""),
        Depends("\"at-ends\", \"inset\"; \"inset\" not with constraint = \"clamped-start\""),
        "Where the row of particles ends: \"at-ends\" (the paper's: a particle at each end, \
         the row covers L + ds) or \"inset\" (each particle in the middle of its L/N, the row \
         covers L) (docs/method.md §2.9).",
    ),
    key(
        "fiber.N.damping",
        "1/s",
        Value("0.0"),
        NonNegative,
        "Velocity damping rate, only to reach a static equilibrium.",
    ),
    key(
        "fiber.N.initial_deflection",
        "m",
        Value("0.0"),
        Depends("at most 0.1 × the free length in size"),
        "Initial transverse deflection: amplitude of the static shape of a uniformly loaded \
         cantilever on each half (from the held midpoint) or on the whole fiber (clamped), \
         used to start free vibrations.",
    ),
    // [load]
    key(
        "load.alpha",
        "-",
        Value("0.0"),
        Closed(0.0, 1000.0),
        "Dead tip load on every fiber's last particle, normal to its undeformed axis (turned \
         −90° from it), of size P = α·EI/L².",
    ),
    key(
        "load.uniform",
        "N/m²",
        Value("[0.0, 0.0]"),
        Depends("[x, y], finite"),
        "Uniform load per m of fiber length and m of depth, on every particle's share of \
         length.",
    ),
    key(
        "load.point_index",
        "-",
        Derived("none"),
        Depends("a whole number in [-n, n − 1] for a fiber of n particles"),
        "Index of the particle (in chain order; negative counts from the end, -1 = last) of \
         every fiber that carries `point_force`.",
    ),
    key(
        "load.point_force",
        "N/m",
        Value("[0.0, 0.0]"),
        Depends("[x, y], finite"),
        "Force on particle `point_index` of every fiber, per m of depth.",
    ),
];

/// The table's entry for a dotted key (`fiber.0.ei`, `fiber[0].ei` and `fiber.N.ei` are the
/// same key).
pub fn find(name: &str) -> Option<&'static Key> {
    let name = name.replace('[', ".").replace(']', "");
    let parts: Vec<&str> = name.split('.').filter(|p| !p.is_empty()).collect();
    let name = match parts.as_slice() {
        ["fiber", i, rest] if i.parse::<usize>().is_ok() || *i == "N" => format!("fiber.N.{rest}"),
        _ => parts.join("."),
    };
    KEYS.iter().find(|k| k.name == name)
}

/// The default of key `name`, as the type the case holds. Panics if the key has no value
/// default or the value does not parse as `T` (the table's tests read every default so).
pub(crate) fn default_of<T: DeserializeOwned>(name: &str) -> T {
    let key = find(name).unwrap_or_else(|| panic!("case key `{name}` is not in keys::KEYS"));
    let KeyDefault::Value(text) = key.default else {
        panic!("case key `{name}` has no value default in keys::KEYS");
    };
    let mut table: toml::Table = format!("v = {text}")
        .parse()
        .unwrap_or_else(|e| panic!("default of `{name}` is not TOML: {e}"));
    table
        .remove("v")
        .expect("parsed key")
        .try_into()
        .unwrap_or_else(|e| panic!("default of `{name}` does not fit its type: {e}"))
}

/// A section's defaults: the section deserialised from an empty table, each field from its
/// key's default in [`KEYS`].
pub(crate) fn section_default<T: DeserializeOwned>() -> T {
    toml::Value::Table(toml::Table::new())
        .try_into()
        .expect("every key of this section has a default in keys::KEYS")
}

/// Keys whose default changed, with the value every earlier version ran with.
pub fn changed_defaults() -> impl Iterator<Item = (&'static str, &'static str)> {
    KEYS.iter().filter_map(|k| k.before.map(|b| (k.name, b)))
}

/// The table as text for a terminal (`fibersph cases keys`).
pub fn text() -> String {
    let mut out = String::from(
        "Case keys (SI units; `--set KEY=VALUE` sets one; fiber.N is the N-th [[fiber]], from 0)\n",
    );
    for k in KEYS {
        out.push_str(&format!(
            "\n{}  [{}]  default: {}\n  allowed: {}\n",
            k.name, k.unit, k.default, k.range
        ));
        for line in wrap(k.doc, 88) {
            out.push_str("  ");
            out.push_str(&line);
            out.push('\n');
        }
        if let Some(b) = k.before {
            out.push_str(&format!(
                "  (runs started before this default ran with {b}, and resume with it)\n"
            ));
        }
    }
    out
}

/// The table as Markdown, one table per section (`docs/case-keys.md`,
/// `fibersph cases keys --markdown`).
pub fn markdown() -> String {
    let mut out = String::from(
        "# Case keys\n\n\
         Generated from the key table in `src/case/keys.rs` by `fibersph cases keys --markdown`;\n\
         a test keeps this file equal to it. SI units; a simulation is 2D with a depth of 1 m,\n\
         so masses are kg per m and forces N per m. `--set KEY=VALUE` sets a key on the command\n\
         line; `fiber.N.KEY` is a key of the N-th `[[fiber]]` table, from 0.\n",
    );
    let mut section = None;
    for k in KEYS {
        let s = match k.name.split_once('.') {
            Some((s, _)) => s,
            None => "",
        };
        if section != Some(s) {
            section = Some(s);
            let title = match s {
                "" => "top level".to_string(),
                "fiber" => "[[fiber]]".to_string(),
                s => format!("[{s}]"),
            };
            out.push_str(&format!(
                "\n## {title}\n\n| Key | Unit | Default | Allowed | Meaning |\n|---|---|---|---|---|\n"
            ));
        }
        let mut doc = k.doc.to_string();
        if let Some(b) = k.before {
            doc.push_str(&format!(
                " Runs started before this default ran with {b}, and resume with it."
            ));
        }
        out.push_str(&format!(
            "| `{}` | {} | {} | {} | {} |\n",
            k.name,
            k.unit,
            cell(&k.default.to_string()),
            cell(&k.range.to_string()),
            cell(&doc)
        ));
    }
    out
}

/// Text for a Markdown table cell: `|` escaped.
fn cell(s: &str) -> String {
    s.replace('|', "\\|")
}

/// Words of `s` in lines of at most `width` characters.
fn wrap(s: &str, width: usize) -> Vec<String> {
    let mut lines = Vec::new();
    let mut line = String::new();
    for w in s.split_whitespace() {
        if !line.is_empty() && line.chars().count() + 1 + w.chars().count() > width {
            lines.push(std::mem::take(&mut line));
        }
        if !line.is_empty() {
            line.push(' ');
        }
        line.push_str(w);
    }
    if !line.is_empty() {
        lines.push(line);
    }
    lines
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::case::{self, CaseError};

    /// Every dotted key of a TOML table, `fiber.N.KEY` for the `[[fiber]]` tables.
    fn dotted(table: &toml::Table, prefix: &str, out: &mut Vec<String>) {
        for (k, v) in table {
            match v {
                toml::Value::Table(t) => dotted(t, &format!("{prefix}{k}."), out),
                toml::Value::Array(items) if k == "fiber" => {
                    for item in items {
                        dotted(item.as_table().expect("a fiber table"), "fiber.N.", out);
                    }
                }
                _ => out.push(format!("{prefix}{k}")),
            }
        }
    }

    /// The value at a dotted key of a case's TOML (the first fiber for `fiber.N.KEY`).
    fn at<'a>(table: &'a toml::Table, name: &str) -> Option<&'a toml::Value> {
        let mut node = table;
        let parts: Vec<&str> = name.split('.').collect();
        for p in &parts[..parts.len() - 1] {
            node = match (*p, node.get(*p)) {
                ("N", _) => continue,
                (_, Some(toml::Value::Array(a))) => a.first()?.as_table()?,
                (_, Some(toml::Value::Table(t))) => t,
                _ => return None,
            };
        }
        node.get(*parts.last()?)
    }

    fn toml_table(c: &case::Case) -> toml::Table {
        c.to_toml().parse().expect("a case's TOML parses")
    }

    #[test]
    fn the_table_lists_exactly_the_keys_a_case_has() {
        // The demo with every optional key set, so that its TOML writes them all.
        let c = case::parse(
            case::builtin("demo").unwrap(),
            "demo",
            &[
                "fiber.0.count=18".into(),
                "fiber.0.mass=4e-3".into(),
                "load.point_index=-1".into(),
            ],
        )
        .unwrap();
        let mut written = Vec::new();
        dotted(&toml_table(&c), "", &mut written);
        written.sort();
        let mut listed: Vec<String> = KEYS.iter().map(|k| k.name.to_string()).collect();
        listed.sort();
        assert_eq!(
            written, listed,
            "keys of a case (left) against the table (right)"
        );
        let mut unique = listed.clone();
        unique.dedup();
        assert_eq!(unique.len(), listed.len(), "a key listed twice");
        for k in KEYS {
            assert!(
                !k.doc.is_empty() && !k.unit.is_empty(),
                "{}: doc and unit",
                k.name
            );
        }
    }

    #[test]
    fn every_default_is_what_a_case_without_the_key_gets() {
        let text = "version = 1\n[domain]\nlength = 0.4\nheight = 0.09\ndx = 2e-3\n\
                    [time]\nt_end = 0.1\n[[fiber]]\nlength = 0.033\ncenter = [0.1, 0.045]\n";
        let c = case::parse(text, "minimal", &[]).unwrap();
        let written = toml_table(&c);
        let mut checked = 0;
        for k in KEYS {
            match k.default {
                KeyDefault::Value(v) => {
                    let want: toml::Table = format!("v = {v}").parse().unwrap();
                    assert_eq!(at(&written, k.name), want.get("v"), "default of {}", k.name);
                    checked += 1;
                }
                KeyDefault::Required => {
                    assert!(at(&written, k.name).is_some(), "{} is given", k.name)
                }
                // The count and the point index are written only when set; the mass is
                // derived at set-up.
                KeyDefault::Derived(_) => assert!(
                    at(&written, k.name).is_none(),
                    "{}: a derived default is not written",
                    k.name
                ),
            }
        }
        assert!(checked >= 50, "{checked} value defaults checked");
        // A section's Default is its keys' defaults.
        assert_eq!(c.fluid, case::Fluid::default());
        assert_eq!(c.output, case::Output::default());
        assert_eq!(c.load, case::Load::default());
        // A key whose default changed has its old value in the table.
        assert_eq!(
            changed_defaults().collect::<Vec<_>>(),
            [("fluid.density_diffusion", "0.0")]
        );
    }

    /// The table key that a case error names: the key of an out-of-range value, or the key
    /// in a parse error's "in `KEY`".
    fn named(e: &CaseError) -> Option<&'static str> {
        let raw = match e {
            CaseError::Invalid { key, .. } => key.clone(),
            CaseError::Parse { message, .. } => {
                let i = message.rfind("in `")? + 4;
                let j = message[i..].find('`')? + i;
                message[i..j].to_string()
            }
            _ => return None,
        };
        let fiber = raw.strip_prefix("fiber.").map(|r| format!("fiber.N.{r}"));
        find(&raw)
            .or_else(|| fiber.as_deref().and_then(find))
            .map(|k| k.name)
    }

    #[test]
    fn each_range_stated_as_numbers_is_the_one_the_validation_enforces() {
        let demo = case::builtin("demo").unwrap();
        let try_value = |name: &str, v: String| -> Option<&'static str> {
            let key = name.replace(".N.", ".0.");
            match case::parse(demo, "demo", &[format!("{key}={v}")]) {
                Ok(_) => None,
                Err(e) => Some(named(&e).unwrap_or_else(|| panic!("{key}={v}: {e}"))),
            }
        };
        let mut probes = 0;
        for k in KEYS {
            let (outside, inside): (Vec<String>, Vec<String>) = match k.range {
                Range::Positive => (vec!["0".into(), "-1".into()], vec![]),
                Range::NonNegative => (vec!["-1e-9".into()], vec!["0".into()]),
                Range::Closed(lo, hi) => {
                    let d = 1e-6 * (hi - lo);
                    (
                        vec![(lo - d).to_string(), (hi + d).to_string()],
                        vec![lo.to_string(), hi.to_string()],
                    )
                }
                Range::LeftOpen(lo, hi) => {
                    let d = 1e-6 * (hi - lo);
                    (
                        vec![lo.to_string(), (hi + d).to_string()],
                        vec![(lo + d).to_string(), hi.to_string()],
                    )
                }
                Range::Open(lo, hi) => {
                    let d = 1e-6 * (hi - lo);
                    (
                        vec![lo.to_string(), hi.to_string()],
                        vec![(lo + d).to_string(), (hi - d).to_string()],
                    )
                }
                Range::Bool => (
                    vec!["\"maybe\"".into()],
                    vec!["true".into(), "false".into()],
                ),
                Range::Words(words) => (
                    vec!["\"nonsense\"".into()],
                    words.iter().map(|w| format!("\"{w}\"")).collect(),
                ),
                Range::Text | Range::Depends(_) => continue,
            };
            for v in outside {
                assert_eq!(
                    try_value(k.name, v.clone()),
                    Some(k.name),
                    "{} = {v} is outside {}",
                    k.name,
                    k.range
                );
                probes += 1;
            }
            // Inside, the value may still be refused for another key's sake (h/dx = 2 needs
            // more wall rows), never for its own.
            for v in inside {
                assert_ne!(
                    try_value(k.name, v.clone()),
                    Some(k.name),
                    "{} = {v} is inside {}",
                    k.name,
                    k.range
                );
                probes += 1;
            }
        }
        assert!(probes >= 60, "{probes} probes");
    }

    /// The default a built-in case's comment states for its key (`# … default 0.1; …`).
    fn stated_default(comment: &str) -> Option<&str> {
        let rest = &comment[comment.find("default ")? + 8..];
        let rest = rest.strip_prefix("is ").unwrap_or(rest);
        let end = rest.find([';', ',', '(', ')', ' ']).unwrap_or(rest.len());
        Some(rest[..end].trim_matches('"')).filter(|s| !s.is_empty())
    }

    #[test]
    fn the_built_in_cases_comments_state_the_tables_defaults() {
        let mut checked = 0;
        for (name, _, text) in case::BUILTIN {
            let mut section = String::new();
            for line in text.lines() {
                let line = line.trim();
                if let Some(s) = line.strip_prefix("[[").and_then(|s| s.split_once("]]")) {
                    section = format!("{}.N.", s.0);
                    continue;
                }
                if let Some(s) = line.strip_prefix('[').and_then(|s| s.split_once(']')) {
                    section = format!("{}.", s.0);
                    continue;
                }
                let (Some((k, _)), Some((_, comment))) =
                    (line.split_once('='), line.split_once('#'))
                else {
                    continue;
                };
                let (Some(key), Some(said)) = (
                    find(&format!("{section}{}", k.trim())),
                    stated_default(comment),
                ) else {
                    continue;
                };
                let KeyDefault::Value(table) = key.default else {
                    continue;
                };
                let table = table.trim_matches('"');
                let same = match (said.parse::<f64>(), table.parse::<f64>()) {
                    (Ok(a), Ok(b)) => a == b,
                    _ => said == table,
                };
                assert!(
                    same,
                    "cases/{name}.toml: `{line}` says default {said}; the table {table}"
                );
                checked += 1;
            }
        }
        assert!(checked >= 100, "{checked} stated defaults");
    }

    #[test]
    fn find_reads_every_spelling_of_a_fiber_key() {
        for s in ["fiber.0.ei", "fiber[0].ei", "fiber.N.ei", "fiber[12].ei"] {
            assert_eq!(find(s).map(|k| k.name), Some("fiber.N.ei"), "{s}");
        }
        assert_eq!(find("fluid.viscosity").map(|k| k.unit), Some("Pa s"));
        assert!(find("fluid.nokey").is_none() && find("fiber.x.ei").is_none());
    }

    #[test]
    fn the_docs_table_is_generated_from_the_keys() {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/docs/case-keys.md");
        let file = std::fs::read_to_string(path).unwrap_or_default();
        assert!(
            file == markdown(),
            "docs/case-keys.md is not the table: write it with \
             `cargo run --release -- cases keys --markdown > docs/case-keys.md`"
        );
        let text = text();
        assert!(text.contains("fluid.viscosity  [Pa s]  default: 0.004\n  allowed: > 0\n"));
    }
}
