//! Kernel throughput (`calib lbm bench`): the fused stream-collide sweep on an
//! all-fluid periodic N^3 box (TRT, nonlinear equilibrium, Guo forcing), and
//! the machine's STREAM-copy bandwidth measured here with a simple parallel
//! copy loop (b[i] = a[i], counted as 16 bytes per element as STREAM does).
//! Useful traffic of one node update: 2 * 19 * 8 = 304 bytes (read and write
//! every population once; write-allocate not counted, as in STREAM).
use super::geometry::Geometry;
use super::lattice::Q;
use super::solver::{Boundary, Collision, Solver, SolverParams};
use crate::core::{CalibError, Result};
use rayon::prelude::*;
use serde_json::{Value, json};
use std::time::Instant;

/// What to measure.
#[derive(Debug, Clone, PartialEq)]
pub struct BenchConfig {
    /// box edge N
    pub edge: usize,
    /// measured steps
    pub steps: usize,
    /// threads (None = rayon default)
    pub threads: Option<usize>,
}

/// STREAM copy bandwidth in GB/s (best of `reps`) over arrays of `n` f64.
pub fn stream_copy_gbs(n: usize, reps: usize) -> f64 {
    let a = vec![1.0f64; n];
    let mut b = vec![0.0f64; n];
    let chunk = (n / (4 * rayon::current_num_threads().max(1))).max(4096);
    let mut best = f64::INFINITY;
    for _ in 0..reps {
        let t = Instant::now();
        b.par_chunks_mut(chunk).zip(a.par_chunks(chunk)).for_each(|(d, s)| d.copy_from_slice(s));
        best = best.min(t.elapsed().as_secs_f64());
    }
    std::hint::black_box(&b);
    16.0 * n as f64 / best / 1e9
}

/// Runs the benchmark; returns the JSON object of `calib lbm bench`.
pub fn run_bench(cfg: &BenchConfig) -> Result<Value> {
    if !(8..=400).contains(&cfg.edge) {
        return Err(CalibError::invalid("cells", cfg.edge, "[8, 400]"));
    }
    if cfg.steps == 0 || cfg.steps > 100_000 {
        return Err(CalibError::invalid("steps", cfg.steps, "[1, 100000]"));
    }
    let threads = cfg.threads.unwrap_or_else(rayon::current_num_threads);
    if threads == 0 || threads > 256 {
        return Err(CalibError::invalid("threads", threads, "[1, 256]"));
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| CalibError::Other(format!("thread pool: {e}")))?;
    pool.install(|| {
        let n = cfg.edge;
        let geom = Geometry::new(n, n, n, vec![], false);
        let params =
            SolverParams { tau: 0.8, magic: 3.0 / 16.0, collision: Collision::Trt, boundary: Boundary::Bounceback, linear: false, mass_correction: false };
        let mut s = Solver::new(geom, params, [1e-6, 0.0, 0.0]);
        for _ in 0..3 {
            s.step();
        }
        let mut best = f64::INFINITY;
        let reps = 3;
        for _ in 0..reps {
            let t = Instant::now();
            for _ in 0..cfg.steps.div_ceil(reps) {
                s.step();
            }
            best = best.min(t.elapsed().as_secs_f64() / cfg.steps.div_ceil(reps) as f64);
        }
        let cells = (n * n * n) as f64;
        let mlups = cells / best / 1e6;
        let bytes = 2.0 * Q as f64 * 8.0;
        // 2 x 64 MiB arrays: far larger than the caches
        let stream = stream_copy_gbs(8 << 20, 10);
        let gbs = mlups * 1e6 * bytes / 1e9;
        Ok(json!({
            "mlups": mlups,
            "precision": "f64",
            "bytes_per_cell_update": bytes,
            "threads": threads,
            "cells": n,
            "lattice_nodes": cells,
            "kernel": "two-grid fused pull, SoA, TRT + Guo",
            "kernel_gbs": gbs,
            "stream_copy_gbs": stream,
            "fraction_of_stream": gbs / stream,
            "seconds_per_step": best,
        }))
    })
}
