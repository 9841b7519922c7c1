//! Fit stage wiring: config -> inputs (LBM, DPM artifacts) -> fits ->
//! `data/fit/<id>/closures.json` (calib.closures/v1) + summary + residuals.

use super::data::{self, Dataset, range};
use super::lsq::{FitResult, Model, select};
use super::models::{self, BEETSTRA};
use crate::artifacts::{Col, InputRef, StageOutcome, Store, Table, code_version};
use crate::closures::file::{ClosureSet, SectionSpec, closure_file, section_json};
use crate::closures::{Kind, drag, solids};
use crate::core::time::now_rfc3339;
use crate::core::{CalibError, Result};
use serde::{Deserialize, Serialize};
use serde_json::{Map, Value, json};
use std::path::Path;

/// Fit config as written in `stages/fit.*.json`.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FitConfigFile {
    /// LBM artifact id, or "latest".
    #[serde(default = "latest")]
    pub lbm: String,
    /// DPM artifact id, "latest", or "none" to fit drag only.
    #[serde(default = "latest")]
    pub dpm: String,
    /// Relative error floor added in quadrature to every data point's error.
    #[serde(default = "floor")]
    pub sigma_floor_rel: f64,
}

fn latest() -> String {
    "latest".into()
}
fn floor() -> f64 {
    0.01
}

/// Validated config (inputs still symbolic until resolved against a store).
#[derive(Debug, Clone, PartialEq)]
pub struct FitConfig {
    pub lbm: String,
    pub dpm: Option<String>,
    pub sigma_floor_rel: f64,
}

/// Parses and validates a fit config.
pub fn config_from_json(v: &Value, origin: &str) -> Result<FitConfig> {
    let f: FitConfigFile = serde_json::from_value(v.clone()).map_err(|e| CalibError::bad_file(origin, e.to_string()))?;
    if !(f.sigma_floor_rel > 0.0 && f.sigma_floor_rel < 1.0) {
        return Err(CalibError::invalid("sigma_floor_rel", f.sigma_floor_rel, "(0, 1)"));
    }
    Ok(FitConfig { lbm: f.lbm, dpm: if f.dpm == "none" { None } else { Some(f.dpm) }, sigma_floor_rel: f.sigma_floor_rel })
}

/// Reads a fit config file.
pub fn load_config(path: &Path) -> Result<FitConfig> {
    let v = crate::core::config::read_json(path)?;
    config_from_json(&v, &path.display().to_string())
}

fn resolve(store: &Store, stage: &str, sel: &str) -> Result<InputRef> {
    let id = if sel == "latest" {
        store.latest(stage)?.ok_or_else(|| CalibError::invalid(stage, "latest", format!("an existing {stage} artifact (run `calib {stage} run` first)")))?
    } else {
        sel.to_string()
    };
    if !store.exists(stage, &id) {
        return Err(CalibError::invalid(stage, &id, format!("a complete artifact under {}", store.root.join(stage).display())));
    }
    store.input_ref(stage, &id)
}

fn fit_json(r: &FitResult) -> Value {
    let params: Map<String, Value> = r.params.iter().map(|(k, v)| (k.clone(), json!(v))).collect();
    let errs: Map<String, Value> = r.params.iter().zip(&r.std_errors).map(|((k, _), e)| (k.clone(), json!(e))).collect();
    json!({"model": r.model, "parameters": params, "std_errors": errs, "covariance": r.covariance,
           "chi2": r.chi2, "dof": r.dof, "aicc": r.aicc, "rms_rel": r.rms_rel, "max_rel": r.max_rel,
           "n_points": r.n_points, "iterations": r.iterations})
}

fn selection_json(cands: &[Model], results: &[std::result::Result<FitResult, String>], best: usize) -> Value {
    let list: Vec<Value> = cands.iter().zip(results).map(|(m, r)| match r {
        Ok(f) => json!({"model": m.name, "aicc": f.aicc, "chi2": f.chi2, "n_params": m.params.len(), "rms_rel": f.rms_rel}),
        Err(e) => json!({"model": m.name, "error": e}),
    }).collect();
    json!({"criterion": "AICc = chi2 + 2k + 2k(k+1)/(n-k-1), lowest wins", "selected": cands[best].name, "candidates": list})
}

