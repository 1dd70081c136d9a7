//! Random values for the case keys: every outcome is a case or an error, never a panic; a
//! case that is accepted has a finite, positive time step, survives its TOML round trip,
//! and (when small) sets up a simulation that takes steps without a panic.

use fibersph::case;
use fibersph::sim::Simulation;
use proptest::prelude::*;

/// Every key of the case table (`fiber.N.` as the first fiber's), and one that is not a key.
fn keys() -> Vec<String> {
    case::keys::KEYS
        .iter()
        .map(|k| k.name.replace(".N.", ".0."))
        .chain(["nokey".to_string(), "fluid.nokey".to_string()])
        .collect()
}

fn value() -> impl Strategy<Value = String> {
    prop_oneof![
        prop::num::f64::ANY.prop_map(|v| format!("{v:e}")),
        (-1e3f64..1e3).prop_map(|v| v.to_string()),
        (0.0f64..1.0).prop_map(|v| format!("{:e}", v * 1e-2)),
        (-5i64..200).prop_map(|v| v.to_string()),
        Just("true".to_string()),
        Just("\"auto\"".to_string()),
        Just("\"10min\"".to_string()),
        Just("\"mirror\"".to_string()),
        Just("\"rigid\"".to_string()),
        Just("\"inset\"".to_string()),
        Just("\"fluid\"".to_string()),
        Just("[0.1, 0.2]".to_string()),
        Just("[[0.0, 1.0], [1.0, 2.0]]".to_string()),
        Just("[]".to_string()),
        Just("nan".to_string()),
        Just("inf".to_string()),
        "[a-z ]{0,6}".prop_map(|s| s),
        prop::sample::select(words()),
    ]
}

/// Every word a key of the table accepts, quoted.
fn words() -> Vec<String> {
    case::keys::KEYS
        .iter()
        .filter_map(|k| match k.range {
            case::keys::Range::Words(w) => Some(w),
            _ => None,
        })
        .flatten()
        .map(|w| format!("\"{w}\""))
        .collect()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]
    #[test]
    fn random_overrides_never_panic(
        base in prop::sample::select(vec!["channel", "vibration", "cantilever", "poiseuille"]),
        sets in prop::collection::vec((prop::sample::select(keys()), value()), 1..4),
    ) {
        let overrides: Vec<String> = sets.iter().map(|(k, v)| format!("{k}={v}")).collect();
        match case::parse(case::builtin(base).unwrap(), base, &overrides) {
            Ok(c) => {
                let d = c.derived();
                prop_assert!(d.dt > 0.0 && d.dt.is_finite(), "accepted with dt = {}: {overrides:?}", d.dt);
                let again = case::parse(&c.to_toml(), "round trip", &[]);
                prop_assert!(again.as_ref().is_ok_and(|a| *a == c), "{overrides:?}: {again:?}");
                let (nx, ny) = c.fluid_lattice();
                if !c.fluid.enabled || nx * ny <= 4000 {
                    let mut sim = Simulation::new(&c);
                    for _ in 0..3 {
                        // A diverging step is an error the run reports, not a panic.
                        if sim.step().is_err() {
                            break;
                        }
                    }
                }
            }
            Err(e) => {
                prop_assert!(!e.to_string().is_empty());
            }
        }
    }
}
