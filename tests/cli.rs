//! The command line and the contract of the README ("Commands", "Output directory").

mod common;

use common::{bin, succeeds};
use std::path::{Path, PathBuf};
use std::process::Command;

/// The arguments `base` followed by `extra`, owned.
fn arguments(base: &[&str], extra: &[&str]) -> Vec<String> {
    base.iter().chain(extra).map(|s| s.to_string()).collect()
}

fn tmpdir(tag: &str) -> PathBuf {
    common::tmpdir("cli", tag)
}

#[test]
fn cases_lists_and_shows_builtins() {
    let out = bin().arg("cases").output().unwrap();
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    for name in ["demo", "poiseuille", "channel"] {
        assert!(text.contains(name), "{text}");
    }
    let out = bin().args(["cases", "show", "channel"]).output().unwrap();
    assert!(out.status.success());
    let toml = String::from_utf8(out.stdout).unwrap();
    assert!(toml.contains("version = 1") && toml.contains("sound_speed"));
    let out = bin().args(["cases", "show", "nope"]).output().unwrap();
    assert!(!out.status.success());
    // The key table, as text and as the Markdown of docs/case-keys.md.
    let out = bin().args(["cases", "keys"]).output().unwrap();
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(out.status.success() && text.contains("fiber.N.c_m  [-]  default: 2.0\n"));
    let out = bin()
        .args(["cases", "keys", "--markdown"])
        .output()
        .unwrap();
    let docs = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/docs/case-keys.md"));
    assert_eq!(String::from_utf8(out.stdout).ok(), docs.ok());
}

/// Every bad-input fixture fails in `check` and `run` with a message that names its file,
/// the key with the value given and the rule or range it breaks: each `# expect:` line of
/// the fixture (at least two: the key = value, the allowed range or rule) must appear in the
/// message.
#[test]
fn bad_cases_fail_naming_the_key() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/bad_cases");
    let mut n = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        let text = std::fs::read_to_string(&path).unwrap();
        let expect: Vec<&str> = text
            .lines()
            .filter_map(|l| l.strip_prefix("# expect: "))
            .map(str::trim)
            .collect();
        assert!(
            expect.len() >= 2,
            "{} needs '# expect: ' lines for the key = value and for the range or rule",
            path.display()
        );
        for cmd in ["check", "run"] {
            let mut c = bin();
            c.arg(cmd).arg(&path);
            if cmd == "run" {
                c.args(["--out", tmpdir("bad").to_str().unwrap()]);
            }
            let out = c.output().unwrap();
            let err = String::from_utf8_lossy(&out.stderr);
            assert_eq!(
                out.status.code(),
                Some(1),
                "{cmd} {}: {err}",
                path.display()
            );
            for e in &expect {
                assert!(
                    err.contains(e),
                    "{cmd} {}: message lacks `{e}`: {err}",
                    path.display()
                );
            }
            assert!(!err.contains("panicked"), "{err}");
            let file = path.file_name().unwrap().to_string_lossy();
            assert!(
                err.contains(file.as_ref()),
                "message lacks the file name: {err}"
            );
        }
        n += 1;
    }
    assert!(n >= 8);
}

#[test]
fn check_prints_derived_quantities() {
    let out = bin().args(["check", "channel"]).output().unwrap();
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.contains("36000 fluid + 0 wall"), "{text}");
    assert!(text.contains("acoustic"), "{text}");
    let out = bin()
        .args(["check", "channel", "--set", "time.cfl=2"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("time.cfl"));
    // The fiber's time-step limit: the chain's own (3.7646e-6 s for the 8.0 cm fiber),
    // k times it with k fiber sub-steps; without fluid the fluid's limits do not apply.
    let limits = |args: &[&str]| -> String {
        let out = succeeds(bin().arg("check").args(args));
        let text = String::from_utf8(out.stdout).unwrap();
        text.lines()
            .find(|l| l.trim_start().starts_with("dt limits"))
            .unwrap_or_else(|| panic!("no dt limits line: {text}"))
            .to_string()
    };
    assert!(limits(&["paper-flex-8.0"]).ends_with("fiber 3.7646e-6 s"));
    let two = limits(&["paper-flex-8.0", "--set", "time.fiber_substeps=2"]);
    assert!(two.ends_with("fiber 7.5292e-6 s (2 sub-steps)"), "{two}");
    let vacuum = limits(&["vibration"]);
    assert!(
        vacuum.contains("acoustic none, viscous none, force none, fiber 4.7246e-6 s"),
        "{vacuum}"
    );
    // Which particles a fiber's constraint holds, and whether the fiber can turn about them:
    // "midpoint" is a pin for an odd count (5.0 cm: 51) and a clamp for an even one (3.3 cm:
    // 34), "midpoint-clamped" (the paper cases' since the pin and the clamp were compared at
    // dx = 1 mm) a clamp for both.
    let held = |args: &[&str]| -> String {
        let out = bin().arg("check").args(args).output().unwrap();
        assert!(out.status.success(), "{args:?}");
        let text = String::from_utf8(out.stdout).unwrap();
        text.lines()
            .find(|l| l.trim_start().starts_with("held "))
            .unwrap_or_else(|| panic!("no held line: {text}"))
            .trim()
            .to_string()
    };
    let pin = held(&["paper-flex-5.0", "--set", "fiber.0.constraint=midpoint"]);
    assert!(pin.starts_with("held [25]: a pin"), "{pin}");
    let clamp = held(&["paper-flex-5.0"]);
    assert!(
        clamp.starts_with(
            "held [25]: clamped at the midpoint (the centre held, its neighbours tied"
        ),
        "{clamp}"
    );
    assert_eq!(
        held(&["paper-flex-3.3"]),
        "held [16, 17]: clamped at the midpoint (position and tangent)"
    );
    let even = held(&["paper-flex-3.3", "--set", "fiber.0.constraint=midpoint"]);
    assert!(
        even.starts_with("held [16, 17]: the midpoint between"),
        "{even}"
    );
    assert_eq!(held(&["paper-rigid-2.0"]), "held all: the whole fiber held");
}

