//! The sweep stage `calib lbm run --config stages/lbm.<preset>.json`:
//! config file -> `LbmConfig` (serde, deny_unknown_fields, defaults filled)
//! -> the list of cases -> run in parallel (each case also parallel inside,
//! rayon nests) with per-case resume (CaseLog) and a progress bar ->
//! artifact data/lbm/<id>/ with cases, extrapolated, species (and
//! stability) tables (see tables.rs for the columns).
use super::case::{CaseConfig, CaseResult, Lattice, Termination, WallCache, Warm, d_seed, run_case, run_case_warm};
use super::stepper;
use super::params::LbmParams;
use super::tables;
use crate::artifacts::{StageOutcome, Store};
use crate::core::{CalibError, Result};
use crate::dist::{self, CaseLine, Extent, Planned, SplitRule, Transport, Wide, cost, decomp};
use serde::{Deserialize, Serialize};
use serde_json::Value;
use std::path::Path;
use std::rc::Rc;

fn d_real() -> u64 {
    1
}
fn d_role() -> String {
    "fit".into()
}
fn d_re() -> Vec<f64> {
    vec![0.0]
}
fn d_split_min_s() -> f64 {
    600.0
}

/// One block of the sweep: the product phi x re x d x realisations.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepGroup {
    pub name: String,
    /// "fit" groups are extrapolated into extrapolated.csv; "study" groups
    /// (error against cost of schemes) only appear in cases.csv
    #[serde(default = "d_role")]
    pub role: String,
    pub lattice: Lattice,
    pub phi: Vec<f64>,
    #[serde(default = "d_re")]
    pub re: Vec<f64>,
    pub d: Vec<f64>,
    #[serde(default = "d_real")]
    pub realisations: u64,
    /// scheme, convergence and array parameters of every case of the group
    /// (defaults: LbmParams::default())
    #[serde(flatten)]
    pub params: LbmParams,
}

/// The stage configuration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LbmConfig {
    #[serde(default)]
    pub preset: String,
    #[serde(default = "d_seed")]
    pub seed: u64,
    pub groups: Vec<SweepGroup>,
    /// run the built-in stiff/extreme cases into stability.csv
    #[serde(default)]
    pub stability: bool,
    /// run the finite-Re cases of one geometry (any group) as one task, a
    /// ladder in increasing Re, each case started from the converged field
    /// of the one before (the first from the Stokes reference run of the
    /// wall calibration, when the ladder needs one) and the Stokes runs of
    /// the calibration shared (wall.rs `WallCache`); the convergence test
    /// is unchanged. List layout only (others start cold). In the id when
    /// true (the results differ from cold starts within the tolerance)
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub warm_start: bool,
    /// MPI sweeps: a case of more lattice cells than this is split across
    /// ceil(cells / max) worker ranks (decomp.rs); none: no memory limit.
    /// Scheduling only, so not part of the artifact's id (not serialised).
    #[serde(default, skip_serializing)]
    pub max_cells_per_rank: Option<u64>,
    /// MPI sweeps: a case expected to take longer than this on one core
    /// (s, cost model × the plan's unit cost) and longer than half the
    /// balanced share is split as `calib plan` models it (dist/wide.rs).
    /// Not part of the id either.
    #[serde(default = "d_split_min_s", skip_serializing)]
    pub split_min_s: f64,
}

/// One case of the sweep with its group.
#[derive(Debug, Clone)]
pub struct SweepCase {
    pub group: usize,
    pub phi_nominal: f64,
    pub cfg: CaseConfig,
}

/// Most cases one sweep may list.
pub const MAX_CASES: u64 = 10_000;

/// Reads and validates a config file.
pub fn load_config(path: &Path) -> Result<LbmConfig> {
    let v = crate::core::config::read_json(path)?;
    config_from_json(&v, &path.display().to_string())
}

