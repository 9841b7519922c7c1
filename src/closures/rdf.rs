//! Radial distribution function at contact, g0(φ).

/// Carnahan & Starling (1969): g0 = (1 − φ/2)/(1 − φ)³ (conventions.md).
pub fn carnahan_starling(phi: f64) -> f64 {
    let eps = 1.0 - phi;
    (1.0 - 0.5 * phi) / (eps * eps * eps)
}

/// dg0/dφ of Carnahan-Starling: (5/2 − φ)/(1 − φ)⁴.
pub fn carnahan_starling_dphi(phi: f64) -> f64 {
    let eps = 1.0 - phi;
    (2.5 - phi) / (eps * eps * eps * eps)
}

/// Ma & Ahmadi (1986): g0 = (1 + 2.5φ + 4.5904φ² + 4.515439φ³) /
/// [1 − (φ/0.64356)³]^0.678021 (numerics-notes.md: MFiX carries a
/// transposed 4.5094).
pub fn ma_ahmadi(phi: f64) -> f64 {
    let x = phi / 0.64356;
    (1.0 + 2.5 * phi + 4.5904 * phi * phi + 4.515439 * phi * phi * phi) / (1.0 - x * x * x).powf(0.678021)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn low_density_virial_expansion() {
        // g0 = 1 + 5/2 phi + O(phi^2) for hard spheres (exact second virial)
        let phi = 1e-4;
        assert!(((carnahan_starling(phi) - 1.0) / phi - 2.5).abs() < 1e-3);
        assert!(((ma_ahmadi(phi) - 1.0) / phi - 2.5).abs() < 1e-3);
    }

    #[test]
    fn known_values_and_derivative() {
        // CS at phi = 0.3: 0.85/0.343
        assert!((carnahan_starling(0.3) - 0.85 / 0.343).abs() < 1e-14);
        // derivative by central differences
        let (p, h) = (0.4, 1e-6);
        let fd = (carnahan_starling(p + h) - carnahan_starling(p - h)) / (2.0 * h);
        assert!((fd / carnahan_starling_dphi(p) - 1.0).abs() < 1e-8);
        // Ma-Ahmadi diverges at random close packing 0.64356
        assert!(ma_ahmadi(0.64) > 20.0);
        // it tracks CS within 5 % below phi = 0.4
        for p in [0.1, 0.2, 0.3, 0.4] {
            assert!((ma_ahmadi(p) / carnahan_starling(p) - 1.0).abs() < 0.05);
        }
    }
}