fn compare(points: &Dataset, laws: &[(&str, &dyn Fn(&[f64]) -> f64)]) -> Value {
    let mut m = Map::new();
    for (name, f) in laws {
        let rels: Vec<f64> = points.points.iter().map(|p| ((f(&p.x) - p.y) / p.y).abs()).collect();
        let n = rels.len().max(1) as f64;
        m.insert(name.to_string(), json!({
            "rms_rel": (rels.iter().map(|r| r * r).sum::<f64>() / n).sqrt(),
            "max_rel": rels.iter().cloned().fold(0.0, f64::max),
        }));
    }
    Value::Object(m)
}

fn quality(r: &FitResult) -> Value {
    json!({"rms_rel": r.rms_rel, "max_rel": r.max_rel, "n_points": r.n_points, "chi2": r.chi2, "dof": r.dof, "aicc": r.aicc, "model": r.model})
}

/// Max relative difference of `f` from `g` on a grid over [lo, hi] (x = [φ] or [φ, Re]).
fn max_dev_1d(f: &dyn Fn(f64) -> f64, g: &dyn Fn(f64) -> f64, lo: f64, hi: f64) -> f64 {
    (0..=50).map(|i| lo + (hi - lo) * i as f64 / 50.0).map(|x| ((f(x) - g(x)) / g(x)).abs()).fold(0.0, f64::max)
}

struct Residuals {
    section: Vec<String>,
    phi: Vec<f64>,
    second: Vec<f64>,
    measured: Vec<f64>,
    sigma: Vec<f64>,
    fitted: Vec<f64>,
}

impl Residuals {
    fn add(&mut self, sec: &str, d: &Dataset, f: &dyn Fn(&[f64]) -> f64) {
        for p in &d.points {
            self.section.push(sec.to_string());
            self.phi.push(p.x[0]);
            self.second.push(p.x.get(1).copied().unwrap_or(0.0));
            self.measured.push(p.y);
            self.sigma.push(p.sigma);
            self.fitted.push(f(&p.x));
        }
    }
}

