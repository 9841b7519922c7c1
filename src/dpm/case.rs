//! One homogeneous periodic-box case: build the state, equilibrate, run
//! production in blocks and measure y (virial), μ (Green-Kubo), collision
//! frequency and dissipation rate, with error bars from blocks.
//!
//! Reduced units m = d = 1 and target θ = 1 (conventions.md). Reported μ is
//! in units of √(mθ)/d² (μ measured at the held θ divided by √θ, the
//! hard-sphere scaling), μ0 = (5/16)√(1/π).
use super::contact::{ContactLaw, design_speed, m_eff, stiffness_for_overlap};
use super::gk::{GkBlock, gk_estimate};
use super::init::{grown_state, rescale_to};
use super::lees_edwards::shear_viscosity;
use super::sim::{Sim, Thermostat};
use super::stats::{MultiTau, block_average};
use crate::closures::rdf::{carnahan_starling, carnahan_starling_dphi};
use crate::closures::solids::{ENSKOG_C, enskog_viscosity, pressure_cs};
use crate::core::rng::seeded;
use crate::core::{CalibError, Range, Result, check_range};
use serde_json::{Value, json};
use std::f64::consts::PI;
use std::time::Instant;

/// μ0 = (5/16)√(mθ/π)/d² at m = d = θ = 1 (conventions.md, no 1.016 factor).
pub const MU0: f64 = 0.3125 / 1.772_453_850_905_516;

/// Largest φ accepted (random growth jams near 0.64; 0.58 leaves margin).
pub const PHI_MAX: f64 = 0.58;

/// What to run.
#[derive(Debug, Clone, PartialEq)]
pub struct CaseSpec {
    pub phi: f64,
    pub e: f64,
    /// Coulomb friction μ_t (0 = frictionless, no rotation).
    pub friction: f64,
    pub n: usize,
    /// Production time (reduced units); None = run until the targets are met.
    pub time: Option<f64>,
    pub seed: u64,
    pub pressure: bool,
    pub viscosity: bool,
    /// Target maximum overlap / d.
    pub overlap: f64,
    /// dt / t_c; None = 1/140 at e = 1 (the velocity-Verlet energy error of
    /// a contact scales as (dt/t_c)²; 1/140 keeps the NVE drift below 1e-4
    /// over a few hundred time units at N ≈ 100) and 1/50 for e < 1.
    pub dt_frac: Option<f64>,
    /// Relative error targets (auto mode).
    pub y_target: f64,
    pub mu_target: f64,
    /// Production-time cap in auto mode.
    pub max_time: f64,
    /// Minimum number of production blocks.
    pub min_blocks: usize,
    /// Growth time of the initial state.
    pub t_grow: f64,
    /// Neighbour-list skin / d.
    pub skin: f64,
    /// Also measure μ by Lees-Edwards shear at γ̇τ = 0.1 and 0.2
    /// (τ = max(μ0/(n g0), 1/ω)), for 8/9 and 1/9 of the production time
    /// (the split that minimises the extrapolation error), extrapolated to
    /// γ̇ → 0 as (4 μ(γ̇) − μ(2γ̇))/3. Frictionless only.
    pub lees_edwards: bool,
}

impl Default for CaseSpec {
    fn default() -> Self {
        CaseSpec {
            phi: 0.3,
            e: 1.0,
            friction: 0.0,
            n: 256,
            time: None,
            seed: 1,
            pressure: true,
            viscosity: true,
            overlap: 0.01,
            dt_frac: None,
            y_target: 0.05,
            mu_target: 0.10,
            max_time: 400.0,
            min_blocks: 8,
            t_grow: 3.0,
            skin: 0.25,
            lees_edwards: false,
        }
    }
}

/// Smallest particle count whose box edge exceeds 2(d + skin), so that the
/// minimum-image convention sees each neighbour once.
pub fn n_min(phi: f64, skin: f64) -> usize {
    let l = 2.0 * (1.0 + skin) * 1.001;
    ((6.0 * phi * l * l * l / PI).ceil() as usize).max(2)
}

