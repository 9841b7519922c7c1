//! Statistics: block-averaging error bars (Flyvbjerg & Petersen 1989) and
//! the multiple-tau correlator of Ramírez, Sinha, Hernández & Ehrenfeld
//! (J. Chem. Phys. 133, 154103, 2010), as LAMMPS `fix ave/correlate/long`.

/// Standard error of the mean of a correlated series by repeated halving
/// (Flyvbjerg-Petersen). Rule: the largest error estimate over the blocking
/// levels that still hold at least 16 blocks (the estimate grows with block
/// length until blocks are independent, then plateaus). Returns (mean, se).
pub fn block_average(x: &[f64]) -> (f64, f64) {
    let n = x.len();
    if n == 0 {
        return (f64::NAN, f64::NAN);
    }
    let mean = x.iter().sum::<f64>() / n as f64;
    if n < 2 {
        return (mean, f64::INFINITY);
    }
    let mut cur: Vec<f64> = x.to_vec();
    let mut best: f64 = 0.0;
    while cur.len() >= 16 {
        let m = cur.len() as f64;
        let mu = cur.iter().sum::<f64>() / m;
        let var = cur.iter().map(|v| (v - mu).powi(2)).sum::<f64>() / (m - 1.0);
        best = best.max((var / m).sqrt());
        cur = cur.chunks_exact(2).map(|c| 0.5 * (c[0] + c[1])).collect();
    }
    if best == 0.0 && n < 16 {
        let var = x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n as f64 - 1.0);
        best = (var / n as f64).sqrt();
    }
    (mean, best)
}

/// Mean and standard error of independent values (sample std / √n).
pub fn mean_se(x: &[f64]) -> (f64, f64) {
    let n = x.len() as f64;
    let mean = x.iter().sum::<f64>() / n;
    if x.len() < 2 {
        return (mean, f64::INFINITY);
    }
    let var = x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0);
    (mean, (var / n).sqrt())
}

/// Multiple-tau autocorrelator for `nch` channels: level 0 holds the raw
/// samples at lags 0..p−1; level l ≥ 1 holds averages of m^l samples at lags
/// j·m^l, j = p/m..p−1. Memory O(levels·p) per channel.
#[derive(Debug, Clone)]
pub struct MultiTau {
    pub p: usize,
    pub m: usize,
    pub levels: usize,
    pub nch: usize,
    /// shift registers [level][channel][p] (newest at `head`)
    buf: Vec<f64>,
    head: Vec<usize>,
    filled: Vec<usize>,
    acc: Vec<f64>,
    acc_n: Vec<usize>,
    corr: Vec<f64>,
    ncorr: Vec<u64>,
}

impl MultiTau {
    /// A correlator with `p` points per level, averaging `m`, `levels` levels.
    pub fn new(nch: usize, p: usize, m: usize, levels: usize) -> Self {
        assert!(nch <= 16 && m >= 2 && p % m == 0, "MultiTau: nch <= 16, m >= 2, p divisible by m");
        MultiTau {
            p,
            m,
            levels,
            nch,
            buf: vec![0.0; levels * nch * p],
            head: vec![0; levels],
            filled: vec![0; levels],
            acc: vec![0.0; levels * nch],
            acc_n: vec![0; levels],
            corr: vec![0.0; levels * nch * p],
            ncorr: vec![0; levels * p],
        }
    }

    /// Adds one sample (one value per channel).
    pub fn push(&mut self, x: &[f64]) {
        self.push_level(0, x);
    }

    fn push_level(&mut self, l: usize, x: &[f64]) {
        if l >= self.levels {
            return;
        }
        let p = self.p;
        let nch = self.nch;
        let h = (self.head[l] + p - 1) % p;
        self.head[l] = h;
        for c in 0..nch {
            self.buf[(l * nch + c) * p + h] = x[c];
        }
        if self.filled[l] < p {
            self.filled[l] += 1;
        }
        let j0 = if l == 0 { 0 } else { p / self.m };
        for j in j0..self.filled[l] {
            let pos = (h + j) % p;
            self.ncorr[l * p + j] += 1;
            for c in 0..nch {
                let b = (l * nch + c) * p;
                self.corr[b + j] += self.buf[b + h] * self.buf[b + pos];
            }
        }
        // accumulate for the next level
        for c in 0..nch {
            self.acc[l * nch + c] += x[c];
        }
        self.acc_n[l] += 1;
        if self.acc_n[l] == self.m {
            let mut y = [0.0; 16];
            let inv = 1.0 / self.m as f64;
            for c in 0..nch {
                y[c] = self.acc[l * nch + c] * inv;
                self.acc[l * nch + c] = 0.0;
            }
            self.acc_n[l] = 0;
            self.push_level(l + 1, &y[..nch]);
        }
    }

