//! Makespan model of a preset on N nodes × C cores (`calib plan`).
//!
//! Each case's single-core time is its expected work (cost.rs: fluid-node
//! updates, particle steps) times a measured cost per unit of work. The
//! LBM kernel is memory-bound: its per-core cost is scaled by the ratio of
//! the per-core memory bandwidth measured here to the target node's
//! (`mem_bw_gbs` / cores), when that is lower. Cases run one per core
//! (one rank per core, one rayon thread), longest first onto the least
//! loaded core (the executor's dynamic order; LPT, within 4/3 of optimal).
//! A case longer than half the balanced share T = total / (N C) (and than
//! the LBM config's `split_min_s`, or larger than its `max_cells_per_rank`)
//! is split across k = ceil(2 t1 / T) cores (at least 4 z layers each) by
//! the rule the sweeps themselves apply (wide.rs `split_ranks`), with, per step,
//! the halo exchange 2 (latency + 40 L² B / bandwidth) and a reduction of
//! 2 latency log2 k added: t_k = t1 / k + steps × (halo + reduce).
use super::cost;
use super::wide::{Extent, SplitRule, split_ranks};
use crate::dpm::stage::DpmConfig;
use crate::lbm::stage::{LbmConfig, cases};
use crate::core::Result;
use serde::Serialize;
use std::cmp::Reverse;
use std::collections::BinaryHeap;

/// Measured unit costs and the target machine.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Machine {
    pub nodes: usize,
    pub cores: usize,
    /// LBM: core-seconds per fluid-node update, measured here
    pub lbm_s_per_update: f64,
    /// memory bandwidth per core where lbm_s_per_update was measured (GB/s)
    pub here_bw_per_core_gbs: f64,
    /// target node's memory bandwidth (GB/s, STREAM-like)
    pub mem_bw_gbs: f64,
    /// DPM: core-seconds per particle step, measured here
    pub dpm_s_per_particle_step: f64,
    /// network latency (s) and bandwidth (GB/s) between ranks
    pub latency_s: f64,
    pub net_gbs: f64,
}

impl Default for Machine {
    /// Costs measured on this 2-core machine: LBM 62 ns per fluid-node
    /// update and core, the quick preset's whole LBM stage (340 s idle on 2
    /// cores for 1.097·10¹⁰ updates with the list layout and warm-started
    /// ladders, 21 Dec; setup, wall calibration and extrapolation included);
    /// DPM 1.6·10⁷ soft-sphere particle steps per core-second (hard-sphere
    /// collisions converted in cost.rs); STREAM copy 27 GB/s over 2 cores.
    /// Target: 64-core nodes with 300 GB/s, a 2 µs, 10 GB/s network
    /// (InfiniBand class).
    fn default() -> Self {
        Machine {
            nodes: 16,
            cores: 64,
            lbm_s_per_update: 62e-9,
            here_bw_per_core_gbs: 13.5,
            mem_bw_gbs: 300.0,
            dpm_s_per_particle_step: 1.0 / 1.6e7,
            latency_s: 2e-6,
            net_gbs: 10.0,
        }
    }
}

/// One stage's part of the model.
#[derive(Debug, Clone, Serialize)]
pub struct StagePlan {
    pub stage: String,
    pub cases: usize,
    pub core_hours: f64,
    /// longest case on one core (s)
    pub longest_case_s: f64,
    /// cases split across cores, and the largest split
    pub decomposed: usize,
    pub max_ranks_per_case: usize,
    /// halo + reduction share of the split cases' time
    pub comm_fraction: f64,
    pub makespan_s: f64,
    /// what bounds the makespan: "balance" (total / cores) or "longest case"
    pub bound: String,
}

struct Job {
    t1: f64,
    steps: f64,
    edge: f64,
}

impl Job {
    fn extent(&self) -> Extent {
        Extent { cells: self.edge.powi(3), edge: self.edge, secs: self.t1 }
    }
}

