//! The report from synthetic artifacts: every promised figure exists as
//! SVG (with its text) and PNG, the page names Ergun and Wen-Yu, and the
//! closure table carries the fitted parameters with errors.
mod common;
use calib::fit::stage::{config_from_json, run_stage};
use calib::report::build::build;
use common::{fake_dpm, fake_lbm, store};

#[test]
fn report_has_the_promised_figures() {
    let s = store("report");
    fake_lbm(&s, 0.02, 3);
    fake_dpm(&s, 0.01);
    let cfg = config_from_json(&serde_json::json!({"lbm": "latest", "dpm": "latest"}), "t").unwrap();
    run_stage(&cfg, &s, false).unwrap();
    let out = s.root.join("reports");
    let r = build(&s, &out, &|_, _, _, _| Ok(())).unwrap();
    for stem in ["drag_stokes", "drag_re", "drag_parity", "drag_residuals_phi", "drag_residuals_re", "solids_pressure", "solids_viscosity_0"] {
        assert!(r.figures.iter().any(|f| f == stem), "missing {stem}: {:?}", r.figures);
        let svg = std::fs::read_to_string(out.join(format!("{stem}.svg"))).unwrap();
        assert!(svg.contains("<text"), "{stem}.svg has no text");
        assert!(std::fs::metadata(out.join(format!("{stem}.png"))).unwrap().len() > 5000);
    }
    let stokes = std::fs::read_to_string(out.join("drag_stokes.svg")).unwrap();
    assert!(stokes.contains("Ergun") && stokes.contains("Wen-Yu") && stokes.contains("van der Hoef 2005") && stokes.contains("Carman"));
    let html = std::fs::read_to_string(out.join("index.html")).unwrap();
    assert!(html.contains("drag_stokes.svg") && html.contains("+-"));
    assert!(std::fs::read_to_string(out.join("index.md")).unwrap().contains("Fitted closures"));
    if std::env::var("CALIB_KEEP_REPORT").is_err() {
        let _ = std::fs::remove_dir_all(&s.root);
    } else {
        eprintln!("report kept in {}", out.display());
    }
}
