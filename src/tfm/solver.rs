//! The two-fluid time stepper (seed 000 eqs. 20-23) on the staggered grid.
//!
//! One step of size dt:
//! 1. cell coefficients: drag β/φ = 18 μ_g ε F/d² from the closure F(φ, Re),
//!    algebraic θ, P_s = ρ_s φ θ (1 + y) + P_f, K = dP_s/dφ, μ_s = μ0 (μ/μ0);
//! 2. momentum predictor at every face, written per unit phase volume,
//!    ρ_k (w − wⁿ)/dt = −∇pⁿ [− ∇P_sⁿ/φ] ± (β/φ_k)(u − v) + ρ_k (g + A_k),
//!    with A_k explicit upwind convection and viscous diffusion; the 2 × 2
//!    drag coupling is solved exactly at each face (partial elimination);
//! 3. pressure correction: the mixture volume flux ε_f u + φ_f v, with the
//!    TVD face fractions that also transport φ, is made divergence-free
//!    (banded Cholesky); velocities respond through the 2 × 2 inverse;
//! 4. φ transport with the same conservative fluxes (TVD, Superbee or van
//!    Leer), so Σφ changes only by boundary fluxes, which are zero for solids;
//! 5. solids-fraction correction implicit through K = dP_s/dφ: the change
//!    δ = φⁿ⁺¹ − φⁿ solves (I − dt ∇·(D ∇)) δ = φ* − φⁿ, D = K·(response of
//!    the solids flux to a solids-only force at fixed mixture flux); the
//!    fluxes J = −D ∇δ are applied conservatively and to both velocities.
//! A step that leaves 0 ≤ φ < φ_max or produces a non-finite value is
//! rejected and retried with dt/2; below dt_min the run stops with the state
//! kept for saving. dt adapts to a CFL number and grows by ≤ 25 % a step.
use super::banded::BandedSpd;
use super::closures::Closures;
use super::grid::{FaceKind, Grid, NONE};
use super::operators::advect_diffuse;
use super::physics::{Phys, solids_pressure, theta_algebraic};
use super::table::SolidsTable;
use crate::core::{CalibError, Result};
use serde::{Deserialize, Serialize};

/// TVD limiter for the solids-fraction fluxes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Limiter {
    Superbee,
    VanLeer,
    /// First-order upwind (ψ = 0), for checks.
    Upwind,
}

impl Limiter {
    /// ψ(r).
    #[inline]
    pub fn psi(&self, r: f64) -> f64 {
        match self {
            Limiter::Superbee => (2.0 * r).min(1.0).max(r.min(2.0)).max(0.0),
            Limiter::VanLeer => {
                if r > 0.0 {
                    2.0 * r / (1.0 + r)
                } else {
                    0.0
                }
            }
            Limiter::Upwind => 0.0,
        }
    }
}

/// Numerical parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Numerics {
    /// CFL number on the fastest phase velocity.
    pub cfl: f64,
    pub dt_init: f64,
    pub dt_max: f64,
    pub dt_min: f64,
    pub limiter: Limiter,
}

impl Default for Numerics {
    fn default() -> Self {
        Numerics { cfl: 0.3, dt_init: 1e-4, dt_max: 2e-3, dt_min: 1e-8, limiter: Limiter::Superbee }
    }
}

/// The fields.
#[derive(Debug, Clone, PartialEq)]
pub struct State {
    /// Solids fraction at cells.
    pub phi: Vec<f64>,
    /// Gas pressure at cells (Pa, gauge, p = 0 at the outlet face).
    pub p: Vec<f64>,
    /// Interstitial gas velocity per axis, on that axis' faces.
    pub ug: [Vec<f64>; 3],
    /// Solids velocity per axis.
    pub us: [Vec<f64>; 3],
    /// Granular temperature at cells (m²/s²).
    pub theta: Vec<f64>,
    /// Solids pressure at cells (Pa).
    pub ps: Vec<f64>,
    /// Simulated time (s).
    pub t: f64,
}

impl State {
    fn copy_from(&mut self, o: &State) {
        self.phi.copy_from_slice(&o.phi);
        self.p.copy_from_slice(&o.p);
        for a in 0..3 {
            self.ug[a].copy_from_slice(&o.ug[a]);
            self.us[a].copy_from_slice(&o.us[a]);
        }
        self.theta.copy_from_slice(&o.theta);
        self.ps.copy_from_slice(&o.ps);
        self.t = o.t;
    }
}

/// Per-face scratch of one axis.
#[derive(Debug, Clone, Default)]
struct FaceScratch {
    phi_a: Vec<f64>,
    phi_t: Vec<f64>,
    bs: Vec<f64>,
    cu: Vec<f64>,
    cv: Vec<f64>,
    ju: Vec<f64>,
    jv: Vec<f64>,
    dcoef: Vec<f64>,
    jflux: Vec<f64>,
    gam: Vec<f64>,
    tcoef: Vec<f64>,
    ag: Vec<f64>,
    as_: Vec<f64>,
}

