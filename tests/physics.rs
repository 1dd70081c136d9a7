//! Fast versions of the physics validations (the long ones are `fibersph validate …` and
//! `fibersph run …` commands, see the README).

mod common;

use fibersph::particles::{Kind, Particles};
use fibersph::run::{self, RunConfig};
use fibersph::sim::Simulation;
use fibersph::validate;

use common::builtin;

fn tmpdir(tag: &str) -> std::path::PathBuf {
    common::tmpdir("test", tag)
}

/// Morris et al. (1997) Poiseuille flow: the binned profile matches the series solution at
/// the reference times and at steady state, within `validate::POISEUILLE_CHECKS` (reached
/// 0.0002 / 0.0002 / 0.0008 / 0.0018 / 0.0028 of V0 at t = 0.0225 / 0.045 / 0.1125 / 0.225 s
/// and steady; the tolerances, about three times that, make a 3 % error in the viscosity
/// fail: 0.0007 / 0.0019 / 0.0075 / 0.0158 / 0.0240 with μ 3 % high).
#[test]
fn poiseuille_transient_matches_series_solution() {
    let case = builtin("poiseuille", &[]);
    let checks = validate::poiseuille(&case, &validate::POISEUILLE_CHECKS, &mut |_| {}).unwrap();
    assert_eq!(checks.len(), 5);
    for (c, &(t, tol)) in checks.iter().zip(&validate::POISEUILLE_CHECKS) {
        assert_eq!(c.tolerance, tol);
        assert!(
            c.l2_rel < tol,
            "t = {}: L2 error {:.4} of V0 (tolerance {tol})",
            c.t,
            c.l2_rel
        );
        assert!(c.passed());
        if t.is_finite() {
            assert!((c.t - t).abs() < 1e-9, "compared at {} for {t}", c.t,);
        }
    }
    // The flow has really developed: the steady check is at the end time.
    assert!((checks[4].t - 1.0).abs() < 1e-9);
}

/// A profile that is wrong by a few percent is caught: the error measure is not blind.
#[test]
fn poiseuille_error_measure_detects_wrong_viscosity() {
    // Run with ν 20 % too high but compare against the solution for the nominal ν.
    let nominal = builtin("poiseuille", &["time.t_end=0.3"]);
    let wrong = builtin("poiseuille", &["time.t_end=0.3", "fluid.viscosity=1.2e-3"]);
    let mut sim = Simulation::new(&wrong);
    while sim.time() < 0.3 - 1e-9 {
        sim.step().unwrap();
    }
    let nu = nominal.fluid.viscosity / nominal.fluid.density;
    let e = validate::profile_error_for(&sim, 40, sim.time(), nu);
    let own = validate::profile_error(&sim, 40, sim.time());
    assert!(
        own < 0.05,
        "against its own viscosity the error is small: {own}"
    );
    assert!(
        e > 0.05,
        "error {e} should exceed 5 % for a 20 % wrong viscosity"
    );
}

/// A small channel with g = 0 stays at rest for 0.05 s with the interparticle force on (fluid
/// and wall partners), and no particle crosses a wall. Reached: max |u| 2e-15 m/s (rounding),
/// density error exactly 0; tolerances 1e-10 m/s and 1e-9. The known-broken setup without
/// the wall partners (`cohesion.with_walls = false`) gives 1.4e-3 m/s and 2e-5 and fails both
/// by orders of magnitude. With a uniform pressure offset (`fluid.pressure_offset`) the
/// mirror images carry it, yet the square lattice is unstable under it: 10 Pa stays at rest
/// (reached 7e-15 m/s, asserted with the same tolerance), 1e5 Pa stirs the channel to
/// 1.6 m/s (asserted > 0.1 m/s: the warning `Case::pressure_offset_warning` gives is true).
#[test]
fn channel_at_rest_stays_at_rest() {
    for offset in ["fluid.pressure_offset=0", "fluid.pressure_offset=10"] {
        let (umax, density_error) = channel_at_rest_with(offset);
        assert!(umax < 1e-10, "{offset}: max |u| = {umax}");
        assert!(
            density_error < 1e-9,
            "{offset}: density error {density_error}"
        );
    }
    let (umax, _) = channel_at_rest_with("fluid.pressure_offset=1e5");
    assert!(
        umax > 0.1,
        "a 1e5 Pa offset left the lattice at rest: {umax} m/s"
    );
}

