//! The fit stage end to end on synthetic LBM and DPM artifacts drawn from
//! known laws with seeded noise: the fitted closures must recover the laws
//! within their stated uncertainties, the closure file must load back and
//! reproduce its check values, and a second run must reuse the artifact.
use calib::artifacts::{Col, Store, Table};
use calib::closures::file::ClosureSet;
use calib::closures::{drag, solids};
use calib::core::rng::{normal, seeded};
use calib::fit::stage::{config_from_json, run_stage};
use serde_json::json;

fn store(tag: &str) -> Store {
    let root = std::env::temp_dir().join(format!("calib-fit-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    Store::new(root)
}

fn fake_lbm(s: &Store, noise: f64, seed: u64) -> String {
    let mut rng = seeded(seed, 0);
    let (mut lat, mut comp, mut sr, mut phi, mut re, mut f, mut fe, mut model, mut res, mut nd, mut dv) =
        (vec![], vec![], vec![], vec![], vec![], vec![], vec![], vec![], vec![], vec![], vec![]);
    let mut push = |p: f64, r: f64, v: f64, rng: &mut calib::core::rng::Rng| {
        lat.push("random".to_string());
        comp.push("mono".to_string());
        sr.push(1.0);
        phi.push(p);
        re.push(r);
        f.push(v * (1.0 + noise * normal(rng)));
        fe.push(noise * v);
        model.push("a/d".to_string());
        res.push(0.0);
        nd.push(3i64);
        dv.push("8;12;16".to_string());
    };
    for p in [0.1, 0.2, 0.3, 0.4, 0.5] {
        push(p, 0.0, drag::vdh2005(p), &mut rng);
    }
    for p in [0.2, 0.35, 0.5] {
        for r in [10.0, 50.0, 100.0, 300.0] {
            push(p, r, drag::beetstra2007(p, r), &mut rng);
        }
    }
    // an ordered array row that must be ignored by the fit
    lat.push("sc".into()); comp.push("mono".into()); sr.push(1.0); phi.push(0.3); re.push(0.0); f.push(100.0); fe.push(1.0);
    model.push("a/d".into()); res.push(0.0); nd.push(3); dv.push("8".into());
    let t = Table::new()
        .with("lattice", Col::Str(lat)).with("composition", Col::Str(comp)).with("size_ratio", Col::F64(sr))
        .with("phi", Col::F64(phi)).with("re", Col::F64(re)).with("F_inf", Col::F64(f)).with("F_inf_err", Col::F64(fe))
        .with("model", Col::Str(model)).with("residual", Col::F64(res)).with("n_d", Col::I64(nd)).with("d_values", Col::Str(dv));
    let mut sp = (vec![], vec![], vec![], vec![], vec![], vec![]);
    for p in [0.2, 0.4] {
        for y in [0.75, 1.5] {
            sp.0.push(p); sp.1.push(0.0); sp.2.push(2.0); sp.3.push(y);
            sp.4.push(drag::bidisperse_factor(p, y) * (1.0 + noise * normal(&mut rng))); sp.5.push(noise);
        }
    }
    let species = Table::new().with("phi", Col::F64(sp.0)).with("re", Col::F64(sp.1)).with("size_ratio", Col::F64(sp.2))
        .with("y_i", Col::F64(sp.3)).with("Fi_over_F", Col::F64(sp.4)).with("Fi_over_F_err", Col::F64(sp.5));
    let cfg = json!({"fake": "lbm", "noise": noise, "seed": seed});
    let id = s.id_for("lbm", &cfg, &[]);
    let mut w = s.begin("lbm", &id, cfg, vec![]).unwrap();
    w.write_table("extrapolated", &t).unwrap();
    w.write_table("species", &species).unwrap();
    w.commit().unwrap();
    id
}

fn fake_dpm(s: &Store, noise: f64) -> String {
    let mut rng = seeded(99, 0);
    let mut c: Vec<Vec<f64>> = vec![vec![]; 7];
    for e in [1.0, 0.9, 0.7] {
        for p in [0.05, 0.1, 0.2, 0.3, 0.4] {
            let y = solids::pressure_cs(p, e);
            let mu = solids::garzo_dufty1999_viscosity(p, e);
            c[0].push(p); c[1].push(e); c[2].push(0.0);
            c[3].push(y * (1.0 + noise * normal(&mut rng))); c[4].push(noise * y);
            c[5].push(mu * (1.0 + 2.0 * noise * normal(&mut rng))); c[6].push(2.0 * noise * mu);
        }
    }
    let n = c[0].len();
    let t = Table::new()
        .with("phi", Col::F64(c[0].clone())).with("e", Col::F64(c[1].clone())).with("friction", Col::F64(c[2].clone()))
        .with("y", Col::F64(c[3].clone())).with("y_err", Col::F64(c[4].clone()))
        .with("mu_over_mu0", Col::F64(c[5].clone())).with("mu_over_mu0_err", Col::F64(c[6].clone()))
        .with("converged", Col::Bool(vec![true; n]));
    let cfg = json!({"fake": "dpm", "noise": noise});
    let id = s.id_for("dpm", &cfg, &[]);
    let mut w = s.begin("dpm", &id, cfg, vec![]).unwrap();
    w.write_table("cases", &t).unwrap();
    w.commit().unwrap();
    id
}

#[test]
fn fit_recovers_published_laws_from_synthetic_artifacts() {
    let s = store("recover");
    fake_lbm(&s, 0.02, 1);
    fake_dpm(&s, 0.01);
    let cfg = config_from_json(&json!({"lbm": "latest", "dpm": "latest"}), "test").unwrap();
    let out = run_stage(&cfg, &s, false).unwrap();
    assert!(!out.reused);
    let cs = ClosureSet::load(&out.path.join("closures.json")).unwrap();
    cs.require(&["drag", "bidisperse", "solids_pressure", "solids_viscosity"]).unwrap();
    // Stokes drag within 5 % of van der Hoef 2005 over the data range (2 % noise)
    for p in [0.1, 0.2, 0.3, 0.4, 0.5] {
        let r = cs.drag_f(p, 0.0) / drag::vdh2005(p);
        assert!((r - 1.0).abs() < 0.05, "phi {p}: {r}");
    }
    // finite Re within 8 % of Beetstra 2007
    for p in [0.2, 0.35, 0.5] {
        for re in [10.0, 100.0, 300.0] {
            let r = cs.drag_f(p, re) / drag::beetstra2007(p, re);
            assert!((r - 1.0).abs() < 0.08, "phi {p} Re {re}: {r}");
        }
    }
    // pressure within 3 % of CS at e = 1, viscosity within 10 % of the GD99 data it was drawn from
    for p in [0.1, 0.2, 0.3, 0.4] {
        assert!((cs.pressure_y(p, 1.0) / solids::pressure_cs(p, 1.0) - 1.0).abs() < 0.03);
        assert!((cs.viscosity_ratio(p, 0.9) / solids::garzo_dufty1999_viscosity(p, 0.9) - 1.0).abs() < 0.10);
    }
    // covariance and errors are present and positive for fitted parameters
    let d = &cs.raw["drag"];
    assert!(d["parameter_errors"]["a"].as_f64().unwrap() > 0.0);
    assert!(d["covariance"][0][0].as_f64().unwrap() > 0.0);
    assert!(d["provenance"].is_null() && cs.raw["provenance"]["inputs"].as_array().unwrap().len() == 2);
    // the fitted a is consistent with 10 within 3 sigma
    let a = d["parameters"]["a"].as_f64().unwrap();
    let sa = d["parameter_errors"]["a"].as_f64().unwrap();
    assert!((a - 10.0).abs() < 3.0 * sa + 0.3, "a = {a} +- {sa}");
    // a second run reuses; the summary names the checks of the issue
    let again = run_stage(&cfg, &s, false).unwrap();
    assert!(again.reused && again.id == out.id);
    let summary: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.path.join("fit_summary.json")).unwrap()).unwrap();
    assert!(summary["drag"]["max_rel_dev_from_vdh2005"].as_f64().unwrap() < 0.05);
    let _ = std::fs::remove_dir_all(&s.root);
}

#[test]
fn new_input_gives_new_fit_and_missing_input_is_bad_input() {
    let s = store("ids");
    let cfg = config_from_json(&json!({"lbm": "latest", "dpm": "none"}), "test").unwrap();
    let err = run_stage(&cfg, &s, false).unwrap_err();
    assert_eq!(err.exit_code(), 2, "{err}");
    fake_lbm(&s, 0.02, 1);
    let a = run_stage(&cfg, &s, false).unwrap();
    fake_lbm(&s, 0.02, 2);
    let b = run_stage(&cfg, &s, false).unwrap();
    assert_ne!(a.id, b.id);
    assert!(config_from_json(&json!({"lbm": "latest", "sigma_floor_rel": 2.0}), "t").is_err());
    assert!(config_from_json(&json!({"lbm": "latest", "typo": 1}), "t").is_err());
    let _ = std::fs::remove_dir_all(&s.root);
}