/// Why an attempt was rejected.
#[derive(Debug, Clone, PartialEq)]
pub enum Reject {
    Bounds { phi_min: f64, phi_max: f64 },
    NonFinite(&'static str),
    Solver(&'static str),
}

/// The stepper: grid, parameters, state and all scratch buffers.
pub struct Solver<'a> {
    pub grid: Grid,
    pub ph: Phys,
    pub num: Numerics,
    closures: &'a dyn Closures,
    table: SolidsTable,
    /// Superficial gas velocity entering through each bottom z-face (m/s),
    /// indexed like `grid.faces[2]` (zero elsewhere).
    pub inflow: Vec<f64>,
    pub state: State,
    backup: State,
    fs: [FaceScratch; 3],
    bs_c: Vec<f64>,
    k_c: Vec<f64>,
    mu_c: Vec<f64>,
    div_c: Vec<f64>,
    shear_c: Vec<f64>,
    theta_new: Vec<f64>,
    phi_star: Vec<f64>,
    phi_star_out: Vec<f64>,
    phi_try: Vec<f64>,
    rhs: Vec<f64>,
    mat: BandedSpd,
    pmat: BandedSpd,
    hidden: Vec<f64>,
    phantom: [Vec<bool>; 3],
    /// Current (next) time step.
    pub dt: f64,
    pub steps: u64,
    pub retries: u64,
    pub last_reject: Option<Reject>,
    /// Faces where the solids kinematic viscosity was capped for stability.
    pub visc_capped: u64,
    /// Cell-steps where the positivity limiter scaled outgoing fluxes.
    pub limited_cells: u64,
}

const PHI_FLOOR: f64 = 1e-8;
/// Donor solids fraction below which a face's solids velocity is phantom.
pub const PHANTOM_PHI: f64 = 1e-6;
/// Passes of the secant iteration of the solids-pressure correction.
const MAX_PACKING_PASSES: usize = 4;

impl<'a> Solver<'a> {
    /// A solver with the given initial φ (gas and solids at rest, gas
    /// pressure hydrostatic for the gas only).
    pub fn new(grid: Grid, ph: Phys, num: Numerics, closures: &'a dyn Closures, phi0: Vec<f64>, inflow: Vec<f64>) -> Result<Self> {
        let nc = grid.ncells();
        if phi0.len() != nc || inflow.len() != grid.faces[2].len() {
            return Err(CalibError::Other("tfm: field sizes do not match the grid".into()));
        }
        let mk = |a: usize| vec![0.0; grid.faces[a].len()];
        let ug = [mk(0), mk(1), mk(2)];
        let us = ug.clone();
        let lz = grid.n[2] as f64 * grid.h[2];
        let p: Vec<f64> = (0..nc)
            .map(|c| {
                let k = c / (grid.n[0] * grid.n[1]);
                ph.rho_g * ph.g * (lz - grid.zc(k))
            })
            .collect();
        let state = State { phi: phi0, p, ug, us, theta: vec![ph.theta_min; nc], ps: vec![0.0; nc], t: 0.0 };
        let mut fs: [FaceScratch; 3] = Default::default();
        for &a in &grid.axes {
            let n = grid.faces[a].len();
            let z = vec![0.0; n];
            fs[a] = FaceScratch {
                phi_a: z.clone(),
                phi_t: z.clone(),
                bs: z.clone(),
                cu: z.clone(),
                cv: z.clone(),
                ju: z.clone(),
                jv: z.clone(),
                dcoef: z.clone(),
                jflux: z.clone(),
                gam: z.clone(),
                tcoef: z.clone(),
                ag: z.clone(),
                as_: z,
            };
        }
        let table = SolidsTable::new(closures, ph.e, ph.phi_max);
        let mat = BandedSpd::new(nc, grid.bandwidth());
        let pmat = mat.clone();
        Ok(Solver {
            backup: state.clone(),
            state,
            fs,
            bs_c: vec![0.0; nc],
            k_c: vec![0.0; nc],
            mu_c: vec![0.0; nc],
            div_c: vec![0.0; nc],
            shear_c: vec![0.0; nc],
            theta_new: vec![0.0; nc],
            phi_star: vec![0.0; nc],
            phi_star_out: vec![0.0; nc],
            phi_try: vec![0.0; nc],
            rhs: vec![0.0; nc],
            mat,
            pmat,
            hidden: vec![0.0; nc],
            phantom: [vec![false; grid.faces[0].len()], vec![false; grid.faces[1].len()], vec![false; grid.faces[2].len()]],
            dt: num.dt_init,
            grid,
            ph,
            num,
            closures,
            table,
            inflow,
            steps: 0,
            retries: 0,
            last_reject: None,
            visc_capped: 0,
            limited_cells: 0,
        })
    }

