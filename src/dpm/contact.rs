//! Linear spring-dashpot contact law (seed 000 eqs. 14-19), reduced units
//! m = d = 1 (conventions.md), with the stiffness and time step chosen from
//! the requested accuracy (numerics-notes.md "Soft-sphere particles").
//!
//! Normal force on i from j (n = (x_i − x_j)/|x_i − x_j|, overlap δ = d − r):
//!   F_n = (k δ − η v_n) n,  v_n = (v_i − v_j)·n,
//! left unclipped (it may turn slightly attractive at the end of a damped
//! contact), as LAMMPS `gran/hooke`, so that the restitution and contact
//! time below are exact for a binary collision:
//!   η = −2 ln e √(m_eff k / (π² + ln² e)),
//!   t_c = π / √(k/m_eff − (η/2m_eff)²).
//! Tangential (only when μ_t > 0): a history-free viscous-Coulomb law,
//!   F_t = −min(γ_t |v_t|, μ_t |F_n|) v_t/|v_t|,
//! v_t the tangential slip at the contact point (eq. 19), with the lever
//! arm r/2 to the contact point so that angular momentum is conserved
//! exactly (the default: sticking contacts as strongly damped sliding).
//! With `kt > 0` instead the Cundall-Strack spring with history (LAMMPS
//! `gran/hooke/history`): the stretch ξ of the pair, rotated into the
//! current tangent plane (length kept), grows by v_t dt each step,
//!   F_t = −k_t ξ − γ_t v_t,  capped at μ_t |F_n| (then ξ = −(F_t + γ_t v_t)/k_t),
//! see `tangential_spring`.
//!
//! With `hertz` (`ContactLaw::hertz`) the normal force is Hertz's with
//! Tsuji damping and the spring's stiffness and damping follow Mindlin's
//! δ-dependence (`super::hertz`).
use super::hertz::{hertz_contact_time, tsuji_alpha};
use crate::core::{CalibError, Range, Result, check_range};

/// The contact law of one monodisperse system.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactLaw {
    /// Particle diameter d (reduced: 1).
    pub d: f64,
    /// Particle mass m (reduced: 1).
    pub m: f64,
    /// Normal spring stiffness k.
    pub k: f64,
    /// Normal dashpot coefficient η (force per velocity).
    pub eta: f64,
    /// Normal coefficient of restitution e (the input η came from).
    pub e: f64,
    /// Coulomb friction coefficient μ_t (0: no tangential force, no rotation).
    pub mu_t: f64,
    /// Tangential damping coefficient γ_t (used only when μ_t > 0).
    pub gamma_t: f64,
    /// Tangential spring stiffness k_t (Cundall-Strack, with history);
    /// 0 = the history-free viscous-Coulomb law.
    pub kt: f64,
    /// Hertz normal force k δ^{3/2} − η δ^{1/4} v_n (k = k_h, η = α √(m* k_h))
    /// instead of the linear k δ − η v_n.
    pub hertz: bool,
    /// Normal impact speed at which `t_c()` is quoted for Hertz contacts
    /// (their t_c ∝ v^{−1/5}); unused for linear ones.
    pub v_ref: f64,
    /// Rolling-friction coefficient μ_r of `rolling_torque` (0: none; needs μ_t > 0).
    pub mu_r: f64,
}

/// Reduced mass of two equal particles.
pub fn m_eff(m: f64) -> f64 {
    0.5 * m
}

/// Dashpot coefficient from restitution (numerics-notes.md):
/// η = −2 ln e √(m_eff k / (π² + ln² e)); η = 0 at e = 1.
pub fn eta_from_restitution(e: f64, k: f64, meff: f64) -> f64 {
    if e >= 1.0 {
        return 0.0;
    }
    let le = e.ln();
    -2.0 * le * (meff * k / (std::f64::consts::PI.powi(2) + le * le)).sqrt()
}

/// Contact time of the damped linear spring: t_c = π / √(k/m_eff − (η/2m_eff)²).
pub fn contact_time(k: f64, eta: f64, meff: f64) -> f64 {
    std::f64::consts::PI / (k / meff - (eta / (2.0 * meff)).powi(2)).sqrt()
}

/// Undamped maximum overlap of a head-on collision at normal approach speed v_n:
/// δ_max = v_n √(m_eff/k).
pub fn undamped_max_overlap(v_n: f64, k: f64, meff: f64) -> f64 {
    v_n * (meff / k).sqrt()
}

