//! Lees-Edwards uniform shear, u_x = γ̇ (y − L/2), as a second, independent
//! viscosity measurement μ = −⟨P_xy⟩/γ̇, extrapolated to γ̇ → 0 from two
//! shear rates (μ(γ̇) = μ + a γ̇² ⇒ μ = (4 μ(γ̇) − μ(2γ̇))/3).
//!
//! The image of particle j at y_j + sL (s = ±1) sits at x_j + sΔ with
//! v_x + s γ̇ L, Δ = γ̇ L t mod L; the dashpot sees that shifted relative
//! velocity and particles crossing y = 0 or L get their x and v_x shifted
//! (numerics-notes.md: ESPResSo 2051/4831, HOOMD 2120 were bugs of exactly
//! this). Viscous heating is removed by rescaling the peculiar velocities
//! c = v − u(y) to θ every step (isokinetic). Small systems only: the
//! neighbour list is built from all pairs (O(N²) per rebuild).
use super::contact::{ContactLaw, pair_force};
use super::sim::Sim;
use crate::core::{CalibError, Result};

/// A sheared periodic cube.
#[derive(Debug, Clone)]
pub struct LeSim {
    pub law: ContactLaw,
    pub l: f64,
    pub dt: f64,
    pub rate: f64,
    pub offset: f64,
    pub theta0: f64,
    pub x: Vec<[f64; 3]>,
    pub v: Vec<[f64; 3]>,
    pub f: Vec<[f64; 3]>,
    disp: Vec<f64>,
    start: Vec<u32>,
    idx: Vec<u32>,
    skin: f64,
    t_build: f64,
    pub time: f64,
    /// P_xy·V from contacts at the last force evaluation.
    pub vir_xy: f64,
    pub max_overlap: f64,
}

impl LeSim {
    /// Starts from an equilibrated system, superposing the shear profile.
    pub fn from_sim(sim: &Sim, rate: f64) -> Result<LeSim> {
        if sim.law.frictional() {
            return Err(CalibError::invalid("friction", sim.law.mu_t, "0 for the Lees-Edwards measurement"));
        }
        let l = sim.pbox.l[0];
        let mut v = sim.v.clone();
        for (vi, xi) in v.iter_mut().zip(&sim.x) {
            vi[0] += rate * (xi[1] - 0.5 * l);
        }
        let n = sim.n();
        let mut s = LeSim {
            law: sim.law,
            l,
            dt: sim.dt,
            rate,
            offset: 0.0,
            theta0: sim.theta(),
            x: sim.x.clone(),
            v,
            f: vec![[0.0; 3]; n],
            disp: vec![0.0; n],
            start: Vec::new(),
            idx: Vec::new(),
            skin: 0.3,
            t_build: 0.0,
            time: 0.0,
            vir_xy: 0.0,
            max_overlap: 0.0,
        };
        s.build();
        s.forces();
        Ok(s)
    }

    /// r = x_i − image of x_j nearest to i, and the image index s.
    #[inline]
    fn sep(&self, i: usize, j: usize) -> ([f64; 3], f64) {
        let (l, h) = (self.l, 0.5 * self.l);
        let mut dy = self.x[i][1] - self.x[j][1];
        let mut s = 0.0;
        if dy > h {
            dy -= self.l;
            s = 1.0;
        } else if dy < -h {
            dy += self.l;
            s = -1.0;
        }
        let mut dx = self.x[i][0] - self.x[j][0] - s * self.offset;
        dx -= l * (dx / l).round();
        let mut dz = self.x[i][2] - self.x[j][2];
        dz -= l * (dz / l).round();
        ([dx, dy, dz], s)
    }

    fn build(&mut self) {
        let n = self.x.len();
        let rc2 = (self.law.d + self.skin).powi(2);
        self.start.clear();
        self.idx.clear();
        for i in 0..n {
            self.start.push(self.idx.len() as u32);
            for j in 0..n {
                if j != i {
                    let (r, _) = self.sep(i, j);
                    if r[0] * r[0] + r[1] * r[1] + r[2] * r[2] < rc2 {
                        self.idx.push(j as u32);
                    }
                }
            }
        }
        self.start.push(self.idx.len() as u32);
        self.disp.iter_mut().for_each(|d| *d = 0.0);
        self.t_build = self.time;
    }

