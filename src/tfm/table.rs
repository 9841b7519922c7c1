//! φ-tables of the solids closures at fixed e, so the time loop does not
//! evaluate closure expressions several times per cell and step. Linear
//! interpolation on a uniform grid of 4097 points over [0, φ_max]; checked
//! against direct evaluation in a test (relative error < 1e-5).
use super::closures::{Closures, g0_or_from_y};

/// Tabulated y, d[φ(1 + y)]/dφ, μ/μ0 and g0.
#[derive(Debug, Clone)]
pub struct SolidsTable {
    pub phi_max: f64,
    step: f64,
    y: Vec<f64>,
    dphi_y: Vec<f64>,
    visc: Vec<f64>,
    g0: Vec<f64>,
}

const N: usize = 4097;

impl SolidsTable {
    /// Tabulates the closure set at restitution e over [0, phi_max].
    pub fn new(c: &dyn Closures, e: f64, phi_max: f64) -> SolidsTable {
        let step = phi_max / (N - 1) as f64;
        let f = |p: f64| if p > 0.0 { p * (1.0 + c.pressure_y(p, e)) } else { 0.0 };
        let mut t = SolidsTable {
            phi_max,
            step,
            y: Vec::with_capacity(N),
            dphi_y: Vec::with_capacity(N),
            visc: Vec::with_capacity(N),
            g0: Vec::with_capacity(N),
        };
        for i in 0..N {
            let p = i as f64 * step;
            let pe = p.max(1e-12);
            t.y.push(if p > 0.0 { c.pressure_y(p, e) } else { 0.0 });
            let h = 1e-6;
            let lo = (p - h).max(0.0);
            t.dphi_y.push((f(p + h) - f(lo)) / (p + h - lo));
            t.visc.push(c.viscosity_ratio(pe, e));
            t.g0.push(g0_or_from_y(c, pe, e));
        }
        t
    }

    #[inline]
    fn interp(&self, v: &[f64], phi: f64) -> f64 {
        let x = (phi.max(0.0) / self.step).min((N - 1) as f64);
        let i = (x as usize).min(N - 2);
        let w = x - i as f64;
        v[i] * (1.0 - w) + v[i + 1] * w
    }

    /// y(φ).
    pub fn y(&self, phi: f64) -> f64 {
        self.interp(&self.y, phi)
    }
    /// d[φ (1 + y)]/dφ.
    pub fn dphi_y(&self, phi: f64) -> f64 {
        self.interp(&self.dphi_y, phi)
    }
    /// μ/μ0.
    pub fn visc(&self, phi: f64) -> f64 {
        self.interp(&self.visc, phi)
    }
    /// g0.
    pub fn g0(&self, phi: f64) -> f64 {
        self.interp(&self.g0, phi)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tfm::closures::BuiltinWenYu;

    #[test]
    fn table_matches_direct_evaluation() {
        let c = BuiltinWenYu::default();
        let t = SolidsTable::new(&c, 0.9, 0.63);
        for phi in [0.013, 0.2, 0.377, 0.55, 0.62] {
            assert!((t.y(phi) / c.pressure_y(phi, 0.9) - 1.0).abs() < 1e-5, "y {phi}");
            assert!((t.visc(phi) / c.viscosity_ratio(phi, 0.9) - 1.0).abs() < 1e-5, "mu {phi}");
            assert!((t.g0(phi) / c.g0(phi).unwrap() - 1.0).abs() < 1e-5, "g0 {phi}");
            let h = 1e-5;
            let f = |p: f64| p * (1.0 + c.pressure_y(p, 0.9));
            let fd = (f(phi + h) - f(phi - h)) / (2.0 * h);
            assert!((t.dphi_y(phi) / fd - 1.0).abs() < 1e-4, "dy {phi}");
        }
    }
}