/// The channel at rest with `offset` for 0.05 s: the largest |u| [m/s] and the density error
/// at the end; asserts that no fluid particle crossed a wall.
fn channel_at_rest_with(offset: &str) -> (f64, f64) {
    let case = builtin(
        "channel",
        &[
            "domain.length=0.04",
            "porous.enabled=false",
            "domain.height=0.02",
            "body_force.g_x=0.0",
            "time.t_end=0.05",
            offset,
        ],
    );
    let mut sim = Simulation::new(&case);
    let mut umax: f64 = 0.0;
    while sim.time() < 0.05 - 1e-12 {
        sim.step().unwrap();
        if sim.steps().is_multiple_of(100) {
            umax = umax.max(sim.sample().u_max);
        }
    }
    let p = &sim.particles;
    for i in 0..p.len() {
        if p.kind[i] == Kind::Fluid {
            assert!(
                p.y[i] > 0.0 && p.y[i] < 0.02,
                "{offset}: particle {} at y = {}",
                p.id[i],
                p.y[i]
            );
        }
    }
    (umax, sim.sample().density_error_max)
}

/// The pair forces conserve momentum: without walls and body force, Σ m_a a_a = 0 to rounding
/// for a disordered particle set with random velocities and densities.
#[test]
fn pair_forces_conserve_momentum() {
    let case = builtin("channel", &["body_force.g_x=0.0"]);
    let dx = case.domain.dx;
    let mut p = Particles::default();
    let mut seed = 12345u64;
    let mut rnd = || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    for j in 20..60 {
        for i in 0..400 {
            let x = ((i as f64 + 0.5 + 0.3 * rnd()) * dx).rem_euclid(0.4);
            let y = (j as f64 + 0.5 + 0.3 * rnd()) * dx;
            p.push(
                Kind::Fluid,
                x,
                y,
                1e-3 * (1.0 + 0.1 * rnd()),
                1000.0 * (1.0 + 0.01 * rnd()),
                1.0,
            );
            let n = p.len() - 1;
            p.vx[n] = rnd();
            p.vy[n] = rnd();
        }
    }
    let sim = Simulation::from_particles(&case, p);
    let p = &sim.particles;
    let (mut fx, mut fy, mut scale) = (0.0, 0.0, 0.0);
    for i in 0..p.len() {
        fx += p.mass[i] * p.ax[i];
        fy += p.mass[i] * p.ay[i];
        scale += p.mass[i] * p.ax[i].hypot(p.ay[i]);
    }
    assert!(scale > 1.0, "forces are not trivial: {scale}");
    assert!(
        fx.abs() < 1e-12 * scale && fy.abs() < 1e-12 * scale,
        "net force ({fx}, {fy}) against {scale}"
    );
}