/// Stiffness for which a head-on collision at relative normal speed `v_design`
/// overlaps at most `overlap`·d (undamped, conservative for e < 1):
/// k = m_eff (v_design / (overlap d))².
pub fn stiffness_for_overlap(overlap: f64, v_design: f64, d: f64, meff: f64) -> f64 {
    meff * (v_design / (overlap * d)).powi(2)
}

/// Design normal speed for a run with `n_coll` expected binary collisions at
/// temperature θ: the collision-flux-weighted normal relative speed has
/// P(v_n > v) = exp(−v²/(4θ)), so the expected largest of n_coll collisions is
/// v ≈ √(4θ ln n_coll); v²/4θ − ln n_coll of the largest is Gumbel
/// distributed, so √(4θ (ln n_coll + 3)) is exceeded in about 5 % of runs. Never below 4√θ
/// (numerics-notes.md).
pub fn design_speed(theta: f64, n_coll: f64) -> f64 {
    let lnn = n_coll.max(1.0).ln() + 3.0;
    (4.0 * theta * lnn).sqrt().max(4.0 * theta.sqrt())
}

impl ContactLaw {
    /// A law for diameter `d`, mass `m`, stiffness `k`, restitution `e` and
    /// friction `mu_t`. The tangential damping γ_t makes the sticking
    /// relaxation time (2/7) m_eff/γ_t equal to t_c/10, i.e. at least 5 steps
    /// at dt ≤ t_c/50.
    pub fn new(d: f64, m: f64, k: f64, e: f64, mu_t: f64) -> Result<ContactLaw> {
        check_range("e", e, Range::open_closed(0.0, 1.0))?;
        check_range("friction", mu_t, Range::closed(0.0, 10.0))?;
        check_range("k", k, Range::open(0.0, f64::INFINITY))?;
        let meff = m_eff(m);
        let eta = eta_from_restitution(e, k, meff);
        let tc = contact_time(k, eta, meff);
        if !tc.is_finite() {
            return Err(CalibError::invalid("e", e, "(0, 1] with an underdamped contact"));
        }
        let gamma_t = if mu_t > 0.0 { (2.0 / 7.0) * meff * 10.0 / tc } else { 0.0 };
        Ok(ContactLaw { d, m, k, eta, e, mu_t, gamma_t, kt: 0.0, hertz: false, v_ref: 0.0, mu_r: 0.0 })
    }

    /// A Hertz law (Tsuji damping for restitution `e`) with k_h = `kh`
    /// (F_n = k_h δ^{3/2} at rest), t_c quoted at impact speed `v_ref` (use
    /// the largest expected one: it gives the shortest contact). γ_t of the
    /// viscous tangential law as in `new`, from that t_c.
    pub fn hertz(d: f64, m: f64, kh: f64, e: f64, mu_t: f64, v_ref: f64) -> Result<ContactLaw> {
        check_range("e", e, Range::closed(0.05, 1.0))?;
        check_range("friction", mu_t, Range::closed(0.0, 10.0))?;
        check_range("k", kh, Range::open(0.0, f64::INFINITY))?;
        check_range("v_ref", v_ref, Range::open(0.0, f64::INFINITY))?;
        let meff = m_eff(m);
        let eta = tsuji_alpha(e) * (meff * kh).sqrt();
        let mut law = ContactLaw { d, m, k: kh, eta, e, mu_t, gamma_t: 0.0, kt: 0.0, hertz: true, v_ref, mu_r: 0.0 };
        if mu_t > 0.0 {
            law.gamma_t = (2.0 / 7.0) * meff * 10.0 / law.t_c();
        }
        Ok(law)
    }

    /// The same law with the Cundall-Strack tangential spring k_t = ratio·k
    /// and tangential damping γ_t = `gamma_t_over_eta`·η (LAMMPS's default
    /// is γ_t = γ_n/2). With k_t/k = 2/7 a sticking contact's tangential
    /// period equals the normal one (m_t = (2/7) m_eff for solid spheres).
    pub fn with_tangential_spring(mut self, kt_over_kn: f64, gamma_t_over_eta: f64) -> Result<ContactLaw> {
        check_range("kt_over_kn", kt_over_kn, Range::open_closed(0.0, 10.0))?;
        check_range("gamma_t_over_eta", gamma_t_over_eta, Range::closed(0.0, 10.0))?;
        self.kt = kt_over_kn * self.k;
        self.gamma_t = gamma_t_over_eta * self.eta;
        Ok(self)
    }

