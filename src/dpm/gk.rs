//! Green-Kubo shear viscosity from per-block stress autocorrelations
//! (conventions.md): μ = V/(10 θ) ∫_0^∞ Σ_ab ⟨P^T_ab(0) P^T_ab(t)⟩ dt over
//! the symmetric traceless pressure tensor, i.e. the three off-diagonal
//! components counted twice plus the three traceless diagonal ones, which
//! averages all five independent components.
//!
//! Plateau rule: t* is the first lag beyond `t_min` (a few contact times,
//! past the collisional peak) at which the block-mean integrand falls below
//! twice its standard error over the blocks (or below zero), capped at
//! `t_max`; μ of each block is its running integral at t*, μ = the block
//! mean and its error the standard error over blocks.
use super::stats::{mean_se, running_integral};

/// One production block: the GK integrand V/(10θ)·ΣC(t) (total stress and
/// kinetic stress only) on the correlator's lag grid.
#[derive(Debug, Clone, PartialEq)]
pub struct GkBlock {
    pub integrand: Vec<f64>,
    pub integrand_kin: Vec<f64>,
}

/// A Green-Kubo estimate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GkEstimate {
    pub mu: f64,
    pub err: f64,
    /// Kinetic-kinetic part at the same plateau time.
    pub mu_kin: f64,
    pub t_plateau: f64,
}

/// Applies the plateau rule to blocks on the common lag grid `lags`.
pub fn gk_estimate(lags: &[f64], blocks: &[GkBlock], t_max: f64, t_min: f64) -> GkEstimate {
    let nl = lags.len();
    let nb = blocks.len();
    if nb == 0 || nl < 2 {
        return GkEstimate { mu: f64::NAN, err: f64::NAN, mu_kin: f64::NAN, t_plateau: f64::NAN };
    }
    let mut i_star = nl - 1;
    for i in 1..nl {
        if lags[i] > t_max {
            i_star = i - 1;
            break;
        }
        if lags[i] < t_min {
            continue;
        }
        let col: Vec<f64> = blocks.iter().map(|b| b.integrand[i]).collect();
        let (m, se) = mean_se(&col);
        if m <= 0.0 || (se.is_finite() && m < 2.0 * se) {
            i_star = i;
            break;
        }
    }
    let t = &lags[..=i_star];
    let per_block = |f: &dyn Fn(&GkBlock) -> &Vec<f64>| -> Vec<f64> {
        blocks.iter().map(|b| *running_integral(t, &f(b)[..=i_star]).last().unwrap_or(&f64::NAN)).collect()
    };
    let tot = per_block(&|b| &b.integrand);
    let kin = per_block(&|b| &b.integrand_kin);
    let (mu, err) = mean_se(&tot);
    let (mu_kin, _) = mean_se(&kin);
    GkEstimate { mu, err, mu_kin, t_plateau: lags[i_star] }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exponential_integrand_plateau() {
        // integrand 2 e^{-t} with block noise: the rule stops where the mean
        // is below 2 s.e. and integrates to ~2
        let lags: Vec<f64> = (0..400).map(|i| i as f64 * 0.05).collect();
        let blocks: Vec<GkBlock> = (0..8)
            .map(|b| {
                let noise = 0.02 * ((b as f64) - 3.5);
                let v: Vec<f64> = lags.iter().map(|t| 2.0 * (-t).exp() + noise).collect();
                GkBlock { integrand: v.clone(), integrand_kin: v }
            })
            .collect();
        let g = gk_estimate(&lags, &blocks, 15.0, 0.0);
        assert!(g.t_plateau > 3.0 && g.t_plateau < 6.0, "{}", g.t_plateau);
        assert!((g.mu - 2.0).abs() < 0.05, "{}", g.mu);
        assert!(g.err > 0.0);
    }
}