/// A short run writes every file of the contract, with the required series columns.
#[test]
fn run_writes_the_contract_files() {
    let dir = tmpdir("run");
    succeeds(
        bin()
            .args(["run", "channel", "--threads", "2", "--out"])
            .arg(&dir)
            .args([
                "--set",
                "domain.dx=2e-3",
                "--set",
                "time.t_end=0.005",
                "--set",
                "output.vtk_every=0.002",
            ]),
    );
    for f in [
        "case.toml",
        "run.json",
        "series.csv",
        "vtk/fluid.pvd",
        "vtk/wall.vtp",
        "vtk/fluid_000000.vtp",
    ] {
        assert!(dir.join(f).is_file(), "{f} missing");
    }
    let header = std::fs::read_to_string(dir.join("series.csv")).unwrap();
    let cols: Vec<String> = header
        .lines()
        .next()
        .unwrap()
        .split(',')
        .map(|c| c.split(" [").next().unwrap().to_string())
        .collect();
    for c in [
        "t",
        "g_x",
        "u_mean",
        "kinetic_energy",
        "density_error_max",
        "drag_x",
        "drag_y",
        "drag_pressure_x",
        "drag_viscous_x",
        "profile_length",
        "end1_x",
        "end1_y",
        "end2_x",
        "end2_y",
        "wall_force_x",
        "momentum_residual",
    ] {
        assert!(
            cols.iter().any(|x| x == c),
            "column {c} missing from {cols:?}"
        );
    }
    let info: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("run.json")).unwrap()).unwrap();
    assert_eq!(info["status"], "finished");
    assert_eq!(info["threads"], 2);
    // The effective case is complete and runs again as written.
    succeeds(bin().arg("check").arg(dir.join("case.toml")));
    // Snapshots at 0, 2, 4 ms and the end; the .pvd lists them all.
    let pvd = std::fs::read_to_string(dir.join("vtk/fluid.pvd")).unwrap();
    assert_eq!(pvd.matches("<DataSet").count(), 4, "{pvd}");
    // A second run into the same directory is refused before it writes anything, and says
    // how to continue the run instead.
    let series = std::fs::read(dir.join("series.csv")).unwrap();
    let again = bin()
        .args(["run", "channel", "--out"])
        .arg(&dir)
        .args(["--set", "domain.dx=2e-3", "--set", "time.t_end=0.002"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&again.stderr);
    assert_eq!(again.status.code(), Some(1), "{err}");
    assert!(
        err.contains("already holds a run (status finished") && err.contains("fibersph resume"),
        "{err}"
    );
    assert_eq!(std::fs::read(dir.join("series.csv")).unwrap(), series);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn diverged_run_exits_with_code_3() {
    let dir = tmpdir("div");
    let out = bin()
        .args(["run", "channel", "--out"])
        .arg(&dir)
        .args([
            "--set",
            "domain.length=0.04",
            "--set",
            "porous.enabled=false",
            "--set",
            "domain.height=0.02",
            "--set",
            "fluid.sound_speed=0.5",
            "--set",
            "body_force.g_x=50",
            "--set",
            "time.t_end=0.0095",
            "--set",
            "guards.density_max=1.00002",
            "--set",
            "guards.density_min=0.99998",
        ])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(3));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("diverged at t =") && err.contains("particle") && err.contains("blowup_"),
        "{err}"
    );
    // run.json says what ran up to the divergence: the steps, a rate, the phase times.
    let info: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("run.json")).unwrap()).unwrap();
    assert_eq!(info["status"], "diverged");
    assert!(info["steps"].as_u64().unwrap() > 0, "{info}");
    assert!(
        info["particle_updates_per_s"].as_f64().unwrap() > 0.0,
        "{info}"
    );
    for phase in ["density", "forces", "integrate"] {
        assert!(
            info["phase_s"][phase].as_f64().unwrap() > 0.0,
            "{phase}: {info}"
        );
    }
    assert!(info["ended"].is_string(), "{info}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `fibersph validate resolution` on a tiny version of the study (a 96 mm × 72 mm channel
/// with a 24 mm fiber, dx = 8, 6 and 4.8 mm, to the first caption, t = 0.1 s): one run per spacing, u_mean at the
/// caption from each, an order or a named reason why none, the Markdown table; a second call
/// keeps the runs, a changed case is refused, a spacing that does not divide the channel
/// names the key.
#[test]
fn validate_resolution_small() {
    let dir = tmpdir("vres");
    let args = |extra: &[&str]| {
        arguments(
            &[
                "validate",
                "resolution",
                "--out",
                dir.to_str().unwrap(),
                "--dx",
                "8e-3,6e-3,4.8e-3",
                "--t-end",
                "0.1",
                "--set",
                "domain.length=0.096",
                "--set",
                "domain.height=0.072",
                "--set",
                "porous.enabled=false",
                "--set",
                "fiber.0.length=0.024",
                "--set",
                "fiber.0.center=[0.048,0.036]",
                "--threads",
                "1",
            ],
            extra,
        )
    };
    let out = bin().args(args(&[])).output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{text}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("resolution.json")).unwrap())
            .unwrap();
    let runs = json["runs"].as_array().unwrap();
    let dx: Vec<f64> = runs.iter().map(|r| r["dx"].as_f64().unwrap()).collect();
    assert_eq!(dx, [8e-3, 6e-3, 4.8e-3], "coarsest first");
    // The free acceleration ∫ g dt to 0.1 s (g = 0.8 + 3 t) bounds u_mean from above.
    let free = 0.8 * 0.1 + 1.5 * 0.01;
    let m0 = &json["metrics"][0];
    assert_eq!(m0["name"], "u_mean at t = 0.1 s");
    assert!((m0["paper"].as_f64().unwrap() - 0.091).abs() < 1e-12);
    for v in m0["values"].as_array().unwrap() {
        let u = v.as_f64().expect("every run reaches the first caption");
        assert!(u > 0.2 * free && u < free, "u_mean {u} against {free}");
    }
    assert!(
        ["monotone", "oscillatory", "divergent", "converged"]
            .contains(&m0["convergence"]["kind"].as_str().unwrap()),
        "{m0}"
    );
    // A caption beyond every run is named, not tabulated.
    let md = std::fs::read_to_string(dir.join("resolution.md")).unwrap();
    assert!(md.contains("| u_mean at t = 0.1 s | m/s |"), "{md}");
    assert!(!md.contains("| u_mean at t = 0.3 s"), "{md}");
    assert!(
        md.contains("Not reached by any run: u_mean at t = 0.3 s"),
        "{md}"
    );
    let again = bin().args(args(&[])).output().unwrap();
    assert_eq!(again.status.code(), Some(0));
    assert_eq!(
        String::from_utf8_lossy(&again.stderr)
            .matches("finished earlier, kept")
            .count(),
        3
    );
    let changed = bin()
        .args(args(&["--set", "fluid.viscosity=0.005"]))
        .output()
        .unwrap();
    assert_eq!(changed.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&changed.stderr).contains("holds a run of another case"));
    let bad = bin().args(args(&["--dx", "7e-3"])).output().unwrap();
    assert_ne!(bad.status.code(), Some(0));
    let err = String::from_utf8_lossy(&bad.stderr);
    assert!(
        err.contains("domain.length") && err.contains("whole number"),
        "{err}"
    );
    // The same study from the run directories (`--from`, finest first: the order given does
    // not matter) gives the same metrics, and a run of another case is refused by name.
    let runs: Vec<String> = ["4800", "6000", "8000"]
        .iter()
        .map(|u| dir.join(format!("dx-{u}um")).to_string_lossy().into_owned())
        .collect();
    let from = dir.join("from");
    let out = bin()
        .args(["validate", "resolution", "--out", from.to_str().unwrap()])
        .args(["--from", &runs.join(",")])
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let json2: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(from.join("resolution.json")).unwrap())
            .unwrap();
    assert_eq!(json2["metrics"], json["metrics"]);
    let other = dir.join("other");
    std::fs::create_dir_all(&other).unwrap();
    let case = fibersph::case::load("demo", &[] as &[String]).unwrap().case;
    std::fs::write(other.join("case.toml"), case.to_toml()).unwrap();
    let out = bin()
        .args(["validate", "resolution", "--out", from.to_str().unwrap()])
        .args(["--from", &format!("{},{}", runs[0], other.display())])
        .output()
        .unwrap();
    assert_ne!(out.status.code(), Some(0));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("other") && err.contains("not one case"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// `fibersph validate timestep` on a tiny version of the study: four runs, a table, a JSON
/// report with every variant at every mark, a verdict that follows from its numbers and an
/// exit code that follows from the verdict; a second call reuses the finished runs, and a
/// changed case is refused instead of being mixed with the old runs.
#[test]
fn validate_timestep_small() {
    let dir = tmpdir("vts");
    let args = |extra: &[&str]| {
        arguments(
            &[
                "validate",
                "timestep",
                "--out",
                dir.to_str().unwrap(),
                "--set",
                "domain.dx=5e-3",
                "--set",
                "fiber.0.length=0.035",
                "--set",
                "time.t_end=0.004",
                "--dt",
                "2e-6",
                "--window",
                "0.002",
            ],
            extra,
        )
    };
    let out = bin().args(args(&[])).output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    for v in ["scatter", "cfl-half", "dt-fixed"] {
        assert!(text.contains(v), "{v} missing from\n{text}");
    }
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("timestep.json")).unwrap()).unwrap();
    let diffs = json["differences"].as_array().unwrap();
    assert_eq!(
        diffs.len(),
        3 * 2,
        "three variants at t = 0.002 and 0.004 s"
    );
    // The verdict is the fixed-dt run's largest |du| and |ddrag| against the 1 % tolerance,
    // and the exit code says it: 0 within, 1 outside.
    let rel = |d: &serde_json::Value, a: &str, b: &str| {
        (d[a].as_f64().unwrap() / d[b].as_f64().unwrap() - 1.0).abs()
    };
    let within = diffs
        .iter()
        .filter(|d| d["variant"] == "dt-fixed")
        .all(|d| rel(d, "u", "u_ref") < 0.01 && rel(d, "drag", "drag_ref") < 0.01);
    assert_eq!(json["within_tolerance"].as_bool(), Some(within), "{json}");
    assert_eq!(
        out.status.code(),
        Some(if within { 0 } else { 1 }),
        "{text}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // Before any unsteadiness the nudged fiber changes nothing measurable.
    for d in diffs.iter().filter(|d| d["variant"] == "scatter") {
        let du = (d["u"].as_f64().unwrap() / d["u_ref"].as_f64().unwrap() - 1.0).abs();
        assert!(du < 1e-6, "{d}");
    }
    let again = bin().args(args(&[])).output().unwrap();
    assert!(String::from_utf8_lossy(&again.stderr).contains("finished earlier, kept"));
    let changed = bin()
        .args(args(&["--set", "fluid.viscosity=0.005"]))
        .output()
        .unwrap();
    assert_eq!(changed.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&changed.stderr).contains("holds a run of another case"));
    // `validate compare` gives the study's numbers for the same runs, and zero for a run
    // against itself.
    let run = |v: &str| dir.join(v).to_str().unwrap().to_string();
    let cmp = bin()
        .args([
            "validate",
            "compare",
            &run("auto"),
            &run("auto"),
            &run("cfl-half"),
        ])
        .args(["--window", "0.002"])
        .output()
        .unwrap();
    let cmp_text = String::from_utf8_lossy(&cmp.stdout);
    assert_eq!(cmp.status.code(), Some(0), "{cmp_text}");
    let largest = |t: &str, v: &str| {
        t.lines()
            .find(|l| l.trim_start().starts_with(&format!("{v}:")))
            .map(str::to_string)
    };
    assert!(largest(&text, "cfl-half").is_some(), "{text}");
    assert_eq!(largest(&cmp_text, "cfl-half"), largest(&text, "cfl-half"));
    assert_eq!(
        largest(&cmp_text, "auto").as_deref().map(str::trim),
        Some("auto: 0.00 %, 0.00 %, 0.0000"),
        "{cmp_text}"
    );
    let missing = bin()
        .args(["validate", "compare", &run("nothing"), &run("auto")])
        .output()
        .unwrap();
    assert_ne!(missing.status.code(), Some(0));
    assert!(
        String::from_utf8_lossy(&missing.stderr).contains("case.toml"),
        "{}",
        String::from_utf8_lossy(&missing.stderr)
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `head` followed by `--set S` for each of `sets`.
fn args_with_sets(head: &[&str], sets: &[&str]) -> Vec<String> {
    let mut args: Vec<String> = head.iter().map(|s| s.to_string()).collect();
    for s in sets {
        args.push("--set".into());
        args.push(s.to_string());
    }
    args
}

/// `fibersph validate channel`: runs the channel into `--out`, prints the table, writes
/// `channel.json` and exits 0 when within the tolerances; `--from` compares an existing run
/// and exits 1 when outside them (here: held to a tolerance below what it reaches); a second
/// call keeps the finished run.
#[test]
fn validate_channel_runs_compares_and_fails_outside_tolerance() {
    let dir = tmpdir("validate-channel");
    let small = [
        "domain.length=0.02",
        "domain.height=0.02",
        "fluid.viscosity=0.1",
        "porous.enabled=false",
        "cohesion.enabled=false",
        "time.t_end=0.1",
    ];
    let mut args = args_with_sets(
        &[
            "validate",
            "channel",
            "--threads",
            "1",
            "--check-from",
            "0.05",
        ],
        &small,
    );
    args.push("--out".into());
    args.push(dir.to_string_lossy().into());
    let out = bin().args(&args).output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout).to_string();
    assert_eq!(
        out.status.code(),
        Some(0),
        "{text}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        text.contains("wall force") && text.contains("passed"),
        "{text}"
    );
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("channel.json")).unwrap()).unwrap();
    assert_eq!(json["passed"], true);
    assert_eq!(json["wall_force"].as_array().unwrap().len(), 2);
    // One profile bin per dx: 20 bins.
    let bins = json["profiles"][0]["bins"].as_array().unwrap().len();
    assert_eq!(bins, 20);
    // Again: the finished run is kept (stderr says so) and compared the same.
    let again = bin().args(&args).output().unwrap();
    assert_eq!(again.status.code(), Some(0));
    assert!(String::from_utf8_lossy(&again.stderr).contains("kept"));
    // Held to 0.1 %, below what it reaches (about 1.5 %): exit 1, FAIL in the table.
    let strict = bin()
        .args(["validate", "channel", "--from"])
        .arg(&dir)
        .args(["--tolerance", "0.001", "--check-from", "0.05"])
        .output()
        .unwrap();
    assert_eq!(strict.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&strict.stdout).contains("FAIL"));
    // A run with a fiber is refused with a message that names its case file.
    let bad = bin()
        .args(["validate", "channel", "--from"])
        .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("tests"))
        .output()
        .unwrap();
    assert_eq!(bad.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("case.toml"));
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `fibersph validate poiseuille`: each time against its own tolerance in the table, exit 0;
/// held to a tolerance below what it reaches, exit 1 with FAIL; a tolerance of zero refused.
#[test]
fn validate_poiseuille_reports_each_time_and_fails_outside_tolerance() {
    let run = |extra: &[&str]| {
        bin()
            .args(arguments(
                &["validate", "poiseuille", "--threads", "1"],
                extra,
            ))
            .output()
            .unwrap()
    };
    let out = run(&[]);
    let text = String::from_utf8_lossy(&out.stdout).to_string();
    assert_eq!(out.status.code(), Some(0), "{text}");
    let rows: Vec<Vec<&str>> = text
        .lines()
        .filter(|l| l.ends_with("pass") || l.ends_with("FAIL"))
        .map(|l| l.split_whitespace().collect())
        .collect();
    assert_eq!(rows.len(), 5, "{text}");
    for (row, (t, tol)) in rows.iter().zip(fibersph::validate::POISEUILLE_CHECKS) {
        let err: f64 = row[2].parse().unwrap();
        let shown: f64 = row[3].parse().unwrap();
        assert_eq!(shown, tol, "{text}");
        assert!(err < tol && row[4] == "pass", "{text}");
        if t.is_finite() {
            assert!((row[0].parse::<f64>().unwrap() - t).abs() < 1e-9, "{text}");
        } else {
            assert_eq!(row[0], "steady");
        }
    }
    assert!(text.trim_end().ends_with("passed"), "{text}");
    // 0.0001 is below what every time reaches except the first two (0.0002).
    let strict = run(&["--tolerance", "0.0001"]);
    let text = String::from_utf8_lossy(&strict.stdout).to_string();
    assert_eq!(strict.status.code(), Some(1), "{text}");
    assert!(
        text.contains("FAIL") && text.trim_end().ends_with("FAILED"),
        "{text}"
    );
    let zero = run(&["--tolerance", "0"]);
    assert!(!zero.status.success());
    assert!(String::from_utf8_lossy(&zero.stderr).contains("--tolerance"));
}