    /// Advances by one accepted step (retrying with dt/2 on rejection).
    /// Returns the dt taken. Stops with `run_failed` below dt_min; the state
    /// is then the last accepted one (see [`Solver::state`]).
    pub fn step(&mut self) -> Result<f64> {
        loop {
            self.backup.copy_from(&self.state);
            let dt = self.dt;
            match self.attempt(dt) {
                Ok(()) => {
                    self.state.t += dt;
                    self.steps += 1;
                    self.dt = self.next_dt(dt);
                    return Ok(dt);
                }
                Err(r) => {
                    self.state.copy_from(&self.backup);
                    self.retries += 1;
                    self.dt = 0.5 * dt;
                    let why = format!("{r:?}");
                    self.last_reject = Some(r);
                    if self.dt < self.num.dt_min {
                        return Err(CalibError::run_failed(
                            "tfm",
                            format!("t = {:.6} s, step {}", self.state.t, self.steps),
                            format!("time step fell below dt_min = {:e} s; last rejection: {why}", self.num.dt_min),
                        ));
                    }
                }
            }
        }
    }

    /// Runs until simulated time t_end (the last step is shortened to land on it).
    pub fn run_until(&mut self, t_end: f64) -> Result<()> {
        while self.state.t < t_end - 1e-12 {
            let rem = t_end - self.state.t;
            if self.dt > rem {
                self.dt = rem;
            }
            self.step()?;
        }
        Ok(())
    }

    fn next_dt(&self, dt: f64) -> f64 {
        let g = &self.grid;
        let s = &self.state;
        let mut rate: f64 = 0.0;
        for c in 0..g.ncells() {
            let mut r = 0.0;
            for &a in &g.axes {
                let (lo, hi) = g.cell_faces[a][c];
                let vmax = s.us[a][lo].abs().max(s.us[a][hi].abs());
                let umax = s.ug[a][lo].abs().max(s.ug[a][hi].abs());
                r += vmax.max(umax) / g.h[a];
            }
            rate = rate.max(r);
        }
        let cfl_dt = if rate > 0.0 { self.num.cfl / rate } else { f64::INFINITY };
        cfl_dt.min(1.25 * dt).min(self.num.dt_max).max(0.5 * self.num.dt_min)
    }

    /// One attempt of size dt; on Err the caller restores the backup.
    fn attempt(&mut self, dt: f64) -> std::result::Result<(), Reject> {
        self.cell_coefficients(dt);
        self.faces_and_predictor(dt)?;
        self.pressure_correction()?;
        self.transport(dt);
        self.packing_correction(dt)?;
        self.reset_phantom_velocities();
        if self.ph.theta_transport {
            self.update_theta(dt);
        }
        // bounds
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for &p in &self.state.phi {
            if !p.is_finite() {
                return Err(Reject::NonFinite("phi"));
            }
            lo = lo.min(p);
            hi = hi.max(p);
        }
        if lo < -1e-12 || hi >= self.ph.phi_max {
            return Err(Reject::Bounds { phi_min: lo, phi_max: hi });
        }
        Ok(())
    }

    /// Drag, θ, P_s, K and μ_s at cells from the state at the start of the step.
    fn cell_coefficients(&mut self, _dt: f64) {
        let g = &self.grid;
        let s = &mut self.state;
        let ph = &self.ph;
        let t = &self.table;
        for c in 0..g.ncells() {
            let phi = s.phi[c].clamp(0.0, ph.phi_max);
            // slip and solids velocity gradient
            let mut slip2 = 0.0;
            let mut div = 0.0;
            let mut grad = [[0.0f64; 3]; 3];
            for &a in &g.axes {
                let (lo, hi) = g.cell_faces[a][c];
                let w = 0.5 * (s.ug[a][lo] + s.ug[a][hi]) - 0.5 * (s.us[a][lo] + s.us[a][hi]);
                slip2 += w * w;
                let daa = (s.us[a][hi] - s.us[a][lo]) / g.h[a];
                grad[a][a] = daa;
                div += daa;
                for &b in &g.axes {
                    if b == a {
                        continue;
                    }
                    // ∂v_a/∂x_b from cell-centred v_a of the neighbours along b
                    let (m, p) = g.cell_nb[b][c];
                    let vc = |cc: usize| {
                        let (l, h) = g.cell_faces[a][cc];
                        0.5 * (s.us[a][l] + s.us[a][h])
                    };
                    let (vm, dm) = if m != NONE { (vc(m), 1.0) } else { (vc(c), 0.0) };
                    let (vp, dp) = if p != NONE { (vc(p), 1.0) } else { (vc(c), 0.0) };
                    let dist = (dm + dp) * g.h[b];
                    grad[a][b] = if dist > 0.0 { (vp - vm) / dist } else { 0.0 };
                }
            }
            let re = ph.reynolds(phi, slip2.sqrt());
            let f = self.closures.drag_f(phi, re);
            let bs = ph.beta_over_phi(f, phi);
            self.bs_c[c] = bs;
            let mut ss = 0.0;
            for &a in &g.axes {
                for &b in &g.axes {
                    let sab = 0.5 * (grad[a][b] + grad[b][a]);
                    ss += sab * sab;
                }
            }
            let shear = 2.0 * ss - 2.0 / 3.0 * div * div;
            let (y, r, g0) = (t.y(phi), t.visc(phi), t.g0(phi));
            self.div_c[c] = div;
            self.shear_c[c] = shear.max(0.0);
            let theta = if ph.theta_transport {
                if phi > 1e-6 { s.theta[c].clamp(ph.theta_min, ph.theta_max) } else { ph.theta_min }
            } else {
                theta_algebraic(ph, phi, y, r, g0, phi * bs, div, shear)
            };
            s.theta[c] = theta;
            let (p_s, k) = solids_pressure(ph, phi, theta, y, t.dphi_y(phi));
            s.ps[c] = p_s;
            self.k_c[c] = k;
            self.mu_c[c] = if phi > 1e-6 { ph.mu0_coef() * theta.sqrt() * r } else { 0.0 };
        }
    }

