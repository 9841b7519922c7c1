//! Synthetic LBM and DPM artifacts drawn from published laws with seeded
//! noise, shared by the fit and report tests.
#![allow(dead_code)]
use calib::artifacts::{Col, Store, Table};
use calib::closures::{drag, solids};
use calib::core::rng::{normal, seeded};
use serde_json::json;

pub fn store(tag: &str) -> Store {
    let root = std::env::temp_dir().join(format!("calib-fit-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    Store::new(root)
}

pub fn fake_lbm(s: &Store, noise: f64, seed: u64) -> String {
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

pub fn fake_dpm(s: &Store, noise: f64) -> String {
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

