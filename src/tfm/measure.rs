//! Measurements on the solver state: solids inventory, bed weight,
//! pressure drops, layer profiles, bed height, speeds.
use super::solver::Solver;

impl Solver<'_> {
    /// Total solids volume per unit depth (m³/m in 2D): Σ φ V.
    pub fn solids_volume(&self) -> f64 {
        self.state.phi.iter().sum::<f64>() * self.grid.cell_volume()
    }

    /// Bed weight pressure (ρ_s − ρ_g) g × (solids volume / area) (Pa).
    pub fn bed_weight_pressure(&self) -> f64 {
        (self.ph.rho_s - self.ph.rho_g) * self.ph.g * self.solids_volume() / self.grid.area_z()
    }

    /// (total, gas) pressure drop bottom to top (Pa), averaged over the
    /// bottom row, gas hydrostatic head removed. Total = gas pressure +
    /// solids normal stress at the distributor (half-cell hydrostatic
    /// extrapolation); gas = gas pressure extrapolated linearly from the two
    /// lowest cells.
    pub fn pressure_drops(&self) -> (f64, f64) {
        let g = &self.grid;
        let s = &self.state;
        let ph = &self.ph;
        let nrow = g.n[0] * g.n[1];
        let lz = g.n[2] as f64 * g.h[2];
        let (mut tot, mut gas) = (0.0, 0.0);
        for c in 0..nrow {
            let phi = s.phi[c];
            let w = ph.rho_g * (1.0 - phi) + ph.rho_s * phi;
            tot += s.p[c] + s.ps[c] + 0.5 * g.h[2] * w * ph.g;
            let p1 = if g.n[2] > 1 { s.p[c + nrow] } else { s.p[c] };
            gas += s.p[c] + 0.5 * (s.p[c] - p1);
        }
        let head = ph.rho_g * ph.g * lz;
        (tot / nrow as f64 - head, gas / nrow as f64 - head)
    }

    /// Lateral mean φ of each layer.
    pub fn layer_phi(&self) -> Vec<f64> {
        let g = &self.grid;
        let nrow = g.n[0] * g.n[1];
        (0..g.n[2]).map(|k| self.state.phi[k * nrow..(k + 1) * nrow].iter().sum::<f64>() / nrow as f64).collect()
    }

    /// Bed height (m): top of the highest layer whose lateral mean φ
    /// exceeds `threshold`.
    pub fn bed_height(&self, threshold: f64) -> f64 {
        let lp = self.layer_phi();
        let top = lp.iter().rposition(|&p| p > threshold).map(|k| k + 1).unwrap_or(0);
        top as f64 * self.grid.h[2]
    }

    /// max |w| over the faces of each phase (gas, solids).
    pub fn max_speeds(&self) -> (f64, f64) {
        let mut m = (0.0f64, 0.0f64);
        for &a in &self.grid.axes {
            for v in &self.state.ug[a] {
                m.0 = m.0.max(v.abs());
            }
            for v in &self.state.us[a] {
                m.1 = m.1.max(v.abs());
            }
        }
        m
    }
}