/// Eq. (13) in size and sign, through the whole pair loop: two fluid particles at rest at
/// ρ0 (no pressure, no viscous force) in the middle of the channel, r apart, accelerate each
/// other by s (m_a + m_b)/(2 m_a) cos(1.5π r/(kh)) along r_ab = x_a − x_b: apart for
/// r < kh/3, together beyond. The case's strength and range are the paper's (s = 5 m/s²,
/// k = 2); a 10 % error in either fails (reached: relative error ≤ 1e-12; tolerance 1e-9).
#[test]
fn eq13_force_has_the_papers_size_and_sign() {
    use std::f64::consts::PI;
    let case = builtin("channel", &["body_force.g_x=0.0"]);
    let (s, kh) = (case.cohesion.strength, case.cohesion.k * case.h());
    assert_eq!(
        (s, case.cohesion.k),
        (5.0, 2.0),
        "the paper's Eq. (13) constants"
    );
    for (frac, m_b) in [(0.25, 1e-3), (0.5, 1e-3), (0.8, 1.5e-3)] {
        let r = frac * kh;
        let m_a = 1e-3;
        let mut p = Particles::default();
        p.push(Kind::Fluid, 0.2 + r, 0.045, m_a, 1000.0, 1.0);
        p.push(Kind::Fluid, 0.2, 0.045, m_b, 1000.0, 1.0);
        let sim = Simulation::from_particles(&case, p);
        let p = &sim.particles;
        let a = (0..2).find(|&i| p.mass[i] == m_a).unwrap();
        let expected = s * (m_a + m_b) / (2.0 * m_a) * (1.5 * PI * frac).cos();
        assert!(
            (p.ax[a] - expected).abs() <= 1e-9 * expected.abs() && p.ay[a].abs() < 1e-12,
            "r = {frac} kh: a = ({}, {}) m/s², Eq. (13) gives {expected}",
            p.ax[a],
            p.ay[a]
        );
        assert_eq!(p.ax[a] > 0.0, frac < 1.0 / 3.0, "repulsive below kh/3 only");
    }
}

/// `series.csv` of a short channel run is identical with 1 and 2 threads; also with the
/// background-pressure shift and the volume correction on (its volume sum runs over fixed
/// chunks: 3 of them here).
#[test]
fn results_do_not_depend_on_thread_count() {
    for options in [
        &[][..],
        &[
            "fluid.background_pressure=1e7",
            "fluid.volume_correction=true",
        ][..],
    ] {
        let mut set = vec![
            "domain.length=0.1",
            "domain.dx=2e-3",
            "time.t_end=0.01",
            "output.sample_every=5e-4",
        ];
        set.extend_from_slice(options);
        let case = builtin("channel", &set);
        let mut out = Vec::new();
        for threads in [1, 2] {
            let dir = tmpdir(&format!("threads{threads}-{}", options.len()));
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| {
                run::run(&case, &RunConfig::new(dir.clone(), threads), &mut |_| {}).unwrap()
            });
            out.push(std::fs::read(dir.join("series.csv")).unwrap());
            std::fs::remove_dir_all(&dir).unwrap();
        }
        assert!(out[0].len() > 1000);
        assert!(
            out[0] == out[1],
            "series.csv differs between 1 and 2 threads ({options:?})"
        );
    }
}