/// Parses and validates a config value (every case is range-checked).
pub fn config_from_json(v: &Value, origin: &str) -> Result<LbmConfig> {
    let cfg: LbmConfig = serde_json::from_value(v.clone()).map_err(|e| CalibError::bad_file(origin, e.to_string()))?;
    if cfg.groups.is_empty() {
        return Err(CalibError::bad_file(origin, "groups: at least one sweep group"));
    }
    if let Some(m) = cfg.max_cells_per_rank.filter(|m| *m < 64) {
        return Err(CalibError::invalid("max_cells_per_rank", m, ">= 64 (4^3 cells)"));
    }
    if !(cfg.split_min_s.is_finite() && cfg.split_min_s >= 0.0) {
        return Err(CalibError::invalid("split_min_s", cfg.split_min_s, "[0, inf) seconds"));
    }
    for g in &cfg.groups {
        if g.role != "fit" && g.role != "study" {
            return Err(CalibError::invalid("role", &g.role, "fit | study"));
        }
        if g.phi.is_empty() || g.d.is_empty() || g.re.is_empty() || g.realisations == 0 {
            return Err(CalibError::bad_file(origin, format!("group {}: phi, re, d and realisations must be non-empty", g.name)));
        }
    }
    // bound the sweep before listing it (a typo such as realisations = 1e15)
    let n: u64 = cfg.groups.iter().fold(0, |t, g| t.saturating_add([g.phi.len(), g.re.len(), g.d.len()].iter().fold(g.realisations, |p, &k| p.saturating_mul(k as u64))));
    if n > MAX_CASES {
        return Err(CalibError::invalid("groups", format!("{n} cases"), format!("at most {MAX_CASES} cases per sweep")));
    }
    for c in cases(&cfg) {
        c.cfg.validate()?;
    }
    Ok(cfg)
}

/// The cases of a config, in a deterministic order.
pub fn cases(cfg: &LbmConfig) -> Vec<SweepCase> {
    let mut out = Vec::new();
    for (gi, g) in cfg.groups.iter().enumerate() {
        for &phi in &g.phi {
            for &re in &g.re {
                for &d in &g.d {
                    for r in 0..g.realisations {
                        let mut c = CaseConfig::new(g.lattice, phi, d, re);
                        c.params = g.params.clone();
                        c.seed = cfg.seed;
                        // ordered lattices: realisation 0 is the centred array, others offset
                        c.realisation = if g.lattice == Lattice::Random { r } else { r + u64::from(g.realisations > 1) };
                        out.push(SweepCase { group: gi, phi_nominal: phi, cfg: c });
                    }
                }
            }
        }
    }
    out
}

fn case_key(c: &CaseConfig) -> String {
    serde_json::to_string(c).unwrap_or_default()
}

/// What the cases of one Re ladder share: the case with its Re, scheme,
/// relaxation, convergence and budget fields set to the defaults (the
/// geometry, boundary, flow direction, layout and precision remain).
fn ladder_key(c: &CaseConfig) -> String {
    let d = LbmParams::default();
    let mut k = c.clone();
    k.re = 0.0;
    k.params = LbmParams { collision: d.collision, tau: None, tol: d.tol, max_steps: d.max_steps, u_lattice: d.u_lattice, re_tol: d.re_tol, window_flow_through: d.window_flow_through, tau_minus_max: None, bulk_tau: None, ghost_tau: None, ..c.params.clone() };
    case_key(&k)
}

/// The tasks of a sweep, each a list of case indices run in order: one
/// case each, or with `warm_start` the finite-Re cases of one geometry as
/// a ladder in increasing Re (ties in case order); tasks in order of their
/// first case.
pub fn tasks(cfg: &LbmConfig, all: &[SweepCase]) -> Vec<Vec<usize>> {
    let mut out: Vec<Vec<usize>> = Vec::new();
    let mut ladder: std::collections::BTreeMap<String, usize> = Default::default();
    for (i, c) in all.iter().enumerate() {
        if !(cfg.warm_start && c.cfg.re > 0.0) {
            out.push(vec![i]);
            continue;
        }
        match ladder.entry(ladder_key(&c.cfg)) {
            std::collections::btree_map::Entry::Occupied(e) => out[*e.get()].push(i),
            std::collections::btree_map::Entry::Vacant(e) => {
                e.insert(out.len());
                out.push(vec![i]);
            }
        }
    }
    for t in out.iter_mut() {
        t.sort_by(|&a, &b| all[a].cfg.re.total_cmp(&all[b].cfg.re).then(a.cmp(&b)));
    }
    out
}

/// Whether a case's drag is wall-calibrated by Stokes runs (wall.rs).
fn calibrated(c: &CaseConfig) -> bool {
    c.re > 0.0 && (c.params.collision == super::solver::Collision::Rr || c.params.tau_minus_max.is_some())
}