impl CaseSpec {
    /// Range checks with the one-line messages of the developers' guide.
    pub fn validate(&self) -> Result<()> {
        check_range("phi", self.phi, Range::open_closed(0.0, PHI_MAX))?;
        check_range("e", self.e, Range::open_closed(0.0, 1.0))?;
        check_range("friction", self.friction, Range::closed(0.0, 10.0))?;
        check_range("overlap", self.overlap, Range::closed(1e-4, 0.05))?;
        if let Some(f) = self.dt_frac {
            check_range("dt_frac", f, Range::open_closed(0.0, 0.02))?;
        }
        check_range("skin", self.skin, Range::closed(0.05, 1.0))?;
        check_range("y_target", self.y_target, Range::open(0.0, 1.0))?;
        check_range("mu_target", self.mu_target, Range::open(0.0, 1.0))?;
        check_range("max_time", self.max_time, Range::open(0.0, 1e6))?;
        check_range("t_grow", self.t_grow, Range::open(0.0, 1e4))?;
        if let Some(t) = self.time {
            check_range("time", t, Range::open(0.0, 1e6))?;
        }
        if self.lees_edwards && self.friction > 0.0 {
            return Err(CalibError::invalid("friction", self.friction, "0 with the Lees-Edwards measurement"));
        }
        if !self.pressure && !self.viscosity && !self.lees_edwards {
            return Err(CalibError::invalid("measure", "(none)", "pressure, viscosity or both"));
        }
        if self.min_blocks < 2 || self.min_blocks > 1000 {
            return Err(CalibError::invalid("min_blocks", self.min_blocks, "[2, 1000]"));
        }
        let nmin = n_min(self.phi, self.skin);
        if self.n < nmin || self.n > 10_000_000 {
            return Err(CalibError::invalid(
                "n",
                self.n,
                format!("[{nmin}, 10000000] at phi = {} (box edge must exceed 2(d + skin))", self.phi),
            ));
        }
        Ok(())
    }
}

/// Everything one case measured.
#[derive(Debug, Clone, PartialEq)]
pub struct CaseResult {
    pub spec: CaseSpec,
    pub theta: f64,
    pub y: f64,
    pub y_err: f64,
    /// Kinetic pressure / (n m θ_ref) (= mean θ with θ_ref = 1).
    pub y_kin: f64,
    /// Collisional pressure / (n m θ_ref) = ⟨Σ r·F⟩/(3N θ_ref); y = y_coll/y_kin.
    pub y_coll: f64,
    pub y_cs: f64,
    /// Estimated relative bias of y from the spring softness (Barker-Henderson
    /// diameter d − √(πθ/2k)): −3 (1 + φ g0'/g0) √(πθ/2k)/d.
    pub y_softness_bias: f64,
    pub mu: f64,
    pub mu_err: f64,
    /// Kinetic-kinetic part of μ (the rest is potential + cross).
    pub mu_kin: f64,
    pub mu_over_mu0: f64,
    pub mu_over_mu0_err: f64,
    pub mu_enskog_over_mu0: f64,
    /// Lees-Edwards μ/μ0 extrapolated to γ̇ → 0 (NaN if not measured).
    pub mu_le_over_mu0: f64,
    pub mu_le_over_mu0_err: f64,
    /// (γ̇, μ/μ0, err) at the two shear rates.
    pub le_rates: Vec<(f64, f64, f64)>,
    pub plateau_t: f64,
    pub collision_rate: f64,
    pub collision_rate_theory: f64,
    pub dissipation_rate: f64,
    pub dissipation_theory: f64,
    pub max_overlap_over_d: f64,
    /// e = 1: (E_end − E_start)/E_start over production; e < 1: the energy
    /// balance residual (E_end − E_start − injected + dissipated)/injected.
    pub energy_drift: f64,
    pub production_time: f64,
    pub steps: u64,
    pub wall_s: f64,
    pub particle_steps_per_s: f64,
    pub converged: bool,
    pub note: String,
    pub k: f64,
    pub dt: f64,
    pub t_c: f64,
    pub eq_time: f64,
    pub eq_ok: bool,
    /// (production time, y_err, mu_over_mu0_err) after each block.
    pub convergence: Vec<(f64, f64, f64)>,
    /// Green-Kubo running integral (lag, μ/μ0 block mean, its s.e.).
    pub gk_curve: Vec<(f64, f64, f64)>,
}