    /// Face fractions, drag, explicit accelerations and the 2 × 2 predictor.
    fn faces_and_predictor(&mut self, dt: f64) -> std::result::Result<(), Reject> {
        let g = &self.grid;
        let ph = &self.ph;
        let lim = self.num.limiter;
        let s = &mut self.state;
        let hmin = g.axes.iter().map(|&a| g.h[a]).fold(f64::INFINITY, f64::min);
        let nu_cap = 0.2 * hmin * hmin / dt;
        let nu_g = ph.mu_g / ph.rho_g;
        let (ag, as_) = (ph.rho_g / dt, ph.rho_s / dt);
        let mut capped = 0u64;
        for &a in &g.axes {
            let fsa = &mut self.fs[a];
            // face fractions and drag first (the predictor needs neighbours' old velocities only)
            for (fi, f) in g.faces[a].iter().enumerate() {
                let (phi_a, bs, phi_t) = match f.kind {
                    FaceKind::Interior => {
                        let (pl, ph_) = (s.phi[f.lo], s.phi[f.hi]);
                        let v = s.us[a][fi];
                        let (up, dn, far) = if v >= 0.0 { (f.lo, f.hi, g.cell_nb[a][f.lo].0) } else { (f.hi, f.lo, g.cell_nb[a][f.hi].1) };
                        let pu = s.phi[up];
                        let pd = s.phi[dn];
                        let pf = if far != NONE { s.phi[far] } else { pu };
                        let den = pd - pu;
                        let r = if den.abs() > 1e-14 { (pu - pf) / den } else { 0.0 };
                        let pt = pu + 0.5 * lim.psi(r) * den;
                        (0.5 * (pl + ph_), 0.5 * (self.bs_c[f.lo] + self.bs_c[f.hi]), pt)
                    }
                    _ => {
                        let c = if f.lo != NONE { f.lo } else { f.hi };
                        (s.phi[c], self.bs_c[c], s.phi[c])
                    }
                };
                fsa.phi_a[fi] = phi_a;
                fsa.bs[fi] = bs;
                fsa.phi_t[fi] = phi_t;
            }
        }
        // explicit accelerations from the old velocities
        for &a in &g.axes {
            let grav = if a == 2 { -ph.g } else { 0.0 };
            for (fi, f) in g.faces[a].iter().enumerate() {
                if !matches!(f.kind, FaceKind::Interior | FaceKind::Outlet) {
                    self.fs[a].ag[fi] = 0.0;
                    self.fs[a].as_[fi] = 0.0;
                    continue;
                }
                let ca = advect_diffuse(g, &s.ug, a, fi, nu_g, None);
                self.fs[a].ag[fi] = grav + ca;
                if f.kind == FaceKind::Interior {
                    let phi_a = self.fs[a].phi_a[fi].max(1e-3);
                    let mut nu_s = 0.5 * (self.mu_c[f.lo] + self.mu_c[f.hi]) / (ph.rho_s * phi_a);
                    if nu_s > nu_cap {
                        nu_s = nu_cap;
                        capped += 1;
                    }
                    self.fs[a].as_[fi] = grav + advect_diffuse(g, &s.us, a, fi, nu_s, Some(&self.phantom));
                } else {
                    self.fs[a].as_[fi] = 0.0;
                }
            }
        }
        self.visc_capped += capped;
        // predictor
        for &a in &g.axes {
            let h = g.h[a];
            let fsa = &mut self.fs[a];
            for (fi, f) in g.faces[a].iter().enumerate() {
                match f.kind {
                    FaceKind::Interior => {
                        let pg = (s.p[f.hi] - s.p[f.lo]) / h;
                        let psg = (s.ps[f.hi] - s.ps[f.lo]) / h;
                        let phi = fsa.phi_a[fi].clamp(PHI_FLOOR, 1.0 - PHI_FLOOR);
                        let eps = 1.0 - phi;
                        let bs = fsa.bs[fi];
                        let bg = bs * phi / eps;
                        let rg = ag * s.ug[a][fi] - pg + ph.rho_g * fsa.ag[fi];
                        let rs = as_ * s.us[a][fi] - pg - psg / phi + ph.rho_s * fsa.as_[fi];
                        let det = (ag + bg) * (as_ + bs) - bg * bs;
                        s.ug[a][fi] = ((as_ + bs) * rg + bg * rs) / det;
                        s.us[a][fi] = (bs * rg + (ag + bg) * rs) / det;
                        let c1 = as_ + bs + bg;
                        let c2 = bs + ag + bg;
                        fsa.cu[fi] = c1 / det;
                        fsa.cv[fi] = c2 / det;
                        // response to a solids-only force at fixed mixture flux
                        let pt = fsa.phi_t[fi];
                        let et = 1.0 - pt;
                        let gam = (et * bg + pt * (ag + bg)) / (et * c1 + pt * c2);
                        fsa.gam[fi] = gam;
                        fsa.jv[fi] = ((ag + bg) - gam * c2) / det;
                        fsa.ju[fi] = (bg - gam * c1) / det;
                    }
                    FaceKind::Outlet => {
                        let pg = (0.0 - s.p[f.lo]) / (0.5 * h);
                        let phi = fsa.phi_a[fi].clamp(0.0, 1.0 - PHI_FLOOR);
                        let bg = fsa.bs[fi] * phi / (1.0 - phi);
                        s.ug[a][fi] = (ag * s.ug[a][fi] - pg + ph.rho_g * fsa.ag[fi]) / (ag + bg);
                        s.us[a][fi] = 0.0;
                        fsa.cu[fi] = 1.0 / (ag + bg);
                        fsa.cv[fi] = 0.0;
                        fsa.ju[fi] = 0.0;
                        fsa.jv[fi] = 0.0;
                    }
                    FaceKind::Inlet => {
                        s.ug[a][fi] = self.inflow[fi] / (1.0 - fsa.phi_t[fi]).max(PHI_FLOOR);
                        s.us[a][fi] = 0.0;
                        fsa.cu[fi] = 0.0;
                        fsa.cv[fi] = 0.0;
                        fsa.ju[fi] = 0.0;
                        fsa.jv[fi] = 0.0;
                    }
                    FaceKind::Wall => {
                        s.ug[a][fi] = 0.0;
                        s.us[a][fi] = 0.0;
                        fsa.cu[fi] = 0.0;
                        fsa.cv[fi] = 0.0;
                        fsa.ju[fi] = 0.0;
                        fsa.jv[fi] = 0.0;
                    }
                }
                if !s.ug[a][fi].is_finite() || !s.us[a][fi].is_finite() {
                    return Err(Reject::NonFinite("predicted velocity"));
                }
            }
        }
        Ok(())
    }

