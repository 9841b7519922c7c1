//! Expected cost of a case, for the executor's longest-first order and the
//! makespan model (`calib plan`).
//!
//! - LBM: fluid node updates = L³ (1 − φ) × steps. The box edge L is the
//!   one `build_geometry` makes (d (π N_eq / 6 φ)^(1/3)); steps to
//!   convergence are, as measured in the quick and standard presets
//!   (reports/*/lbm_cases.csv, 160 cases): Stokes a L²/ν with
//!   a = 0.2 (0.1/φ)^0.6 for random arrays (0.06-0.2 measured) and 0.09/φ
//!   for ordered ones (0.2-0.7); finite Re 8 flow-through times L/U
//!   (4-12.5 measured, ramp included), U = Re ν / d; a wall-calibrated run
//!   (RR or a τ⁻ cap) adds its two Stokes runs (×1.1-1.4 measured, 1.25
//!   taken). Capped at max_steps.
//! - LBM with `warm_start` (a ladder of finite-Re cases per geometry):
//!   finite-Re cases cost [`WARM_FINITE_RE`] of their cold cost (the quick
//!   preset's finite-Re cell updates, 1.878·10¹⁰ cold → 9.56·10⁹ warm).
//! - DPM, soft spheres: particle steps = N × steps, steps = (production +
//!   growth time) / dt with dt = t_c/140 (e = 1) or t_c/50 (e < 1) and
//!   t_c ∝ overlap (measured 70 000 steps per unit time at overlap 0.01,
//!   e = 1); the production time, when not fixed, is 12 φ^-1.15
//!   (0.15/μ_target)² (108/N) capped at max_time (fits the quick preset
//!   within a factor 2).
//! - DPM, hard spheres (event-driven): collisions = N ω t / 2 with the
//!   kinetic-theory frequency ω = 24 φ g0 /√π (θ = 1, d = 1), production
//!   time, when not fixed, 200 φ^-1.15 / (N μ_target²) capped at max_time
//!   (quick preset, N = 1000: case times 0.85-2.0× the measured, their sum
//!   1.15×; standard, N = 2000: production times 0.4-0.9× the measured),
//!   each collision costing [`HS_COLLISION`] soft
//!   particle steps (2.2-2.5 µs per collision and core at e = 1 in the quick
//!   preset, 1/1.6·10⁷ s per particle step), × [`HS_INELASTIC`] below e = 1
//!   (the thermostat; 3.4-4.6 µs measured).
//! - Either is replaced by the work a previous run of the same case (same
//!   key in any case log of the stage, e.g. before a code change) measured.
use crate::artifacts::CaseLog;
use crate::closures::rdf::carnahan_starling;
use crate::dpm::case::CaseSpec;
use crate::dpm::params::Engine;
use crate::lbm::case::{CaseConfig, Lattice};
use crate::lbm::solver::Collision;
use serde_json::Value;
use std::collections::BTreeMap;
use std::f64::consts::PI;
use std::path::Path;

/// Box edge of an LBM case (as `build_geometry` sizes it, bidisperse
/// arrays approximately).
pub fn lbm_edge(c: &CaseConfig) -> f64 {
    let n_eq = match c.lattice {
        Lattice::Random => c.params.n_spheres as f64,
        Lattice::Sc => 1.0,
        Lattice::Bcc => 2.0,
        Lattice::Fcc => 4.0,
    };
    (c.d * (PI * n_eq / (6.0 * c.phi)).cbrt()).round().max(4.0)
}

/// Expected time steps of an LBM case.
pub fn lbm_steps(c: &CaseConfig) -> f64 {
    let l = lbm_edge(c);
    let eps = 1.0 - c.phi;
    let steps = if c.re == 0.0 {
        let tau = c.params.tau.unwrap_or(1.0);
        let nu = (tau - 0.5) / 3.0;
        let a = if c.lattice == Lattice::Random { 0.2 * (0.1 / c.phi).powf(0.6) } else { 0.09 / c.phi };
        a * l * l / nu
    } else {
        let tau = c.params.tau.unwrap_or((0.5 + 3.0 * c.params.u_lattice * eps * c.d / c.re).min(1.0));
        let nu = (tau - 0.5) / 3.0;
        let u = c.re * nu / c.d;
        8.0 * l / u
    };
    steps.min(c.params.max_steps as f64)
}