    fn forces(&mut self) {
        let d2 = self.law.d * self.law.d;
        let mut vir = 0.0;
        let mut mo: f64 = 0.0;
        let jump = self.rate * self.l;
        for i in 0..self.x.len() {
            let mut fi = [0.0; 3];
            for k in self.start[i] as usize..self.start[i + 1] as usize {
                let j = self.idx[k] as usize;
                let (r, s) = self.sep(i, j);
                let r2 = r[0] * r[0] + r[1] * r[1] + r[2] * r[2];
                if r2 >= d2 {
                    continue;
                }
                let dv = [self.v[i][0] - self.v[j][0] - s * jump, self.v[i][1] - self.v[j][1], self.v[i][2] - self.v[j][2]];
                let pf = pair_force(&self.law, r, r2, dv, [0.0; 3], [0.0; 3]);
                for a in 0..3 {
                    fi[a] += pf.f[a];
                }
                vir += 0.25 * (r[0] * pf.f[1] + r[1] * pf.f[0]);
                mo = mo.max(pf.overlap);
            }
            self.f[i] = fi;
        }
        self.vir_xy = vir;
        self.max_overlap = mo;
    }

    /// One kick-drift-kick step with the boundary shifts and the isokinetic
    /// rescale of peculiar velocities.
    pub fn step(&mut self) {
        let h = 0.5 * self.dt / self.law.m;
        let (l, dt) = (self.l, self.dt);
        let jump = self.rate * l;
        for i in 0..self.x.len() {
            let mut sp = 0.0;
            for a in 0..3 {
                self.v[i][a] += h * self.f[i][a];
                self.x[i][a] += self.v[i][a] * dt;
                sp += self.v[i][a] * self.v[i][a];
            }
            self.disp[i] += sp.sqrt() * dt;
            if self.x[i][1] >= l {
                self.x[i][1] -= l;
                self.x[i][0] -= self.offset;
                self.v[i][0] -= jump;
            } else if self.x[i][1] < 0.0 {
                self.x[i][1] += l;
                self.x[i][0] += self.offset;
                self.v[i][0] += jump;
            }
            for a in [0, 2] {
                self.x[i][a] -= l * (self.x[i][a] / l).floor();
            }
        }
        self.offset = (self.offset + jump * dt).rem_euclid(l);
        self.time += dt;
        let dmax = self.disp.iter().fold(0.0f64, |a, &b| a.max(b));
        if 2.0 * dmax + jump * (self.time - self.t_build) > self.skin {
            self.build();
        }
        self.forces();
        for i in 0..self.x.len() {
            for a in 0..3 {
                self.v[i][a] += h * self.f[i][a];
            }
        }
        // isokinetic: peculiar velocities back to θ0
        let n = self.x.len() as f64;
        let mut k = 0.0;
        for i in 0..self.x.len() {
            let cx = self.v[i][0] - self.rate * (self.x[i][1] - 0.5 * l);
            k += cx * cx + self.v[i][1] * self.v[i][1] + self.v[i][2] * self.v[i][2];
        }
        let theta = self.law.m * k / (3.0 * n);
        let s = (self.theta0 / theta).sqrt();
        for i in 0..self.x.len() {
            let u = self.rate * (self.x[i][1] - 0.5 * l);
            self.v[i][0] = u + s * (self.v[i][0] - u);
            self.v[i][1] *= s;
            self.v[i][2] *= s;
        }
    }

    /// P_xy·V = Σ m c_x c_y + Σ_{i<j} r_x F_y (symmetrised).
    pub fn pxy_v(&self) -> f64 {
        let l = self.l;
        let mut k = 0.0;
        for i in 0..self.x.len() {
            let cx = self.v[i][0] - self.rate * (self.x[i][1] - 0.5 * l);
            k += self.law.m * cx * self.v[i][1];
        }
        k + self.vir_xy
    }
}

/// μ(γ̇) = −⟨P_xy⟩/γ̇ with a block-averaging error, after `t_relax` of
/// start-up, over `t_prod`; returns (μ, err, max overlap).
pub fn shear_viscosity(sim: &Sim, rate: f64, t_relax: f64, t_prod: f64) -> Result<(f64, f64, f64)> {
    let mut le = LeSim::from_sim(sim, rate)?;
    let vol = le.l.powi(3);
    let relax = (t_relax / le.dt).ceil() as u64;
    for _ in 0..relax {
        le.step();
    }
    let steps = (t_prod / le.dt).ceil() as u64;
    let every = 10u64;
    let mut xs = Vec::with_capacity((steps / every + 1) as usize);
    let mut mo: f64 = 0.0;
    for s in 0..steps {
        le.step();
        mo = mo.max(le.max_overlap);
        if s % every == 0 {
            xs.push(-le.pxy_v() / (vol * rate));
        }
    }
    if !xs.iter().all(|x| x.is_finite()) {
        return Err(CalibError::run_failed("dpm", "Lees-Edwards", "non-finite stress"));
    }
    let (m, se) = super::stats::block_average(&xs);
    Ok((m, se, mo))
}
