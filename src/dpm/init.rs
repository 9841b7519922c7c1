//! Initial states at any φ up to 0.58 without large overlaps: random
//! positions with tiny spheres, then the diameter grows linearly to d in
//! time `t_grow` while the dynamics runs isokinetically (velocities rescaled
//! to θ every step), a soft-sphere variant of Lubachevsky-Stillinger growth.
//! Above the freezing point φ ≈ 0.494 this fast compression gives a
//! metastable disordered state, not the equilibrium crystal (numerics-notes.md).
use super::contact::ContactLaw;
use super::sim::{Sim, kinetic_tensor};
use crate::core::PeriodicBox;
use crate::core::rng::{normal, seeded, uniform};

/// Box edge for `n` spheres of diameter `d` at volume fraction φ.
pub fn box_edge(n: usize, phi: f64, d: f64) -> f64 {
    (n as f64 * std::f64::consts::PI * d * d * d / (6.0 * phi)).cbrt()
}

/// Rescales velocities to temperature θ (zero total momentum assumed).
pub fn rescale_to(sim: &mut Sim, theta: f64) {
    let kin = kinetic_tensor(&sim.v, sim.law.m, sim.parallel);
    let t = (kin[0] + kin[1] + kin[2]) / (3.0 * sim.n() as f64 * sim.law.m);
    if t > 0.0 {
        let s = (theta / t).sqrt();
        for v in sim.v.iter_mut() {
            for a in 0..3 {
                v[a] *= s;
            }
        }
    }
    sim.kin = kinetic_tensor(&sim.v, sim.law.m, sim.parallel);
}

/// Random positions and Maxwellian velocities (zero mean, exactly θ), then
/// growth from diameter s0·d (φ_start = 1e-3) to d over `t_grow`.
/// Returns the system at full diameter with θ exact.
pub fn grown_state(law: ContactLaw, phi: f64, n: usize, theta: f64, dt: f64, skin: f64, t_grow: f64, seed: u64) -> Sim {
    let l = box_edge(n, phi, law.d);
    let pbox = PeriodicBox::cube(l);
    let mut rx = seeded(seed, 1);
    let mut rv = seeded(seed, 2);
    let x: Vec<[f64; 3]> = (0..n).map(|_| [uniform(&mut rx) * l, uniform(&mut rx) * l, uniform(&mut rx) * l]).collect();
    let mut v: Vec<[f64; 3]> = (0..n).map(|_| [normal(&mut rv), normal(&mut rv), normal(&mut rv)]).collect();
    let mut mean = [0.0; 3];
    for vi in &v {
        for a in 0..3 {
            mean[a] += vi[a] / n as f64;
        }
    }
    for vi in v.iter_mut() {
        for a in 0..3 {
            vi[a] -= mean[a];
        }
    }
    let s0 = (1e-3 / phi).cbrt().min(1.0);
    let mut grow_law = law;
    grow_law.d = s0 * law.d;
    // growth runs elastic (η = 0); the heat of compression is removed by rescaling
    grow_law.eta = 0.0;
    let mut sim = Sim::new(grow_law, pbox, dt, x, v, skin);
    rescale_to(&mut sim, theta);
    let nsteps = (t_grow / dt).ceil() as u64;
    for s in 1..=nsteps {
        let frac = s as f64 / nsteps as f64;
        sim.law.d = law.d * (s0 + (1.0 - s0) * frac);
        sim.step();
        rescale_to(&mut sim, theta);
    }
    sim.law = law;
    sim.eval_forces();
    sim.time = 0.0;
    sim.steps = 0;
    sim
}