    /// (lag in samples, correlation per channel) for every lag with data,
    /// in increasing lag order.
    pub fn result(&self) -> Vec<(f64, Vec<f64>)> {
        let mut out = Vec::new();
        let p = self.p;
        for l in 0..self.levels {
            let j0 = if l == 0 { 0 } else { p / self.m };
            let scale = (self.m as f64).powi(l as i32);
            for j in j0..p {
                let nc = self.ncorr[l * p + j];
                if nc == 0 {
                    continue;
                }
                let v: Vec<f64> = (0..self.nch).map(|c| self.corr[(l * self.nch + c) * p + j] / nc as f64).collect();
                out.push((j as f64 * scale, v));
            }
        }
        out
    }
}

/// Running trapezoid integral of y(t) on the increasing grid t.
pub fn running_integral(t: &[f64], y: &[f64]) -> Vec<f64> {
    let mut out = Vec::with_capacity(t.len());
    let mut s = 0.0;
    out.push(0.0);
    for i in 1..t.len() {
        s += 0.5 * (y[i] + y[i - 1]) * (t[i] - t[i - 1]);
        out.push(s);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::rng::{normal, seeded};

    #[test]
    fn multitau_matches_direct_for_ar1() {
        // AR(1) x_t = a x_{t-1} + noise: C(k) = a^k/(1-a^2)
        let a: f64 = 0.9;
        let mut r = seeded(3, 0);
        let mut mt = MultiTau::new(1, 16, 2, 12);
        let mut x = 0.0;
        let n = 400_000;
        for _ in 0..n {
            x = a * x + normal(&mut r);
            mt.push(&[x]);
        }
        let res = mt.result();
        let c0 = 1.0 / (1.0 - a * a);
        for (lag, c) in &res {
            if *lag <= 15.0 {
                let exact = a.powf(*lag) * c0;
                assert!((c[0] - exact).abs() < 0.05 * c0, "lag {lag}: {} vs {exact}", c[0]);
            }
        }
        // integral ∫C ≈ c0 (1+a)/(2(1-a)) in the discrete sense; check the running
        // integral of the multi-tau output against Σ_k C(k) − C(0)/2 within 5 %
        let t: Vec<f64> = res.iter().map(|r| r.0).collect();
        let y: Vec<f64> = res.iter().map(|r| r.1[0]).collect();
        let ri = running_integral(&t, &y);
        let k = t.iter().position(|&l| l >= 200.0).unwrap();
        let exact = c0 * (1.0 / (1.0 - a) - 0.5);
        assert!((ri[k] / exact - 1.0).abs() < 0.06, "{} vs {exact}", ri[k]);
    }

    #[test]
    fn blocking_error_of_correlated_series() {
        // AR(1) with a = 0.9: the true s.e. of the mean is σ_x √((1+a)/(1−a)/n)
        let a: f64 = 0.9;
        let mut r = seeded(5, 0);
        let n = 1 << 17;
        let mut xs = Vec::with_capacity(n);
        let mut x = 0.0;
        for _ in 0..n {
            x = a * x + normal(&mut r);
            xs.push(x);
        }
        let (_m, se) = block_average(&xs);
        let sx = (1.0 / (1.0 - a * a)).sqrt();
        let exact = sx * ((1.0 + a) / (1.0 - a) / n as f64).sqrt();
        assert!((se / exact - 1.0).abs() < 0.3, "{se} vs {exact}");
        let naive = sx / (n as f64).sqrt();
        assert!(se > 2.5 * naive);
    }
}