    /// The same law with rolling resistance μ_r ∈ [0, 1] (`rolling_torque`);
    /// rotation needs friction, so μ_r > 0 needs μ_t > 0.
    pub fn with_rolling(mut self, mu_r: f64) -> Result<ContactLaw> {
        check_range("rolling_friction", mu_r, Range::closed(0.0, 1.0))?;
        if mu_r > 0.0 && self.mu_t == 0.0 {
            return Err(CalibError::invalid("rolling_friction", mu_r, "0 without friction (rotation needs friction > 0)"));
        }
        self.mu_r = mu_r;
        Ok(self)
    }

    /// Whether the tangential spring with history is active.
    pub fn history(&self) -> bool {
        self.kt > 0.0 && self.mu_t > 0.0
    }

    /// Contact time t_c of a binary collision (Hertz: at speed `v_ref`).
    pub fn t_c(&self) -> f64 {
        let meff = m_eff(self.m);
        if self.hertz {
            hertz_contact_time(self.k, self.eta / (meff * self.k).sqrt(), meff, self.v_ref)
        } else {
            contact_time(self.k, self.eta, meff)
        }
    }

    /// Normal stiffness and damping at overlap δ: (k, η) linear, (k_h δ^{1/2},
    /// η δ^{1/4}) Hertz, so that F_n = k δ − η v_n in both.
    #[inline(always)]
    pub fn normal_coefficients(&self, overlap: f64) -> (f64, f64) {
        if self.hertz {
            let s = overlap.max(0.0).sqrt();
            (self.k * s, self.eta * s.sqrt())
        } else {
            (self.k, self.eta)
        }
    }

    /// Elastic energy of the normal spring at overlap δ given its
    /// `normal_coefficients` stiffness k: ½ k δ² linear, (2/5) k δ² Hertz.
    #[inline(always)]
    pub fn normal_energy(&self, k: f64, overlap: f64) -> f64 {
        (if self.hertz { 0.4 } else { 0.5 }) * k * overlap * overlap
    }

    /// Whether rotation and tangential forces are active.
    pub fn frictional(&self) -> bool {
        self.mu_t > 0.0
    }

    /// Moment of inertia of a solid sphere, (2/5) m (d/2)² = m d²/10.
    pub fn inertia(&self) -> f64 {
        0.1 * self.m * self.d * self.d
    }
}

/// Result of one pair evaluation, force on particle i.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct PairForce {
    /// Total force on i.
    pub f: [f64; 3],
    /// Torque on i (zero without friction).
    pub torque: [f64; 3],
    /// Overlap δ.
    pub overlap: f64,
    /// Dissipated power of this pair (η v_n² + |F_t·v_t|).
    pub power: f64,
    /// Spring energy ½ k δ².
    pub energy: f64,
    /// Magnitude of the normal force |F_n|.
    pub fnorm: f64,
}

/// Normal-only pair force on i for separation r = x_i − x_j (already
/// minimum-imaged) with |r|² = r2 < d², relative velocity dv = v_i − v_j.
#[derive(Debug, Clone, Copy)]
pub struct NormalForce {
    pub f: [f64; 3],
    pub overlap: f64,
    /// Normal approach speed (v_i − v_j)·n, n from j to i.
    pub vn: f64,
    /// Stiffness and damping at this overlap (`normal_coefficients`).
    pub k: f64,
    pub eta: f64,
}

/// The normal force on i (linear or Hertz per `law.hertz`).
#[inline(always)]
pub fn normal_force(law: &ContactLaw, r: [f64; 3], r2: f64, dv: [f64; 3]) -> NormalForce {
    let dist = r2.sqrt();
    let inv = 1.0 / dist;
    let n = [r[0] * inv, r[1] * inv, r[2] * inv];
    let overlap = law.d - dist;
    let vn = dv[0] * n[0] + dv[1] * n[1] + dv[2] * n[2];
    let (k, eta) = law.normal_coefficients(overlap);
    let fmag = k * overlap - eta * vn;
    NormalForce { f: [fmag * n[0], fmag * n[1], fmag * n[2]], overlap, vn, k, eta }
}