/// Finite-Re cost of a warm-started ladder rung over its cold cost.
pub const WARM_FINITE_RE: f64 = 0.51;

/// Expected fluid-node updates of an LBM case (the executor's cost).
pub fn lbm_cost(c: &CaseConfig) -> f64 {
    let l = lbm_edge(c);
    let calibrated = c.re > 0.0 && (c.params.collision == Collision::Rr || c.params.tau_minus_max.is_some());
    l.powi(3) * (1.0 - c.phi) * lbm_steps(c) * if calibrated { 1.25 } else { 1.0 }
}

/// [`lbm_cost`] in a sweep that warm-starts its finite-Re ladders or not.
pub fn lbm_sweep_cost(c: &CaseConfig, warm_start: bool) -> f64 {
    lbm_cost(c) * if warm_start && c.re > 0.0 { WARM_FINITE_RE } else { 1.0 }
}

/// One hard-sphere collision, in soft-sphere particle steps of time.
pub const HS_COLLISION: f64 = 38.0;
/// Extra cost per collision of the inelastic (thermostatted) hard spheres.
pub const HS_INELASTIC: f64 = 1.7;

/// Expected cost of a DPM case, in soft-sphere particle steps (hard-sphere
/// collisions converted by [`HS_COLLISION`]).
pub fn dpm_cost(s: &CaseSpec) -> f64 {
    if s.engine() == Engine::HardSphere {
        let n = s.params.n as f64;
        let t = s.params.time.unwrap_or_else(|| (200.0 * s.phi.powf(-1.15) / (n * s.params.mu_target.powi(2))).min(s.params.max_time));
        let omega = 24.0 * s.phi * carnahan_starling(s.phi) / PI.sqrt();
        return 0.5 * n * omega * t * HS_COLLISION * if s.e < 1.0 { HS_INELASTIC } else { 1.0 };
    }
    // dt = dt_frac t_c (default 1/140 at e = 1, 1/50 below), t_c proportional to the overlap
    let frac = s.params.dt_frac.unwrap_or(if s.e >= 1.0 { 1.0 / 140.0 } else { 0.02 });
    let per_time = 70_000.0 * (0.01 / s.params.overlap) / (140.0 * frac);
    let t = s.params.time.unwrap_or_else(|| (12.0 * s.phi.powf(-1.15) * (0.15 / s.params.mu_target).powi(2) * (108.0 / s.params.n as f64)).min(s.params.max_time));
    s.params.n as f64 * (t + s.params.t_grow) * per_time
}

/// Work measured by earlier runs, by case key, from every case log of
/// `stage` under `root` (the newest record of a key wins; logs are read
/// in name order). `work` extracts the measure from a record.
pub fn measured(root: &Path, stage: &str, work: &dyn Fn(&Value) -> Option<f64>) -> BTreeMap<String, f64> {
    let mut out = BTreeMap::new();
    let dir = root.join(stage);
    let mut logs: Vec<_> = std::fs::read_dir(&dir)
        .into_iter()
        .flatten()
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.file_name().and_then(|n| n.to_str()).is_some_and(|n| n.ends_with(".cases.jsonl")))
        .collect();
    logs.sort();
    for p in logs {
        if let Ok(log) = CaseLog::open(p) {
            for (k, v) in log.records() {
                if let Some(w) = work(v).filter(|w| w.is_finite() && *w > 0.0) {
                    out.insert(k.clone(), w);
                }
            }
        }
    }
    out
}

/// The plan with each cost replaced by the measured work of the same key.
pub fn refine(plan: &mut [crate::dist::Planned], measured: &BTreeMap<String, f64>) {
    for p in plan.iter_mut() {
        if let Some(w) = measured.get(&p.key) {
            p.cost = *w;
        }
    }
}

/// Measured LBM work of a record (fluid-node updates).
pub fn lbm_record_work(v: &Value) -> Option<f64> {
    v.get("cell_updates").and_then(Value::as_f64)
}