/// Runs one task: a single case cold, or a ladder (see `tasks`), each case
/// warm-started from the last converged state, the first from the Stokes
/// reference run when a case of the ladder is calibrated.
fn run_task(all: &[SweepCase], task: &[usize]) -> Vec<CaseResult> {
    let fail = |i: usize, e: CalibError| failed_result(&all[i].cfg, e.to_string());
    if let [i] = task {
        return vec![run_case(&all[*i].cfg).unwrap_or_else(|e| fail(*i, e))];
    }
    let mut cache = WallCache::shared();
    let mut warm: Option<Warm> = None;
    let mut pre_s = 0.0;
    let mut pre_cu = 0.0;
    if let Some(&i) = task.iter().find(|&&i| calibrated(&all[i].cfg)) {
        let c = &all[i].cfg;
        if let Ok((r, w, _)) = cache.reference(c, &stepper::serial(c.params.layout, c.params.precision)) {
            warm = w;
            (pre_s, pre_cu) = (r.wall_s, r.cell_updates);
        }
    }
    let mut out = Vec::with_capacity(task.len());
    for &i in task {
        let c = &all[i].cfg;
        let make = stepper::serial(c.params.layout, c.params.precision);
        let mut r = match run_case_warm(c, &make, warm.as_ref(), &mut cache, true) {
            Ok((r, w)) => {
                if w.is_some() {
                    warm = w;
                }
                r
            }
            Err(e) => fail(i, e),
        };
        // the shared reference Stokes run is counted by the first case
        r.wall_s += std::mem::take(&mut pre_s);
        r.cell_updates += std::mem::take(&mut pre_cu);
        r.mlups = r.cell_updates / r.wall_s.max(1e-9) / 1e6;
        out.push(r);
    }
    out
}

fn failed_result(c: &CaseConfig, msg: String) -> CaseResult {
    CaseResult {
        lattice: c.lattice.name().into(),
        composition: if c.bidisperse() { "bi".into() } else { "mono".into() },
        size_ratio: c.params.size_ratio,
        phi: c.phi,
        d: c.d,
        cells: 0,
        n_spheres: 0,
        re_target: c.re,
        re: f64::NAN,
        tau: c.params.tau.unwrap_or(f64::NAN),
        collision: c.params.collision.name().into(),
        boundary: c.params.boundary.name().into(),
        layout: c.params.layout.name().into(),
        precision: c.params.precision.name().into(),
        seed: c.seed,
        realisation: c.realisation,
        f: None,
        k: None,
        f_mem_over_body: None,
        f_std: None,
        species: vec![],
        steps: 0,
        converged: false,
        termination: Termination::Rejected,
        message: msg,
        wall_s: 0.0,
        cell_updates: 0.0,
        mlups: 0.0,
        g: f64::NAN,
        u_max: f64::NAN,
        magic: c.params.magic,
        bulk_tau: c.bulk_tau_eff(),
        stokes_ratio: f64::NAN,
    }
}

/// A case as the log names it.
fn case_what(c: &CaseConfig) -> String {
    format!("{} {} phi={} d={} re={} r{}", c.lattice.name(), c.params.collision.name(), c.phi, c.d, c.re, c.realisation)
}

/// A case's result as the log gives it.
fn case_outcome(r: &CaseResult) -> String {
    match r.f {
        Some(f) if r.converged => format!("F = {f:.4}, converged ({} steps)", r.steps),
        Some(f) => format!("F = {f:.4}, not converged ({})", r.message),
        None => format!("failed ({})", r.message),
    }
}

/// Measured work of a task's record (cell updates; a ladder's record is
/// the list of its cases).
fn lbm_task_work(v: &Value) -> Option<f64> {
    match v.as_array() {
        Some(a) => a.iter().map(cost::lbm_record_work).sum(),
        None => cost::lbm_record_work(v),
    }
}

/// Ranks each task of the sweep asks on a world of `size` ranks
/// (dist::split_ranks: the memory and makespan rules of the config).
fn split_plan(cfg: &LbmConfig, all: &[SweepCase], tasks: &[Vec<usize>], plan: &[Planned], size: usize) -> Vec<usize> {
    let unit = dist::plan::Machine::default().lbm_s_per_update;
    let ext: Vec<Extent> = tasks
        .iter()
        .zip(plan)
        .map(|(t, p)| {
            let edge = t.iter().map(|&i| cost::lbm_edge(&all[i].cfg)).fold(0.0, f64::max);
            Extent { cells: edge.powi(3), edge, secs: p.cost * unit }
        })
        .collect();
    let rule = SplitRule { max_cells_per_rank: cfg.max_cells_per_rank.map(|m| m as f64), min_split_s: cfg.split_min_s };
    dist::split_ranks(&ext, size.saturating_sub(1), size * rayon::current_num_threads(), &rule)
}