/// Full pair force (normal + tangential + torque) on i. `wi`, `wj` are the
/// angular velocities (ignored when μ_t = 0).
#[inline]
pub fn pair_force(law: &ContactLaw, r: [f64; 3], r2: f64, dv: [f64; 3], wi: [f64; 3], wj: [f64; 3]) -> PairForce {
    let nf = normal_force(law, r, r2, dv);
    let fnv = nf.f;
    let fnorm = dot(fnv, fnv).sqrt();
    let mut out = PairForce { f: fnv, torque: [0.0; 3], overlap: nf.overlap, power: nf.eta * nf.vn * nf.vn, energy: law.normal_energy(nf.k, nf.overlap), fnorm };
    if law.mu_t > 0.0 {
        let dist = r2.sqrt();
        // n_ij from i to j
        let nij = [-r[0] / dist, -r[1] / dist, -r[2] / dist];
        let arm = 0.5 * dist;
        let ws = [wi[0] + wj[0], wi[1] + wj[1], wi[2] + wj[2]];
        let wxn = cross(ws, nij);
        let vs = [dv[0] + arm * wxn[0], dv[1] + arm * wxn[1], dv[2] + arm * wxn[2]];
        let vsn = vs[0] * nij[0] + vs[1] * nij[1] + vs[2] * nij[2];
        let vt = [vs[0] - vsn * nij[0], vs[1] - vsn * nij[1], vs[2] - vsn * nij[2]];
        let vtm = (vt[0] * vt[0] + vt[1] * vt[1] + vt[2] * vt[2]).sqrt();
        if vtm > 0.0 {
            let ftm = (law.gamma_t * vtm).min(law.mu_t * fnorm);
            let s = -ftm / vtm;
            let ft = [s * vt[0], s * vt[1], s * vt[2]];
            for a in 0..3 {
                out.f[a] += ft[a];
            }
            let an = [arm * nij[0], arm * nij[1], arm * nij[2]];
            out.torque = cross(an, ft);
            out.power += ftm * vtm;
        }
    }
    out
}

/// Pair force on i with the Cundall-Strack tangential spring; `xi` is i's
/// copy of the pair's stretch half a step ahead, ξ(t + dt/2) (j holds −ξ,
/// updated by the mirrored call, bitwise antisymmetric), advanced by v_t·dt
/// with the force taken at ξ(t) = ξ(t − dt/2) + v_t dt/2 (dt = 0: evaluate
/// only).
/// `power` is the dissipation −F_t·v_t − d(½ k_t ξ²)/dt (γ_t v_t² at dt = 0),
/// `energy` includes ½ k_t ξ².
#[inline]
#[allow(clippy::too_many_arguments)]
pub fn pair_force_spring(law: &ContactLaw, r: [f64; 3], r2: f64, dv: [f64; 3], wi: [f64; 3], wj: [f64; 3], xi: &mut [f64; 3], dt: f64) -> PairForce {
    let nf = normal_force(law, r, r2, dv);
    let (fnv, overlap, vn) = (nf.f, nf.overlap, nf.vn);
    // Mindlin: tangent stiffness and damping scale with the normal ones
    let (kt, gamma_t) = if law.hertz {
        let s = overlap.max(0.0).sqrt();
        (1.5 * law.kt * s, law.gamma_t * s.sqrt())
    } else {
        (law.kt, law.gamma_t)
    };
    let dist = r2.sqrt();
    let nij = [-r[0] / dist, -r[1] / dist, -r[2] / dist];
    let arm = 0.5 * dist;
    let ws = [wi[0] + wj[0], wi[1] + wj[1], wi[2] + wj[2]];
    let wxn = cross(ws, nij);
    let vs = [dv[0] + arm * wxn[0], dv[1] + arm * wxn[1], dv[2] + arm * wxn[2]];
    let vsn = dot(vs, nij);
    let vt = [vs[0] - vsn * nij[0], vs[1] - vsn * nij[1], vs[2] - vsn * nij[2]];
    // rotate ξ into the current tangent plane, keeping its length
    let old2 = dot(*xi, *xi);
    let xn = dot(*xi, nij);
    let mut x = [xi[0] - xn * nij[0], xi[1] - xn * nij[1], xi[2] - xn * nij[2]];
    let p2 = dot(x, x);
    if p2 > 0.0 {
        let s = (old2 / p2).sqrt();
        x = [x[0] * s, x[1] * s, x[2] * s];
    }
    let e_old = 0.5 * kt * old2;
    // the stored ξ is the stretch half a step ahead of the force (t + dt/2):
    // the force sees ξ(t) = ξ(t − dt/2) + v_t(t) dt/2 and ξ(t + dt/2) =
    // ξ(t − dt/2) + v_t(t) dt is kept, the midpoint rule (second order); the
    // plain ξ += v_t dt with the full-step v_t is a right-rectangle sum, and
    // its O(dt) lag put the sticking β 1.5 % (linear) and 2.4 % (Hertz) off
    // at dt = t_c/400 in tests/dpm_oblique.rs
    let half = 0.5 * dt;
    for a in 0..3 {
        x[a] += vt[a] * half;
    }
    let mut ft = [-kt * x[0] - gamma_t * vt[0], -kt * x[1] - gamma_t * vt[1], -kt * x[2] - gamma_t * vt[2]];
    let fnorm = dot(fnv, fnv).sqrt();
    let cap = law.mu_t * fnorm;
    let ftm = dot(ft, ft).sqrt();
    if ftm > cap {
        let s = cap / ftm;
        for a in 0..3 {
            ft[a] *= s;
            x[a] = -(ft[a] + gamma_t * vt[a]) / kt;
        }
    }
    for a in 0..3 {
        x[a] += vt[a] * half;
    }
    *xi = x;
    let e_new = 0.5 * kt * dot(x, x);
    let an = [arm * nij[0], arm * nij[1], arm * nij[2]];
    let diss_t = if dt > 0.0 { -dot(ft, vt) - (e_new - e_old) / dt } else { gamma_t * dot(vt, vt) };
    PairForce {
        f: [fnv[0] + ft[0], fnv[1] + ft[1], fnv[2] + ft[2]],
        torque: cross(an, ft),
        overlap,
        power: nf.eta * vn * vn + diss_t,
        energy: law.normal_energy(nf.k, overlap) + e_new,
        fnorm,
    }
}