/// Schedules `jobs` on the machine's cores, splitting them across cores by
/// the sweeps' own rule (wide.rs [`split_ranks`], every core a worker).
fn schedule(stage: &str, jobs: &[Job], m: &Machine, rule: &SplitRule) -> StagePlan {
    let slots = (m.nodes * m.cores).max(1);
    let total: f64 = jobs.iter().map(|j| j.t1).sum();
    let share = total / slots as f64;
    let comm = |edge: f64, k: usize| {
        let halo = 2.0 * (m.latency_s + 40.0 * edge * edge / (m.net_gbs * 1e9));
        halo + 2.0 * m.latency_s * (k as f64).log2().max(1.0)
    };
    let ext: Vec<Extent> = jobs.iter().map(Job::extent).collect();
    let ranks = split_ranks(&ext, slots, slots, rule);
    let (mut times, mut split, mut kmax, mut comm_s, mut split_s) = (Vec::new(), 0, 1, 0.0, 0.0);
    for (j, &k) in jobs.iter().zip(&ranks) {
        if k > 1 {
            let c = j.steps * comm(j.edge, k);
            let t = j.t1 / k as f64 + c;
            split += 1;
            kmax = kmax.max(k);
            comm_s += c;
            split_s += t;
            times.extend(std::iter::repeat_n(t, k));
        } else {
            times.push(j.t1);
        }
    }
    times.sort_by(|a, b| b.partial_cmp(a).unwrap_or(std::cmp::Ordering::Equal));
    // longest first onto the least loaded core (loads in ns, integer keys)
    let mut heap: BinaryHeap<Reverse<u64>> = (0..slots).map(|_| Reverse(0)).collect();
    for t in &times {
        if let Some(Reverse(l)) = heap.pop() {
            heap.push(Reverse(l + (t * 1e9) as u64));
        }
    }
    let makespan = heap.into_iter().map(|Reverse(l)| l as f64 * 1e-9).fold(0.0, f64::max);
    let longest_after = times.first().copied().unwrap_or(0.0);
    StagePlan {
        stage: stage.into(),
        cases: jobs.len(),
        core_hours: total / 3600.0,
        longest_case_s: jobs.iter().map(|j| j.t1).fold(0.0, f64::max),
        decomposed: split,
        max_ranks_per_case: kmax,
        comm_fraction: if split_s > 0.0 { comm_s / split_s } else { 0.0 },
        makespan_s: makespan,
        bound: if longest_after >= 0.95 * makespan {
            "longest case".into()
        } else if makespan <= 1.1 * share {
            "balance".into()
        } else {
            "packing".into()
        },
    }
}

/// The model for the LBM and DPM sweeps of a preset.
pub fn plan(lbm: &LbmConfig, dpm: &DpmConfig, m: &Machine) -> Result<Vec<StagePlan>> {
    let bw_core = m.mem_bw_gbs / m.cores.max(1) as f64;
    let lbm_cost = m.lbm_s_per_update * (m.here_bw_per_core_gbs / bw_core).max(1.0);
    let lj: Vec<Job> = cases(lbm)
        .iter()
        .map(|c| Job { t1: cost::lbm_sweep_cost(&c.cfg, lbm.warm_start) * lbm_cost, steps: cost::lbm_steps(&c.cfg), edge: cost::lbm_edge(&c.cfg) })
        .collect();
    // DPM cases are not split (no spatial decomposition of the DPM here)
    let dj: Vec<Job> = dpm.cases()?.iter().map(|s| Job { t1: cost::dpm_cost(s) * m.dpm_s_per_particle_step, steps: 0.0, edge: 0.0 }).collect();
    // the LBM sweep's split knobs; DPM cases have no z layers (edge 0): never split
    let rule = SplitRule { max_cells_per_rank: lbm.max_cells_per_rank.map(|c| c as f64), min_split_s: lbm.split_min_s };
    let mut out = vec![schedule("lbm", &lj, m, &rule), schedule("dpm", &dj, m, &rule)];
    // both sweeps in one queue (they are independent): not what `calibrate`
    // does today (stages in sequence), what it could do
    let both: Vec<Job> = lj.into_iter().chain(dj).collect();
    let mut one = schedule("one queue", &both, m, &rule);
    one.stage = "lbm+dpm in one queue".into();
    let total = out.iter().map(|s| s.makespan_s).sum();
    out.push(StagePlan {
        stage: "total".into(),
        cases: out.iter().map(|s| s.cases).sum(),
        core_hours: out.iter().map(|s| s.core_hours).sum(),
        longest_case_s: out.iter().map(|s| s.longest_case_s).fold(0.0, f64::max),
        decomposed: out.iter().map(|s| s.decomposed).sum(),
        max_ranks_per_case: out.iter().map(|s| s.max_ranks_per_case).max().unwrap_or(1),
        comm_fraction: 0.0,
        makespan_s: total,
        bound: "stages in sequence".into(),
    });
    out.push(one);
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn schedule_balances_and_splits_the_longest() {
        let m = Machine { nodes: 1, cores: 4, latency_s: 0.0, ..Machine::default() };
        let jobs: Vec<Job> = [4.0, 1.0, 1.0, 1.0, 1.0].iter().map(|&t| Job { t1: t, steps: 0.0, edge: 64.0 }).collect();
        let rule = SplitRule { max_cells_per_rank: None, min_split_s: 0.0 };
        let p = schedule("x", &jobs, &m, &rule);
        // total 8 over 4 cores: the 4 s case is split in 4 (1 s each), everything fits in 2 s
        assert_eq!((p.decomposed, p.max_ranks_per_case), (1, 4));
        assert!((p.makespan_s - 2.0).abs() < 1e-6, "{}", p.makespan_s);
        assert_eq!(p.bound, "balance");
        // a box of 4 layers cannot be split: bounded by the longest case
        let jobs: Vec<Job> = [4.0, 1.0].iter().map(|&t| Job { t1: t, steps: 0.0, edge: 4.0 }).collect();
        let p = schedule("x", &jobs, &m, &rule);
        assert_eq!(p.bound, "longest case");
        assert!((p.makespan_s - 4.0).abs() < 1e-6);
    }
}
