//! The `calib closures` command line as a user meets it: exit codes,
//! one-line messages naming the field, export -> eval round trips, and a
//! malformed file refused with the position of the error.
use std::process::Command;

fn calib(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_calib")).args(args).output().expect("run calib");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).to_string(),
        String::from_utf8_lossy(&out.stderr).to_string(),
    )
}

fn tmp(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("calib-cli-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}

#[test]
fn eval_json_is_one_object_with_the_interface_keys() {
    let (code, out, _) = calib(&["closures", "eval", "beetstra2007", "--phi", "0.3", "--re", "100", "--json"]);
    assert_eq!(code, 0);
    let v: serde_json::Value = serde_json::from_str(&out).expect("stdout is exactly one JSON object");
    for k in ["name", "phi", "re", "F", "K", "beta_tilde"] {
        assert!(v.get(k).is_some(), "missing {k}");
    }
    // Beetstra 2007 at phi = 0.3, Re = 100, evaluated by hand from the paper's form
    let (p, re, eps) = (0.3f64, 100.0f64, 0.7f64);
    let f0 = 10.0 * p / (eps * eps) + eps * eps * (1.0 + 1.5 * p.sqrt());
    let f1 = 0.413 * re / (24.0 * eps * eps) * (1.0 / eps + 3.0 * eps * p + 8.4 * re.powf(-0.343))
        / (1.0 + 10f64.powf(3.0 * p) * re.powf(-(1.0 + 4.0 * p) / 2.0));
    let f = v["F"].as_f64().unwrap();
    assert!((f / (f0 + f1) - 1.0).abs() < 1e-12, "{f} vs {}", f0 + f1);
    assert!((v["K"].as_f64().unwrap() - f / eps).abs() < 1e-12);
}

#[test]
fn bad_values_exit_2_naming_the_field() {
    for (args, needle) in [
        (vec!["closures", "eval", "wen-yu", "--phi", "1.5", "--re", "1"], "phi = 1.5"),
        (vec!["closures", "eval", "wen-yu", "--phi", "0.3", "--re", "-1"], "re = -1"),
        (vec!["closures", "eval", "wen-yu", "--phi", "NaN", "--re", "1"], "phi = NaN"),
        (vec!["closures", "eval", "lun1984", "--phi", "0.3", "--e", "1.2"], "e = 1.2"),
        (vec!["closures", "eval", "koch-hill", "--phi", "0.005", "--re", "1"], "phi = 0.005"),
        (vec!["closures", "eval", "nosuchlaw", "--phi", "0.3"], "law = nosuchlaw"),
        (vec!["closures", "eval", "wen-yu", "--phi", "0.3", "--set", "q=2"], "set = q=2"),
    ] {
        let (code, out, err) = calib(&args);
        assert_eq!(code, 2, "{args:?}: {err}");
        assert!(out.is_empty(), "{args:?} printed on stdout: {out}");
        assert!(err.contains(needle), "{args:?}: {err}");
        assert_eq!(err.trim().lines().count(), 1, "{args:?}: not one line: {err}");
    }
}

#[test]
fn export_then_eval_from_file_reproduces_the_laws() {
    let f = tmp("wcl.json");
    let fs = f.to_str().unwrap();
    let (code, _, err) = calib(&["closures", "export", "wen-yu", "carnahan-starling", "lun1984", "--out", fs, "--set", "n=2.7"]);
    assert_eq!(code, 0, "{err}");
    let (code, out, err) = calib(&["closures", "eval", "--file", fs, "--phi", "0.25", "--re", "40", "--e", "0.9", "--json"]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let (p, re, e) = (0.25f64, 40.0f64, 0.9f64);
    let wy = (1.0 + 0.15 * re.powf(0.687)) * (1.0 - p).powf(-3.7);
    assert!((v["F"].as_f64().unwrap() / wy - 1.0).abs() < 1e-12);
    let g0 = (1.0 - p / 2.0) / (1.0 - p).powi(3);
    assert!((v["y"].as_f64().unwrap() / (2.0 * (1.0 + e) * p * g0) - 1.0).abs() < 1e-12);
    assert!(v["mu_over_mu0"].as_f64().unwrap() > 1.0);
    // two drag laws in one file are refused
    let (code, _, err) = calib(&["closures", "export", "wen-yu", "ergun", "--out", fs]);
    assert_eq!(code, 2, "{err}");
}

#[test]
fn malformed_closure_file_is_refused_with_position() {
    let good = tmp("good.json");
    let (code, _, _) = calib(&["closures", "export", "ergun", "--out", good.to_str().unwrap()]);
    assert_eq!(code, 0);
    let mut v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&good).unwrap()).unwrap();
    v["drag"]["expression"] = serde_json::json!("(150*phi/(1-phi) + 1.75*Re/(1-phi)/(18*(1-phi))");
    let bad = tmp("bad.json");
    std::fs::write(&bad, serde_json::to_string(&v).unwrap()).unwrap();
    let (code, out, err) = calib(&["closures", "eval", "--file", bad.to_str().unwrap(), "--phi", "0.3", "--json"]);
    assert_eq!(code, 2);
    assert!(out.is_empty());
    assert!(err.contains("drag.expression") && err.contains("position"), "{err}");
    std::fs::write(&bad, "{ not json").unwrap();
    let (code, _, err) = calib(&["closures", "eval", "--file", bad.to_str().unwrap(), "--phi", "0.3"]);
    assert_eq!(code, 2);
    assert!(err.contains("not valid JSON"), "{err}");
}
