//! `fibersph analyze` on a synthetic run directory: a U-shaped fiber whose drag follows
//! D = α U^(4/3), which starts flapping at a known time, with vortex shedding in the lift.

mod common;

use common::{bin, succeeds};
use std::path::PathBuf;
use std::process::Command;

fn tmpdir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("fibersph-analysis-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Writes a synthetic run of built-in case `name` into `dir` (its `case.toml` and a
/// `series.csv` every 1 ms to `t_end`): u_mean = `accel`·t, a drag D = α U^β with 5 %
/// noise, the fiber's ends 0.3 L downstream of its centre (U-shaped), flapping at 8 Hz from
/// t = 1.5 s, and a lift oscillating at 40 Hz from t = 1.0 s.
fn synthetic_run(dir: &std::path::Path, name: &str, accel: f64, alpha: f64, beta: f64, t_end: f64) {
    let pi2 = 2.0 * std::f64::consts::PI;
    let lift = |t: f64, drag: f64| {
        if t >= 1.0 {
            0.4 * drag * (pi2 * 40.0 * t).sin()
        } else {
            0.0
        }
    };
    synthetic_run_with_lift(dir, name, accel, alpha, beta, t_end, lift);
}

/// [`synthetic_run`] with the lift `lift(t, drag)` [N/m].
fn synthetic_run_with_lift(
    dir: &std::path::Path,
    name: &str,
    accel: f64,
    alpha: f64,
    beta: f64,
    t_end: f64,
    lift: impl Fn(f64, f64) -> f64,
) {
    synthetic_run_flapping(dir, name, accel, alpha, beta, t_end, lift, 1.5, 8.0);
}

/// [`synthetic_run_with_lift`] whose ends flap (±0.15 L, in phase opposition) at `flap_hz`
/// from `flap_from` [s].
#[allow(clippy::too_many_arguments)]
fn synthetic_run_flapping(
    dir: &std::path::Path,
    name: &str,
    accel: f64,
    alpha: f64,
    beta: f64,
    t_end: f64,
    lift: impl Fn(f64, f64) -> f64,
    flap_from: f64,
    flap_hz: f64,
) {
    std::fs::create_dir_all(dir).unwrap();
    let case = fibersph::case::parse(fibersph::case::builtin(name).unwrap(), name, &[]).unwrap();
    std::fs::write(dir.join("case.toml"), case.to_toml()).unwrap();
    let (xc, yc, l) = (
        case.fiber[0].center[0],
        case.fiber[0].center[1],
        case.fiber[0].length,
    );
    let mut seed = 5u64;
    let mut noise = || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    let mut csv = String::from(
        "t [s],u_mean [m/s],drag_x [N/m],drag_y [N/m],profile_length [m],end1_x [m],end1_y [m],end2_x [m],end2_y [m]\n",
    );
    let pi2 = 2.0 * std::f64::consts::PI;
    for i in 0..=(t_end * 1e3).round() as usize {
        let t = i as f64 * 1e-3;
        let u = accel * t;
        let drag = alpha * u.powf(beta) * (1.0 + 0.05 * noise());
        let (dx, half) = (0.3 * l, 0.4 * l);
        let flap = if t >= flap_from {
            0.15 * l * (pi2 * flap_hz * t).sin()
        } else {
            0.0
        };
        let lift = lift(t, drag);
        csv.push_str(&format!(
            "{t},{u},{drag},{lift},{},{},{},{},{}\n",
            2.0 * half,
            xc + dx,
            yc - half + flap,
            xc + dx,
            yc + half - flap
        ));
    }
    std::fs::write(dir.join("series.csv"), csv).unwrap();
}

#[test]
fn analyze_recovers_exponent_modes_and_onset_of_a_synthetic_run() {
    let dir = tmpdir("synthetic");
    synthetic_run(&dir, "paper-flex-3.3", 1.2, 30.0, 4.0 / 3.0, 2.5);
    // A row cut short by a writer still running is ignored.
    let mut csv = std::fs::read_to_string(dir.join("series.csv")).unwrap();
    csv.push_str("2.501,3.0");
    std::fs::write(dir.join("series.csv"), csv).unwrap();
    std::fs::write(dir.join("summary.json"), r#"{"t": 2.5, "from_run": true}"#).unwrap();

    succeeds(bin().arg("analyze").arg(&dir));
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["from_run"], true, "the run's own keys are kept");
    assert_eq!(s["samples"], 2501);
    let beta = s["drag"]["fit"]["beta"].as_f64().unwrap();
    assert!((beta - 4.0 / 3.0).abs() < 0.01, "beta = {beta}");
    // Velocities below 0.2 m/s are left out.
    assert!(s["drag"]["fit"]["u_min"].as_f64().unwrap() >= 0.2);
    let modes = s["modes"].as_array().unwrap();
    let names: Vec<&str> = modes.iter().map(|m| m["mode"].as_str().unwrap()).collect();
    assert_eq!(names, ["u-shape", "flapping"], "{modes:?}");
    let flap = &modes[1];
    let t_flap = flap["t_start"].as_f64().unwrap();
    // Each end swings by 0.3 L peak to peak (threshold 0.2 L): the window [t − 0.05, t +
    // 0.05] s must hold 0.069 s of the 8 Hz swing (past its first trough) before its peak-
    // to-peak passes 0.2 L, so the onset is seen from t ≈ 1.52 s, later by what the trend
    // taken off the window removes, and within one window of 1.5 s.
    assert!(
        (1.5..1.6).contains(&t_flap),
        "flapping from {t_flap} (the swing starts at 1.5 s)"
    );
    assert!((flap["u_start"].as_f64().unwrap() - 1.2 * t_flap).abs() < 1e-9);
    assert!((flap["frequency_hz"].as_f64().unwrap() - 8.0).abs() < 0.2);
    // The ends' swing by u_mean (u = 1.2 t): none before the swing starts at u = 1.8 m/s,
    // each end's 0.3 L peak to peak over the whole bins after it.
    let bins = s["end_swing"].as_array().unwrap();
    for b in bins {
        let (from, swing) = (
            b["u_from"].as_f64().unwrap(),
            b["swing_over_length"].as_f64().unwrap(),
        );
        if from < 1.5 {
            assert!(swing < 1e-9, "{b}");
        } else if (2.0..3.0).contains(&from) {
            assert!((swing - 0.3).abs() < 0.01, "{b}");
        }
    }
    assert_eq!(bins.len(), 7, "0.5 m/s bins to u = 3.0 m/s: {bins:?}");
    let onset = s["shedding_onset"]["t"].as_f64().unwrap();
    assert!((onset - 1.0).abs() < 0.04, "shedding onset {onset}");
    for stem in [
        "u_mean",
        "drag_smoothing",
        "drag_vs_u_loglog",
        "drag_coefficient",
        "end_y_vs_u",
    ] {
        for ext in ["svg", "csv"] {
            let p = dir.join("figures").join(format!("{stem}.{ext}"));
            assert!(p.is_file(), "{} missing", p.display());
        }
    }
    // Analysing again replaces the analysis and keeps the file valid.
    let again = bin()
        .args(["analyze", "--smoothing-length", "0.02"])
        .arg(&dir)
        .output()
        .unwrap();
    assert!(again.status.success());
    let s2: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s2["options"]["smoothing_length"], 0.02);
    let bad = bin()
        .args(["analyze", "--smoothing-length", "0"])
        .arg(&dir)
        .output()
        .unwrap();
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("--smoothing-length"));
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `fibersph paper --quick` on a very short end time: every case runs (with an override for
/// all of them), the figure set and the comparison table are written, and a second call keeps
/// the finished cases.
#[test]
fn paper_quick_runs_all_cases_and_writes_figures_and_table() {
    let dir = tmpdir("paper");
    let run = || {
        bin()
            .args([
                "paper",
                "--quick",
                "--t-end",
                "0.004",
                "--set",
                "time.cfl=0.4",
            ])
            .arg("--out")
            .arg(&dir)
            .output()
            .unwrap()
    };
    let out = run();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for case in fibersph::paper::CASES {
        assert!(dir.join(case).join("series.csv").is_file(), "{case}");
        let s = std::fs::read_to_string(dir.join(case).join("case.toml")).unwrap();
        assert!(s.contains("dx = 0.002"), "quick resolution in {case}");
        assert!(s.contains("cfl = 0.4"), "--set in {case}");
    }
    for fig in [
        "fig02_u_mean",
        "fig07_end_y",
        "fig11_drag_loglog",
        "fig12_drag_coefficient",
    ] {
        assert!(
            dir.join("figures").join(format!("{fig}.svg")).is_file(),
            "{fig}"
        );
        assert!(
            dir.join("figures").join(format!("{fig}.csv")).is_file(),
            "{fig}"
        );
    }
    let table = std::fs::read_to_string(dir.join("paper_comparison.md")).unwrap();
    assert!(
        table.contains("| paper-flex-8.0 | 1 | 1.609 | not reached"),
        "{table}"
    );
    // Ours: each case at dx = 2 mm reached t = 0.004 s (the paper's numbers beside them are
    // checked against synthetic runs in `paper_figures_only_reports_the_record_not_the_paper`).
    for case in fibersph::paper::CASES {
        assert!(
            table.contains(&format!("| {case} | 2 | 0.004 | ")),
            "{case} in\n{table}"
        );
    }
    let again = run();
    assert!(again.status.success());
    let err = String::from_utf8_lossy(&again.stderr);
    assert_eq!(err.matches("finished earlier, kept").count(), 4, "{err}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `fibersph paper` goes on past a case that diverges (a resumed deterministic run would
/// only diverge again), writes the table as far as the study went with the stopped cases
/// marked, exits 3, and tells for each the command to go on with a stiffer fiber; following
/// it for one case, a second `paper` keeps that case and meets the others' divergences at
/// the same steps.
#[test]
fn paper_goes_on_past_a_diverged_case_and_says_how_to_go_on() {
    let dir = tmpdir("paper-diverged");
    // A soft fiber pulled along its axis: the three flexible cases stretch past 5 % at
    // t ≈ 2.7 ms, after the checkpoints at 1 and 2 ms; the rigid one holds.
    let paper = || {
        bin()
            .args(["paper", "--quick", "--t-end", "0.003", "--threads", "1"])
            .args(["--set", "fiber.0.ea=10", "--set", "load.uniform=[0,100]"])
            .args([
                "--set",
                "output.vtk_every=0",
                "--set",
                "output.checkpoint_every=0.001",
            ])
            .arg("--out")
            .arg(&dir)
            .output()
            .unwrap()
    };
    let steps_of = |err: &str| -> Vec<String> {
        err.lines()
            .filter(|l| l.contains("simulation diverged"))
            .map(|l| {
                l.split("step ")
                    .nth(1)
                    .unwrap()
                    .split(',')
                    .next()
                    .unwrap()
                    .to_string()
            })
            .collect()
    };
    let out = paper();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(3), "{err}");
    let flex = ["paper-flex-3.3", "paper-flex-5.0", "paper-flex-8.0"];
    for case in flex {
        let d = dir.join(case);
        assert!(
            err.contains(&format!("{case}: error: simulation diverged at t = "))
                && err.contains("a segment of fiber 0 stretched by")
                && err.contains(&format!(
                    "fibersph resume {} --set fiber.0.ea=20",
                    d.display()
                )),
            "{case}: {err}"
        );
        let run: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(d.join("run.json")).unwrap()).unwrap();
        assert_eq!(run["status"], "diverged", "{case}");
    }
    let first = steps_of(&err);
    assert_eq!(first.len(), 3, "{err}");
    assert!(err.contains("paper-flex-3.3, paper-flex-5.0, paper-flex-8.0 diverged"));
    let table = std::fs::read_to_string(dir.join("paper_comparison.md")).unwrap();
    assert!(
        table.contains("| paper-rigid-2.0 | 2 | 0.003 | "),
        "{table}"
    );
    for case in flex {
        assert!(
            table.contains(&format!("| {case} | 2 | 0.003 (diverged) | ")),
            "{case}: {table}"
        );
    }
    // Go on with the 3.3 cm fiber stiff enough to hold, then the study again.
    succeeds(
        bin()
            .args(["resume", "--threads", "1", "--set", "fiber.0.ea=1000"])
            .arg(dir.join("paper-flex-3.3")),
    );
    let out = paper();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(3), "{err}");
    assert_eq!(err.matches("finished earlier, kept").count(), 2, "{err}");
    assert_eq!(steps_of(&err), first[1..].to_vec(), "{err}");
    let table = std::fs::read_to_string(dir.join("paper_comparison.md")).unwrap();
    assert!(
        table.contains("| paper-flex-3.3 | 2 | 0.003 | ")
            && table.contains("from t = 0.002 s: fiber.0.ea=1000"),
        "{table}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `fibersph paper --jobs 2`: the four cases two at a time, one thread each, give the same
/// series to the last bit as one at a time on two threads (results do not depend on the
/// thread count), and the figure set is written.
#[test]
fn paper_jobs_run_cases_side_by_side_with_the_same_results() {
    let dir = tmpdir("paper-jobs");
    let run = |sub: &str, extra: &[&str]| {
        let out = succeeds(
            bin()
                .args(["paper", "--quick", "--t-end", "0.003", "--threads", "2"])
                .args(extra)
                .arg("--out")
                .arg(dir.join(sub)),
        );
        String::from_utf8_lossy(&out.stderr).to_string()
    };
    run("one", &[]);
    let err = run("two", &["--jobs", "2"]);
    assert!(err.contains("2 cases at a time, 1 thread(s) each"), "{err}");
    for case in fibersph::paper::CASES {
        let series =
            |sub: &str| std::fs::read(dir.join(sub).join(case).join("series.csv")).unwrap();
        assert_eq!(series("one"), series("two"), "{case}");
        let run_json =
            std::fs::read_to_string(dir.join("two").join(case).join("run.json")).unwrap();
        assert!(run_json.contains("\"threads\": 1"), "{run_json}");
    }
    assert!(dir.join("two").join("paper_comparison.md").is_file());
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `fibersph paper --figures-only` and `--record` on a folder without a case fail naming it,
/// and write nothing there (an empty table would read as a study with no results).
#[test]
fn paper_from_a_folder_without_a_study_says_so_and_writes_nothing() {
    let dir = tmpdir("no-study");
    let empty = dir.join("empty");
    std::fs::create_dir_all(&empty).unwrap();
    for extra in [vec!["--figures-only"], vec!["--record", "rec"]] {
        let out = bin()
            .current_dir(&dir)
            .args(["paper", "--out", "empty"])
            .args(&extra)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{extra:?}: {err}");
        assert!(
            err.contains("empty: no case of the study there") && err.contains("series.csv"),
            "{extra:?}: {err}"
        );
    }
    assert_eq!(std::fs::read_dir(&empty).unwrap().count(), 0);
    assert!(!dir.join("rec").exists());
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `fibersph paper --figures-only` on a record of synthetic runs: nothing is run, and the
/// table's "ours" column holds what those runs say (u_mean at the captions, the fitted
/// exponents), not the paper's numbers.
#[test]
fn paper_figures_only_reports_the_record_not_the_paper() {
    let dir = tmpdir("figures-only");
    // The rigid fiber at β = 2 reaching 2.4 m/s; the flexible ones at β = 4/3, each with its
    // own acceleration so that its caption rows differ from the paper by a known amount.
    synthetic_run(
        &dir.join("paper-rigid-2.0"),
        "paper-rigid-2.0",
        1.2,
        200.0,
        2.0,
        2.0,
    );
    synthetic_run(
        &dir.join("paper-flex-3.3"),
        "paper-flex-3.3",
        1.1,
        30.0,
        4.0 / 3.0,
        1.2,
    );
    synthetic_run(
        &dir.join("paper-flex-5.0"),
        "paper-flex-5.0",
        1.3,
        40.0,
        4.0 / 3.0,
        1.2,
    );
    synthetic_run(
        &dir.join("paper-flex-8.0"),
        "paper-flex-8.0",
        1.6,
        50.0,
        4.0 / 3.0,
        1.2,
    );
    succeeds(bin().args(["paper", "--figures-only", "--out"]).arg(&dir));
    for case in fibersph::paper::CASES {
        assert!(
            !dir.join(case).join("checkpoint").exists()
                && !dir.join(case).join("run.json").exists(),
            "{case} was run"
        );
    }
    let table = std::fs::read_to_string(dir.join("paper_comparison.md")).unwrap();
    // u = 1.1 t: 0.110 at 0.1 s (caption 0.091), 0.330 at 0.3 s (0.335), 1.100 at 1.0 s (1.403).
    for row in [
        "| paper-flex-3.3 | 0.1 | 0.091 | 0.110 | +20.9 % |",
        "| paper-flex-3.3 | 0.3 | 0.335 | 0.330 | -1.5 % |",
        "| paper-flex-3.3 | 1 | 1.403 | 1.100 | -21.6 % |",
        "| paper-flex-3.3 | 1.3 | 1.988 | not reached | |",
        // u = 1.6 t at 1.0 s: 1.600 against 1.609.
        "| paper-flex-8.0 | 1 | 1.609 | 1.600 | -0.6 % |",
    ] {
        assert!(table.contains(row), "no row {row:?} in\n{table}");
    }
    let beta = |case: &str, quantity: &str| -> f64 {
        let prefix = format!("| {case} | {quantity} | ");
        let line = table
            .lines()
            .find(|l| l.starts_with(&prefix))
            .unwrap_or_else(|| panic!("no {prefix:?} in\n{table}"));
        let ours = line.rsplit('|').nth(1).unwrap().trim();
        ours.split(' ')
            .next()
            .unwrap()
            .parse()
            .unwrap_or_else(|e| panic!("{line}: {e}"))
    };
    let rigid = beta("paper-rigid-2.0", "β, all U ≥ 0.2 m/s");
    assert!((rigid - 2.0).abs() < 0.02, "rigid β {rigid}");
    // Eq. (28): the rigid run's D = 200 U² on a profile of 0.8 L = 16 mm, so at U = 1 m/s
    // D/L_y = 12 500 N/m and D*/L_y = 12 500 × 2.1e-6 N/m = 26.25 mN/m (the first row at
    // u ≥ 1 is at u = 1.0008; the 5 % noise, smoothed over 10 ms, leaves well under 1 %);
    // the 3.3 cm run (u = 1.1 t to 1.2 s) never reaches 1.5 m/s.
    let eq28 = table
        .lines()
        .find(|l| l.starts_with("| paper-rigid-2.0 | 2.1 | 1 | "))
        .unwrap_or_else(|| panic!("no Eq. (28) row at 1 m/s in\n{table}"));
    let converted: f64 = eq28.split('|').nth(4).unwrap().trim().parse().unwrap();
    assert!((converted / 26.25 - 1.0).abs() < 0.01, "{eq28}");
    assert!(
        table.contains("| paper-flex-3.3 | 1.6 | 1.5 | not reached | |"),
        "{table}"
    );
    // The synthetic lift sets in at t = 1.0 s (u = 1.2 t on the rigid fiber); the lift
    // smoothed over h_t = 10 ms (Eq. 26) crosses the criterion 11 ms before it.
    let shed = table
        .lines()
        .find(|l| {
            l.starts_with(
                "| paper-rigid-2.0 | vortex shedding onset | ≈ 1.6–1.7 (at the drag transition) | u = ",
            )
        })
        .unwrap_or_else(|| panic!("no rigid shedding row in\n{table}"));
    let t_on: f64 = shed.split("(t = ").nth(1).unwrap()[..5].parse().unwrap();
    assert!((t_on - 1.0).abs() < 0.02, "{shed}");
    // The synthetic profile length is constant: the drag and the drag per unit profile
    // length have the same exponent.
    for case in ["paper-flex-3.3", "paper-flex-5.0", "paper-flex-8.0"] {
        for quantity in [
            "β in the U-shaped mode, drag per unit profile length D/L_y (the quantity of Figs. 10–11)",
            "β in the U-shaped mode, drag D (Alben et al.'s quantity)",
        ] {
            let b = beta(case, quantity);
            assert!((b - 4.0 / 3.0).abs() < 0.02, "{case}, {quantity}: β {b}");
        }
    }
    assert!(dir.join("figures").join("fig02_u_mean.svg").is_file());
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `fibersph paper` stopped by Ctrl-C in its first case (exit 130, that case `interrupted`,
/// the later ones not started) and run again: the first case resumes from its checkpoint and
/// ends byte-identical to a straight run of the same case, and the study completes.
#[test]
fn paper_interrupted_resumes_to_the_straight_result() {
    let dir = tmpdir("paper-interrupted");
    let args = ["paper", "--quick", "--t-end", "0.006", "--threads", "1"];
    let first = fibersph::paper::CASES[0];
    let mut child = bin()
        .args(args)
        .arg("--out")
        .arg(&dir)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let start = std::time::Instant::now();
    loop {
        let rows = std::fs::read_to_string(dir.join(first).join("series.csv"))
            .map(|s| s.lines().count())
            .unwrap_or(0);
        if rows >= 3 {
            break; // header, t = 0 and t = 1 ms of 6 ms
        }
        assert!(child.try_wait().unwrap().is_none(), "the study ended early");
        assert!(start.elapsed().as_secs() < 300, "no progress");
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    let ok = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(ok.success());
    assert_eq!(child.wait().unwrap().code(), Some(130));
    let status = |case: &str| -> String {
        let p = dir.join(case).join("run.json");
        let v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap();
        v["status"].as_str().unwrap().to_string()
    };
    assert_eq!(status(first), "interrupted");
    for case in &fibersph::paper::CASES[1..] {
        assert!(!dir.join(case).exists(), "{case} was started");
    }

    let again = bin().args(args).arg("--out").arg(&dir).output().unwrap();
    let err = String::from_utf8_lossy(&again.stderr);
    assert!(again.status.success(), "{err}");
    assert!(
        err.contains(&format!("{first}: resuming from its checkpoint")),
        "{err}"
    );
    for case in fibersph::paper::CASES {
        assert_eq!(status(case), "finished", "{case}");
    }

    // The same case run straight through, with the study's overrides.
    let set = fibersph::paper::overrides(true, Some(0.006));
    let case = fibersph::case::parse(fibersph::case::builtin(first).unwrap(), first, &set).unwrap();
    let straight = dir.join("straight");
    fibersph::run::run(
        &case,
        &fibersph::run::RunConfig::new(straight.clone(), 1),
        &mut |_| {},
    )
    .unwrap();
    for f in ["series.csv", "fiber.csv", "checkpoint/state.ckpt"] {
        assert!(
            std::fs::read(dir.join(first).join(f)).unwrap()
                == std::fs::read(straight.join(f)).unwrap(),
            "{f} of the resumed {first} differs from a straight run"
        );
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The paper's U² drag above 3 m/s (Fig. 11(c)-(d)) and its closed mode, as the table reads
/// them: a synthetic 8.0 cm run to 5 m/s with D ∝ U² gives β = 2 above 3 m/s; its ends never
/// meet, so the closed mode is not seen; a run that stops below 3.5 m/s has not reached it.
#[test]
fn paper_table_reads_the_drag_above_3_m_s_and_the_closed_mode() {
    let dir = tmpdir("above3");
    synthetic_run(
        &dir.join("paper-flex-8.0"),
        "paper-flex-8.0",
        2.0,
        40.0,
        2.0,
        2.5,
    );
    synthetic_run(
        &dir.join("paper-flex-5.0"),
        "paper-flex-5.0",
        1.2,
        40.0,
        2.0,
        2.5,
    );
    succeeds(bin().args(["paper", "--figures-only", "--out"]).arg(&dir));
    let table = std::fs::read_to_string(dir.join("paper_comparison.md")).unwrap();
    let row = |start: &str| -> String {
        table
            .lines()
            .find(|l| l.starts_with(start))
            .unwrap_or("")
            .to_string()
    };
    let above = row("| paper-flex-8.0 | β above 3 m/s");
    let beta: f64 = above
        .rsplit("| 2 | ")
        .next()
        .and_then(|v| v.split(' ').next())
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("{table}"));
    // 5 % noise on the drag over U = 3-5 m/s, smoothed: β within 0.05 of 2.
    assert!((beta - 2.0).abs() < 0.05, "{above}");
    assert!(above.contains("(U = 3.0"), "{above}");
    assert!(
        !row("| paper-flex-8.0 | closed from | ≈ 3.5 | not seen (run reached u = 5.00 m/s)")
            .is_empty(),
        "{table}"
    );
    assert!(
        row("| paper-flex-8.0 | β in the closed mode").ends_with("| 2 | no closed span |"),
        "{table}"
    );
    assert!(
        row("| paper-flex-5.0 | β above 3 m/s")
            .ends_with("| 2 | not reached (the run reached u = 3.00 m/s) |"),
        "{table}"
    );
}

/// A record written again from a study of one of its cases: that case is replaced (its
/// series, its sources in record.json, its flow-field PNGs: the new study's or none), the
/// other is kept with its own source.
#[test]
fn a_record_written_again_from_part_of_a_study_keeps_the_other_cases() {
    let dir = tmpdir("record_part");
    let (first, second, rec) = (dir.join("first"), dir.join("second"), dir.join("record"));
    synthetic_run(
        &first.join("paper-flex-3.3"),
        "paper-flex-3.3",
        1.1,
        30.0,
        4.0 / 3.0,
        1.2,
    );
    synthetic_run(
        &first.join("paper-flex-8.0"),
        "paper-flex-8.0",
        1.6,
        50.0,
        4.0 / 3.0,
        1.2,
    );
    synthetic_run(
        &second.join("paper-flex-8.0"),
        "paper-flex-8.0",
        1.3,
        50.0,
        4.0 / 3.0,
        1.5,
    );
    let record = |study: &std::path::Path| {
        succeeds(
            bin()
                .args(["paper", "--out"])
                .arg(study)
                .arg("--record")
                .arg(&rec),
        );
        let text = std::fs::read_to_string(rec.join("record.json")).unwrap();
        serde_json::from_str::<serde_json::Value>(&text).unwrap()
    };
    let one = record(&first);
    assert_eq!(
        one["cases"],
        serde_json::json!(["paper-flex-3.3", "paper-flex-8.0"])
    );
    let series33 = std::fs::read_to_string(rec.join("paper-flex-3.3/series.csv")).unwrap();
    // Flow fields of the first study's runs, as its snapshots would have given them.
    let figs = rec.join("figures");
    for f in [
        "fig13_paper-flex-3_3_t1_00.png",
        "fig15_paper-flex-8_0_t1_00.png",
    ] {
        std::fs::write(figs.join(f), b"png").unwrap();
    }
    let two = record(&second);
    assert_eq!(
        two["cases"],
        serde_json::json!(["paper-flex-3.3", "paper-flex-8.0"]),
        "{two}"
    );
    assert_eq!(two["written_now"], serde_json::json!(["paper-flex-8.0"]));
    let study_of =
        |v: &serde_json::Value, c: &str| v["sources"][c]["study"].as_str().map(PathBuf::from);
    assert_eq!(
        study_of(&two, "paper-flex-3.3"),
        Some(first.clone()),
        "{two}"
    );
    assert_eq!(
        study_of(&two, "paper-flex-8.0"),
        Some(second.clone()),
        "{two}"
    );
    assert_eq!(
        two["sources"]["paper-flex-3.3"],
        one["sources"]["paper-flex-3.3"]
    );
    // The kept case is as it was; the rewritten one is the second run (to 1.5 s).
    assert_eq!(
        std::fs::read_to_string(rec.join("paper-flex-3.3/series.csv")).unwrap(),
        series33
    );
    let table = std::fs::read_to_string(rec.join("paper_comparison.md")).unwrap();
    assert!(table.contains("| paper-flex-8.0 | 1 | 1.500 |"), "{table}");
    assert!(table.contains("| paper-flex-3.3 | 1 | 1.200 |"), "{table}");
    assert!(figs.join("fig13_paper-flex-3_3_t1_00.png").is_file());
    assert!(
        !figs.join("fig15_paper-flex-8_0_t1_00.png").exists(),
        "the replaced run's field"
    );
}

/// `fibersph paper --record`: the record of a (synthetic) study is small, runs nothing, and
/// tells what the study does: its table's caption rows and exponents as the study's, its
/// series thinned with the impulse kept, the fiber's shapes only at the mode changes and the
/// end, the wall time summed over a resumed run's parts; `--figures-only` on the record
/// writes the same table again.
#[test]
fn paper_record_keeps_what_the_study_says_in_a_small_folder() {
    let dir = tmpdir("record");
    let (study, rec) = (dir.join("study"), dir.join("record"));
    for (name, accel, alpha, beta, t_end) in [
        ("paper-rigid-2.0", 1.2, 200.0, 2.0, 2.0),
        ("paper-flex-3.3", 1.1, 30.0, 4.0 / 3.0, 1.2),
    ] {
        synthetic_run(&study.join(name), name, accel, alpha, beta, t_end);
    }
    // The 8.0 cm fiber flaps at 50 Hz from 0.6 s: its 1 ms rows see it, rows every 10 ms
    // (one per half period, at the same phase) would not.
    let no_lift = |_: f64, _: f64| 0.0;
    let f8 = study.join("paper-flex-8.0");
    synthetic_run_flapping(
        &f8,
        "paper-flex-8.0",
        1.6,
        50.0,
        4.0 / 3.0,
        1.2,
        no_lift,
        0.6,
        50.0,
    );
    // A fiber.csv every 1 ms (3 particles) and a run.json of a run resumed once, on the 3.3 cm case.
    let case33 = study.join("paper-flex-3.3");
    let mut fiber = String::from("t [s],fiber [-],index [-],x [m],y [m]\n");
    for i in 0..=1200 {
        for k in 0..3 {
            fiber.push_str(&format!(
                "{},0,{k},0.1,{}\n",
                i as f64 * 1e-3,
                0.03 + 0.01 * k as f64
            ));
        }
    }
    std::fs::write(case33.join("fiber.csv"), fiber).unwrap();
    std::fs::write(
        case33.join("run.json"),
        r#"{"steps": 20, "wall_s": 1800.0, "git_hash": "bbb",
            "changes": [{"t": 1.0, "step": 10, "set": ["time.t_end=2", "fluid.density_diffusion=0.1", "output.vtk_every=0"]}],
            "segments": [{"t": 0.0, "step": 0, "git_hash": "aaa", "started": "x", "wall_s": 3600.0},
                         {"t": 1.0, "step": 10, "git_hash": "bbb", "started": "y"}]}"#,
    )
    .unwrap();
    succeeds(
        bin()
            .args(["paper", "--out"])
            .arg(&study)
            .arg("--record")
            .arg(&rec),
    );
    assert!(rec.join("record.json").is_file());
    let table_study = std::fs::read_to_string(study.join("paper_comparison.md")).unwrap();
    let table_rec = std::fs::read_to_string(rec.join("paper_comparison.md")).unwrap();
    // The caption and exponent rows are the study's (the fits of the thinned series to the
    // printed digits); the record says what it is.
    let rows = |t: &str| -> Vec<String> {
        t.lines()
            .filter(|l| l.starts_with("| paper-") && !l.contains("wall time"))
            .filter(|l| !l.contains(" | 1.2") || l.contains("not reached"))
            .map(|l| {
                // The exponent's ± and R² move with the thinning: compare β alone.
                match l.find(" ± ") {
                    Some(i) => l[..i].to_string(),
                    None => l.to_string(),
                }
            })
            .filter(|l| !l.contains("shedding onset") && !l.contains("breakpoint"))
            .collect()
    };
    let (a, b) = (rows(&table_study), rows(&table_rec));
    let caption_and_beta: Vec<&String> = a
        .iter()
        .filter(|l| l.contains(" % |") || l.contains("not reached") || l.contains("β"))
        .collect();
    assert!(caption_and_beta.len() >= 8, "{table_study}");
    for l in caption_and_beta {
        assert!(
            b.contains(l),
            "the study's row {l:?} not in the record's table\n{table_rec}"
        );
    }
    assert!(table_rec.contains("record of a study"), "{table_rec}");
    // The modes and the ends' swing are the study's: read from the ends at every row.
    let mode_rows = |t: &str| -> Vec<String> {
        t.lines()
            .filter(|l| {
                l.contains("| mode sequence |")
                    || l.contains("the ends' swing")
                    || l.contains("the ends' smallest distance")
            })
            .map(str::to_string)
            .collect()
    };
    let (modes_study, modes_rec) = (mode_rows(&table_study), mode_rows(&table_rec));
    assert_eq!(modes_study.len(), 6, "{table_study}");
    // The ends 0.8 L apart, then 0.8 L − 0.3 L sin(2π 50 t) from t = 0.6 s (u = 0.96 m/s).
    assert!(
        modes_rec.iter().any(
            |l| l.starts_with("| paper-flex-8.0 | the ends' smallest distance")
                && l.ends_with("| 0.0–0.5: 0.80; 0.5–1.0: 0.50; 1.0–1.5: 0.50; 1.5–2.0: 0.50 |")
        ),
        "{table_rec}"
    );
    // The 50 Hz flap of amplitude 0.15 L over its span, seen in the record as in the study
    // (10 ms rows alone would see no flap at all); the frequency from the crossings of the
    // ends' y, which the record keeps to 7 digits (study 50.0 Hz, record 49.9).
    for t in [&table_study, &table_rec] {
        let flap8 = t
            .lines()
            .find(|l| l.starts_with("| paper-flex-8.0 | flapping: frequency"))
            .unwrap_or_else(|| panic!("no flapping row in\n{t}"));
        let ours = flap8.rsplit('|').nth(1).unwrap().trim();
        let hz: f64 = ours.split(' ').next().unwrap().parse().unwrap();
        assert!((hz - 50.0).abs() < 0.25, "{flap8}");
        assert!(ours.ends_with("Hz, 0.15 L (u = 0.90–1.92 m/s)"), "{flap8}");
    }
    assert_eq!(modes_rec, modes_study, "{table_rec}");
    let seq8 = |t: &str| -> String {
        t.lines()
            .find(|l| l.starts_with("| paper-flex-8.0 | mode sequence |"))
            .unwrap_or("")
            .to_string()
    };
    assert!(
        seq8(&table_study).contains("flapping from u ="),
        "{table_study}"
    );
    let ends8 = std::fs::read_to_string(rec.join("paper-flex-8.0").join("ends.csv")).unwrap();
    assert_eq!(
        ends8.lines().count(),
        1 + 1201,
        "one row per row of the run"
    );
    assert_eq!(
        ends8.lines().next().unwrap(),
        "t [s],u_mean [m/s],end1_x [m],end1_y [m],end2_x [m],end2_y [m]"
    );
    let ends2 = std::fs::read_to_string(rec.join("paper-rigid-2.0").join("ends.csv")).unwrap();
    assert_eq!(
        ends2.lines().count(),
        1 + 2001,
        "the rigid fiber's ends too"
    );
    // The resumed run: 1 h + 0.5 h over two builds.
    assert!(
        table_rec
            .contains("| 20 | 1.50 | aaa, bbb | from t = 1.000 s: fluid.density_diffusion=0.1 |"),
        "{table_rec}"
    );
    assert!(
        table_rec.contains("| paper-flex-8.0 | 1 | 1.200 | 1.920 | – | – | – | none |"),
        "{table_rec}"
    );
    for name in ["paper-rigid-2.0", "paper-flex-3.3", "paper-flex-8.0"] {
        let (full, thin) = (
            std::fs::read_to_string(study.join(name).join("series.csv")).unwrap(),
            std::fs::read_to_string(rec.join(name).join("series.csv")).unwrap(),
        );
        let (nf, nt) = (full.lines().count(), thin.lines().count());
        assert!(
            nt <= nf / 10 + 2 && nt > nf / 11,
            "{name}: {nt} of {nf} lines"
        );
        assert!(
            !rec.join(name).join("figures").exists(),
            "{name}: the record has no figures of its own"
        );
        assert!(
            rec.join(name).join("summary.json").is_file()
                && rec.join(name).join("case.toml").is_file()
        );
    }
    // The 3.3 cm fiber: U-shaped from the start, so its shapes at t = 0 and at the end.
    let fib = std::fs::read_to_string(rec.join("paper-flex-3.3").join("fiber.csv")).unwrap();
    let times: std::collections::BTreeSet<&str> = fib
        .lines()
        .skip(1)
        .map(|l| l.split(',').next().unwrap())
        .collect();
    assert_eq!(times.into_iter().collect::<Vec<_>>(), ["0", "1.2"], "{fib}");
    assert_eq!(fib.lines().count(), 1 + 2 * 3);
    assert!(
        rec.join("figures").join("fig02_u_mean.png").is_file()
            || rec.join("figures").join("fig02_u_mean.svg").is_file()
    );
    // Again from the record alone: the same table.
    succeeds(bin().args(["paper", "--figures-only", "--out"]).arg(&rec));
    assert_eq!(
        std::fs::read_to_string(rec.join("paper_comparison.md")).unwrap(),
        table_rec
    );
    assert!(!rec.join("paper-flex-3.3").join("figures").exists());
    // The control: without its ends.csv the record reads the 50 Hz flapping from its 10 ms
    // rows, and misses it.
    std::fs::remove_file(rec.join("paper-flex-8.0").join("ends.csv")).unwrap();
    let out = bin()
        .args(["paper", "--figures-only", "--out"])
        .arg(&rec)
        .output()
        .unwrap();
    assert!(out.status.success());
    let thinned = std::fs::read_to_string(rec.join("paper_comparison.md")).unwrap();
    assert!(!seq8(&thinned).contains("flapping from"), "{thinned}");
    // A record needs a study, and is not the study's own folder.
    for (from, to) in [(&rec.join("nothing"), &dir.join("r2")), (&study, &study)] {
        let out = bin()
            .args(["paper", "--out"])
            .arg(from)
            .arg("--record")
            .arg(to)
            .output()
            .unwrap();
        assert!(
            !out.status.success(),
            "{} -> {}",
            from.display(),
            to.display()
        );
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The shedding onset is found in the lift smoothed as the drag is (Eq. 26): an acoustic
/// ringing of the 1 ms means (300 Hz, peak-to-peak the whole drag, from t = 0.5 s) is not
/// shedding; a 15 Hz lift of 0.3 of the drag's amplitude from t = 1.2 s is.
#[test]
fn shedding_onset_is_not_the_acoustic_ringing_of_the_lift() {
    let dir = tmpdir("ringing");
    let pi2 = 2.0 * std::f64::consts::PI;
    let lift = |t: f64, drag: f64| {
        let ringing = if t >= 0.5 {
            0.5 * drag * (pi2 * 300.0 * t + 0.3).sin()
        } else {
            0.0
        };
        let shedding = if t >= 1.2 {
            0.3 * drag * (pi2 * 15.0 * t).sin()
        } else {
            0.0
        };
        ringing + shedding
    };
    synthetic_run_with_lift(&dir, "paper-flex-3.3", 1.2, 30.0, 4.0 / 3.0, 2.0, lift);
    let r = fibersph::analysis::analyze(&dir, &fibersph::analysis::Options::default()).unwrap();
    let onset = r.shedding_onset.expect("the 15 Hz lift is shedding");
    assert!((onset.t - 1.2).abs() < 0.03, "onset at {} s", onset.t);
    std::fs::remove_dir_all(&dir).unwrap();
}