/// Measured DPM work of a record, in the units of [`dpm_cost`] (a
/// hard-sphere record's `steps` are its collisions).
pub fn dpm_record_work(v: &Value) -> Option<f64> {
    let steps = v.get("steps")?.as_f64()?;
    if v.get("engine").and_then(Value::as_str) == Some(Engine::HardSphere.as_str()) {
        let e = v.get("e")?.as_f64()?;
        return Some(steps * HS_COLLISION * if e < 1.0 { HS_INELASTIC } else { 1.0 });
    }
    Some(v.get("n")?.as_f64()? * steps)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dpm::DpmParams;

    #[test]
    fn lbm_model_matches_measured_cases_within_a_factor_two() {
        // (lattice, phi, d, re, collision, u_lattice) -> measured steps, edge (reports/lbm_cases.csv)
        let rows = [
            (Lattice::Random, 0.1, 6.0, 0.0, Collision::Trt, 0.04, 729.0, 26.0),
            (Lattice::Random, 0.4, 10.0, 0.0, Collision::Trt, 0.04, 282.0, 28.0),
            (Lattice::Sc, 0.216, 12.0, 0.0, Collision::Trt, 0.04, 651.0, 16.0),
            (Lattice::Random, 0.4, 16.0, 100.0, Collision::Rr, 0.05, 10262.0, 44.0),
            (Lattice::Random, 0.4, 20.0, 300.0, Collision::Rr, 0.03, 25976.0, 55.0),
        ];
        for (lat, phi, d, re, col, u, steps, edge) in rows {
            let mut c = CaseConfig::new(lat, phi, d, re);
            c.params.collision = col;
            c.params.u_lattice = u;
            c.params.n_spheres = 16;
            assert!((lbm_edge(&c) - edge).abs() <= 1.0, "edge {} vs {edge}", lbm_edge(&c));
            let r = lbm_steps(&c) / steps;
            assert!((0.5..2.0).contains(&r), "{lat:?} phi {phi} re {re}: model/measured steps {r}");
        }
    }

    #[test]
    fn hard_sphere_model_matches_the_quick_preset_within_a_factor_two() {
        // reports/dpm_cases.csv (quick, 21 Dec): (phi, e, wall_s), N = 1000,
        // mu_target 0.04, max_time 2000, two cases at a time on 2 cores
        let rows = [
            (0.05, 1.0, 2.16),
            (0.05, 0.9, 2.64),
            (0.1, 1.0, 3.67),
            (0.1, 0.9, 6.06),
            (0.2, 1.0, 3.75),
            (0.2, 0.9, 8.5),
            (0.3, 1.0, 2.99),
            (0.3, 0.9, 11.36),
            (0.4, 1.0, 6.64),
            (0.4, 0.9, 9.9),
        ];
        let unit = crate::dist::plan::Machine::default().dpm_s_per_particle_step;
        let (mut model, mut measured) = (0.0, 0.0);
        for (phi, e, wall) in rows {
            let params = DpmParams { n: 1000, mu_target: 0.04, max_time: 2000.0, engine: Engine::Auto, ..DpmParams::default() };
            let s = CaseSpec { phi, e, params, ..CaseSpec::default() };
            assert_eq!(s.engine(), Engine::HardSphere);
            let t = dpm_cost(&s) * unit;
            assert!((0.5..2.05).contains(&(t / wall)), "phi {phi} e {e}: model {t} s, measured {wall} s");
            model += t;
            measured += wall;
        }
        assert!((0.8..1.25).contains(&(model / measured)), "stage sum: model {model} s, measured {measured} s");
    }

    #[test]
    fn dpm_model_orders_by_particle_steps() {
        let s = |phi: f64, e: f64| {
            let params = DpmParams { n: 108, overlap: 0.01, mu_target: 0.15, max_time: 500.0, ..DpmParams::default() };
            CaseSpec { phi, e, params, ..CaseSpec::default() }
        };
        // measured (quick): phi 0.05 e 1 -> 2.9e9 particle steps, phi 0.4 e 0.9 -> 6.6e7
        let a = dpm_cost(&s(0.05, 1.0)) / 2.95e9;
        let b = dpm_cost(&s(0.4, 0.9)) / 6.6e7;
        assert!((0.5..2.0).contains(&a) && (0.3..3.0).contains(&b), "{a} {b}");
    }
}
