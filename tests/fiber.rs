//! EBG fibers against beam theory without fluid (docs/method.md §3(d)).

mod common;

use fibersph::fiber::relax::Relaxation;
use fibersph::fiber::Elasticity;
use fibersph::validate::elastica;

/// A cantilever of `n` free segments clamped at s = 0 with EI = 1, L = 1: particles 0 and 1
/// held at x = −ds/2 and +ds/2 (the clamp point is their midpoint, which holds position and
/// tangent there), particles k ≥ 1 at s = (k − ½) ds, the tip at s = L, ds = L/(n + ½).
fn cantilever_chain(
    n: usize,
    c_m: f64,
    load: impl Fn(usize, usize, f64) -> [f64; 2],
) -> Relaxation {
    let np = n + 2;
    let ds = 1.0 / (n as f64 + 0.5);
    let x: Vec<f64> = (0..np).map(|k| (k as f64 - 0.5) * ds).collect();
    let mut held = vec![false; np];
    held[0] = true;
    held[1] = true;
    Relaxation {
        x,
        y: vec![0.0; np],
        mass: ds,
        held,
        load: (0..np).map(|k| load(k, np, ds)).collect(),
        elasticity: Elasticity {
            ea: 1e4,
            ei: 1.0,
            c_m,
            rest_length: ds,
            rest_angle: 0.0,
        },
    }
}

fn relax(r: &mut Relaxation, tol: f64) {
    let omega1 = 3.516 * (0.5 * r.elasticity.c_m).sqrt();
    let out = r.run(omega1, tol, 5_000_000);
    assert!(out.residual < tol, "not relaxed: {out:?}");
}

/// (v/L, Δ/L, θ_tip) of a cantilever of `n` segments under a tip load α = PL²/EI normal to
/// its axis; θ_tip from the direction of the last segment.
fn tip_loaded(n: usize, alpha: f64, c_m: f64) -> (f64, f64, f64) {
    let mut r = cantilever_chain(n, c_m, |k, np, _| {
        if k == np - 1 {
            [0.0, -alpha]
        } else {
            [0.0, 0.0]
        }
    });
    relax(&mut r, 1e-7);
    let np = r.x.len();
    let (dxt, dyt) = (r.x[np - 1] - r.x[np - 2], r.y[np - 1] - r.y[np - 2]);
    (-r.y[np - 1], 1.0 - r.x[np - 1], (-dyt).atan2(dxt))
}

/// The tolerance of the static fiber checks against the elastica and beam theory [-]: the
/// chain reaches 0.081 % at worst (Δ/L at α = 0.5 in the `cantilever` case; 0.05 % or less
/// elsewhere), so about three times that; a 1 % error in the bending stiffness moves v/L and
/// θ_tip by 0.5–1 % and fails.
const TOL: f64 = 0.0025;

fn assert_close(what: &str, got: f64, want: f64, rel: f64) {
    assert!(
        (got - want).abs() <= rel * want.abs(),
        "{what}: {got:.6} vs elastica {want:.6} ({:+.2} %)",
        100.0 * (got - want) / want
    );
}

/// Large-deflection cantilever, c_M = 2 (physical EI): the elastica within [`TOL`] at 40 segments.
#[test]
fn cantilever_matches_elastica_with_physical_rigidity() {
    for alpha in [0.5, 1.0, 2.0] {
        let (v, d, t) = tip_loaded(40, alpha, 2.0);
        let (ve, de, te) = elastica(alpha);
        assert_close(&format!("α = {alpha} v/L"), v, ve, TOL);
        assert_close(&format!("α = {alpha} Δ/L"), d, de, TOL);
        assert_close(&format!("α = {alpha} θ_tip"), t, te, TOL);
    }
}

/// With Eq. (18) as printed (c_M = 1) the same chain behaves as if its rigidity were EI/2: it
/// matches the elastica at 2α.
#[test]
fn cantilever_with_printed_moment_matches_elastica_at_twice_alpha() {
    for alpha in [0.5, 1.0] {
        let (v, d, t) = tip_loaded(40, alpha, 1.0);
        let (ve, de, te) = elastica(2.0 * alpha);
        assert_close(&format!("α = {alpha} v/L"), v, ve, TOL);
        assert_close(&format!("α = {alpha} Δ/L"), d, de, TOL);
        assert_close(&format!("α = {alpha} θ_tip"), t, te, TOL);
        // And it is clearly not the elastica at α.
        let (v1, _, _) = elastica(alpha);
        assert!((v - v1).abs() > 0.1 * v1);
    }
}