    /// Makes the mixture volume flux divergence-free.
    fn pressure_correction(&mut self) -> std::result::Result<(), Reject> {
        let g = &self.grid;
        let s = &mut self.state;
        self.pmat.clear();
        self.rhs.iter_mut().for_each(|x| *x = 0.0);
        for &a in &g.axes {
            let h = g.h[a];
            for (fi, f) in g.faces[a].iter().enumerate() {
                let fsa = &self.fs[a];
                let pt = fsa.phi_t[fi];
                let flux = (1.0 - pt) * s.ug[a][fi] + pt * s.us[a][fi];
                if f.lo != NONE {
                    self.rhs[f.lo] -= flux / h;
                }
                if f.hi != NONE {
                    self.rhs[f.hi] += flux / h;
                }
                let tcoef = (1.0 - pt) * fsa.cu[fi] + pt * fsa.cv[fi];
                self.fs[a].tcoef[fi] = tcoef;
                match f.kind {
                    FaceKind::Interior => {
                        let c = tcoef / (h * h);
                        self.pmat.add(f.lo, f.lo, c);
                        self.pmat.add(f.hi, f.hi, c);
                        self.pmat.add(f.hi, f.lo, -c);
                    }
                    FaceKind::Outlet => self.pmat.add(f.lo, f.lo, 2.0 * tcoef / (h * h)),
                    _ => {}
                }
            }
        }
        if !self.pmat.factor_solve(&mut self.rhs) {
            return Err(Reject::Solver("pressure matrix not positive definite"));
        }
        let pc = &self.rhs;
        for &a in &g.axes {
            let h = g.h[a];
            let fsa = &self.fs[a];
            for (fi, f) in g.faces[a].iter().enumerate() {
                match f.kind {
                    FaceKind::Interior => {
                        let dp = (pc[f.hi] - pc[f.lo]) / h;
                        s.ug[a][fi] -= fsa.cu[fi] * dp;
                        s.us[a][fi] -= fsa.cv[fi] * dp;
                    }
                    FaceKind::Outlet => {
                        let dp = (0.0 - pc[f.lo]) / (0.5 * h);
                        s.ug[a][fi] -= fsa.cu[fi] * dp;
                    }
                    _ => {}
                }
            }
        }
        for (p, d) in s.p.iter_mut().zip(pc) {
            *p += d;
        }
        Ok(())
    }