/// `fibersph bench --json`: one entry per thread count, each rate the particle updates over
/// the wall time it reports, and the phases adding up to the time of a step; `--from` a run
/// directory measures that run's state.
#[test]
fn bench_measures_each_thread_count_and_from_a_run() {
    let parse = |out: std::process::Output| -> Vec<serde_json::Value> {
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        serde_json::from_slice(&out.stdout).unwrap()
    };
    let entries = parse(
        bin()
            .args([
                "bench",
                "--case",
                "demo",
                "--steps",
                "30",
                "--threads",
                "1",
                "--threads",
                "2",
                "--json",
            ])
            .output()
            .unwrap(),
    );
    assert_eq!(entries.len(), 2);
    for (e, threads) in entries.iter().zip([1, 2]) {
        assert_eq!(e["threads"], threads);
        assert_eq!(e["case"], "demo");
        assert_eq!(e["steps"], 30);
        let n = e["particles"].as_f64().unwrap();
        assert_eq!(n, 9000.0, "the demo's fluid particles");
        let wall = e["wall_s"].as_f64().unwrap();
        let rate = e["updates_per_s"].as_f64().unwrap();
        assert!(
            (rate - n * 30.0 / wall).abs() <= 1e-9 * rate,
            "{rate} against {}",
            n * 30.0 / wall
        );
        let phases: f64 = e["phase_per_step_s"]
            .as_object()
            .unwrap()
            .values()
            .map(|v| v.as_f64().unwrap())
            .sum();
        let per_step = wall / 30.0;
        assert!(
            phases <= 1.01 * per_step && phases >= 0.5 * per_step,
            "phases {phases} s against {per_step} s per step"
        );
        assert!(
            e["phase_per_step_s"]["fiber"].as_f64().unwrap() > 0.0,
            "the demo has a fiber"
        );
    }

    let dir = tmpdir("bench-from");
    let run = bin()
        .args(["run", "channel", "--threads", "1", "--out"])
        .arg(&dir)
        .args(arguments(
            &[],
            &[
                "--set",
                "domain.length=0.1",
                "--set",
                "domain.height=0.04",
                "--set",
                "domain.dx=2e-3",
                "--set",
                "time.t_end=0.01",
            ],
        ))
        .output()
        .unwrap();
    assert!(run.status.success());
    let from = parse(
        bin()
            .args([
                "bench",
                "--steps",
                "10",
                "--threads",
                "1",
                "--json",
                "--from",
            ])
            .arg(&dir)
            .output()
            .unwrap(),
    );
    assert_eq!(from.len(), 1);
    assert_eq!(from[0]["particles"], 1000);
    assert_eq!(from[0]["steps"], 10);
    // As text, with the paper study's wall time projected at the rate measured.
    let text = bin()
        .args(["bench", "--steps", "10", "--threads", "1", "--from"])
        .arg(&dir)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&text.stdout);
    let rate = text
        .split("updates_per_s=")
        .nth(1)
        .and_then(|r| r.split_whitespace().next())
        .unwrap_or_else(|| panic!("{text}"));
    assert!(
        text.contains("projected: the paper's four cases")
            && text.contains(&format!("at {rate} updates/s")),
        "{text}"
    );
    let missing = bin()
        .args(["bench", "--steps", "10", "--from"])
        .arg(dir.join("nothing-here"))
        .output()
        .unwrap();
    assert!(!missing.status.success());
    assert!(String::from_utf8_lossy(&missing.stderr).contains("nothing-here"));
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `fibersph validate added-mass`: runs the rigid plate into `--out` (here a small channel at
/// dx = 1 mm, where the paper's scheme is +79 % above the added mass), prints the table,
/// writes `added_mass.json`, exits 1 outside the tolerance and 0 inside a wide one
/// (`--from`); a fiber that is not held rigid is refused, naming the key.
#[test]
fn validate_added_mass_runs_compares_and_refuses_a_flexible_fiber() {
    let dir = tmpdir("validate-added-mass");
    let small = [
        "domain.length=0.04",
        "domain.height=0.02",
        "fiber.0.length=0.008",
        "fiber.0.center=[0.02, 0.01]",
    ];
    let args = args_with_sets(&["validate", "added-mass", "--threads", "1"], &small);
    let mut run = args.clone();
    run.push("--out".into());
    run.push(dir.to_string_lossy().into());
    let out = bin().args(&run).output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout).to_string();
    assert_eq!(out.status.code(), Some(1), "{text}");
    assert!(
        text.contains("rho J dU/dt") && text.contains("FAILED"),
        "{text}"
    );
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("added_mass.json")).unwrap())
            .unwrap();
    let rel = json["rel_error"].as_f64().unwrap();
    assert!(rel > 0.1 && json["passed"] == false, "{json}");
    // The particles' extent: 9 particles at 1 mm for the 8 mm plate (one at each end), each
    // carrying 1 mm: 9 mm, and the reference of that plate lies above the one of 8 mm.
    let f = |k: &str| json[k].as_f64().unwrap();
    assert!((f("particle_extent") - 0.009).abs() < 1e-12, "{json}");
    assert!(f("drag_reference_extent") > f("drag_reference"), "{json}");
    let ext = f("drag_sph") / f("drag_reference_extent") - 1.0;
    assert!((f("rel_error_extent") - ext).abs() < 1e-12, "{json}");
    // The parts tile the window, and their drags average to the window's (equal row counts).
    let parts = json["parts"].as_array().unwrap();
    assert_eq!(parts.len(), 4, "{json}");
    let (w0, w1) = (
        json["window"][0].as_f64().unwrap(),
        json["window"][1].as_f64().unwrap(),
    );
    assert_eq!(parts[0]["t0"].as_f64().unwrap(), w0);
    assert_eq!(parts[3]["t1"].as_f64().unwrap(), w1);
    for k in 1..4 {
        assert_eq!(parts[k]["t0"], parts[k - 1]["t1"]);
    }
    let mean = parts
        .iter()
        .map(|p| p["drag_sph"].as_f64().unwrap())
        .sum::<f64>()
        / 4.0;
    assert!((mean / f("drag_sph") - 1.0).abs() < 1e-9, "{mean} {json}");
    let wide = bin()
        .args(["validate", "added-mass", "--tolerance", "2", "--from"])
        .arg(&dir)
        .output()
        .unwrap();
    assert_eq!(wide.status.code(), Some(0));
    assert!(String::from_utf8_lossy(&wide.stdout).contains("passed"));
    let mut flexible = args.clone();
    flexible.extend(["--set".into(), "fiber.0.constraint=midpoint".into()]);
    flexible.extend([
        "--out".into(),
        dir.join("flexible").to_string_lossy().into(),
    ]);
    let refused = bin().args(&flexible).output().unwrap();
    let err = String::from_utf8_lossy(&refused.stderr);
    assert_eq!(refused.status.code(), Some(1), "{err}");
    assert!(err.contains("fiber.0.constraint"), "{err}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `fibersph sweep`: a 2 × 2 grid over a tiny channel with `--jobs 2` gives four case
/// directories named by index and values and a `sweep.csv` with one row each, the axes as
/// columns in the spec's order; a second call keeps every finished case; a case that diverges
/// (a density guard band that a case of the grid breaks) is reported, the others run, the exit
/// code is 3; a spec whose grid holds a value the case validation refuses runs nothing and
/// names the axis and the value.
#[test]
fn sweep_runs_a_grid_keeps_finished_cases_and_goes_on_past_a_divergence() {
    let dir = tmpdir("sweep");
    std::fs::create_dir_all(&dir).unwrap();
    let common = r#"base = "channel"
[set]
"domain.length" = 0.04
"domain.height" = 0.02
"domain.dx" = 2e-3
"porous.enabled" = false
"output.vtk_every" = 0
"#;
    let spec = dir.join("grid.toml");
    std::fs::write(
        &spec,
        format!(
            "{common}\"time.t_end\" = 0.002\n[axes]\n\"fluid.viscosity\" = [0.004, 0.008]\n\
             \"body_force.g_x\" = {{ from = 1.0, to = 4.0, count = 2, scale = \"log\" }}\n"
        ),
    )
    .unwrap();
    let out = dir.join("out");
    let run = |spec: &Path| {
        bin()
            .args([
                "sweep",
                spec.to_str().unwrap(),
                "--out",
                out.to_str().unwrap(),
            ])
            .args(["--jobs", "2", "--threads", "2"])
            .output()
            .unwrap()
    };
    let first = run(&spec);
    let err = String::from_utf8_lossy(&first.stderr).to_string();
    assert_eq!(first.status.code(), Some(0), "{err}");
    let csv = std::fs::read_to_string(out.join("sweep.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines.len(), 5, "{csv}");
    assert!(
        lines[0].starts_with("index,fluid.viscosity,body_force.g_x,status,dir,"),
        "{csv}"
    );
    let cells: Vec<Vec<&str>> = lines[1..].iter().map(|l| l.split(',').collect()).collect();
    let expect = [
        ("0.004", "1.0"),
        ("0.004", "4.0"),
        ("0.008", "1.0"),
        ("0.008", "4.0"),
    ];
    for (i, (row, (mu, g))) in cells.iter().zip(expect).enumerate() {
        assert_eq!(
            (row[0], row[1], row[2], row[3]),
            (&*i.to_string(), mu, g, "finished")
        );
        let name = format!("{i:03}-fluid.viscosity={mu}-body_force.g_x={g}");
        assert_eq!(row[4], name);
        assert!(out.join(&name).join("series.csv").is_file());
        // u_mean after 2 ms of g: g t, less a little wall friction.
        let u: f64 = row[7].parse().unwrap();
        let g: f64 = g.parse().unwrap();
        assert!((u / (g * 0.002) - 1.0).abs() < 0.01, "row {i}: u_mean {u}");
    }
    // Again: every case kept, nothing rerun.
    let again = run(&spec);
    let err = String::from_utf8_lossy(&again.stderr).to_string();
    assert_eq!(again.status.code(), Some(0), "{err}");
    assert_eq!(err.matches("finished earlier, kept").count(), 4, "{err}");
    assert_eq!(std::fs::read_to_string(out.join("sweep.csv")).unwrap(), csv);
    // The Slurm job array: one task per case, each run here with SLURM_ARRAY_TASK_ID set
    // (no scheduler needed), then --collect: the same series as the local sweep's, the same
    // rows but for the wall time.
    let array = dir.join("array");
    let on_array = || {
        let mut c = bin();
        c.args([
            "sweep",
            spec.to_str().unwrap(),
            "--out",
            array.to_str().unwrap(),
        ]);
        c
    };
    let emit = on_array()
        .args(["--emit", "slurm", "--time", "00:10:00", "--threads", "1"])
        .output()
        .unwrap();
    assert_eq!(emit.status.code(), Some(0), "{:?}", emit);
    let script = std::fs::read_to_string(array.join("sweep.sbatch")).unwrap();
    assert!(script.contains("#SBATCH --array=0-3\n"), "{script}");
    assert!(script.contains("#SBATCH --time=00:10:00\n"), "{script}");
    for task in 0..4 {
        let t = Command::new("bash")
            .arg(array.join("sweep.sbatch"))
            .env("SLURM_ARRAY_TASK_ID", task.to_string())
            .output()
            .unwrap();
        assert_eq!(t.status.code(), Some(0), "task {task}: {t:?}");
        // A task runs its case only and leaves sweep.csv to --collect.
        assert!(!array.join("sweep.csv").exists());
    }
    let collect = on_array().arg("--collect").output().unwrap();
    assert_eq!(collect.status.code(), Some(0), "{collect:?}");
    let collected = std::fs::read_to_string(array.join("sweep.csv")).unwrap();
    let without_wall = |text: &str| -> Vec<String> {
        text.lines()
            .map(|l| {
                let mut c: Vec<&str> = l.split(',').collect();
                c.remove(5);
                c.join(",")
            })
            .collect()
    };
    assert_eq!(without_wall(&collected), without_wall(&csv));
    let name = "002-fluid.viscosity=0.008-body_force.g_x=1.0";
    assert_eq!(
        std::fs::read(array.join(name).join("series.csv")).unwrap(),
        std::fs::read(out.join(name).join("series.csv")).unwrap()
    );
    let beyond = on_array().args(["--only", "4"]).output().unwrap();
    let e = String::from_utf8_lossy(&beyond.stderr).to_string();
    assert_eq!(beyond.status.code(), Some(1), "{e}");
    assert!(e.contains("--only 4") && e.contains("has 4 cases"), "{e}");
    // A case that diverges: the others still run, and the row says so. (The paper's scheme,
    // δ = 0: its density passes 1 + 1e-7 within these few steps; with the density diffusion
    // it stays below.)
    std::fs::remove_dir_all(&out).unwrap();
    let guard = dir.join("guard.toml");
    std::fs::write(
        &guard,
        format!(
            "{common}\"time.t_end\" = 0.0095\n\"fluid.sound_speed\" = 0.5\n\
             \"fluid.density_diffusion\" = 0\n\
             \"body_force.g_x\" = 50.0\n\"guards.density_min\" = 0.5\n\
             [axes]\n\"guards.density_max\" = [1.0000001, 1.5]\n"
        ),
    )
    .unwrap();
    let bad = run(&guard);
    let err = String::from_utf8_lossy(&bad.stderr).to_string();
    assert_eq!(bad.status.code(), Some(3), "{err}");
    assert!(
        err.contains("000-guards.density_max=1.0000001: diverged"),
        "{err}"
    );
    let csv = std::fs::read_to_string(out.join("sweep.csv")).unwrap();
    let rows: Vec<&str> = csv.lines().skip(1).collect();
    assert!(rows[0].starts_with("0,1.0000001,diverged,"), "{csv}");
    assert!(rows[1].starts_with("1,1.5,finished,"), "{csv}");
    // A refused value: nothing runs, and the error names the file, the axis and the value.
    std::fs::remove_dir_all(&out).unwrap();
    let refused = dir.join("refused.toml");
    std::fs::write(
        &refused,
        format!("{common}\"time.t_end\" = 0.002\n[axes]\n\"fluid.viscosity\" = [0.004, -1.0]\n"),
    )
    .unwrap();
    let no = run(&refused);
    let err = String::from_utf8_lossy(&no.stderr).to_string();
    assert_eq!(no.status.code(), Some(1), "{err}");
    assert!(
        err.contains("refused.toml: case 1 (fluid.viscosity = -1.0)"),
        "{err}"
    );
    assert!(err.contains("fluid.viscosity"), "{err}");
    assert!(!out.exists(), "a refused sweep created {}", out.display());
    // A fiber case: its row has the modes (from `fibersph analyze`) and the Cauchy number
    // ρ U² L³ / EI at the u_mean reached.
    let fiber = dir.join("fiber.toml");
    std::fs::write(
        &fiber,
        "base = \"paper-flex-3.3\"\n[set]\n\"domain.dx\" = 5e-3\n\"fiber.0.length\" = 0.035\n\
         \"time.t_end\" = 0.01\n\"output.vtk_every\" = 0\n[axes]\n\"fiber.0.ei\" = [2.8e-3]\n\
         [reconfiguration]\nvelocities = [0.005, 1.0]\nrigid_cd = 2.0\n",
    )
    .unwrap();
    let f = run(&fiber);
    assert_eq!(f.status.code(), Some(0), "{f:?}");
    let csv = std::fs::read_to_string(out.join("sweep.csv")).unwrap();
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let row: Vec<&str> = csv.lines().nth(1).unwrap().split(',').collect();
    let col = |name: &str| row[header.iter().position(|h| *h == name).unwrap()];
    assert_eq!(col("modes"), "straight@0.00", "{csv}");
    let u: f64 = col("u_mean [m/s]").parse().unwrap();
    let ca: f64 = col("cauchy [-]").parse().unwrap();
    let expect = 1000.0 * u * u * 0.035f64.powi(3) / 2.8e-3;
    assert!((ca / expect - 1.0).abs() < 1e-5, "Ca {ca} against {expect}");
    // At U = 5 mm/s (reached): the drag there, Ca and R = D / (½ρU²L C_D); 1 m/s is not
    // reached: no drag, no R, Ca still defined.
    let d: f64 = col("drag@0.005 [N/m]").parse().unwrap();
    assert!(d > 0.0, "{csv}");
    let ca: f64 = col("cauchy@0.005 [-]").parse().unwrap();
    assert!((ca / (1000.0 * 0.005f64.powi(2) * 0.035f64.powi(3) / 2.8e-3) - 1.0).abs() < 1e-5);
    let r: f64 = col("R@0.005 [-]").parse().unwrap();
    let expect = d / (0.5 * 1000.0 * 0.005f64.powi(2) * 0.035 * 2.0);
    assert!((r / expect - 1.0).abs() < 1e-5, "R {r} against {expect}");
    assert_eq!((col("drag@1 [N/m]"), col("R@1 [-]")), ("", ""), "{csv}");
    assert!(!col("cauchy@1 [-]").is_empty());
    // The figures: R against Ca (one point: no Vogel fit, said so) and β against the one axis
    // (the run is too short for a drag fit: not drawn).
    let say = String::from_utf8_lossy(&f.stdout);
    assert!(say.contains("no Vogel exponent"), "{say}");
    let figs = out.join("figures");
    let points = std::fs::read_to_string(figs.join("reconfiguration.csv")).unwrap();
    assert_eq!(points.lines().count(), 2, "{points}");
    assert!(points.contains("U = 0.005 m/s,"), "{points}");
    assert!(!figs.join("reconfiguration.json").exists());
    assert!(!figs.join("beta-fiber.0.ei.svg").exists());
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `FIBERSPH_ISA` caps the pair loops' instruction set: a run under `baseline` says so in its
/// `run.json` and its `series.csv` is the uncapped run's to the last bit; a value that names
/// no instruction set is warned about (naming the variable and the value) and caps nothing.
#[test]
fn fibersph_isa_caps_the_instruction_set_and_names_a_wrong_value() {
    let run = |isa: Option<&str>, tag: &str| -> (PathBuf, String) {
        let dir = tmpdir(&format!("isa-{tag}"));
        let mut c = bin();
        c.args(["run", "demo", "--threads", "1", "--out"])
            .arg(&dir)
            .args(["--set", "time.t_end=0.002", "--set", "output.vtk_every=0"]);
        match isa {
            Some(v) => c.env("FIBERSPH_ISA", v),
            None => c.env_remove("FIBERSPH_ISA"),
        };
        let out = succeeds(&mut c);
        (dir, String::from_utf8_lossy(&out.stderr).into_owned())
    };
    let isa_of = |dir: &Path| -> String {
        let info: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("run.json")).unwrap()).unwrap();
        info["isa"].as_str().unwrap().to_string()
    };
    let (best, _) = run(None, "best");
    let (base, _) = run(Some("baseline"), "baseline");
    let (wrong, said) = run(Some("avx-2"), "wrong");
    assert_eq!(isa_of(&base), "baseline");
    assert_eq!(isa_of(&wrong), isa_of(&best));
    assert!(
        said.contains("FIBERSPH_ISA") && said.contains("\"avx-2\""),
        "{said}"
    );
    let series = |d: &Path| std::fs::read(d.join("series.csv")).unwrap();
    assert!(series(&best) == series(&base), "baseline and best differ");
    assert!(series(&best).len() > 1000);
    for d in [best, base, wrong] {
        std::fs::remove_dir_all(d).unwrap();
    }
}