/// Small deflection under a uniform load q: w(L) = qL⁴/(8EI) within [`TOL`].
#[test]
fn uniform_load_tip_deflection() {
    let q = 0.08; // qL⁴/(8EI) = 0.01
                  // Each free particle carries the load of its ds; the tip its half.
    let mut r = cantilever_chain(40, 2.0, |k, np, ds| {
        if k < 2 {
            [0.0, 0.0]
        } else if k == np - 1 {
            [0.0, -0.5 * q * ds]
        } else {
            [0.0, -q * ds]
        }
    });
    relax(&mut r, 1e-5);
    let w = -r.y[r.y.len() - 1];
    assert_close("w(L)", w, q / 8.0, TOL);
}

// ---- The same physics through the engine: built-in cases, case files, summary.json ----

use fibersph::case::Case;
use fibersph::run::{self, RunConfig};
use fibersph::sim::Simulation;

use common::builtin;

fn run_summary(case: &Case, tag: &str) -> serde_json::Value {
    let dir = std::env::temp_dir().join(format!("fibersph-fiber-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    run::run(case, &RunConfig::new(dir.clone(), 1), &mut |_| {}).unwrap();
    let read = |f: &str| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(dir.join(f)).unwrap()).unwrap()
    };
    let mut s = read("summary.json");
    // The steps taken, from run.json.
    s["steps"] = read("run.json")["steps"].clone();
    for f in [
        "fiber.csv",
        "vtk/fiber.pvd",
        "vtk/fiber_000000.vtp",
        "series.csv",
    ] {
        assert!(dir.join(f).is_file(), "{f} missing");
    }
    std::fs::remove_dir_all(&dir).unwrap();
    s
}

/// `cantilever` (40 segments, c_M = 2) reproduces the elastica within [`TOL`] at α = 0.5, 1, 2.
#[test]
fn cantilever_case_matches_elastica() {
    for alpha in [0.5, 1.0, 2.0] {
        let a = format!("load.alpha={alpha}");
        let s = run_summary(&builtin("cantilever", &[&a]), &format!("cant{alpha}"));
        let (ve, de, te) = elastica(alpha);
        let get = |k: &str| s[k].as_f64().unwrap();
        assert_close(
            &format!("α = {alpha} v/L"),
            get("tip_deflection_over_length"),
            ve,
            TOL,
        );
        assert_close(
            &format!("α = {alpha} Δ/L"),
            get("tip_shortening_over_length"),
            de,
            TOL,
        );
        assert_close(&format!("α = {alpha} θ_tip"), get("tip_rotation"), te, TOL);
    }
}

/// With `c_m = 1` (Eq. 18 as printed) the case matches the elastica at 2α.
#[test]
fn cantilever_case_with_printed_moment_is_twice_as_soft() {
    let s = run_summary(
        &builtin("cantilever", &["load.alpha=1.0", "fiber.0.c_m=1.0"]),
        "cantcm1",
    );
    let (ve, _, te) = elastica(2.0);
    assert_close(
        "v/L",
        s["tip_deflection_over_length"].as_f64().unwrap(),
        ve,
        TOL,
    );
    assert_close("θ_tip", s["tip_rotation"].as_f64().unwrap(), te, TOL);
}

/// Free vibration of the paper's 5 cm fiber held at its midpoint: the first symmetric
/// frequency is that of a cantilever of length L/2. Against Euler–Bernoulli with λ = fiber
/// mass / length within 3 % (reached −2.94 %: the model differs by the chain's tip mass), and
/// within 0.3 % against the same beam with the tip mass the discrete chain really has (its
/// end particle carries m for a length ds/2: μ = 0.02, β₁L = 1.83929, 45.58 Hz; reached
/// −0.12 %; f ∝ √EI, so a 1 % error in the bending stiffness, +0.5 %, fails).
#[test]
fn vibration_frequency_matches_euler_bernoulli() {
    let case = builtin("vibration", &[]);
    let s = run_summary(&case, "vib");
    let f = s["tip_frequency_hz"].as_f64().unwrap();
    let n = 51.0;
    let lambda = n * 1e-3 / 0.05;
    let eb = 1.8751041f64.powi(2) * (2.8e-3 / (lambda * 0.025f64.powi(4))).sqrt()
        / (2.0 * std::f64::consts::PI);
    assert!(
        (f / eb - 1.0).abs() < 0.03,
        "f = {f} Hz, Euler–Bernoulli {eb} Hz"
    );
    let tip_mass = 1.839293508f64.powi(2) * (2.8e-3 / (1.0 * 0.025f64.powi(4))).sqrt()
        / (2.0 * std::f64::consts::PI);
    assert!(
        (f / tip_mass - 1.0).abs() < 0.003,
        "f = {f} Hz, with tip mass {tip_mass} Hz"
    );
    eprintln!(
        "vibration: f = {f:.4} Hz; Euler–Bernoulli {eb:.4} Hz ({:+.2} %); with tip mass {tip_mass:.4} Hz ({:+.2} %)",
        100.0 * (f / eb - 1.0),
        100.0 * (f / tip_mass - 1.0)
    );
    // Stretch stays below 1 % with EA from the paper's rule ("auto").
    assert!(s["max_stretch"].as_f64().unwrap() < 0.01);
}