    /// Conservative TVD transport of φ with the corrected solids velocity.
    /// Outgoing fluxes of a cell are scaled down if they would take out more
    /// than it holds (positivity; conservation is untouched).
    fn transport(&mut self, dt: f64) {
        let g = &self.grid;
        let s = &self.state;
        let out = &mut self.phi_star_out;
        out.iter_mut().for_each(|x| *x = 0.0);
        for &a in &g.axes {
            let h = g.h[a];
            let fsa = &mut self.fs[a];
            for (fi, f) in g.faces[a].iter().enumerate() {
                if f.kind != FaceKind::Interior {
                    fsa.jflux[fi] = 0.0;
                    continue; // solids never cross walls, inlet or outlet
                }
                let flux = dt * fsa.phi_t[fi] * s.us[a][fi] / h;
                fsa.jflux[fi] = flux;
                if flux > 0.0 {
                    out[f.lo] += flux;
                } else {
                    out[f.hi] -= flux;
                }
            }
        }
        let mut limited = 0u64;
        for (o, &p) in out.iter_mut().zip(&s.phi) {
            *o = if *o > p.max(0.0) {
                limited += 1;
                p.max(0.0) / *o
            } else {
                1.0
            };
        }
        self.limited_cells += limited;
        self.phi_star.copy_from_slice(&s.phi);
        for &a in &g.axes {
            let fsa = &self.fs[a];
            for (fi, f) in g.faces[a].iter().enumerate() {
                let flux = fsa.jflux[fi];
                if flux == 0.0 {
                    continue;
                }
                let flux = flux * if flux > 0.0 { out[f.lo] } else { out[f.hi] };
                self.phi_star[f.lo] -= flux;
                self.phi_star[f.hi] += flux;
            }
        }
    }

    /// Implicit solids-fraction correction through K = dP_s/dφ, written for
    /// the solids-pressure increment π = K δ (δ = φⁿ⁺¹ − φⁿ) so that the
    /// force −∇π is a gradient (momentum conserving):
    /// (diag(1/K) + dt A) π = φ* − φⁿ on cells with K > 0 (π = 0 elsewhere),
    /// A = −∇·(D ∇), D = (φ_t/φ_a) × (solids-velocity response to a
    /// solids-only force at fixed mixture flux). SPD.
    fn packing_correction(&mut self, dt: f64) -> std::result::Result<(), Reject> {
        self.hidden.iter_mut().for_each(|x| *x = 0.0);
        // secant iterations: K is re-evaluated as (P(φ_try) − P(φⁿ))/(φ_try − φⁿ)
        // until it changes by < 20 % (P_s is convex and stiff near φ_max)
        for pass in 0..MAX_PACKING_PASSES {
            if !self.packing_solve(dt)? {
                self.state.phi.copy_from_slice(&self.phi_star);
                return Ok(());
            }
            if pass + 1 == MAX_PACKING_PASSES || !self.update_secant_k(dt) {
                break;
            }
        }
        let g = &self.grid;
        let s = &mut self.state;
        let pi = &self.rhs;
        // J = −D ∇π; outgoing fluxes of a cell are scaled so that no cell
        // empties below zero (a flux limiter: conservation is untouched)
        let out = &mut self.phi_star_out;
        out.iter_mut().for_each(|x| *x = 0.0);
        for &a in &g.axes {
            let h = g.h[a];
            let fsa = &mut self.fs[a];
            for (fi, f) in g.faces[a].iter().enumerate() {
                let d = fsa.dcoef[fi];
                if d == 0.0 {
                    fsa.jflux[fi] = 0.0;
                    continue;
                }
                let j = -d * (pi[f.hi] - pi[f.lo]) / h;
                fsa.jflux[fi] = j;
                if j > 0.0 {
                    out[f.lo] += dt * j / h;
                } else {
                    out[f.hi] -= dt * j / h;
                }
            }
        }
        for (o, &p) in out.iter_mut().zip(&self.phi_star) {
            *o = if *o > p.max(0.0) { p.max(0.0) / *o } else { 1.0 };
        }
        s.phi.copy_from_slice(&self.phi_star);
        for &a in &g.axes {
            let h = g.h[a];
            let fsa = &self.fs[a];
            for (fi, f) in g.faces[a].iter().enumerate() {
                if fsa.dcoef[fi] == 0.0 {
                    continue;
                }
                let scale = if fsa.jflux[fi] > 0.0 { out[f.lo] } else { out[f.hi] };
                let j = fsa.jflux[fi] * scale;
                s.phi[f.lo] -= dt * j / h;
                s.phi[f.hi] += dt * j / h;
                let force = -scale * (pi[f.hi] - pi[f.lo]) / h / fsa.phi_a[fi].max(PHI_FLOOR);
                s.us[a][fi] += fsa.jv[fi] * force;
                s.ug[a][fi] += fsa.ju[fi] * force;
                // the gas-pressure gradient that held the mixture flux fixed
                let tg = fsa.tcoef[fi] * fsa.gam[fi] * force / h;
                self.hidden[f.lo] += tg;
                self.hidden[f.hi] -= tg;
            }
        }
        for (ps, d) in s.ps.iter_mut().zip(pi.iter()) {
            *ps += d;
        }
        // record that gas pressure: A p_h = −∇·(T g_p) with the factored pressure matrix
        self.pmat.solve_factored(&mut self.hidden);
        for (p, d) in s.p.iter_mut().zip(&self.hidden) {
            *p += d;
        }
        Ok(())
    }

