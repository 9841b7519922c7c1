//! Random arrays of non-overlapping spheres in a periodic cube, reproducible
//! from a seed: random sequential addition (RSA) in an enlarged box at a
//! dilute fraction, then compaction by hard-sphere Monte Carlo "shaking"
//! sweeps alternated with affine compressions of the box (each compression as
//! large as the closest pair allows), until the target box edge is reached;
//! then further sweeps to decorrelate from the compression. Reaches
//! phi = 0.5 (and somewhat above) for mono- and bidisperse sets.
use crate::core::rng::{Rng, seeded, uniform};
use crate::core::{CalibError, PeriodicBox, Result};

/// Largest contact ratio max_ij sigma_ij / r_ij over pairs (> 1 means overlap).
fn max_contact(pos: &[[f64; 3]], diam: &[f64], bx: &PeriodicBox) -> f64 {
    let mut m: f64 = 0.0;
    for i in 0..pos.len() {
        for j in i + 1..pos.len() {
            let s = 0.5 * (diam[i] + diam[j]);
            m = m.max(s / bx.dist(pos[i], pos[j]));
        }
    }
    m
}

fn overlaps(i: usize, p: [f64; 3], pos: &[[f64; 3]], diam: &[f64], bx: &PeriodicBox) -> bool {
    for (j, q) in pos.iter().enumerate() {
        if j == i {
            continue;
        }
        let s = 0.5 * (diam[i] + diam[j]);
        if bx.dist(p, *q) < s {
            return true;
        }
    }
    false
}

/// One Monte Carlo sweep with maximal step `delta`; returns the acceptance rate.
fn sweep(pos: &mut [[f64; 3]], diam: &[f64], bx: &PeriodicBox, delta: f64, rng: &mut Rng) -> f64 {
    let mut acc = 0;
    for i in 0..pos.len() {
        let mut p = pos[i];
        for a in 0..3 {
            p[a] += delta * (2.0 * uniform(rng) - 1.0);
        }
        let p = bx.wrap(p);
        if !overlaps(i, p, pos, diam, bx) {
            pos[i] = p;
            acc += 1;
        }
    }
    acc as f64 / pos.len().max(1) as f64
}

/// Centres for spheres of diameters `diam` in a periodic cube of edge `edge`,
/// without overlaps (centre distance >= (d_i + d_j)/2 * (1 + gap)).
/// Deterministic for (seed, stream).
pub fn random_packing(diam: &[f64], edge: f64, gap: f64, seed: u64, stream: u64) -> Result<Vec<[f64; 3]>> {
    let n = diam.len();
    let excl: Vec<f64> = diam.iter().map(|d| d * (1.0 + gap)).collect();
    let v: f64 = excl.iter().map(|d| std::f64::consts::PI * d.powi(3) / 6.0).sum();
    let phi = v / edge.powi(3);
    if phi >= 0.6 {
        return Err(CalibError::invalid("phi (random packing)", phi, "[0, 0.6) including the gap"));
    }
    let mut rng = seeded(seed, 0x5EED_0000 + stream);
    // RSA at phi0 <= 0.2, large spheres first
    let phi0 = phi.min(0.2);
    let mut l = edge * (phi / phi0).cbrt();
    let mut bx = PeriodicBox::cube(l);
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|a, b| excl[*b].partial_cmp(&excl[*a]).unwrap().then(a.cmp(b)));
    let mut pos = vec![[f64::NAN; 3]; n];
    let mut placed: Vec<usize> = Vec::new();
    for &i in &order {
        let mut ok = false;
        for _ in 0..100_000 {
            let p = [uniform(&mut rng) * l, uniform(&mut rng) * l, uniform(&mut rng) * l];
            let clash = placed.iter().any(|&j| bx.dist(p, pos[j]) < 0.5 * (excl[i] + excl[j]));
            if !clash {
                pos[i] = p;
                placed.push(i);
                ok = true;
                break;
            }
        }
        if !ok {
            return Err(CalibError::run_failed("lbm", "random packing", "RSA could not place a sphere"));
        }
    }
    let dmin = excl.iter().cloned().fold(f64::INFINITY, f64::min);
    let mut delta = 0.2 * dmin;
    let mut iters = 0;
    while l > edge {
        let acc = sweep(&mut pos, &excl, &bx, delta, &mut rng);
        delta *= if acc > 0.4 { 1.1 } else { 0.8 };
        delta = delta.clamp(1e-4 * dmin, 0.5 * dmin);
        let m = max_contact(&pos, &excl, &bx);
        // scaling every distance by s keeps all pairs apart iff s >= max sigma/r = m
        let s = m * (1.0 + 1e-12);
        let lnew = (l * s.min(1.0)).max(edge).max(l * 0.95);
        let f = lnew / l;
        for p in pos.iter_mut() {
            for a in 0..3 {
                p[a] *= f;
            }
        }
        l = lnew;
        bx = PeriodicBox::cube(l);
        iters += 1;
        if iters > 200_000 {
            return Err(CalibError::run_failed("lbm", "random packing", format!("compaction stalled at phi = {:.4}", v / l.powi(3))));
        }
    }
    bx = PeriodicBox::cube(edge);
    for _ in 0..200 {
        let acc = sweep(&mut pos, &excl, &bx, delta, &mut rng);
        delta *= if acc > 0.4 { 1.1 } else { 0.8 };
        delta = delta.clamp(1e-4 * dmin, 0.5 * dmin);
    }
    if max_contact(&pos, &excl, &bx) > 1.0 + 1e-9 {
        return Err(CalibError::run_failed("lbm", "random packing", "overlap after compaction"));
    }
    Ok(pos.into_iter().map(|p| bx.wrap(p)).collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reaches_half_without_overlap_and_is_reproducible() {
        let d = vec![1.0; 40];
        let edge = (40.0 * std::f64::consts::PI / 6.0 / 0.5f64).cbrt();
        let a = random_packing(&d, edge, 0.0, 3, 0).unwrap();
        let b = random_packing(&d, edge, 0.0, 3, 0).unwrap();
        let c = random_packing(&d, edge, 0.0, 3, 1).unwrap();
        assert_eq!(a, b);
        assert_ne!(a, c);
        let bx = PeriodicBox::cube(edge);
        assert!(max_contact(&a, &d, &bx) <= 1.0 + 1e-9);
    }
}