impl CaseResult {
    /// The JSON of `calib dpm case --json` (interfaces.md keys plus details).
    pub fn to_json(&self) -> Value {
        let f = |x: f64| if x.is_finite() { json!(x) } else { Value::Null };
        json!({
            "phi": self.spec.phi, "e": self.spec.e, "friction": self.spec.friction, "n": self.spec.n,
            "theta": f(self.theta), "y": f(self.y), "y_err": f(self.y_err),
            "y_kin": f(self.y_kin), "y_coll": f(self.y_coll), "y_carnahan_starling": f(self.y_cs),
            "y_softness_bias": f(self.y_softness_bias),
            "mu": f(self.mu), "mu_err": f(self.mu_err), "mu_kin": f(self.mu_kin),
            "mu_over_mu0": f(self.mu_over_mu0), "mu_over_mu0_err": f(self.mu_over_mu0_err),
            "mu_enskog_over_mu0": f(self.mu_enskog_over_mu0), "gk_plateau_t": f(self.plateau_t),
            "mu_le_over_mu0": f(self.mu_le_over_mu0), "mu_le_over_mu0_err": f(self.mu_le_over_mu0_err),
            "le_rates": self.le_rates.iter().map(|r| json!([r.0, f(r.1), f(r.2)])).collect::<Vec<_>>(),
            "collision_rate": f(self.collision_rate), "collision_rate_theory": f(self.collision_rate_theory),
            "dissipation_rate": f(self.dissipation_rate), "dissipation_theory": f(self.dissipation_theory),
            "max_overlap_over_d": f(self.max_overlap_over_d), "energy_drift": f(self.energy_drift),
            "production_time": self.production_time, "steps": self.steps,
            "wall_s": self.wall_s, "particle_steps_per_s": f(self.particle_steps_per_s),
            "converged": self.converged, "note": self.note,
            "k": self.k, "dt": self.dt, "t_c": self.t_c,
            "equilibration_time": self.eq_time, "equilibrated": self.eq_ok,
            "y_rel_err": f(self.y_err / self.y), "mu_rel_err": f(self.mu_err / self.mu),
            "threads": rayon::current_num_threads(),
        })
    }
}

/// Kinetic-theory collision frequency per particle: ω = 24 φ g0 √(θ/π)/d.
pub fn collision_rate_kt(phi: f64, theta: f64) -> f64 {
    24.0 * phi * carnahan_starling(phi) * (theta / PI).sqrt()
}

/// Collisional dissipation per particle from seed 000 eq. 27 (∇·v = 0)
/// divided by the number density n = 6φ/(π d³):
/// Γ = 12 (1 − e²) φ g0 m θ^{3/2}/(d √π).
pub fn dissipation_kt(phi: f64, e: f64, theta: f64) -> f64 {
    12.0 * (1.0 - e * e) * phi * carnahan_starling(phi) * theta.powf(1.5) / PI.sqrt()
}

/// Running production sums.
#[derive(Default)]
struct Acc {
    w: Vec<f64>,
    th: Vec<f64>,
    contact_time: f64,
    diss: f64,
    max_overlap: f64,
    steps: u64,
}