/// Rolling resistance of the constant directional torque type (Zhou et al.
/// 1999, model A of Ai, Chen, Rotter & Ooi 2011, LIGGGHTS `rolling_friction
/// cdt`): the torque on i is M_r = −μ_r R* |F_n| ω_r/|ω_r|, with ω_r the
/// part of ω_i − ω_j in the tangent plane (rolling; twisting is not
/// resisted) and R* = d/4; j gets −M_r. A pure rolling pair therefore
/// decelerates at the constant rate dω_r/dt = −2 μ_r R* |F_n|/I. With dt > 0
/// |M_r| is capped at I |ω_r|/(2 dt), the torque that stops the relative
/// rolling within the step, so that it stops instead of reversing (the
/// chattering of the plain model). Returns (M_r, dissipated power −M_r·ω_r).
#[inline]
pub fn rolling_torque(law: &ContactLaw, r: [f64; 3], r2: f64, wi: [f64; 3], wj: [f64; 3], fnorm: f64, dt: f64) -> ([f64; 3], f64) {
    let inv2 = 1.0 / r2;
    let wd = [wi[0] - wj[0], wi[1] - wj[1], wi[2] - wj[2]];
    let wn = dot(wd, r) * inv2;
    let wr = [wd[0] - wn * r[0], wd[1] - wn * r[1], wd[2] - wn * r[2]];
    let wm = dot(wr, wr).sqrt();
    if wm == 0.0 {
        return ([0.0; 3], 0.0);
    }
    let mut m = law.mu_r * 0.25 * law.d * fnorm;
    if dt > 0.0 {
        m = m.min(0.5 * law.inertia() * wm / dt);
    }
    let s = -m / wm;
    ([s * wr[0], s * wr[1], s * wr[2]], m * wm)
}

#[inline(always)]
fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// Cross product a × b.
#[inline(always)]
pub fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn damping_formula_limits() {
        assert_eq!(eta_from_restitution(1.0, 1e5, 0.5), 0.0);
        let k = 1e5;
        let tc = contact_time(k, 0.0, 0.5);
        assert!((tc - std::f64::consts::PI * (0.5f64 / k).sqrt()).abs() < 1e-15);
        // stiffness from overlap: undamped overlap at v_design equals target
        let k = stiffness_for_overlap(0.01, 5.0, 1.0, 0.5);
        assert!((undamped_max_overlap(5.0, k, 0.5) - 0.01).abs() < 1e-15);
        assert!(design_speed(1.0, 1.0) == 4.0);
        assert!((design_speed(1.0, 1e6) - (4.0 * (1e6f64.ln() + 3.0)).sqrt()).abs() < 1e-12);
    }

    #[test]
    fn bad_inputs() {
        assert!(ContactLaw::new(1.0, 1.0, 1e5, 0.0, 0.0).is_err());
        assert!(ContactLaw::new(1.0, 1.0, 1e5, 1.2, 0.0).is_err());
        assert!(ContactLaw::new(1.0, 1.0, 1e5, 0.9, -0.1).is_err());
    }
}
