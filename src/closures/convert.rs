//! Conversions between the drag normalisations of conventions.md.
//! F is canonical; ε = 1 − φ, Re superficial.
//!
//! | quantity | in terms of F |
//! |---|---|
//! | K (Zick & Homsy, Hill-Koch-Ladd: total force) | F/ε |
//! | β̃ = β d²/(μ φ) (seed 001) | 18 ε F |
//! | β (force per volume = β (u − v)) | 18 μ φ ε F / d² |
//! | MFiX `DgA` (F_gs = DgA·EP_s, `DRAG_BVK`) | 18 μ ε F / d² |
//! | OpenFOAM `CdRe` (K = 0.75 CdRe φ μ/d², `dispersedDragModel::Ki`) | 24 ε F |

/// K = F/ε.
pub fn k_from_f(f: f64, phi: f64) -> f64 {
    f / (1.0 - phi)
}
/// F = ε K.
pub fn f_from_k(k: f64, phi: f64) -> f64 {
    k * (1.0 - phi)
}
/// β̃ = 18 ε F.
pub fn beta_tilde_from_f(f: f64, phi: f64) -> f64 {
    18.0 * (1.0 - phi) * f
}
/// F = β̃ / (18 ε).
pub fn f_from_beta_tilde(bt: f64, phi: f64) -> f64 {
    bt / (18.0 * (1.0 - phi))
}
/// β = 18 μ φ ε F / d² (SI: kg m⁻³ s⁻¹).
pub fn beta_from_f(f: f64, phi: f64, mu: f64, d: f64) -> f64 {
    18.0 * mu * phi * (1.0 - phi) * f / (d * d)
}
/// F = β d² / (18 μ φ ε).
pub fn f_from_beta(beta: f64, phi: f64, mu: f64, d: f64) -> f64 {
    beta * d * d / (18.0 * mu * phi * (1.0 - phi))
}
/// MFiX DgA = β/φ = 18 μ ε F / d².
pub fn mfix_dga_from_f(f: f64, phi: f64, mu: f64, d: f64) -> f64 {
    18.0 * mu * (1.0 - phi) * f / (d * d)
}
/// F = DgA d² / (18 μ ε).
pub fn f_from_mfix_dga(dga: f64, phi: f64, mu: f64, d: f64) -> f64 {
    dga * d * d / (18.0 * mu * (1.0 - phi))
}
/// OpenFOAM CdRe = β d² / (0.75 φ μ) = 24 ε F.
pub fn openfoam_cdre_from_f(f: f64, phi: f64) -> f64 {
    24.0 * (1.0 - phi) * f
}
/// F = CdRe / (24 ε).
pub fn f_from_openfoam_cdre(cdre: f64, phi: f64) -> f64 {
    cdre / (24.0 * (1.0 - phi))
}
/// Per-particle drag force from β: F_d = β V_p (u − v)/φ (conventions.md).
pub fn particle_force_from_beta(beta: f64, d: f64, slip: f64, phi: f64) -> f64 {
    beta * std::f64::consts::PI * d * d * d / 6.0 * slip / phi
}

/// The conversion expressions written into closure files (in F, phi,
/// mu_g, d; Re superficial).
pub fn conversion_expressions() -> Vec<(&'static str, &'static str)> {
    vec![
        ("K", "F/(1-phi)"),
        ("beta_tilde", "18*(1-phi)*F"),
        ("beta", "18*mu_g*phi*(1-phi)*F/d^2"),
        ("mfix_DgA", "18*mu_g*(1-phi)*F/d^2"),
        ("openfoam_CdRe", "24*(1-phi)*F"),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::closures::drag;

    #[test]
    fn round_trips() {
        let (f, phi, mu, d) = (7.3, 0.35, 1.8e-5, 5e-4);
        assert!((f_from_k(k_from_f(f, phi), phi) - f).abs() < 1e-13);
        assert!((f_from_beta_tilde(beta_tilde_from_f(f, phi), phi) - f).abs() < 1e-13);
        assert!((f_from_beta(beta_from_f(f, phi, mu, d), phi, mu, d) - f).abs() < 1e-12);
        assert!((f_from_mfix_dga(mfix_dga_from_f(f, phi, mu, d), phi, mu, d) - f).abs() < 1e-12);
        assert!((f_from_openfoam_cdre(openfoam_cdre_from_f(f, phi), phi) - f).abs() < 1e-13);
    }

    #[test]
    fn matches_mfix_and_openfoam_published_code() {
        // MFiX DRAG_WEN_YU: DgA = 0.75 C_d VREL ROPg EPg^-2.65 / d, C_d = 24/Re (1 + 0.15 Re^0.687),
        // Re = d VREL ROPg / mu (superficial). Evaluate independently in SI.
        let (mu, rho, d, vrel, phi): (f64, f64, f64, f64, f64) = (1.8e-5, 1.2, 2.5e-4, 0.3, 0.3);
        let eps = 1.0 - phi;
        let re = d * vrel * rho * eps / mu;
        let cd = 24.0 / re * (1.0 + 0.15 * re.powf(0.687));
        let dga_mfix = 0.75 * cd * vrel * rho * eps * eps.powf(-2.65) / d;
        let f = drag::wen_yu(phi, re, 2.65);
        assert!((mfix_dga_from_f(f, phi, mu, d) / dga_mfix - 1.0).abs() < 1e-12);
        // OpenFOAM Beetstra::CdRe() = 24 alpha2 (F0 + F1)
        let fb = drag::beetstra2007(phi, re);
        assert!((openfoam_cdre_from_f(fb, phi) - 24.0 * eps * fb).abs() < 1e-12);
        // the per-particle force from beta recovers 3 pi mu d U_s F
        let beta = beta_from_f(f, phi, mu, d);
        let fd = particle_force_from_beta(beta, d, vrel, phi);
        let expect = 3.0 * std::f64::consts::PI * mu * d * eps * vrel * f;
        assert!((fd / expect - 1.0).abs() < 1e-12);
    }
}
