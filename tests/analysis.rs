//! `fibersph analyze` on a synthetic run directory: a U-shaped fiber whose drag follows
//! D = α U^(4/3), which starts flapping at a known time, with vortex shedding in the lift.

use std::path::PathBuf;
use std::process::Command;

fn tmpdir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("fibersph-analysis-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn analyze_recovers_exponent_modes_and_onset_of_a_synthetic_run() {
    let dir = tmpdir("synthetic");
    let case = fibersph::case::parse(
        fibersph::case::builtin("paper-flex-3.3").unwrap(),
        "paper-flex-3.3",
        &[],
    )
    .unwrap();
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
    for i in 0..=2500 {
        let t = i as f64 * 1e-3;
        let u = 1.2 * t;
        let drag = 30.0 * u.powf(4.0 / 3.0) * (1.0 + 0.05 * noise());
        // U from the start (ends 0.3 L downstream), flapping at 8 Hz from t = 1.5 s; the lift
        // oscillates at 40 Hz from t = 1.0 s.
        let (dx, half) = (0.3 * l, 0.4 * l);
        let flap = if t >= 1.5 {
            0.15 * l * (pi2 * 8.0 * t).sin()
        } else {
            0.0
        };
        let lift = if t >= 1.0 {
            0.4 * drag * (pi2 * 40.0 * t).sin()
        } else {
            0.0
        };
        csv.push_str(&format!(
            "{t},{u},{drag},{lift},{},{},{},{},{}\n",
            2.0 * half,
            xc + dx,
            yc - half + flap,
            xc + dx,
            yc + half - flap
        ));
    }
    // A row cut short by a writer still running is ignored.
    csv.push_str("2.501,3.0");
    std::fs::write(dir.join("series.csv"), csv).unwrap();
    std::fs::write(dir.join("summary.json"), r#"{"t": 2.5, "from_run": true}"#).unwrap();

    let out = Command::new(env!("CARGO_BIN_EXE_fibersph"))
        .arg("analyze")
        .arg(&dir)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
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
    assert!((t_flap - 1.5).abs() < 0.06, "flapping from {t_flap}");
    assert!((flap["u_start"].as_f64().unwrap() - 1.2 * t_flap).abs() < 1e-9);
    assert!((flap["frequency_hz"].as_f64().unwrap() - 8.0).abs() < 0.2);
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
    let again = Command::new(env!("CARGO_BIN_EXE_fibersph"))
        .args(["analyze", "--smoothing-length", "0.02"])
        .arg(&dir)
        .output()
        .unwrap();
    assert!(again.status.success());
    let s2: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s2["options"]["smoothing_length"], 0.02);
    let bad = Command::new(env!("CARGO_BIN_EXE_fibersph"))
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
        Command::new(env!("CARGO_BIN_EXE_fibersph"))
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
    assert!(table.contains("β below the breakpoint | 1.96"));
    let again = run();
    assert!(again.status.success());
    let err = String::from_utf8_lossy(&again.stderr);
    assert_eq!(err.matches("finished earlier, kept").count(), 4, "{err}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `fibersph paper --jobs 2`: the four cases two at a time, one thread each, give the same
/// series to the last bit as one at a time on two threads (results do not depend on the
/// thread count), and the figure set is written.
#[test]
fn paper_jobs_run_cases_side_by_side_with_the_same_results() {
    let dir = tmpdir("paper-jobs");
    let run = |sub: &str, extra: &[&str]| {
        let out = Command::new(env!("CARGO_BIN_EXE_fibersph"))
            .args(["paper", "--quick", "--t-end", "0.003", "--threads", "2"])
            .args(extra)
            .arg("--out")
            .arg(dir.join(sub))
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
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