/// Runs the sweep (reusing a complete artifact unless `force`). Under MPI
/// every rank calls this; the cases are shared out by the executor
/// (src/dist/exec.rs) and only rank 0 writes the artifact.
pub fn run_stage(cfg: &LbmConfig, store: &Store, force: bool) -> Result<StageOutcome> {
    let resolved = serde_json::to_value(cfg)?;
    let id = store.id_for("lbm", &resolved, &[]);
    if dist::root_decides(store.exists("lbm", &id) && !force) {
        return Ok(StageOutcome { stage: "lbm".into(), id: id.clone(), path: store.path("lbm", &id), reused: true });
    }
    let t0 = std::time::Instant::now();
    let all = cases(cfg);
    let tasks = tasks(cfg, &all);
    // a one-case task keeps the case's key (and its measured cost)
    let mut plan: Vec<Planned> = tasks
        .iter()
        .map(|t| Planned {
            key: t.iter().map(|&i| case_key(&all[i].cfg)).collect::<Vec<_>>().join("\n"),
            cost: t.iter().map(|&i| cost::lbm_sweep_cost(&all[i].cfg, cfg.warm_start)).sum(),
        })
        .collect();
    cost::refine(&mut plan, &cost::measured(&store.root, "lbm", &lbm_task_work));
    let mut log = store.case_log("lbm", &id)?;
    let run = |t: usize| Ok(run_task(&all, &tasks[t]));
    let describe = |t: usize, r: &Vec<CaseResult>| CaseLine {
        what: tasks[t].iter().map(|&i| case_what(&all[i].cfg)).collect::<Vec<_>>().join(" | "),
        secs: r.iter().map(|r| r.wall_s).sum(),
        result: r.iter().map(case_outcome).collect::<Vec<_>>().join(" | "),
    };
    // under MPI: the cases too large or too long for one rank, decomposed over a group
    // (on the case's own layout and precision; the cases of a ladder start cold there)
    let run_split = |t: usize, w: Rc<dyn Transport>| {
        Ok(tasks[t]
            .iter()
            .map(|&i| decomp::run_case_decomposed(&all[i].cfg, w.clone()).map(|(r, _)| r).unwrap_or_else(|e| failed_result(&all[i].cfg, e.to_string())))
            .collect::<Vec<_>>())
    };
    let wide = dist::current().map(|w| Wide { ranks: split_plan(cfg, &all, &tasks, &plan, w.size()), run: &run_split });
    let Some(done) = dist::execute_wide("lbm", &plan, &mut log, true, run, &describe, wide.as_ref())? else {
        // an MPI rank other than 0: its cases went to rank 0
        return Ok(StageOutcome { stage: "lbm".into(), id: id.clone(), path: store.path("lbm", &id), reused: false });
    };
    let sweep_s = t0.elapsed().as_secs_f64();
    // back into case order
    let mut slots: Vec<Option<CaseResult>> = vec![None; all.len()];
    for (t, rs) in tasks.iter().zip(done) {
        for (&i, r) in t.iter().zip(rs) {
            slots[i] = Some(r);
        }
    }
    let res: Vec<CaseResult> = slots.into_iter().enumerate().map(|(i, r)| r.unwrap_or_else(|| failed_result(&all[i].cfg, "no result".into()))).collect();

    let stab = if cfg.stability { tables::stability_cases() } else { Vec::new() };
    let ts = std::time::Instant::now();
    let stab_res: Vec<(String, String, std::result::Result<CaseResult, String>)> = stab
        .into_iter()
        .map(|(name, what, c)| {
            let r = run_case(&c).map_err(|e| e.to_string());
            (name, what, r)
        })
        .collect();
    let stab_s = ts.elapsed().as_secs_f64();

    let mut w = store.begin("lbm", &id, resolved, vec![])?;
    w.write_table("cases", &tables::cases_table(cfg, &all, &res))?;
    w.write_table("extrapolated", &tables::extrapolated_table(cfg, &all, &res))?;
    w.write_table("species", &tables::species_table(cfg, &all, &res))?;
    if cfg.stability {
        w.write_table("stability", &tables::stability_table(&stab_res))?;
    }
    let cu: f64 = res.iter().map(|r| r.cell_updates).sum();
    let busy: f64 = res.iter().map(|r| r.wall_s).sum();
    w.timing("sweep_s", sweep_s);
    w.timing("stability_s", stab_s);
    w.set_extra(
        "summary",
        serde_json::json!({
            "cases": res.len(),
            "converged": res.iter().filter(|r| r.converged).count(),
            "cell_updates": cu,
            "case_wall_s_sum": busy,
            "seconds_per_cell_update": if cu > 0.0 { sweep_s / cu } else { 0.0 },
            "threads": rayon::current_num_threads(),
        }),
    );
    let path = w.commit()?;
    Ok(StageOutcome { stage: "lbm".into(), id, path, reused: false })
}
