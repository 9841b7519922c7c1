//! Green-Kubo shear viscosity from per-block stress autocorrelations
//! (conventions.md): μ = V/(10 θ) ∫_0^∞ Σ_ab ⟨P^T_ab(0) P^T_ab(t)⟩ dt over
//! the symmetric traceless pressure tensor, i.e. the three off-diagonal
//! components counted twice plus the three traceless diagonal ones, which
//! averages all five independent components.
//!
//! Plateau rule: with I(t) the block-mean running integral and σ_I(t) its
//! standard error over blocks, t1 is the first lag ≥ `t_min` (the caller
//! passes the kinetic-theory relaxation time max(μ0/(n g0), 1/ω), so that
//! the flat stretch between the collisional peak and the slow rise is not
//! taken for the plateau) at which the
//! further increase I(2 t1) − I(t1) is below its own standard error over the
//! blocks (the remaining tail is lost in the noise); the plateau time is
//! t* = 4 t1 (two more doublings, so that a slow tail hidden in the noise is
//! still integrated; capped at `t_max`),
//! μ = I(t*) and its error σ_I(t*), i.e. the spread of the block integrals.
use super::stats::{mean_se, running_integral};

/// One production block: the GK integrand V/(10θ)·ΣC(t) (total stress and
/// kinetic stress only) on the correlator's lag grid.
#[derive(Debug, Clone, PartialEq)]
pub struct GkBlock {
    pub integrand: Vec<f64>,
    pub integrand_kin: Vec<f64>,
}

/// A Green-Kubo estimate.
#[derive(Debug, Clone, PartialEq)]
pub struct GkEstimate {
    pub mu: f64,
    pub err: f64,
    /// Kinetic-kinetic part at the same plateau time.
    pub mu_kin: f64,
    pub t_plateau: f64,
    /// (lag, block-mean running integral, its standard error) up to t_max.
    pub curve: Vec<(f64, f64, f64)>,
}

/// Applies the plateau rule to blocks on the common lag grid `lags`.
pub fn gk_estimate(lags: &[f64], blocks: &[GkBlock], t_max: f64, t_min: f64) -> GkEstimate {
    let nl = lags.len();
    let nb = blocks.len();
    if nb == 0 || nl < 2 {
        return GkEstimate { mu: f64::NAN, err: f64::NAN, mu_kin: f64::NAN, t_plateau: f64::NAN, curve: Vec::new() };
    }
    // usable lags: up to t_max
    let nl = lags.iter().position(|&t| t > t_max).unwrap_or(nl).max(2);
    let t = &lags[..nl];
    let run_tot: Vec<Vec<f64>> = blocks.iter().map(|b| running_integral(t, &b.integrand[..nl])).collect();
    let run_kin: Vec<Vec<f64>> = blocks.iter().map(|b| running_integral(t, &b.integrand_kin[..nl])).collect();
    let stat = |i: usize| mean_se(&run_tot.iter().map(|r| r[i]).collect::<Vec<f64>>());
    let idx_at = |tt: f64| t.iter().position(|&x| x >= tt).unwrap_or(nl - 1);
    let mut i_end = nl - 1;
    for i in 1..nl {
        if t[i] < t_min {
            continue;
        }
        let j = idx_at(2.0 * t[i]);
        if j >= nl - 1 && t[nl - 1] < 2.0 * t[i] {
            break;
        }
        let (dm, ds) = mean_se(&run_tot.iter().map(|r| r[j] - r[i]).collect::<Vec<f64>>());
        if !ds.is_finite() || dm < ds {
            // two more doublings: the slow tail below the noise is kept
            i_end = idx_at(4.0 * t[i]);
            break;
        }
    }
    let (mu, err) = stat(i_end);
    let (mu_kin, _) = mean_se(&run_kin.iter().map(|r| r[i_end]).collect::<Vec<f64>>());
    let curve = (0..nl).map(|i| { let (m, e) = stat(i); (t[i], m, e) }).collect();
    GkEstimate { mu, err, mu_kin, t_plateau: t[i_end], curve }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exponential_integrand_plateau() {
        // integrand 2 e^{-t} with block-to-block noise: the rule stops where
        // the running integral has levelled off within its error, near 2
        let lags: Vec<f64> = (0..400).map(|i| i as f64 * 0.05).collect();
        let blocks: Vec<GkBlock> = (0..8)
            .map(|b| {
                let noise = 0.02 * ((b as f64) - 3.5);
                let v: Vec<f64> = lags.iter().map(|t| 2.0 * (-t).exp() + noise).collect();
                GkBlock { integrand: v.clone(), integrand_kin: v }
            })
            .collect();
        let g = gk_estimate(&lags, &blocks, 15.0, 0.0);
        assert!(g.t_plateau > 2.0 && g.t_plateau < 15.0, "{}", g.t_plateau);
        assert!((g.mu - 2.0).abs() < 0.05, "{}", g.mu);
        assert!(g.err > 0.0);
    }
}