/// Runs the fit stage.
pub fn run_stage(cfg: &FitConfig, store: &Store, force: bool) -> Result<StageOutcome> {
    let lbm = resolve(store, "lbm", &cfg.lbm)?;
    let dpm = match &cfg.dpm {
        Some(s) => Some(resolve(store, "dpm", s)?),
        None => None,
    };
    let resolved = json!({"lbm": lbm.id, "dpm": dpm.as_ref().map(|d| d.id.clone()), "sigma_floor_rel": cfg.sigma_floor_rel});
    let mut inputs = vec![lbm.clone()];
    inputs.extend(dpm.clone());
    let id = store.id_for("fit", &resolved, &inputs);
    if !force && store.exists("fit", &id) {
        return Ok(StageOutcome { stage: "fit".into(), path: store.path("fit", &id), id, reused: true });
    }
    let t0 = std::time::Instant::now();
    let floor = cfg.sigma_floor_rel;
    let lbm_dir = store.path("lbm", &lbm.id);
    let (stokes, inertial) = data::lbm_drag(&lbm_dir, floor)?;
    let species = data::lbm_species(&lbm_dir, floor)?;
    let mut summary = Map::new();
    let mut sections: Vec<(Kind, Value)> = Vec::new();
    let mut res = Residuals { section: vec![], phi: vec![], second: vec![], measured: vec![], sigma: vec![], fitted: vec![] };

    // ---- drag, Stokes part
    if stokes.points.len() < 3 {
        return Err(CalibError::run_failed("fit", "drag (Stokes)", format!("{} Stokes points in {} (need >= 3 random monodisperse Re = 0 rows)", stokes.points.len(), lbm.id)));
    }
    let sc = models::stokes_candidates();
    let (sb, sres) = select(&sc, &stokes.points, "drag (Stokes)")?;
    let sfit = sres[sb].clone().map_err(|e| CalibError::run_failed("fit", "drag (Stokes)", e))?;
    let sform = sc[sb].name.clone();
    let sp: Vec<f64> = sfit.params.iter().map(|(_, v)| *v).collect();
    let (plo, phi_hi) = range(&stokes, 0);
    let stokes_f = { let (f, p) = (sform.clone(), sp.clone()); move |phi: f64| models::stokes_value(&f, phi, &p) };
    let sfn = stokes_f.clone();
    let vdh_dev = max_dev_1d(&sfn, &drag::vdh2005, plo, phi_hi);
    res.add("drag_stokes", &stokes, &|x| sfn(x[0]));

    // ---- drag, finite Re on top of the fixed Stokes part
    let mut coeffs = BEETSTRA;
    let mut ifit: Option<FitResult> = None;
    let mut ifree: Vec<usize> = vec![];
    let mut isel = Value::Null;
    if inertial.points.len() >= 2 {
        let (sub, frees): (Vec<Model>, Vec<Vec<usize>>) =
            models::inertial_candidates(stokes_f.clone()).into_iter().unzip();
        let (ib, ires) = select(&sub, &inertial.points, "drag (finite Re)")?;
        let f = ires[ib].clone().map_err(|e| CalibError::run_failed("fit", "drag (finite Re)", e))?;
        ifree = frees[ib].clone();
        for (j, &k) in ifree.iter().enumerate() {
            coeffs[k] = f.params[j].1;
        }
        isel = selection_json(&sub, &ires, ib);
        ifit = Some(f);
    }
    let full_drag = { let s = stokes_f.clone(); move |x: &[f64]| s(x[0]) + models::beetstra_inertial(x[0], x[1], coeffs) };
    res.add("drag_finite_re", &inertial, &full_drag);
    let re_hi = if inertial.points.is_empty() { 0.0 } else { range(&inertial, 1).1 };
    let phi_lo_all = if inertial.points.is_empty() { plo } else { plo.min(range(&inertial, 0).0) };
    let phi_hi_all = if inertial.points.is_empty() { phi_hi } else { phi_hi.max(range(&inertial, 0).1) };
    // parameters: Stokes ones, then c1..c4 (fixed ones at Beetstra's values, zero covariance)
    let mut pnames: Vec<String> = sfit.params.iter().map(|(k, _)| k.clone()).collect();
    let mut pvals: Vec<f64> = sp.clone();
    for (k, name) in ["c1", "c2", "c3", "c4"].iter().enumerate() {
        pnames.push(name.to_string());
        pvals.push(coeffs[k]);
    }
    let n = pnames.len();
    let ns = sp.len();
    let mut cov = vec![vec![0.0; n]; n];
    for a in 0..ns {
        for b in 0..ns {
            cov[a][b] = sfit.covariance[a][b];
        }
    }
    if let Some(f) = &ifit {
        for (i, &ka) in ifree.iter().enumerate() {
            for (j, &kb) in ifree.iter().enumerate() {
                cov[ns + ka][ns + kb] = f.covariance[i][j];
            }
        }
    }
    let drag_expr = format!("{} + {}", sc[sb].expression, models::inertial_expression());
    let beet_dev = if ifit.is_some() {
        // max deviation from Beetstra 2007 over the fitted range, Re <= 300
        // over the phi range that has finite-Re data
        let (flo, fhi) = range(&inertial, 0);
        let mut m: f64 = 0.0;
        for i in 0..=20 {
            for j in 0..=20 {
                let phi = flo + (fhi - flo) * i as f64 / 20.0;
                let re = re_hi.min(300.0) * j as f64 / 20.0;
                m = m.max((full_drag(&[phi, re]) / drag::beetstra2007(phi, re) - 1.0).abs());
            }
        }
        Some(m)
    } else {
        None
    };
    let mut all_drag = stokes.clone();
    all_drag.points.extend(inertial.points.iter().cloned());
    let mut extra = Map::new();
    extra.insert("fitted_parameters".into(), json!(sfit.params.iter().map(|(k, _)| k.clone()).chain(ifree.iter().map(|&k| format!("c{}", k + 1))).collect::<Vec<_>>()));
    extra.insert("covariance_order".into(), json!(pnames));
    extra.insert("parameter_errors".into(), json!((0..n).map(|i| (pnames[i].clone(), json!(cov[i][i].sqrt()))).collect::<Map<String, Value>>()));
    extra.insert("model_selection".into(), json!({"stokes": selection_json(&sc, &sres, sb), "finite_re": isel}));
    extra.insert("stokes_fit".into(), fit_json(&sfit));
    extra.insert("finite_re_fit".into(), ifit.as_ref().map(fit_json).unwrap_or(Value::Null));
    extra.insert("comparison".into(), compare(&all_drag, &[
        ("vdh2005/beetstra2007", &|x: &[f64]| drag::beetstra2007(x[0], x.get(1).copied().unwrap_or(0.0))),
        ("ergun", &|x: &[f64]| drag::ergun(x[0], x.get(1).copied().unwrap_or(0.0))),
        ("wen-yu", &|x: &[f64]| drag::wen_yu(x[0], x.get(1).copied().unwrap_or(0.0), 2.65)),
        ("carman", &|x: &[f64]| drag::carman(x[0])),
        ("tenneti2011", &|x: &[f64]| drag::tenneti2011(x[0], x.get(1).copied().unwrap_or(0.0))),
    ]));
    let overall = {
        let rels: Vec<f64> = all_drag.points.iter().map(|p| ((full_drag(&[p.x[0], p.x.get(1).copied().unwrap_or(0.0)]) - p.y) / p.y).abs()).collect();
        json!({"rms_rel": (rels.iter().map(|r| r * r).sum::<f64>() / rels.len() as f64).sqrt(), "max_rel": rels.iter().cloned().fold(0.0, f64::max),
               "n_points": rels.len(), "stokes": quality(&sfit), "finite_re": ifit.as_ref().map(quality)})
    };
    let spec = SectionSpec {
        kind: Kind::Drag,
        form: format!("{sform} + beetstra2007-inertial"),
        expression: drag_expr,
        parameters: pnames.iter().cloned().zip(pvals.iter().cloned()).collect(),
        covariance: cov,
        validity: vec![("phi".into(), phi_lo_all, phi_hi_all), ("Re".into(), 0.0, re_hi)],
        fit_quality: Some(overall),
        reference: format!("fitted by calib to LBM artifact {} (forms of van der Hoef 2005 / Beetstra 2007)", lbm.id),
        extra,
    };
    sections.push((Kind::Drag, section_json(&spec, &|x| full_drag(x))?));
    summary.insert("drag".into(), json!({"stokes_form": sform, "max_rel_dev_from_vdh2005": vdh_dev,
        "max_rel_dev_from_beetstra2007_re_le_300": beet_dev, "phi_range": [phi_lo_all, phi_hi_all], "re_max": re_hi,
        "parameters": pnames.iter().cloned().zip(pvals.iter().map(|v| json!(v))).collect::<Map<String, Value>>()}));

    // ---- bidisperse factor
    let bc = models::bidisperse_candidates();
    if species.points.len() >= 2 {
        let usable: Vec<Model> = bc;
        let (bb, bres) = select(&usable, &species.points, "bidisperse")?;
        let f = bres[bb].clone().map_err(|e| CalibError::run_failed("fit", "bidisperse", e))?;
        let p: Vec<f64> = f.params.iter().map(|(_, v)| *v).collect();
        let m = &usable[bb];
        let fun = |x: &[f64]| (m.f)(x, &p);
        res.add("bidisperse", &species, &fun);
        let (ylo, yhi) = range(&species, 1);
        let (flo, fhi) = range(&species, 0);
        let mut extra = Map::new();
        extra.insert("model_selection".into(), selection_json(&usable, &bres, bb));
        extra.insert("comparison".into(), compare(&species, &[("vdh2005-bidisperse", &|x: &[f64]| drag::bidisperse_factor(x[0], x[1]))]));
        let spec = SectionSpec {
            kind: Kind::Bidisperse,
            form: m.name.clone(),
            expression: m.expression.clone(),
            parameters: f.params.clone(),
            covariance: f.covariance.clone(),
            validity: vec![("phi".into(), flo, fhi), ("y_i".into(), ylo, yhi)],
            fit_quality: Some(quality(&f)),
            reference: format!("tested/refitted against bidisperse LBM runs of {}", lbm.id),
            extra,
        };
        sections.push((Kind::Bidisperse, section_json(&spec, &fun)?));
        summary.insert("bidisperse".into(), json!({"selected": m.name, "rms_rel": f.rms_rel, "n_points": f.n_points}));
    } else {
        summary.insert("bidisperse".into(), json!({"selected": null, "note": format!("{} bidisperse points: not fitted", species.points.len())}));
    }

    // ---- solids pressure and viscosity
    if let Some(dpm) = &dpm {
        let (pdata, vdata) = data::dpm_solids(&store.path("dpm", &dpm.id), floor)?;
        for (kind, d, cands, sec) in [
            (Kind::SolidsPressure, &pdata, models::pressure_candidates(), "solids_pressure"),
            (Kind::SolidsViscosity, &vdata, models::viscosity_candidates(), "solids_viscosity"),
        ] {
            if d.points.len() < 2 {
                return Err(CalibError::run_failed("fit", sec, format!("{} converged DPM points in {}", d.points.len(), dpm.id)));
            }
            let usable: Vec<Model> = cands;
            let (b, r) = select(&usable, &d.points, sec)?;
            let f = r[b].clone().map_err(|e| CalibError::run_failed("fit", sec, e))?;
            let p: Vec<f64> = f.params.iter().map(|(_, v)| *v).collect();
            let m = &usable[b];
            let fun = |x: &[f64]| (m.f)(x, &p);
            res.add(sec, d, &fun);
            let (flo, fhi) = range(d, 0);
            let (elo, ehi) = range(d, 1);
            let refs: Vec<(&str, &dyn Fn(&[f64]) -> f64)> = if kind == Kind::SolidsPressure {
                vec![("carnahan-starling", &|x: &[f64]| solids::pressure_cs(x[0], x[1]))]
            } else {
                vec![
                    ("enskog", &|x: &[f64]| solids::enskog_viscosity(x[0], solids::ENSKOG_C)),
                    ("lun1984", &|x: &[f64]| solids::lun1984_viscosity(x[0], x[1], 1.0)),
                    ("garzo-dufty1999", &|x: &[f64]| solids::garzo_dufty1999_viscosity(x[0], x[1])),
                ]
            };
            // deviation of the fit from the reference at e = 1 over the fitted phi range
            let dev_e1 = (0..=40).map(|i| flo + (fhi - flo) * i as f64 / 40.0).map(|phi| {
                let want = refs[0].1(&[phi, 1.0]);
                (fun(&[phi, 1.0]) / want - 1.0).abs()
            }).fold(0.0, f64::max);
            let mut extra = Map::new();
            extra.insert("model_selection".into(), selection_json(&usable, &r, b));
            extra.insert("comparison".into(), compare(d, &refs));
            extra.insert("parameter_errors".into(), json!(f.params.iter().zip(&f.std_errors).map(|((k, _), e)| (k.clone(), json!(e))).collect::<Map<String, Value>>()));
            let spec = SectionSpec {
                kind,
                form: m.name.clone(),
                expression: m.expression.clone(),
                parameters: f.params.clone(),
                covariance: f.covariance.clone(),
                validity: vec![("phi".into(), flo, fhi), ("e".into(), elo, ehi)],
                fit_quality: Some(quality(&f)),
                reference: format!("fitted by calib to DPM artifact {}", dpm.id),
                extra,
            };
            sections.push((kind, section_json(&spec, &fun)?));
            summary.insert(sec.into(), json!({"selected": m.name, "parameters": f.params.iter().map(|(k, v)| (k.clone(), json!(v))).collect::<Map<String, Value>>(),
                "std_errors": f.std_errors, "rms_rel": f.rms_rel, "max_rel": f.max_rel, "n_points": f.n_points,
                format!("max_rel_dev_from_{}_at_e1", refs[0].0): dev_e1}));
        }
    }

    let provenance: Vec<Value> = inputs.iter().map(|i| json!({"stage": i.stage, "id": i.id, "sha256": i.sha256})).collect();
    let file = closure_file(sections, provenance, &code_version(), &now_rfc3339());
    // what we write must load back and verify
    ClosureSet::from_json(&file, "closures.json (fit output)")?;
    let mut w = store.begin("fit", &id, resolved.clone(), inputs)?;
    w.write_json("closures.json", &file)?;
    let t = Table::new()
        .with("section", Col::Str(res.section))
        .with("phi", Col::F64(res.phi))
        .with("x2", Col::F64(res.second))
        .with("measured", Col::F64(res.measured.clone()))
        .with("sigma", Col::F64(res.sigma))
        .with("fitted", Col::F64(res.fitted.clone()))
        .with("rel_residual", Col::F64(res.fitted.iter().zip(&res.measured).map(|(f, m)| (f - m) / m).collect()));
    w.write_table("residuals", &t)?;
    summary.insert("closures_id".into(), file["id"].clone());
    w.write_json("fit_summary.json", &Value::Object(summary))?;
    w.timing("fit_s", t0.elapsed().as_secs_f64());
    let path = w.commit()?;
    Ok(StageOutcome { stage: "fit".into(), id, path, reused: false })
}