/// Runs one case.
pub fn run_case(spec: &CaseSpec) -> Result<CaseResult> {
    spec.validate()?;
    let t0 = Instant::now();
    let theta = 1.0;
    let (phi, n) = (spec.phi, spec.n);
    let nf = n as f64;
    let omega = collision_rate_kt(phi, theta);
    let dens = 6.0 * phi / PI;
    let g0 = carnahan_starling(phi);
    let tau_eta = (MU0 / (dens * g0)).max(1.0 / omega);
    let mut t_block = if spec.viscosity { (30.0 * tau_eta).max(2.0) } else { (20.0 / omega).max(0.5) };
    if let Some(t) = spec.time {
        let nb = ((t / t_block).round() as usize).max(spec.min_blocks);
        t_block = t / nb as f64;
    }
    let t_est = spec.time.unwrap_or((4.0 * spec.min_blocks as f64 * t_block).min(spec.max_time)) + spec.t_grow + 10.0 / omega;
    let meff = m_eff(1.0);
    let n_coll = nf * omega * t_est / 2.0;
    // with Lees-Edwards the shear adds up to γ̇_max d = 0.2 d/τ to the
    // normal approach speed
    let v_shear = if spec.lees_edwards { 0.2 / tau_eta } else { 0.0 };
    let v_design = (design_speed(theta, n_coll).powi(2) + v_shear * v_shear).sqrt();
    let k = stiffness_for_overlap(spec.overlap, v_design, 1.0, meff);
    let law = ContactLaw::new(1.0, 1.0, k, spec.e, spec.friction)?;
    let t_c = law.t_c();
    let dt = spec.dt_frac.unwrap_or(if spec.e >= 1.0 { 1.0 / 140.0 } else { 0.02 }) * t_c;

    // initial state
    let mut sim = grown_state(law, phi, n, theta, dt, spec.skin, spec.t_grow, spec.seed);
    let mut total_steps = (spec.t_grow / dt).ceil() as u64;
    if spec.e < 1.0 {
        let power_guess = nf * dissipation_kt(phi, spec.e, theta);
        sim.thermostat = Some(Thermostat::new(theta, 5, 10.0 / omega, 2.0 / omega, power_guess, seeded(spec.seed, 3)));
    }

    // equilibration: windows of ~5 collisions per particle (at least 0.5); at least 3
    // windows (15 collisions per particle) and until y of two successive
    // windows agrees within 3 %; at most 12 windows
    let t_win = (5.0 / omega).max(0.5);
    let win_steps = (t_win / dt).ceil() as u64;
    let mut y_prev = f64::NAN;
    let mut eq_ok = false;
    let mut eq_windows = 0;
    for wdx in 0..12 {
        let (mut sw, mut st) = (0.0, 0.0);
        for _ in 0..win_steps {
            sim.step();
            sw += sim.sums.virial[0] + sim.sums.virial[1] + sim.sums.virial[2];
            st += sim.theta();
        }
        check_state(&sim, "equilibration")?;
        total_steps += win_steps;
        eq_windows += 1;
        if spec.e >= 1.0 {
            rescale_to(&mut sim, theta);
        }
        let y = sw / (3.0 * nf * st);
        if wdx >= 2 && (y - y_prev).abs() <= 0.03 * y.abs().max(1e-3) {
            eq_ok = true;
            break;
        }
        y_prev = y;
    }
    let eq_time = eq_windows as f64 * win_steps as f64 * dt;
    if spec.e >= 1.0 {
        rescale_to(&mut sim, theta);
        sim.eval_forces();
    }

    // production
    let vol = sim.pbox.volume();
    let e0 = sim.energy();
    let inj0 = sim.thermostat.as_ref().map(|t| t.injected).unwrap_or(0.0);
    let block_steps = (t_block / dt).ceil() as u64;
    let levels = ((block_steps as f64 / 16.0).log2().ceil() as usize + 2).clamp(4, 30);
    let sample_every = 10u64;
    let mut acc = Acc::default();
    let mut blocks: Vec<GkBlock> = Vec::new();
    let mut convergence = Vec::new();
    let mut prod_steps = 0u64;
    let max_blocks = match spec.time {
        Some(_) => usize::MAX,
        None => ((spec.max_time / t_block).floor() as usize).max(spec.min_blocks),
    };
    let fixed_blocks = spec.time.map(|t| ((t / t_block).round() as usize).max(1));
    let mut lags: Vec<f64> = Vec::new();
    let mut diss_sum;
    loop {
        let mut mt = if spec.viscosity { Some(MultiTau::new(12, 16, 2, levels)) } else { None };
        let mut th_sum = 0.0;
        for s in 0..block_steps {
            sim.step();
            let vir = sim.sums.virial;
            let kin = sim.kin;
            if let Some(mt) = mt.as_mut() {
                let mut ch = [0.0; 12];
                let tr_t = (kin[0] + kin[1] + kin[2] + vir[0] + vir[1] + vir[2]) / 3.0;
                let tr_k = (kin[0] + kin[1] + kin[2]) / 3.0;
                for a in 0..3 {
                    ch[a] = (kin[3 + a] + vir[3 + a]) / vol;
                    ch[3 + a] = (kin[a] + vir[a] - tr_t) / vol;
                    ch[6 + a] = kin[3 + a] / vol;
                    ch[9 + a] = (kin[a] - tr_k) / vol;
                }
                mt.push(&ch);
            }
            let th = sim.theta();
            th_sum += th;
            acc.contact_time += sim.sums.contacts as f64 * dt;
            acc.diss += sim.sums.power * dt;
            acc.max_overlap = acc.max_overlap.max(sim.sums.max_overlap);
            if s % sample_every == 0 {
                acc.w.push((vir[0] + vir[1] + vir[2]) / (3.0 * nf));
                acc.th.push(th);
            }
        }
        check_state(&sim, "production")?;
        acc.steps += block_steps;
        prod_steps += block_steps;
        diss_sum = acc.diss;
        if let Some(mt) = mt {
            let theta_b = th_sum / block_steps as f64;
            let res = mt.result();
            let lag_b: Vec<f64> = res.iter().map(|r| r.0 * dt).collect();
            let scale = vol / (10.0 * theta_b) / theta_b.sqrt();
            let comb = |c: &[f64], o: usize| scale * (2.0 * (c[o] + c[o + 1] + c[o + 2]) + c[o + 3] + c[o + 4] + c[o + 5]);
            let tot: Vec<f64> = res.iter().map(|r| comb(&r.1, 0)).collect();
            let kin: Vec<f64> = res.iter().map(|r| comb(&r.1, 6)).collect();
            if lags.is_empty() || lag_b.len() < lags.len() {
                lags = lag_b;
            }
            blocks.push(GkBlock { integrand: tot, integrand_kin: kin });
        }
        // error after this block
        let (y, y_err) = y_estimate(&acc);
        let t_max = t_block / 4.0;
        let gk = if blocks.len() >= 2 { Some(gk_estimate(&lags, &blocks, t_max, tau_eta)) } else { None };
        let mu_rel = gk.as_ref().map(|g| g.err / g.mu).unwrap_or(f64::INFINITY);
        convergence.push((
            prod_steps as f64 * dt,
            y_err,
            gk.as_ref().map(|g| g.err / MU0).unwrap_or(f64::NAN),
        ));
        let nb = blocks.len().max(convergence.len());
        let enough = match fixed_blocks {
            Some(fb) => nb >= fb,
            None => {
                nb >= spec.min_blocks
                    && (!spec.pressure || y_err <= spec.y_target * y.abs())
                    && (!spec.viscosity || mu_rel <= spec.mu_target)
            }
        };
        if enough || nb >= max_blocks {
            break;
        }
    }
    let production_time = prod_steps as f64 * dt;
    total_steps += prod_steps;

    let mut le_rates = Vec::new();
    let (mut mu_le, mut mu_le_err) = (f64::NAN, f64::NAN);
    if spec.lees_edwards {
        let th = sim.theta();
        // the extrapolation (4 μ1 − μ2)/3 has variance (16 σ1² + σ2²)/9 with
        // σ_i² ∝ 1/(γ̇_i² T_i): for a fixed total it is smallest at T1 = 8 T2
        let t_total = production_time.max(40.0 * tau_eta);
        let t_relax = 5.0 * tau_eta;
        for (rate, t_le) in [(0.1 / tau_eta, t_total * 8.0 / 9.0), (0.2 / tau_eta, (t_total / 9.0).max(10.0 * tau_eta))] {
            let (m, e, mo) = shear_viscosity(&sim, rate, t_relax, t_le)?;
            acc.max_overlap = acc.max_overlap.max(mo);
            total_steps += ((t_le + t_relax) / dt).ceil() as u64;
            le_rates.push((rate, m / th.sqrt() / MU0, e / th.sqrt() / MU0));
        }
        let (m1, e1) = (le_rates[0].1, le_rates[0].2);
        let (m2, e2) = (le_rates[1].1, le_rates[1].2);
        mu_le = (4.0 * m1 - m2) / 3.0;
        mu_le_err = (16.0 * e1 * e1 + e2 * e2).sqrt() / 3.0;
    }

    let (y, y_err) = y_estimate(&acc);
    let th_mean = acc.th.iter().sum::<f64>() / acc.th.len() as f64;
    let y_coll = acc.w.iter().sum::<f64>() / acc.w.len() as f64 / theta;
    let (mu, mu_err, mu_kin, plateau_t, gk_curve) = if spec.viscosity {
        let g = gk_estimate(&lags, &blocks, t_block / 4.0, tau_eta);
        let c = g.curve.iter().map(|&(t, m, e)| (t, m / MU0, e / MU0)).collect();
        (g.mu, g.err, g.mu_kin, g.t_plateau, c)
    } else {
        (f64::NAN, f64::NAN, f64::NAN, f64::NAN, Vec::new())
    };
    let e_end = sim.energy();
    let energy_drift = match &sim.thermostat {
        None => (e_end - e0) / e0,
        // energy balance residual relative to the energy injected
        Some(th) => (e_end - e0 - (th.injected - inj0) + diss_sum) / (th.injected - inj0).max(e0),
    };
    let wall_s = t0.elapsed().as_secs_f64();
    let y_rel = y_err / y;
    let mu_rel = mu_err / mu;
    let mut notes = Vec::new();
    let mut converged = true;
    if spec.pressure && !(y_rel <= spec.y_target) {
        converged = false;
        notes.push(format!("y rel. error {:.3} above target {}", y_rel, spec.y_target));
    }
    if spec.viscosity && !(mu_rel <= spec.mu_target) {
        converged = false;
        notes.push(format!("mu rel. error {:.3} above target {}", mu_rel, spec.mu_target));
    }
    if !eq_ok {
        notes.push("equilibration criterion (y of successive windows within 3 %) not met in 12 windows".into());
    }
    if phi > 0.494 {
        notes.push("phi above freezing (0.494): metastable state from fast growth".into());
    }
    notes.push(format!(
        "reached y rel. err {:.4}, mu rel. err {:.4} in production time {:.3}",
        y_rel, mu_rel, production_time
    ));
    Ok(CaseResult {
        spec: spec.clone(),
        theta: th_mean,
        y,
        y_err,
        y_kin: th_mean / theta,
        y_coll,
        y_cs: pressure_cs(phi, spec.e),
        y_softness_bias: -3.0 * (1.0 + phi * carnahan_starling_dphi(phi) / g0) * (PI * theta / (2.0 * k)).sqrt(),
        mu,
        mu_err,
        mu_kin,
        mu_over_mu0: mu / MU0,
        mu_over_mu0_err: mu_err / MU0,
        mu_enskog_over_mu0: enskog_viscosity(phi, ENSKOG_C),
        mu_le_over_mu0: mu_le,
        mu_le_over_mu0_err: mu_le_err,
        le_rates,
        plateau_t,
        collision_rate: 2.0 * acc.contact_time / (t_c * nf * production_time),
        collision_rate_theory: collision_rate_kt(phi, th_mean),
        dissipation_rate: acc.diss / (nf * production_time),
        dissipation_theory: dissipation_kt(phi, spec.e, th_mean),
        max_overlap_over_d: acc.max_overlap / law.d,
        energy_drift,
        production_time,
        steps: total_steps,
        wall_s,
        particle_steps_per_s: total_steps as f64 * nf / wall_s,
        converged,
        note: notes.join("; "),
        k,
        dt,
        t_c,
        eq_time,
        eq_ok,
        convergence,
        gk_curve,
    })
}

/// y = ⟨W⟩/(3N⟨θ⟩) with the block-averaging error of the ratio
/// (delta method on z = W/(3N) − y θ).
fn y_estimate(acc: &Acc) -> (f64, f64) {
    let nw = acc.w.len() as f64;
    let wm = acc.w.iter().sum::<f64>() / nw;
    let tm = acc.th.iter().sum::<f64>() / nw;
    let y = wm / tm;
    let z: Vec<f64> = acc.w.iter().zip(&acc.th).map(|(w, t)| w - y * t).collect();
    let (_, se) = block_average(&z);
    (y, se / tm)
}

fn check_state(sim: &Sim, stage: &str) -> Result<()> {
    let e = sim.energy();
    if !e.is_finite() || sim.sums.max_overlap > 0.5 * sim.law.d {
        return Err(CalibError::run_failed(
            "dpm",
            format!("{stage}, t = {:.4}", sim.time),
            format!("diverged: energy {e}, max overlap {:.3} d", sim.sums.max_overlap / sim.law.d),
        ));
    }
    Ok(())
}
