//! The fluid–fiber coupling (docs/method.md §2.3 Proposal A) in the paper's channel.

mod common;

use fibersph::case::Case;
use fibersph::run::{self, RunConfig};

use common::builtin;

/// The rigid 2.0 cm fiber at dx = 2 mm in a 0.2 m channel: the x-momentum balance of the
/// fluid (`momentum_residual`: the driving force less the change of momentum, the drag and the
/// wall force) closes to rounding in every row (reached: at most 3.7e-11 N/m against M g ≈
/// 15 N/m and a drag of 3.5 N/m; tolerance 1e-8 N/m, so a force left out of the books — the
/// drag of one of its 11 particles is ~0.3 N/m — fails); over the 0.02 s after u_mean passes
/// 0.3 m/s the drag is its pressure and viscous parts (reached: equal to 1e-13 relative;
/// tolerance 1e-9), and pressure dominates it, as for a plate normal to the flow (reached
/// 99.96 %; asserted > 95 %).
#[test]
fn rigid_fiber_momentum_balance() {
    let case = builtin(
        "paper-rigid-2.0",
        &[
            "domain.dx=2e-3",
            "domain.length=0.2",
            "time.t_end=0.33",
            "output.vtk_every=0",
        ],
    );
    let dir = std::env::temp_dir().join(format!("fibersph-coupling-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    run::run(&case, &RunConfig::new(dir.clone(), 2), &mut |_| {}).unwrap();
    let text = std::fs::read_to_string(dir.join("series.csv")).unwrap();
    let mut lines = text.lines();
    let header: Vec<String> = lines
        .next()
        .unwrap()
        .split(',')
        .map(|c| c.split(" [").next().unwrap().to_string())
        .collect();
    let col = |n: &str| header.iter().position(|c| c == n).unwrap();
    let (t, u, d, dp, dv, res) = (
        col("t"),
        col("u_mean"),
        col("drag_x"),
        col("drag_pressure_x"),
        col("drag_viscous_x"),
        col("momentum_residual"),
    );
    let rows: Vec<Vec<f64>> = lines
        .skip(1)
        .map(|l| {
            l.split(',')
                .map(|v| v.parse().unwrap_or(f64::NAN))
                .collect()
        })
        .collect();
    let fast: Vec<&Vec<f64>> = rows.iter().filter(|r| r[u] > 0.3).collect();
    assert!(
        fast.len() >= 20,
        "u_mean exceeds 0.3 m/s in {} rows only",
        fast.len()
    );
    let t0 = fast[0][t];
    let window: Vec<&&Vec<f64>> = fast.iter().filter(|r| r[t] <= t0 + 0.02).collect();
    let drag = window.iter().map(|r| r[d]).sum::<f64>() / window.len() as f64;
    assert!(drag > 1.0, "drag {drag} N/m");
    for r in &rows {
        assert!(
            r[res].abs() < 1e-8,
            "momentum residual {} N/m at t = {} s (drag {} N/m)",
            r[res],
            r[t],
            r[d]
        );
    }
    let pressure = window.iter().map(|r| r[dp]).sum::<f64>() / window.len() as f64;
    let viscous = window.iter().map(|r| r[dv]).sum::<f64>() / window.len() as f64;
    assert!(
        (pressure + viscous - drag).abs() < 1e-9 * drag,
        "pressure {pressure} + viscous {viscous} against drag {drag}"
    );
    assert!(
        pressure > 0.95 * drag,
        "pressure {pressure}, viscous {viscous}, drag {drag}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A 2 cm fiber in a 0.1 m × 0.04 m channel at dx = 4 mm driven by g_x = 200 m/s² (several
/// metres per second within 0.03 s), with wall model `walls` and the settings `extra`. EA is
/// 4 × the case's "auto" (4e4 N, from an expected tension of 400 N/m): in this flow the
/// tension reaches 5 times that, and with the auto EA the fiber's 5 % stretch guard stopped
/// the particle-wall run at step 1897 (the fiber's pressure from the fluid) or 2231 (its own);
/// with 1.6e5 N every variant runs past 2600 steps, the fiber's dt limit (2e-5 s) still above
/// the acoustic one (9.4e-6 s).
fn fast_flow_case(walls: &str, extra: &[&str]) -> Case {
    let sliding = if walls == "particles" {
        // Fixed wall particles are refused under a flow along them unless asked for: here
        // they exercise the code paths, not the physics.
        "walls.allow_sliding=true"
    } else {
        "walls.allow_sliding=false"
    };
    let walls = format!("walls.model={walls}");
    let mut set = vec![
        sliding,
        "domain.dx=4e-3",
        "domain.length=0.1",
        "domain.height=0.04",
        "fiber.0.center=[0.052, 0.02]",
        "fiber.0.length=0.02",
        "body_force.g_x=200",
        "time.t_end=0.03",
        "fiber.0.ea=1.6e5",
        walls.as_str(),
    ];
    set.extend_from_slice(extra);
    builtin("paper-flex-3.3", &set)
}

/// The pair list stays complete while the fluid streams past a flapping fiber and along the
/// walls at several metres per second (the rebuild criterion of `neighbors::pairs::Moved`):
/// after every step, every pair within the support (real pairs, wall particles and mirror
/// images, at the end-of-step and the mid-step positions) is listed; and the list was reused
/// between builds, so the check is not vacuous.
#[test]
fn pair_list_stays_complete_in_fast_flow() {
    // The shifting moves particles after the drift: the skin check must see that too.
    for (walls, shifting) in [("mirror", "0"), ("particles", "0"), ("mirror", "2")] {
        let shift = format!("fluid.shifting={shifting}");
        let case = fast_flow_case(walls, &["porous.enabled=false", &shift]);
        let mut sim = fibersph::sim::Simulation::new(&case);
        let mut max_u = 0.0f64;
        for _ in 0..2000 {
            sim.step().unwrap();
            if sim.steps().is_multiple_of(10) {
                assert_eq!(sim.pair_list_misses(), 0, "{walls}: step {}", sim.steps());
            }
            max_u = max_u.max(sim.sample().u_max);
        }
        let builds = sim.pair_list_builds();
        assert!(max_u > 2.0, "{walls}: u_max only {max_u} m/s");
        assert!(
            builds > 20 && builds < sim.steps() / 3,
            "{walls}: {builds} builds in {} steps",
            sim.steps()
        );
    }
}

/// The pair loops give the same state to the last bit with every instruction set this CPU has
/// (the batch form of `fluid::batch` is the scalar code lane by lane): a fiber in a fast flow
/// with mirror and with particle walls, 300 steps; and the fluid alone with one fluid particle
/// a little heavier, so that the batch loop reads every particle's mass (no
/// `FluidModel::fluid_mass`); and with the density diffusion, the particle shifting, the
/// background-pressure shift and (mirror walls) the volume correction on.
#[test]
fn pair_loops_do_not_depend_on_the_instruction_set() {
    use fibersph::fluid::batch::Isa;
    use fibersph::sim::Simulation;
    // The volume correction needs mirror walls.
    let options: &[&str] = &[
        "fluid.density_diffusion=0.1",
        "fluid.shifting=2",
        "fluid.background_pressure=1e7",
    ];
    let mirror_options: &[&str] = &[
        "fluid.density_diffusion=0.1",
        "fluid.shifting=2",
        "fluid.background_pressure=1e7",
        "fluid.volume_correction=true",
    ];
    // Nothing to compare with one instruction set: on x86-64 every CPU since 2013 has AVX2
    // beside the baseline, so one alone means the detection broke; elsewhere (one set built)
    // the test says so.
    let isas = Isa::available();
    #[cfg(target_arch = "x86_64")]
    assert!(
        isas.len() >= 2,
        "only {:?} detected on x86-64",
        isas.iter().map(|i| i.name()).collect::<Vec<_>>()
    );
    if isas.len() < 2 {
        eprintln!("one instruction set on this CPU: the pair loops are not compared");
        return;
    }
    for (walls, uniform, set) in [
        ("mirror", true, &[][..]),
        ("particles", true, &[][..]),
        ("particles", false, &[][..]),
        ("mirror", true, mirror_options),
        ("particles", false, options),
    ] {
        let case = fast_flow_case(walls, set);
        let make = || {
            let sim = Simulation::new(&case);
            if uniform {
                return sim;
            }
            let mut p = sim.particles.clone();
            let fluid = fibersph::particles::Kind::Fluid;
            let i = p.kind.iter().position(|&k| k == fluid).unwrap();
            p.mass[i] *= 1.0 + 1e-6;
            Simulation::from_particles(&case, p)
        };
        let mut states = Vec::new();
        for &isa in &isas {
            let mut sim = make();
            assert_eq!(sim.model().fluid_mass.is_some(), uniform);
            sim.set_isa(isa);
            for _ in 0..300 {
                sim.step().unwrap();
            }
            let p = &sim.particles;
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            let state = [&p.x, &p.y, &p.vx, &p.vy, &p.rho].map(|v| bits(v));
            states.push((isa.name(), state, sim.sample().u_max));
        }
        let (name0, ref0, u0) = &states[0];
        assert!(
            *u0 > 0.1,
            "{walls}: the flow did not start (u_max {u0} m/s)"
        );
        for (name, state, _) in &states[1..] {
            assert!(
                state == ref0,
                "{walls} (uniform fluid mass: {uniform}, {set:?}): {name} differs from {name0}"
            );
        }
    }
}

/// The small form of `fibersph validate added-mass`: a rigid plate (L = 8 mm) across a
/// 40 mm × 20 mm channel (L/H = 0.4, as the paper's 3.3 cm fiber in 9 cm), the fluid started
/// from rest by the paper's g(t); over 2–10 ms (20 acoustic periods L_x/c, the fluid moved
/// 0.04 mm) the drag against the potential-flow added mass ρ J dU/dt
/// (`validate::added_mass`, J from the closed form that its unit test checks against a
/// Laplace solve). Reached with the paper's scheme: +79 % at dx = 1 mm, +53 % at 0.5 mm
/// (+39 % at 0.25 mm, not run here): the SPH plate acts longer than L, by 2.4 / 1.7 / 1.3 mm,
/// and the excess shrinks as dx^0.5 (docs/fluid-fidelity.md). Asserted: the drag is above the
/// reference at both spacings and the error falls by at least a fifth when dx halves (reached:
/// to 0.68 of it). A coupling whose error does not fall with dx fails, such as the
/// background-pressure shift's (`fluid.background_pressure = 4e7`: −24 % at 2 mm, −41 % at
/// 1 mm in the paper's channel; +10 % at 1 mm and −12 % at 0.5 mm here, checked by hand: it
/// falls through the reference and on, so the error does not shrink).
#[test]
fn the_early_drag_of_a_plate_converges_towards_its_added_mass() {
    let mut errors = Vec::new();
    for dx in ["1e-3", "5e-4"] {
        let rep = small_plate(dx, &[]);
        let table = fibersph::validate::added_mass::table(&rep);
        assert!(rep.rel_error > 0.0, "{table}");
        errors.push((rep.rel_error, table));
    }
    let ((coarse, t1), (fine, t2)) = (&errors[0], &errors[1]);
    assert!(
        fine.abs() / coarse.abs() < 0.8,
        "the error does not fall with dx: {coarse:+.3} at 1 mm, {fine:+.3} at 0.5 mm\n{t1}{t2}"
    );
}

/// The rigid plate of [`the_early_drag_of_a_plate_converges_towards_its_added_mass`] at
/// spacing `dx` with further overrides `extra`, run to 10.5 ms and compared with its added
/// mass over 2–10 ms.
fn small_plate(dx: &str, extra: &[&str]) -> fibersph::validate::added_mass::AddedMassReport {
    use fibersph::validate::added_mass::{compare, unsuitable, WINDOW};
    let mut set = vec![
        "domain.length=0.04".to_string(),
        "domain.height=0.02".into(),
        format!("domain.dx={dx}"),
        "fiber.0.length=0.008".into(),
        "fiber.0.center=[0.02, 0.01]".into(),
        "fiber.0.constraint=rigid".into(),
        "porous.enabled=false".into(),
        "time.t_end=0.0105".into(),
        "output.sample_every=2e-4".into(),
        "output.vtk_every=0".into(),
    ];
    set.extend(extra.iter().map(|s| s.to_string()));
    let refs: Vec<&str> = set.iter().map(String::as_str).collect();
    let case = builtin("paper-flex-3.3", &refs);
    assert_eq!(unsuitable(&case), None);
    // One directory per call: the tests of this file run side by side in one process.
    static CALLS: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let call = CALLS.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
    let dir =
        std::env::temp_dir().join(format!("fibersph-added-mass-{}-{call}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    run::run(&case, &RunConfig::new(dir.clone(), 2), &mut |_| {}).unwrap();
    let rep = compare(&dir, WINDOW, 0.1).unwrap();
    std::fs::remove_dir_all(&dir).unwrap();
    rep
}

/// `fiber.0.ends = "inset"` (N = L/dx particles, each in the middle of its L/N) makes the row
/// cover L instead of the paper's L + ds, and so removes the extent's share of the early
/// drag: in the small channel at dx = 1 mm the error against ρ J(L) dU/dt falls from +79 %
/// (9 particles, 9 mm) to +40 % (8 particles), which is what the paper's row makes against
/// the added mass of its own 9 mm (+38.5 %). Asserted: at least 0.2 lower, and within 0.05 of
/// the paper row's error against its extent (reached 0.39 and 0.018); a layout that moved the
/// row without changing its extent would fail the first.
#[test]
fn an_inset_row_removes_the_extent_part_of_the_early_drag() {
    let at_ends = small_plate("1e-3", &[]);
    let inset = small_plate("1e-3", &["fiber.0.ends=inset"]);
    assert!((inset.particle_extent - 0.008).abs() < 1e-12);
    let t = fibersph::validate::added_mass::table;
    assert!(
        inset.rel_error < at_ends.rel_error - 0.2,
        "{}{}",
        t(&at_ends),
        t(&inset)
    );
    assert!(
        (inset.rel_error - at_ends.rel_error_extent).abs() < 0.05,
        "{}{}",
        t(&at_ends),
        t(&inset)
    );
}

/// `fluid.shifting_band` keeps the background-pressure shift next to the walls and out of a
/// fiber's neighbourhood. In the small channel at dx = 1 mm the shift everywhere
/// (`fluid.background_pressure = 4e7` with the volume correction) takes the early drag from
/// the paper scheme's +79 % to +10.7 % against ρ J dU/dt, by rearranging the plate's
/// neighbours; with a band of 1 mm (the shift fading to nothing 3 mm from each wall, the
/// plate's nearest fluid neighbours 4 mm away) it is +51.9 % (reached). The shift at the walls
/// still reaches the plate through the pressure (docs/fluid-fidelity.md, "A shift next to the
/// walls only"), so the band is not the paper's scheme there. Asserted: the band at least 0.3
/// above the shift everywhere (a band that let the shift reach the plate fails) and not above
/// the paper scheme's error (+0.02 for the run-to-run spread).
#[test]
fn a_wall_band_keeps_the_shift_out_of_a_fibers_neighbourhood() {
    let options = [
        "fluid.background_pressure=4e7",
        "fluid.volume_correction=true",
    ];
    let paper = small_plate("1e-3", &[]);
    let everywhere = small_plate("1e-3", &options);
    let band = small_plate(
        "1e-3",
        &[options[0], options[1], "fluid.shifting_band=1e-3"],
    );
    let t = fibersph::validate::added_mass::table;
    let tables = || format!("{}{}{}", t(&paper), t(&everywhere), t(&band));
    assert!(
        band.rel_error > everywhere.rel_error + 0.3,
        "the shift reached the plate: {}",
        tables()
    );
    assert!(
        band.rel_error < paper.rel_error + 0.02,
        "the band above the paper's scheme: {}",
        tables()
    );
}

/// The fluid force that `fiber.csv` reports per fiber particle (`fluid_x`, `fluid_y`: F^D of
/// Eq. 14) sums over the fiber to its drag in `series.csv` (the same pair forces, gathered
/// per pair for the diagnostics): the flexible 3.3 cm fiber at dx = 5 mm after 400 steps,
/// while it moves. Reached: equal to 1e-13 relative; tolerance 1e-9 of the drag (one of its
/// 8 particles left out would be ~10 %).
#[test]
fn the_fiber_particles_fluid_forces_sum_to_the_drag() {
    use fibersph::sim::Simulation;
    let case = builtin(
        "paper-flex-3.3",
        &["domain.dx=5e-3", "fiber.0.length=0.035", "time.t_end=1"],
    );
    let mut sim = Simulation::new(&case);
    for _ in 0..400 {
        sim.step().unwrap();
    }
    let drag = sim.sample().drag.unwrap();
    let ch = &sim.fibers().chains[0];
    let (sx, sy) = ch
        .fluid
        .iter()
        .fold((0.0, 0.0), |(a, b), f| (a + f[0], b + f[1]));
    assert!(drag.x.abs() > 0.01, "no drag yet: {}", drag.x);
    let scale = drag.x.hypot(drag.y);
    assert!(
        (sx - drag.x).abs() < 1e-9 * scale && (sy - drag.y).abs() < 1e-9 * scale,
        "per particle {sx}, {sy} N/m; drag {}, {} N/m",
        drag.x,
        drag.y
    );
    // And the fiber moves (the forces are not those of held particles only).
    assert!(ch.held.iter().filter(|&&h| !h).count() > 5);
}

/// `fluid.volume_correction_in_band`: holding only the wall band's mean density (at the
/// rest's) lets the band's rows slide while a fiber's neighbourhood keeps the paper's scheme.
/// The 3.3 cm fiber in half the paper's channel (0.2 m × 0.09 m, dx = 2.5 mm, the inset row,
/// EA = 1.764e4 N),
/// the fiber's impulse ∫D dt by t = 0.15 s: the paper's scheme 0.327 N s/m; with the shift in
/// a 10 mm wall band (p_b = 4e7) and the correction in the band 0.294 (0.90 of it; reached);
/// with the whole fluid's volume corrected instead 0.175 (0.54; reached), the drag that the
/// fluid's mean-density drift carries taken away (docs/fluid-fidelity.md, "A shift next to the
/// walls only": 1.20 against 1.19 and 0.50 N s/m by 0.3 s in the full channel at 2 mm).
/// Asserted: the band's correction at least 0.8 of the paper's scheme, the whole-fluid
/// correction below 0.65 of it (the negative control: it fails the first), and the two apart
/// by a factor 1.4.
#[test]
fn the_volume_correction_in_the_band_keeps_a_fibers_drag() {
    let impulse = |options: &[&str]| {
        let mut set = vec![
            "domain.dx=2.5e-3",
            "domain.length=0.2",
            "fiber.0.ends=inset",
            // Fixed, not "auto" (which is sized from the body force up to t_end).
            "fiber.0.ea=17640",
            "output.vtk_every=0",
        ];
        set.extend_from_slice(options);
        let mut sim = fibersph::sim::Simulation::new(&builtin("paper-flex-3.3", &set));
        let mut impulse = 0.0;
        while sim.time() < 0.15 {
            let t0 = sim.time();
            sim.step().unwrap();
            if let Some(f) = sim.take_interval_forces() {
                impulse += f.drag.x * (sim.time() - t0);
            }
        }
        impulse
    };
    let band = [
        "fluid.background_pressure=4e7",
        "fluid.volume_correction=true",
        "fluid.shifting_band=0.01",
    ];
    let paper = impulse(&[]);
    let whole = impulse(&band);
    let in_band = impulse(&[&band[..], &["fluid.volume_correction_in_band=true"]].concat());
    assert!(
        in_band > 0.8 * paper && whole < 0.65 * paper && in_band > 1.4 * whole,
        "impulse by 0.15 s [N s/m]: paper {paper:.4}, in the band {in_band:.4}, whole fluid {whole:.4}"
    );
}

/// The 3.3 cm fiber across the middle of a 60 × 60 mm channel at dx = 2 mm without the porous
/// layer, with `extra` overrides.
fn fiber_in_a_box(extra: &[&str]) -> Case {
    let mut o = vec![
        "domain.dx=2e-3",
        "domain.length=0.06",
        "domain.height=0.06",
        "fiber.0.center=[0.03, 0.03]",
        "porous.enabled=false",
    ];
    o.extend_from_slice(extra);
    builtin("paper-flex-3.3", &o)
}

/// `fluid.shifting_fiber_clearance`: over one step (the shift comes last in a step) the bulk
/// is shifted beyond the clearance and not within it. The 3.3 cm fiber in a 60 × 60 mm
/// channel at dx = 2 mm, the fluid lattice disordered by ±0.1 dx, a 4 mm wall band, once
/// without and once with a 10 mm clearance: the particles within 10 mm of the fiber (and
/// outside the band) stand where the band alone leaves them, to the bit; most of the bulk
/// beyond 10 mm + 2h moved.
#[test]
fn the_fiber_clearance_shifts_the_bulk_and_leaves_the_fibers_neighbourhood() {
    use fibersph::particles::Kind;
    use fibersph::sim::Simulation;
    let one_step = |clearance: &str| {
        let case = fiber_in_a_box(&[
            "fluid.background_pressure=4e7",
            "fluid.shifting_band=4e-3",
            clearance,
        ]);
        let mut p = Simulation::initial_particles(&case);
        let mut seed: u64 = 7;
        let dx = case.domain.dx;
        for i in 0..p.len() {
            if p.kind[i] == Kind::Fluid {
                for v in [&mut p.x[i], &mut p.y[i]] {
                    seed = seed
                        .wrapping_mul(6364136223846793005)
                        .wrapping_add(1442695040888963407);
                    *v += ((seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 0.2 * dx;
                }
            }
        }
        let mut sim = Simulation::from_particles(&case, p);
        sim.step().unwrap();
        let p = &sim.particles;
        let mut by_id = vec![(0.0, 0.0, Kind::Wall); p.len()];
        for i in 0..p.len() {
            by_id[p.id[i] as usize] = (p.x[i], p.y[i], p.kind[i]);
        }
        by_id
    };
    let band = one_step("fluid.shifting_fiber_clearance=0");
    let bulk = one_step("fluid.shifting_fiber_clearance=0.01");
    let fiber: Vec<(f64, f64)> = band
        .iter()
        .filter(|q| q.2 == Kind::Fiber)
        .map(|q| (q.0, q.1))
        .collect();
    assert!(!fiber.is_empty());
    let (mut near, mut near_same, mut far, mut far_moved) = (0, 0, 0, 0);
    for (a, b) in band.iter().zip(&bulk) {
        if a.2 != Kind::Fluid || a.1 < 8e-3 || a.1 > 0.052 {
            continue;
        }
        let d = fiber
            .iter()
            .map(|f| (a.0 - f.0).hypot(a.1 - f.1))
            .fold(f64::INFINITY, f64::min);
        if d < 0.01 {
            near += 1;
            near_same += (a.0 == b.0 && a.1 == b.1) as usize;
        } else if d > 0.014 {
            far += 1;
            far_moved += (a.0 != b.0 || a.1 != b.1) as usize;
        }
    }
    assert!(near > 50 && far > 50, "near {near}, far {far}");
    assert_eq!(
        near_same, near,
        "particles within the clearance were shifted"
    );
    assert!(
        far_moved as f64 > 0.9 * far as f64,
        "only {far_moved} of {far} bulk particles shifted"
    );
}

/// `fluid.fiber_pressure = "fluid"`: after every force evaluation each fiber particle's
/// pressure is the kernel-weighted mean of the fluid's around it plus the body force's
/// hydrostatic term (`fibersph::fiber::pressure`), recomputed here by brute force over every
/// fluid particle (minimum image across the period) to 1e-9 relative; its own density set
/// 1 % low at the start (−100 kPa by Eq. 11) is forgotten. The fluid starts with a pressure
/// wave of ±20 kPa across the channel, so that what the fiber takes from it varies (reached:
/// −8.7 to +7.2 kPa along the fiber after 40 steps, asserted to span more than 5 kPa). With
/// the default `"continuity"` the same start keeps much of its deficit (negative control;
/// reached a mean of −24.1 kPa after 40 steps, asserted below −10 kPa). The 3.3 cm fiber in
/// a 60 × 60 mm channel at dx = 2 mm.
#[test]
fn the_fluid_fiber_pressure_is_the_fluids_around_each_fiber_particle() {
    use fibersph::particles::Kind;
    use fibersph::sim::Simulation;
    let run = |source: &str| {
        // The paper's scheme (δ = 0), in which the control's figure below was measured
        // (with δ = 0.1 the fiber's own pressure recovers faster: a mean of −6.7 kPa).
        let case = fiber_in_a_box(&[
            &format!("fluid.fiber_pressure=\"{source}\""),
            "fluid.density_diffusion=0",
        ]);
        let mut p = Simulation::initial_particles(&case);
        let (rho0, height) = (case.fluid.density, case.domain.height);
        for i in 0..p.len() {
            match p.kind[i] {
                Kind::Fiber => p.rho[i] = 0.99 * rho0,
                // A pressure wave of ±20 kPa across the channel, so that the fluid's pressure
                // varies along the fiber (which stands across it).
                Kind::Fluid => {
                    let phase = 2.0 * std::f64::consts::PI * p.y[i] / height;
                    p.rho[i] = rho0 * (1.0 + 2e-3 * phase.sin());
                }
                Kind::Wall => {}
            }
        }
        let mut sim = Simulation::from_particles(&case, p);
        for _ in 0..40 {
            sim.step().unwrap();
        }
        (case, sim)
    };
    let (case, sim) = run("fluid");
    let p = &sim.particles;
    let (h, length) = (case.domain.dx, case.domain.length);
    let alpha = 10.0 / (7.0 * std::f64::consts::PI * h * h);
    let w = |r: f64| {
        let s = r / h;
        if s < 1.0 {
            alpha * (1.0 - 1.5 * s * s + 0.75 * s * s * s)
        } else if s < 2.0 {
            alpha * 0.25 * (2.0 - s).powi(3)
        } else {
            0.0
        }
    };
    let gx = case.body_force.g_x.at(sim.time());
    let mut checked = 0;
    for a in 0..p.len() {
        if p.kind[a] != Kind::Fiber {
            continue;
        }
        let (mut sw, mut spw, mut srx) = (0.0, 0.0, 0.0);
        for b in 0..p.len() {
            if p.kind[b] != Kind::Fluid {
                continue;
            }
            let mut dx = p.x[a] - p.x[b];
            dx -= length * (dx / length).round();
            let dy = p.y[a] - p.y[b];
            let wab = w(dx.hypot(dy));
            sw += wab;
            spw += p.p[b] * wab;
            srx += p.rho[b] * dx * wab;
        }
        let want = (spw + gx * srx) / sw;
        assert!(
            (p.p[a] - want).abs() <= 1e-9 * want.abs().max(1.0),
            "fiber particle {}: {} Pa against the fluid's {want} Pa",
            p.id[a],
            p.p[a]
        );
        checked += 1;
    }
    assert_eq!(
        checked, 18,
        "the 3.3 cm fiber at dx = 2 mm has 18 particles"
    );
    let fiber_mean = |sim: &Simulation| {
        let p = &sim.particles;
        let v: Vec<f64> = (0..p.len())
            .filter(|&i| p.kind[i] == Kind::Fiber)
            .map(|i| p.p[i])
            .collect();
        v.iter().sum::<f64>() / v.len() as f64
    };
    let fiber_p: Vec<f64> = (0..p.len())
        .filter(|&i| p.kind[i] == Kind::Fiber)
        .map(|i| p.p[i])
        .collect();
    let lo = fiber_p.iter().cloned().fold(f64::INFINITY, f64::min);
    let hi = fiber_p.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    assert!(
        hi - lo > 5e3,
        "fluid: the fiber's pressures span {lo}–{hi} Pa only"
    );
    let mean = fiber_mean(&run("continuity").1);
    assert!(
        mean < -1e4,
        "continuity: the fiber's mean pressure {mean} Pa"
    );
}

/// The demo's fiber drag averaged over its first `t_end` seconds [N/m] and u_mean at the end
/// [m/s], with the `--set` overrides `extra`.
fn demo_drag_and_speed(t_end: f64, extra: &[&str]) -> (f64, f64) {
    let mut case = builtin("demo", extra);
    case.time.t_end = t_end;
    let mut sim = fibersph::sim::Simulation::new(&case);
    let mut impulse = 0.0;
    while sim.time() < t_end {
        let dt = sim.dt();
        sim.step().unwrap();
        impulse += dt * sim.sample().drag.unwrap().x;
    }
    (impulse / sim.time(), sim.sample().u_mean)
}

/// Fiber sub-steps (`time.fiber_substeps`, multiple time stepping of the EBG forces with the
/// fluid force held) at the same time step leave the coupled flow where one evaluation per
/// step has it: over the demo's first 0.06 s the fiber's mean drag with k = 3 is that of
/// k = 1 to 1e-5 and u_mean to 1e-6 (reached: 1.7e-8 and 6.5e-10; moving the fiber by
/// 1e-9 m changes the drag over 0.05 s by 7e-8). The density pass must take the fiber
/// particles' mean velocity over the step, (x^{n+1} − x^n)/Δt, as velocity Verlet's
/// v^{n+½} is: with their end-of-sub-steps velocity instead the drag moves by 9.1e-4 and
/// u_mean by 3.5e-5, and this test fails.
#[test]
fn fiber_substeps_keep_the_coupled_flow() {
    let (d1, u1) = demo_drag_and_speed(0.06, &[]);
    let (d3, u3) = demo_drag_and_speed(0.06, &["time.fiber_substeps=3"]);
    eprintln!(
        "demo to 0.06 s: drag {d1:.6} / {d3:.6} N/m ({:+.1e}), u_mean {u1:.8} / {u3:.8} m/s ({:+.1e})",
        d3 / d1 - 1.0,
        u3 / u1 - 1.0
    );
    assert!(d1 > 1.0, "the demo's fiber takes a drag by 0.06 s: {d1}");
    assert!((d3 / d1 - 1.0).abs() < 1e-5, "drag {d1} / {d3}");
    assert!((u3 / u1 - 1.0).abs() < 1e-6, "u_mean {u1} / {u3}");
}