/// The body-force ramp drives the channel as u = ∫g dt less a small wall friction, the wall
/// force stays below the laminar Stokes-layer value (the layer, √(νt) ≈ 0.45 mm, is thinner
/// than dx = 2 mm, so SPH can only under-resolve it), and the momentum balance of series.csv
/// closes. The wall force at t = 0.05 s is also held to the value this setup reached,
/// 0.12898 N/m, within 1 % (it is bit-identical run to run and across thread counts; μ 10 %
/// low or high gives 0.11644 / 0.14144, so a 3 % viscosity error or a free-slip wall fails).
/// The residual reached 1.4e-12 N/m; tolerance 1e-9 N/m (against M g ≈ 29 N/m).
#[test]
fn ramp_drives_channel_and_momentum_balances() {
    let case = builtin(
        "channel",
        &[
            "domain.dx=2e-3",
            "time.t_end=0.05",
            "output.sample_every=5e-3",
        ],
    );
    let dir = tmpdir("ramp");
    let r = run::run(&case, &RunConfig::new(dir.clone(), 1), &mut |_| {}).unwrap();
    let free = case.body_force.g_x.integral(0.05);
    let u = r.last.u_mean;
    assert!(
        u < free && u > 0.995 * free,
        "u_mean = {u}, frictionless {free}"
    );
    // Laminar wall shear under a suddenly applied body force g: τ = 2ρg√(νt/π) per wall.
    let (rho, nu, g, t) = (1000.0, 4e-6, case.body_force.g_x.at(0.05), 0.05);
    let laminar = 2.0 * 0.4 * 2.0 * rho * g * (nu * t / std::f64::consts::PI).sqrt();
    let wall = r.last.wall_force_x;
    assert!(
        wall > 0.0 && wall < laminar,
        "wall force {wall} N/m, laminar {laminar} N/m"
    );
    let reached = 0.12898;
    assert!(
        (wall / reached - 1.0).abs() < 0.01,
        "wall force {wall} N/m, reached before {reached} N/m"
    );
    let text = std::fs::read_to_string(dir.join("series.csv")).unwrap();
    let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
    let col = header
        .iter()
        .position(|h| h.starts_with("momentum_residual ["))
        .expect("a momentum_residual column");
    let residuals: Vec<f64> = text
        .lines()
        .skip(2) // the header and t = 0, where no step has been taken
        .map(|l| l.split(',').nth(col).unwrap().parse().unwrap())
        .collect();
    assert_eq!(residuals.len(), 10);
    for res in residuals {
        assert!(res.abs() < 1e-9, "momentum residual {res} N/m");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// With fixed wall particles (Adami et al. 2012) the fluid also stays at rest, and the walls
/// keep it in. Reached: max |u| 5e-16 m/s at 0.01 s (rounding, growing linearly); tolerance
/// 1e-10 m/s.
#[test]
fn particle_walls_keep_channel_at_rest() {
    let case = builtin(
        "channel",
        &[
            "domain.length=0.04",
            "porous.enabled=false",
            "domain.height=0.02",
            "walls.model=particles",
            "body_force.g_x=0.0",
            "time.t_end=0.01",
        ],
    );
    let mut sim = Simulation::new(&case);
    assert_eq!(sim.particles.count(Kind::Wall), 2 * 3 * 40);
    while sim.time() < 0.01 - 1e-12 {
        sim.step().unwrap();
    }
    let s = sim.sample();
    assert!(s.u_max < 1e-10, "max |u| = {}", s.u_max);
}

/// A guard stops the run: with c = 0.5 m/s and g = 50 m/s² (Mach ≈ 0.9 at the end, which
/// validation lets through with a warning) the density error leaves a tight band
/// (|ρ/ρ0 − 1| ≤ 2e-5); the run stops with the typed error (time, step, particle), writes
/// `blowup_<step>.vtp`, and run.json says `diverged`. (A sound speed below the expected
/// velocity itself is refused by validation, see tests/bad_cases/.)
#[test]
fn density_guard_stops_run_with_typed_error() {
    let case = builtin(
        "channel",
        &[
            "domain.length=0.04",
            "porous.enabled=false",
            "domain.height=0.02",
            "fluid.sound_speed=0.5",
            "body_force.g_x=50.0",
            "time.t_end=0.0095",
            "guards.density_max=1.00002",
            "guards.density_min=0.99998",
        ],
    );
    let dir = tmpdir("diverge");
    let err = run::run(&case, &RunConfig::new(dir.clone(), 1), &mut |_| {}).unwrap_err();
    let div = match err {
        fibersph::Error::Diverged(d) => d,
        e => panic!("expected divergence, got {e}"),
    };
    assert!(div.t > 0.0 && div.step > 0);
    let msg = div.to_string();
    assert!(msg.contains("step") && msg.contains("particle"), "{msg}");
    let info: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("run.json")).unwrap()).unwrap();
    assert_eq!(info["status"], "diverged");
    assert_eq!(info["divergence"]["step"], div.step);
    let series = std::fs::read_to_string(dir.join("series.csv")).unwrap();
    assert!(series.lines().count() >= 2);
    let blowup = std::fs::read_to_string(dir.join(format!("blowup_{}.vtp", div.step))).unwrap();
    assert!(blowup.contains("<VTKFile") && !blowup.contains("NumberOfPoints=\"0\""));
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The porous layer (Eq. 23) damps u_y inside x ∈ [0, 0.05) only, implicitly:
/// u_y = u_y' / (1 + λ(|u|) Δt) against the same step without the layer, and leaves u_x and
/// everything outside the layer exactly as they were.
#[test]
fn porous_layer_damps_vertical_velocity_inside_only() {
    let set = [
        "domain.length=0.1",
        "domain.height=0.02",
        "body_force.g_x=0.0",
    ];
    let on = builtin("channel", &set);
    let mut off_set = set.to_vec();
    off_set.push("porous.enabled=false");
    let off = builtin("channel", &off_set);
    assert!(on.porous.enabled && !off.porous.enabled);
    let layer = fibersph::boundary::porous::PorousLayer::new(0.0, 0.05, 0.9, 1e-3, 4e-6, 0.1);
    let mut a = Simulation::new(&on);
    let mut b = Simulation::new(&off);
    for s in [&mut a, &mut b] {
        for i in 0..s.particles.len() {
            let y = s.particles.y[i];
            s.particles.vx[i] = 0.1;
            s.particles.vy[i] = 0.01 * (std::f64::consts::PI * y / 0.02).sin();
        }
    }
    let dt = a.dt();
    a.step().unwrap();
    b.step().unwrap();
    let (pa, pb) = (&a.particles, &b.particles);
    let mut inside = 0;
    for i in 0..pa.len() {
        assert_eq!(pa.id[i], pb.id[i]);
        assert_eq!(pa.vx[i], pb.vx[i]);
        if layer.contains(pa.x[i]) {
            let want = pb.vy[i] / (1.0 + layer.rate(pb.vx[i].hypot(pb.vy[i])) * dt);
            assert!(
                (pa.vy[i] - want).abs() <= 1e-15 * want.abs().max(1e-300),
                "particle {}",
                pa.id[i]
            );
            inside += 1;
        } else {
            assert_eq!(pa.vy[i], pb.vy[i]);
        }
    }
    assert_eq!(inside, 50 * 20);
}

/// The SPH vorticity of the output: ω = −γκ for the shear u = γ y and 2Ωκ for the rigid
/// rotation u = Ω (−(y − y0), x − x0), in the interior of a lattice, where κ is the SPH
/// gradient of a linear field on that lattice, −Σ_b V_b x_ab² F(r_ab) (≈ 1; with h = dx the
/// discrete sum is about 1 % off, a property of the discretisation, checked separately).
#[test]
fn vorticity_of_shear_and_rotation() {
    let case = builtin("channel", &["body_force.g_x=0.0", "domain.dx=2e-3"]);
    let dx = case.domain.dx;
    let kernel = fibersph::kernel::CubicSpline::new(case.h());
    let mut kappa = 0.0;
    for j in -3i32..=3 {
        for i in -3i32..=3 {
            let (x, y) = (i as f64 * dx, j as f64 * dx);
            let r = x.hypot(y);
            if r > 0.0 {
                kappa -= dx * dx * x * x * kernel.grad_factor(r);
            }
        }
    }
    assert!(
        (kappa - 1.0).abs() < 0.02,
        "lattice gradient factor {kappa}"
    );
    let (gamma, omega, x0, y0) = (3.0, 5.0, 0.2, 0.045);
    for (which, expect) in [("shear", -gamma * kappa), ("rotation", 2.0 * omega * kappa)] {
        let mut p = Particles::default();
        for j in 0..45 {
            for i in 0..200 {
                let (x, y) = ((i as f64 + 0.5) * dx, (j as f64 + 0.5) * dx);
                p.push(Kind::Fluid, x, y, 1000.0 * dx * dx, 1000.0, 1.0);
                let n = p.len() - 1;
                (p.vx[n], p.vy[n]) = if which == "shear" {
                    (gamma * y, 0.0)
                } else {
                    (-omega * (y - y0), omega * (x - x0))
                };
            }
        }
        let sim = Simulation::from_particles(&case, p);
        let w = sim.vorticity();
        let p = &sim.particles;
        let mut checked = 0;
        for (i, wi) in w.iter().enumerate() {
            let interior = (p.y[i] - y0).abs() < 0.02 && (p.x[i] - x0).abs() < 0.1;
            if interior {
                assert!(
                    (wi - expect).abs() < 1e-9 * expect.abs(),
                    "{which}: ω = {wi} at ({}, {}), expected {expect}",
                    p.x[i],
                    p.y[i]
                );
                checked += 1;
            }
        }
        assert!(checked > 1000, "{checked}");
    }
}

/// The paper's viscosity (μ = 0.004 Pa s) in a small channel (40 mm × 20 mm, dx = 2 mm,
/// to t = 0.5 s): the particle rows lock under the paper's scheme, and the whole channel slides
/// as a plug on its walls (docs/fluid-fidelity.md), so the profile misses the exact start-up
/// solution by 16.3 % of the bulk speed (RMS) at 0.5 s. With the transport-velocity shift of
/// a background pressure p_b = ρ0 c² and the volume correction both on, the rows slide and the
/// profile is within 2.7 % at 0.25 s and 2.7 % at 0.5 s (reached; tolerance 4 %). Negative
/// controls: either option alone leaves the rows locked (reached: background pressure only
/// 8.2 / 14.9 %, volume correction only 10.6 / 16.0 %); each must be above 6 % at 0.5 s.
/// The wall force is not held here: at dx = 2 mm the wall layer (√(νt) = 1.4 mm at 0.5 s) is
/// thinner than a spacing.
#[test]
fn channel_rows_slide_with_background_pressure_and_volume_correction() {
    use fibersph::validate::channel::compare;
    let run_with = |tag: &str, options: &[&str]| {
        let mut set = vec![
            "domain.dx=2e-3",
            "domain.length=0.04",
            "porous.enabled=false",
            "time.t_end=0.5",
            "output.vtk_every=0",
        ];
        // A height among the options replaces the 20 mm.
        if !options.iter().any(|o| o.starts_with("domain.height=")) {
            set.extend_from_slice(&["domain.height=0.02", "output.profile_bins=10"]);
        }
        set.extend_from_slice(options);
        let dir = tmpdir(&format!("channel-rows-{tag}"));
        run::run(
            &builtin("channel", &set),
            &RunConfig::new(dir.clone(), 1),
            &mut |_| {},
        )
        .unwrap();
        let rep = compare(&dir, |t| t.profile_times = vec![0.25, 0.5]).unwrap();
        std::fs::remove_dir_all(&dir).unwrap();
        let rms: Vec<f64> = rep
            .profiles
            .iter()
            .filter(|p| p.checked)
            .map(|p| p.rms_rel)
            .collect();
        assert_eq!(rms.len(), 2, "profiles at 0.25 and 0.5 s");
        rms
    };
    let pb = "fluid.background_pressure=1e7";
    let vc = "fluid.volume_correction=true";
    let both = run_with("both", &[pb, vc]);
    assert!(
        both.iter().all(|&e| e < 0.04),
        "both options: profile RMS {both:?}"
    );
    // With the shift in a band next to each wall only (`fluid.shifting_band`) the rows slide
    // as with the shift everywhere, where the band holds the wall layer: 30 mm high, p_b =
    // 4 ρ0 c², a band of 5 mm fading over the next 4 mm (the middle 12 mm unshifted). Reached
    // 2.55 / 2.76 % (everywhere 2.57 / 2.84 %); tolerance 4 %. (Not every band does: with p_b =
    // ρ0 c² this one gives 6.0 / 4.3 % against 2.0 / 2.0 %, and a 4 mm band in the 20 mm
    // channel 16.3 / 4.7 %; docs/fluid-fidelity.md.)
    let band = run_with(
        "band",
        &[
            "fluid.background_pressure=4e7",
            vc,
            "fluid.shifting_band=5e-3",
            "domain.height=0.03",
            "output.profile_bins=15",
        ],
    );
    assert!(
        band.iter().all(|&e| e < 0.04),
        "both options in a wall band: profile RMS {band:?}"
    );
    // The same with the volume correction held to the band too
    // (`fluid.volume_correction_in_band`: the band's mean density at the rest's): reached
    // 2.56 / 2.80 %; tolerance 4 %. (Without any correction this band leaves the rows
    // locked: 3.03 / 10.33 %.)
    let in_band = run_with(
        "in-band",
        &[
            "fluid.background_pressure=4e7",
            vc,
            "fluid.volume_correction_in_band=true",
            "fluid.shifting_band=5e-3",
            "domain.height=0.03",
            "output.profile_bins=15",
        ],
    );
    assert!(
        in_band.iter().all(|&e| e < 0.04),
        "the correction in the band: profile RMS {in_band:?}"
    );
    for (tag, option) in [("pb", pb), ("vc", vc)] {
        let one = run_with(tag, &[option]);
        assert!(
            one[1] > 0.06,
            "{option} alone: profile RMS {one:?}: the rows slide"
        );
    }
}

/// `walls.image_velocity = "balance"`: the mirror image's streamwise velocity continues the
/// profile through the wall with the wall's momentum balance (ν u_yy(0) = −g, u = 0 on the
/// wall), where the paper's mirror (−u) has u_yy(0) = 0. In the start-up channel (40 × 30 mm,
/// dx = 2 mm, the rows kept sliding by p_b = 4 ρ0 c² and the volume correction) the wall force
/// then follows the exact solution: reached −1.0 / −2.8 / −4.2 % at t = 0.3 / 0.4 / 0.5 s
/// (tolerance 6 %), and u_mean −0.08 % at 0.5 s (tolerance 0.5 %). Negative control: the
/// paper's mirror in the same run takes −34.1 / −29.9 / −27.0 % (must be more than 20 % low at
/// each) and runs u_mean +2.4 % ahead (must be above 1.5 %). (An ordered lattice with the same
/// two walls, `python3 docs/scripts/lattice_channel.py`: −31.1 / −22.8 % at 0.3 / 0.5 s with
/// the mirror, +2.9 / +1.3 % with the balance.)
#[test]
fn a_wall_image_from_the_walls_momentum_balance_takes_the_exact_wall_force() {
    use fibersph::validate::channel::compare;
    let run_with = |image: &str| {
        let set = [
            "domain.dx=2e-3",
            "domain.length=0.04",
            "domain.height=0.03",
            "porous.enabled=false",
            "time.t_end=0.5",
            "output.vtk_every=0",
            "output.profile_bins=0",
            "fluid.background_pressure=4e7",
            "fluid.volume_correction=true",
            &format!("walls.image_velocity=\"{image}\""),
        ];
        let dir = tmpdir(&format!("wall-image-{image}"));
        run::run(
            &builtin("channel", &set),
            &RunConfig::new(dir.clone(), 1),
            &mut |_| {},
        )
        .unwrap();
        let rep = compare(&dir, |_| {}).unwrap();
        std::fs::remove_dir_all(&dir).unwrap();
        let at = |t: f64| {
            let c = rep
                .wall_force
                .iter()
                .find(|c| (c.t - t).abs() < 1e-3)
                .unwrap_or_else(|| panic!("no wall-force row at {t} s"));
            (c.rel_error, c.u_mean / c.u_mean_exact - 1.0)
        };
        [at(0.3), at(0.4), at(0.5)]
    };
    let balance = run_with("balance");
    assert!(
        balance.iter().all(|(f, _)| f.abs() < 0.06) && balance[2].1.abs() < 0.005,
        "the balance image: (wall force, u_mean) errors at 0.3 / 0.4 / 0.5 s {balance:?}"
    );
    let mirror = run_with("mirror");
    assert!(
        mirror.iter().all(|(f, _)| *f < -0.2) && mirror[2].1 > 0.015,
        "the paper's mirror: (wall force, u_mean) errors {mirror:?}"
    );
}

/// The volume correction holds the particles' volume as set up, fiber included: a fiber in
/// a closed channel at rest, the flow not driven, keeps a zero mean pressure. A fiber's
/// particles sit between the fluid's lattice columns in addition to it; filling length ×
/// height with them instead compressed the fluid by their share (here 11 particles among
/// 400: 2.7 %, a mean pressure of 2.7e5 Pa) and gave the coupled cases a drag several
/// times that of the paper's scheme (that code fails this test). Reached: |mean p| = 7e-11 Pa
/// over 200 steps; tolerance 1 Pa.
#[test]
fn volume_correction_keeps_the_mean_pressure_with_a_fiber() {
    let case = builtin(
        "paper-flex-3.3",
        &[
            "domain.dx=2e-3",
            "domain.length=0.04",
            "domain.height=0.04",
            "porous.enabled=false",
            "fiber.0.length=0.02",
            "fiber.0.center=[0.02,0.02]",
            "body_force.g_x=0",
            "fluid.volume_correction=true",
        ],
    );
    let mut sim = Simulation::new(&case);
    let n_fiber = (0..sim.particles.len())
        .filter(|&i| sim.particles.kind[i] == Kind::Fiber)
        .count();
    assert_eq!(n_fiber, 11);
    let mut worst = 0.0f64;
    for _ in 0..200 {
        sim.step().unwrap();
        let p = &sim.particles;
        let (sum, n) = (0..p.len())
            .filter(|&i| p.kind[i] == Kind::Fluid)
            .fold((0.0, 0), |(s, n), i| (s + p.p[i], n + 1));
        worst = worst.max((sum / n as f64).abs());
    }
    assert!(worst < 1.0, "mean fluid pressure up to {worst} Pa");
}

/// The channel started from rest against the exact start-up solution
/// (`fibersph validate channel`, small form): a 20 mm channel with μ = 0.1 Pa s, so that the
/// Stokes layers (√(νt) = 2.2–5 mm at t = 0.05–0.25 s) are resolved by dx = 1 mm and the flow
/// stays laminar (Re ≈ 40). Without Eq. (13) the SPH wall force is within 1.6 % of the exact
/// one from t = 0.05 s and the profile within 0.9 % RMS (reached); the tolerances are 3 % and
/// 2 %. Negative controls: the same run compared with the solution for a viscosity 20 % too
/// high, and the run with Eq. (13) on every pair (the paper as printed; its lattice stiffness
/// carries shear stress a fluid does not: +27 % at 0.05 s), both fail.
#[test]
fn channel_startup_matches_exact_solution_when_resolved() {
    use fibersph::validate::channel::{compare, Tolerances};
    let set = |cohesion: bool| {
        builtin(
            "channel",
            &[
                "domain.length=0.02",
                "domain.height=0.02",
                "fluid.viscosity=0.1",
                "porous.enabled=false",
                "time.t_end=0.25",
                "output.vtk_every=0",
                "output.profile_bins=20",
                if cohesion {
                    "cohesion.enabled=true"
                } else {
                    "cohesion.enabled=false"
                },
            ],
        )
    };
    let tol = || Tolerances {
        wall_force: 0.03,
        wall_force_from: 0.05,
        profile: 0.02,
        profile_times: vec![0.25],
    };
    let mut worst = Vec::new();
    for cohesion in [false, true] {
        let dir = tmpdir(&format!("channel-startup-{cohesion}"));
        run::run(&set(cohesion), &RunConfig::new(dir.clone(), 1), &mut |_| {}).unwrap();
        let rep = compare(&dir, |t| *t = tol()).unwrap();
        assert_eq!(rep.wall_force.len(), 5, "a check every 0.05 s to 0.25 s");
        assert_eq!(rep.profiles.iter().filter(|p| p.checked).count(), 1);
        worst.push((rep.passed, rep.wall_force_worst, rep.profiles[0].rms_rel));
        if !cohesion {
            assert!(rep.passed, "{}", fibersph::validate::channel::table(&rep));
            // The same run against the solution for ν 20 % too high fails.
            let text = std::fs::read_to_string(dir.join("case.toml")).unwrap();
            let wrong = text.replace("viscosity = 0.1", "viscosity = 0.12");
            assert_ne!(wrong, text, "the case file names the viscosity");
            std::fs::write(dir.join("case.toml"), wrong).unwrap();
            let rep = compare(&dir, |t| *t = tol()).unwrap();
            assert!(!rep.passed, "a 20 % viscosity error goes unnoticed");
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }
    let (passed, force, _) = worst[1];
    assert!(
        !passed && force > 0.1,
        "Eq. (13) on every pair: wall force error only {force}"
    );
}