/// Fiber sub-steps without fluid: a step of k sub-steps is k velocity-Verlet steps of the
/// chain, so the vibration case with `time.fiber_substeps` = 4 and 16 takes 4 and 16 times
/// fewer steps (each sub-step at the fiber's own limit) and vibrates at the frequency of one
/// force evaluation per step to 1e-5 (reached 3e-7 and 6e-7; a 1 % error in the bending
/// stiffness moves it by 0.5 %), its stretch within 1 %. A sub-stepped step that lost the
/// elastic part of the acceleration between steps, or kicked it twice, moves the frequency
/// by far more.
#[test]
fn fiber_substeps_keep_the_vibration() {
    let one = run_summary(&builtin("vibration", &[]), "vib-k1");
    let f1 = one["tip_frequency_hz"].as_f64().unwrap();
    let steps1 = one["steps"].as_u64().unwrap();
    for k in [4u64, 16] {
        let set = format!("time.fiber_substeps={k}");
        let s = run_summary(&builtin("vibration", &[&set]), &format!("vib-k{k}"));
        let f = s["tip_frequency_hz"].as_f64().unwrap();
        let steps = s["steps"].as_u64().unwrap();
        eprintln!(
            "vibration, {k} fiber sub-steps: f = {f:.6} Hz against {f1:.6} ({:+.1e}), {steps} steps against {steps1}",
            f / f1 - 1.0
        );
        assert!(
            (f / f1 - 1.0).abs() < 1e-5,
            "k = {k}: f = {f} Hz, k = 1: {f1}"
        );
        assert!(
            steps * k <= steps1 + k && steps * k + k >= steps1,
            "k = {k}: {steps} steps, k = 1: {steps1}"
        );
        assert!(s["max_stretch"].as_f64().unwrap() < 0.01);
    }
}

/// An undamped vibrating fiber keeps its energy within 0.5 % over 100 periods.
#[test]
fn vibration_conserves_energy() {
    let case = builtin("vibration", &["time.t_end=2.2"]);
    let mut sim = Simulation::new(&case);
    let e0: f64 = {
        let (k, u) = sim.fibers().energy(&sim.particles);
        k + u
    };
    assert!(e0 > 0.0);
    let mut worst: f64 = 0.0;
    while sim.time() < 2.2 {
        sim.step().unwrap();
        if sim.steps().is_multiple_of(50) {
            let (k, u) = sim.fibers().energy(&sim.particles);
            worst = worst.max(((k + u) / e0 - 1.0).abs());
        }
    }
    eprintln!("vibration: largest relative energy change over 100 periods {worst:.3e}");
    assert!(worst < 0.005, "energy drift {worst}");
}

/// A rigid fiber (every particle held) does not move under a load.
#[test]
fn rigid_fiber_stays_put() {
    let case = builtin(
        "cantilever",
        &[
            "fiber.0.constraint=rigid",
            "fiber.0.length=0.04",
            "time.t_end=0.01",
        ],
    );
    let s = run_summary(&case, "rigid");
    assert!(s["tip_deflection_over_length"].as_f64().unwrap().abs() < 1e-15);
}

/// The `cantilever` case under a small uniform load instead of the tip load: w(L) = qL⁴/(8EI)
/// within [`TOL`].
#[test]
fn cantilever_case_uniform_load() {
    // q L⁴/(8 EI) = 0.01 L with L = 0.0405 m, EI = 2.8e-3: q = 0.08 EI / L³.
    let q = 0.08 * 2.8e-3 / 0.0405f64.powi(3);
    let u = format!("load.uniform=[0.0, {}]", -q);
    let s = run_summary(&builtin("cantilever", &["load.alpha=0.0", &u]), "cantq");
    assert_close(
        "w(L)/L",
        s["tip_deflection_over_length"].as_f64().unwrap(),
        0.01,
        TOL,
    );
}

/// A point load on a chosen particle: the tip load given as `load.point_*` is the same
/// cantilever as `load.alpha` (α = 1: P = EI/L²).
#[test]
fn point_load_on_a_chosen_particle() {
    let p = 2.8e-3 / 0.0405f64.powi(2);
    let f = format!("load.point_force=[0.0, {}]", -p);
    let s = run_summary(
        &builtin("cantilever", &["load.alpha=0.0", "load.point_index=-1", &f]),
        "point",
    );
    let (ve, _, _) = elastica(1.0);
    assert_close(
        "v/L",
        s["tip_deflection_over_length"].as_f64().unwrap(),
        ve,
        TOL,
    );
    // A load on the clamped particle 1 moves nothing.
    let s = run_summary(
        &builtin("cantilever", &["load.alpha=0.0", "load.point_index=1", &f]),
        "point1",
    );
    assert!(s["tip_deflection_over_length"].as_f64().unwrap().abs() < 1e-12);
}