    /// Assembles and solves (diag(1/K) + dt A) π = φ* − φⁿ into `rhs`.
    /// Returns false when no face carries a solids-pressure response.
    fn packing_solve(&mut self, dt: f64) -> std::result::Result<bool, Reject> {
        let g = &self.grid;
        self.mat.clear();
        let mut any = false;
        for &a in &g.axes {
            let h = g.h[a];
            let fsa = &mut self.fs[a];
            for (fi, f) in g.faces[a].iter().enumerate() {
                if f.kind != FaceKind::Interior {
                    fsa.dcoef[fi] = 0.0;
                    continue;
                }
                let (al, ah) = (self.k_c[f.lo] > 0.0, self.k_c[f.hi] > 0.0);
                let ratio = fsa.phi_t[fi] / fsa.phi_a[fi].max(PHI_FLOOR);
                let d = (ratio * fsa.jv[fi]).max(0.0);
                fsa.dcoef[fi] = if al || ah { d } else { 0.0 };
                if d > 0.0 && (al || ah) {
                    any = true;
                    let c = dt * d / (h * h);
                    if al {
                        self.mat.add(f.lo, f.lo, c);
                    }
                    if ah {
                        self.mat.add(f.hi, f.hi, c);
                    }
                    if al && ah {
                        self.mat.add(f.hi, f.lo, -c);
                    }
                }
            }
        }
        if !any {
            return Ok(false);
        }
        let s = &self.state;
        for c in 0..g.ncells() {
            let k = self.k_c[c];
            if k > 0.0 {
                self.mat.add(c, c, 1.0 / k);
                self.rhs[c] = self.phi_star[c] - s.phi[c];
            } else {
                self.mat.add(c, c, 1.0);
                self.rhs[c] = 0.0;
            }
        }
        if !self.mat.factor_solve(&mut self.rhs) {
            return Err(Reject::Solver("solids-pressure matrix not positive definite"));
        }
        Ok(true)
    }

    /// Tentative φ from the current π; replaces K by the secant slope where
    /// it differs by more than 20 % (frictional cells only). Returns whether any K changed.
    fn update_secant_k(&mut self, dt: f64) -> bool {
        let g = &self.grid;
        let pi = &self.rhs;
        let t = &mut self.phi_try;
        t.copy_from_slice(&self.phi_star);
        for &a in &g.axes {
            let h = g.h[a];
            let fsa = &self.fs[a];
            for (fi, f) in g.faces[a].iter().enumerate() {
                let d = fsa.dcoef[fi];
                if d == 0.0 {
                    continue;
                }
                let j = -d * (pi[f.hi] - pi[f.lo]) / h;
                t[f.lo] -= dt * j / h;
                t[f.hi] += dt * j / h;
            }
        }
        let s = &self.state;
        let mut changed = false;
        // only where the stiff frictional branch is reached (the kinetic part is nearly linear)
        let fmin = self.ph.friction.map(|f| f.phi_min).unwrap_or(self.ph.phi_max);
        for c in 0..g.ncells() {
            let k = self.k_c[c];
            if k <= 0.0 || t[c].max(s.phi[c]) <= fmin {
                continue;
            }
            let d = t[c] - s.phi[c];
            if d.abs() < 1e-12 {
                continue;
            }
            let x = t[c].clamp(0.0, self.ph.phi_max - 1e-9);
            let (pn, _) = solids_pressure(&self.ph, x, s.theta[c], self.table.y(x), self.table.dphi_y(x));
            let dx = x - s.phi[c];
            if dx.abs() < 1e-12 {
                continue;
            }
            let ks = (pn - s.ps[c]) / dx;
            if ks.is_finite() && ks > 0.0 && (ks - k).abs() > 0.2 * k {
                self.k_c[c] = ks;
                changed = true;
            }
        }
        changed
    }

