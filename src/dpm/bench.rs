//! Throughput benchmark of the full velocity-Verlet step (forces from
//! neighbour lists, list rebuilds, kinetic stress): particle-steps per
//! second with 1 and 2 rayon threads, elastic NVE at θ = 1.
use super::contact::{ContactLaw, design_speed, m_eff, stiffness_for_overlap};
use super::sim::Sim;
use crate::core::rng::{normal, seeded, uniform};
use crate::core::{CalibError, PeriodicBox, Range, Result, check_range};
use serde_json::{Value, json};
use std::time::Instant;

/// What to benchmark.
#[derive(Debug, Clone, PartialEq)]
pub struct BenchSpec {
    pub n: usize,
    pub phi: f64,
    pub steps: u64,
}

/// A state without overlaps: a jittered simple-cubic lattice at φ (φ ≤ 0.45),
/// Maxwellian velocities with zero mean at θ = 1.
pub fn lattice_state(n: usize, phi: f64, seed: u64) -> Result<Sim> {
    check_range("phi", phi, Range::open_closed(0.0, 0.45))?;
    let side = (n as f64).cbrt().ceil() as usize;
    let l = (n as f64 * std::f64::consts::PI / (6.0 * phi)).cbrt();
    let a = l / side as f64;
    if a < 1.0 {
        return Err(CalibError::invalid("phi", phi, "a lattice without overlaps"));
    }
    let mut r = seeded(seed, 7);
    let jit = 0.45 * (a - 1.0);
    let mut x = Vec::with_capacity(n);
    'fill: for i in 0..side {
        for j in 0..side {
            for k in 0..side {
                if x.len() == n {
                    break 'fill;
                }
                let c = [i, j, k];
                let mut p = [0.0; 3];
                for q in 0..3 {
                    p[q] = (c[q] as f64 + 0.5) * a + jit * (2.0 * uniform(&mut r) - 1.0);
                }
                x.push(p);
            }
        }
    }
    let mut v: Vec<[f64; 3]> = (0..n).map(|_| [normal(&mut r), normal(&mut r), normal(&mut r)]).collect();
    let mut mean = [0.0; 3];
    for vi in &v {
        for q in 0..3 {
            mean[q] += vi[q] / n as f64;
        }
    }
    for vi in v.iter_mut() {
        for q in 0..3 {
            vi[q] -= mean[q];
        }
    }
    let k = stiffness_for_overlap(0.01, design_speed(1.0, 1e6), 1.0, m_eff(1.0));
    let law = ContactLaw::new(1.0, 1.0, k, 1.0, 0.0)?;
    let dt = 0.02 * law.t_c();
    Ok(Sim::new(law, PeriodicBox::cube(l), dt, x, v, 0.25))
}

fn timed(sim: &mut Sim, steps: u64) -> f64 {
    let t = Instant::now();
    for _ in 0..steps {
        sim.step();
    }
    (steps as f64 * sim.n() as f64) / t.elapsed().as_secs_f64()
}

/// Runs the benchmark; JSON keys particle_steps_per_s (at the pool's thread
/// count), threads, n, scaling_2_over_1, plus the serial and 1/2-thread rates.
pub fn run_bench(spec: &BenchSpec) -> Result<Value> {
    if spec.n < 1000 || spec.n > 5_000_000 {
        return Err(CalibError::invalid("n", spec.n, "[1000, 5000000]"));
    }
    if spec.steps < 10 {
        return Err(CalibError::invalid("steps", spec.steps, "[10, inf)"));
    }
    let base = lattice_state(spec.n, spec.phi, 1)?;
    let mut sim = base.clone();
    // warm-up: 0.2 time units (about two collisions per particle at φ = 0.3),
    // so that the timed steps see the collisional steady state
    sim.parallel = true;
    let warm = (0.2 / sim.dt).ceil() as u64;
    for _ in 0..warm {
        sim.step();
    }
    sim.parallel = false;
    let serial = timed(&mut sim.clone(), spec.steps);
    let rate = |threads: usize| -> Result<f64> {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .map_err(|e| CalibError::Other(format!("thread pool: {e}")))?;
        let mut s = sim.clone();
        s.parallel = true;
        Ok(pool.install(|| timed(&mut s, spec.steps)))
    };
    let r1 = rate(1)?;
    let r2 = rate(2)?;
    let threads = rayon::current_num_threads();
    let mut s = sim.clone();
    s.parallel = threads > 1;
    let r_pool = timed(&mut s, spec.steps);
    Ok(json!({
        "particle_steps_per_s": r_pool,
        "threads": threads,
        "n": spec.n,
        "phi": spec.phi,
        "steps": spec.steps,
        "scaling_2_over_1": r2 / r1,
        "particle_steps_per_s_serial": serial,
        "particle_steps_per_s_1_thread": r1,
        "particle_steps_per_s_2_threads": r2,
        "per_core": r_pool / threads as f64,
        "neighbours_per_particle": sim.list.idx.len() as f64 / sim.n() as f64,
        "contacts_per_particle": sim.sums.contacts as f64 / sim.n() as f64,
        "warmup_steps": warm,
        "note": "full velocity-Verlet step incl. list rebuilds and kinetic stress; elastic, frictionless, dt = t_c/50",
    }))
}
