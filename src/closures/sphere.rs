//! Isolated-sphere drag corrections C(Re) = C_D Re / 24 (seed 001's list),
//! so that F = C(Re) for a single sphere in the F normalisation
//! (conventions.md; φ = 0, Re = ρ d |u − v| / μ).

use super::drag::step;

/// Schiller & Naumann (1933): C = 1 + 0.15 Re^0.687 for Re ≤ 1000,
/// C = 0.44 Re/24 above (MFiX `C_DS_SN` with the Newton-regime cut).
pub fn schiller_naumann(re: f64) -> f64 {
    if re <= 1000.0 { 1.0 + 0.15 * re.powf(0.687) } else { 0.44 * re / 24.0 }
}

/// Clift, Grace & Weber (1978), four ranges (seed 001):
/// Re ≤ 0.01: 1 + 3/16 Re; ≤ 20: 1 + 0.1315 Re^(0.82 − 0.05 log10 Re);
/// ≤ 260: 1 + 0.1935 Re^0.6305; ≤ 1500: 1.8335 Re^(−0.1242 + 0.1558 log10 Re)
/// (the last from log10 C_D = 1.6435 − 1.1242 w + 0.1558 w²).
pub fn clift_grace_weber(re: f64) -> f64 {
    // the same arithmetic as the closure-file expression, so both agree
    // exactly; each piece's argument is clamped to its own range so the
    // pieces not selected stay finite (0 * inf would poison the sum)
    let r2 = re.max(0.01);
    let r4 = re.max(260.0);
    let c1 = 1.0 + 3.0 / 16.0 * re;
    let c2 = 1.0 + 0.1315 * r2.powf(0.82 - 0.05 * r2.log10());
    let c3 = 1.0 + 0.1935 * re.powf(0.6305);
    let c4 = 1.8335 * r4.powf(-0.1242 + 0.1558 * r4.log10());
    let s1 = step(re - 0.01);
    let s2 = step(re - 20.0);
    let s3 = step(re - 260.0);
    (1.0 - s1) * c1 + s1 * ((1.0 - s2) * c2 + s2 * ((1.0 - s3) * c3 + s3 * c4))
}

/// Turton & Levenspiel (1986): C = 1 + 0.173 Re^0.657 + (0.413/24) Re/(1 + 16300 Re^−1.09).
pub fn turton_levenspiel(re: f64) -> f64 {
    1.0 + 0.173 * re.powf(0.657) + 0.413 / 24.0 * re / (1.0 + 16300.0 * re.powf(-1.09))
}

/// Dallavalle (1948): C_D = (0.63 + 4.8/√Re)², so C = (0.63 √Re + 4.8)²/24
/// (MFiX `C_DSXRE_DV`/24). Its Stokes limit is 0.96, not 1; seed 001's
/// "(1 + 0.63/4.8 Re^½)²" is this divided by 0.96.
pub fn dallavalle(re: f64) -> f64 {
    let s = 0.63 * re.sqrt() + 4.8;
    s * s / 24.0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stokes_and_standard_points() {
        assert_eq!(schiller_naumann(0.0), 1.0);
        assert_eq!(clift_grace_weber(0.0), 1.0);
        assert_eq!(turton_levenspiel(0.0), 1.0);
        assert!((dallavalle(0.0) - 0.96).abs() < 1e-15);
        // C_D of a sphere at Re = 100 is about 1.09 (standard drag curve, +-5 %)
        for c in [schiller_naumann(100.0), clift_grace_weber(100.0), turton_levenspiel(100.0)] {
            let cd = 24.0 * c / 100.0;
            assert!((cd - 1.09).abs() < 0.06, "C_D(100) = {cd}");
        }
        // Newton regime: C_D ~ 0.44 at Re = 1000..1500
        assert!((24.0 * schiller_naumann(2000.0) / 2000.0 - 0.44).abs() < 1e-12);
        let cd = 24.0 * clift_grace_weber(1000.0) / 1000.0;
        assert!((cd - 0.46).abs() < 0.03, "CGW C_D(1000) = {cd}");
    }

    #[test]
    fn clift_grace_weber_pieces() {
        let re: f64 = 5.0;
        let expect = 1.0 + 0.1315 * re.powf(0.82 - 0.05 * re.log10());
        assert!((clift_grace_weber(re) - expect).abs() < 1e-14);
        assert_eq!(clift_grace_weber(0.005), 1.0 + 3.0 / 16.0 * 0.005);
        let re: f64 = 100.0;
        assert!((clift_grace_weber(re) - (1.0 + 0.1935 * re.powf(0.6305))).abs() < 1e-13);
    }
}