    /// Granular-temperature transport (seed 000 eq. 24, optional), per cell:
    /// (3/2) ρ_s φ (∂θ/∂t + v·∇θ) = μ_s Φ − P_s ∇·v + ∇·(κ ∇θ) − 3βθ − γ,
    /// γ of eq. 27, κ = (15/4) μ_s (dilute ratio; the closure file carries
    /// no conductivity), upwind advection with the cell-centred solids
    /// velocity, conduction explicit (κ capped for stability), dissipation,
    /// gas damping and compression (∇·v > 0) implicit. Strain from the
    /// start of the step.
    fn update_theta(&mut self, dt: f64) {
        let g = &self.grid;
        let ph = &self.ph;
        let t = &self.table;
        let s = &self.state;
        let e = ph.e;
        let sqrt_pi = std::f64::consts::PI.sqrt();
        for c in 0..g.ncells() {
            let phi = s.phi[c].clamp(0.0, ph.phi_max);
            if phi <= 1e-6 {
                self.theta_new[c] = ph.theta_min;
                continue;
            }
            let th = s.theta[c];
            let m = 1.5 * ph.rho_s * phi;
            let mut explicit = m * th / dt + self.mu_c[c] * self.shear_c[c];
            let mut implicit = m / dt;
            let kcap = 0.2 * m / dt;
            for &a in &g.axes {
                let (lo, hi) = g.cell_faces[a][c];
                let vc = 0.5 * (s.us[a][lo] + s.us[a][hi]);
                let (nm, np) = g.cell_nb[a][c];
                let tm = if nm != NONE { s.theta[nm] } else { th };
                let tp = if np != NONE { s.theta[np] } else { th };
                let h = g.h[a];
                let grad = if vc > 0.0 { (th - tm) / h } else { (tp - th) / h };
                explicit -= m * vc * grad;
                let kap = |nb: usize| if nb != NONE { (3.75 * 0.5 * (self.mu_c[c] + self.mu_c[nb])).min(kcap * h * h) } else { 0.0 };
                explicit += (kap(nm) * (tm - th) + kap(np) * (tp - th)) / (h * h);
            }
            let d = self.div_c[c];
            let g0 = t.g0(phi);
            let comp = ph.rho_s * phi * (1.0 + t.y(phi)) * d;
            let diss = 3.0 * (1.0 - e * e) * g0 * ph.rho_s * phi * phi * (4.0 / (ph.d * sqrt_pi) * th.sqrt() - d);
            let gas = 3.0 * phi * self.bs_c[c];
            for k in [comp, diss, gas] {
                if k > 0.0 {
                    implicit += k;
                } else {
                    explicit -= k * th;
                }
            }
            self.theta_new[c] = (explicit / implicit).clamp(ph.theta_min, ph.theta_max);
        }
        self.state.theta.copy_from_slice(&self.theta_new);
    }

    /// A solids velocity at a face whose donor cell holds no solids carries
    /// no flux but would feel drag and advect momentum; it is set to the
    /// gas velocity (no slip, no force), which changes no flux.
    fn reset_phantom_velocities(&mut self) {
        let g = &self.grid;
        let s = &mut self.state;
        for &a in &g.axes {
            for (fi, f) in g.faces[a].iter().enumerate() {
                if f.kind != FaceKind::Interior {
                    continue;
                }
                let donor = if s.us[a][fi] >= 0.0 { f.lo } else { f.hi };
                let ph = s.phi[donor] < PHANTOM_PHI;
                if ph {
                    s.us[a][fi] = s.ug[a][fi];
                }
                self.phantom[a][fi] = ph;
            }
        }
    }

    /// Largest |gas mixture-flux divergence| × dt over cells (volume
    /// continuity defect per step, dimensionless).
    pub fn continuity_defect(&self) -> f64 {
        let g = &self.grid;
        let s = &self.state;
        let mut worst: f64 = 0.0;
        for c in 0..g.ncells() {
            let mut div = 0.0;
            for &a in &g.axes {
                let (lo, hi) = g.cell_faces[a][c];
                let fl = |fi: usize| {
                    let pt = self.fs[a].phi_t[fi];
                    (1.0 - pt) * s.ug[a][fi] + pt * s.us[a][fi]
                };
                div += (fl(hi) - fl(lo)) / g.h[a];
            }
            worst = worst.max(div.abs());
        }
        worst * self.dt
    }

    /// The closures in use.
    pub fn closures(&self) -> &dyn Closures {
        self.closures
    }

    /// K = dP_s/dφ at each cell (from the last step).
    pub fn k_cells(&self) -> &[f64] {
        &self.k_c
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn limiters_are_tvd_and_second_order_at_r_1() {
        for l in [Limiter::Superbee, Limiter::VanLeer] {
            assert_eq!(l.psi(-1.0), 0.0);
            assert_eq!(l.psi(0.0), 0.0);
            assert!((l.psi(1.0) - 1.0).abs() < 1e-15);
            for r in [0.1, 0.5, 2.0, 10.0] {
                let p = l.psi(r);
                assert!(p >= 0.0 && p <= 2.0 && p <= 2.0 * r + 1e-15, "{l:?} {r} {p}");
            }
        }
        assert_eq!(Limiter::Superbee.psi(0.5), 1.0);
        assert_eq!(Limiter::Superbee.psi(3.0), 2.0);
        assert!((Limiter::VanLeer.psi(3.0) - 1.5).abs() < 1e-15);
        assert_eq!(Limiter::Upwind.psi(1.0), 0.0);
    }
}