/// The last row of every particle of fiber 0 in `fiber.csv` of `dir`: (x, y) by chain index.
fn last_shape(dir: &std::path::Path) -> Vec<(f64, f64)> {
    let text = std::fs::read_to_string(dir.join("fiber.csv")).unwrap();
    let rows: Vec<Vec<f64>> = text
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|c| c.parse().unwrap()).collect())
        .collect();
    let t_last = rows.last().unwrap()[0];
    let mut shape: Vec<(usize, f64, f64)> = rows
        .iter()
        .filter(|r| r[0] == t_last && r[1] == 0.0)
        .map(|r| (r[2] as usize, r[3], r[4]))
        .collect();
    shape.sort_by_key(|s| s.0);
    shape.into_iter().map(|(_, x, y)| (x, y)).collect()
}

fn run_shape(case: &Case, tag: &str) -> Vec<(f64, f64)> {
    let dir = common::tmpdir("fiber", tag);
    run::run(case, &RunConfig::new(dir.clone(), 1), &mut |_| {}).unwrap();
    let s = last_shape(&dir);
    std::fs::remove_dir_all(&dir).unwrap();
    s
}

/// `midpoint-clamped` on the 5.0 cm fiber (51 particles: the centre held, its neighbours
/// tied across the axis). Under a load normal to the fiber at one end, damped to rest, the
/// loaded half is a cantilever of length a = L/2 (tip deflection P a³/(3 EI) = 0.01 a here:
/// reached −2.9 %, the discrete clamp; tolerance 5 %) and the other half stays nearly
/// straight on the axis (its tip moves 3.1 % of the loaded tip, through the tie's first
/// cell; tolerance 10 %). With the pin of `midpoint` the same load
/// turns the whole fiber about its centre: the other tip moves the other way, by more than
/// the loaded one. Symmetric, both constraints are the same fiber: the vibration case's
/// shape after 0.05 s agrees to 1e-12 m.
#[test]
fn midpoint_clamp_holds_the_tangent_and_a_pin_does_not() {
    let (ei, a): (f64, f64) = (2.8e-3, 0.025);
    let p = 0.03 * ei / (a * a);
    let force = format!("load.point_force=[{p}, 0.0]");
    let set = |constraint: &str| {
        builtin(
            "vibration",
            &[
                "fiber.0.initial_deflection=0",
                "fiber.0.damping=600",
                "load.point_index=-1",
                &force,
                "time.t_end=0.12",
                "output.vtk_every=0",
                &format!("fiber.0.constraint={constraint}"),
            ],
        )
    };
    let clamp = run_shape(&set("midpoint-clamped"), "clamp");
    let (x0, n) = (0.1, clamp.len());
    assert_eq!(n, 51);
    let (loaded, other) = (clamp[n - 1].0 - x0, clamp[0].0 - x0);
    let want = p * a.powi(3) / (3.0 * ei);
    eprintln!(
        "clamp: loaded tip {loaded:.4e} m (cantilever {want:.4e}, {:+.2} %), other tip {other:.4e} m ({:.1} % of it)",
        100.0 * (loaded / want - 1.0),
        100.0 * other / loaded
    );
    assert!((loaded / want - 1.0).abs() < 0.05, "{loaded} vs {want}");
    assert!(other.abs() < 0.1 * loaded, "{other} vs {loaded}");
    // The tie: the centre's neighbours on one line with the axis.
    assert!((clamp[24].0 - clamp[26].0).abs() < 1e-12 * x0);
    let pin = run_shape(&set("midpoint"), "pin");
    let (loaded_pin, other_pin) = (pin[n - 1].0 - x0, pin[0].0 - x0);
    assert!(
        other_pin < 0.0 && -other_pin > loaded,
        "the pin turns: {other_pin} vs {loaded}"
    );
    assert!(loaded_pin > loaded);
    // Symmetric: the same fiber.
    let sym = |c: &str| {
        let case = builtin(
            "vibration",
            &[
                "time.t_end=0.05",
                "output.vtk_every=0",
                &format!("fiber.0.constraint={c}"),
            ],
        );
        run_shape(&case, &format!("sym-{c}"))
    };
    let (s_pin, s_clamp) = (sym("midpoint"), sym("midpoint-clamped"));
    let worst = s_pin
        .iter()
        .zip(&s_clamp)
        .map(|(a, b)| (a.0 - b.0).abs().max((a.1 - b.1).abs()))
        .fold(0.0, f64::max);
    let moved = (s_pin[0].0 - x0).abs();
    assert!(moved > 1e-5, "the symmetric fiber moves: {moved}");
    assert!(worst < 1e-12, "{worst}");
}
