//! `run_stage`: artifact layout, closure-file hash in the inputs, reuse.
use calib::artifacts::{Store, sha256_hex};
use calib::tfm::stage::{config_from_json, run_stage};
use serde_json::json;
use std::process::Command;

#[test]
fn stage_writes_artifact_with_closure_hash_and_reuses_it() {
    let root = std::env::temp_dir().join(format!("calib-tfm-stage-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    std::fs::create_dir_all(&root).unwrap();
    let cf = root.join("wenyu.json");
    let o = Command::new(env!("CARGO_BIN_EXE_calib"))
        .args(["closures", "export", "wen-yu", "carnahan-starling", "lun1984", "--out"])
        .arg(&cf)
        .output()
        .unwrap();
    assert!(o.status.success());
    let cfg = config_from_json(
        &json!({
            "closures": [cf, root.join("missing.json")],
            "skip_missing": true,
            "scenes": [{"scene": "settled-bed", "overrides": {"nz": 40, "time": 0.2}},
                       {"scene": "settled-bed", "overrides": {"nz": 40, "time": 0.2, "u": 0.03}}],
            "e_comparison": {"scene": "bubbling", "e": [0.8, 0.99], "overrides": {"nx": 6, "nz": 30, "height": 0.3, "width": 0.06, "fill_height": 0.15, "time": 0.2, "frame_dt": 0.05}}
        }),
        "test",
    )
    .unwrap();
    let store = Store::new(root.join("data"));
    let out = run_stage(&cfg, &store, false).unwrap();
    assert!(!out.reused);
    let m = store.manifest("tfm", &out.id).unwrap();
    let sha = sha256_hex(&std::fs::read(&cf).unwrap());
    assert_eq!(m["inputs"][0]["stage"], "closures");
    assert_eq!(m["inputs"][0]["sha256"], sha);
    assert_eq!(m["inputs"].as_array().unwrap().len(), 1);
    for f in ["cases.csv", "cases.parquet", "summary.json", "timeseries_wenyu_settled-bed-0.csv", "timeseries_wenyu_settled-bed-1.parquet",
        "frames/wenyu_bubbling_e0.8_strip.png", "e_comparison/wenyu_e0.8_vs_e0.99.png", "bubbles_wenyu_bubbling_e0.99.csv"] {
        assert!(out.path.join(f).exists(), "missing {f}");
        assert!(m["files"].get(f).is_some(), "manifest lacks {f}");
    }
    let cases = std::fs::read_to_string(out.path.join("cases.csv")).unwrap();
    assert_eq!(cases.lines().count(), 5, "{cases}");
    // the two settled-bed entries are distinct cases (u = 0 and u = 0.03)
    let us: Vec<&str> = cases.lines().skip(1).take(2).map(|l| l.split(',').nth(3).unwrap()).collect();
    assert_eq!(us, ["0.0", "0.03"]);
    assert!(cases.lines().next().unwrap().contains("pressure_drop,gas_pressure_drop,bed_weight_pressure"));
    let again = run_stage(&cfg, &store, false).unwrap();
    assert!(again.reused);
    assert_eq!(again.id, out.id);
    let _ = std::fs::remove_dir_all(&root);
}
