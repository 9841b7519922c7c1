//! Two-particle tests of the contact law and the velocity-Verlet stepper.
use calib::core::PeriodicBox;
use calib::dpm::Sim;
use calib::dpm::contact::{ContactLaw, cross, stiffness_for_overlap};

/// Head-on collision at relative speed `vrel`; returns (e measured, contact
/// time from linearly interpolated crossings of r = d, max overlap).
fn head_on(law: ContactLaw, vrel: f64, dt_frac: f64) -> (f64, f64, f64) {
    let dt = dt_frac * law.t_c();
    let x = vec![[9.4, 10.0, 10.0], [10.6, 10.0, 10.0]];
    let v = vec![[0.5 * vrel, 0.0, 0.0], [-0.5 * vrel, 0.0, 0.0]];
    let mut sim = Sim::new(law, PeriodicBox::cube(20.0), dt, x, v, 0.3);
    let mut r_prev = sim.x[1][0] - sim.x[0][0];
    let (mut t_in, mut t_out) = (f64::NAN, f64::NAN);
    let mut max_ov: f64 = 0.0;
    for _ in 0..200_000 {
        sim.step();
        let r = sim.x[1][0] - sim.x[0][0];
        let t = sim.time;
        if r_prev >= 1.0 && r < 1.0 {
            t_in = t - dt * (1.0 - r) / (r_prev - r);
        }
        if r_prev < 1.0 && r >= 1.0 {
            t_out = t - dt * (r - 1.0) / (r - r_prev);
        }
        max_ov = max_ov.max(1.0 - r);
        r_prev = r;
        if t_out.is_finite() && r > 1.1 {
            break;
        }
    }
    let vafter = sim.v[1][0] - sim.v[0][0];
    (vafter / vrel, t_out - t_in, max_ov)
}

#[test]
fn head_on_restitution_and_contact_time() {
    let k = stiffness_for_overlap(0.01, 4.0, 1.0, 0.5);
    for e in [1.0, 0.9, 0.7, 0.3] {
        let law = ContactLaw::new(1.0, 1.0, k, e, 0.0).unwrap();
        for vrel in [1.0, 4.0] {
            let (em, tc, ov) = head_on(law, vrel, 0.02);
            println!("e {e} v {vrel}: e_meas {em:.6} tc {tc:.6e} formula {:.6e} overlap {ov:.5}", law.t_c());
            assert!((em - e).abs() < 1e-3, "e = {e}: measured {em}");
            assert!((tc / law.t_c() - 1.0).abs() < 1e-3, "e = {e}: contact time {tc} vs {}", law.t_c());
            // overlap never exceeds the undamped design value at the design speed
            assert!(ov <= 0.01 * vrel / 4.0 * 1.0001, "overlap {ov}");
        }
    }
}

#[test]
fn oblique_frictional_collision_conserves_angular_momentum() {
    let k = stiffness_for_overlap(0.01, 4.0, 1.0, 0.5);
    let law = ContactLaw::new(1.0, 1.0, k, 0.8, 0.4).unwrap();
    let dt = 0.02 * law.t_c();
    let x = vec![[9.3, 10.0, 10.0], [10.7, 10.5, 10.1]];
    let v = vec![[1.5, 0.2, -0.1], [-1.5, -0.3, 0.2]];
    let mut sim = Sim::new(law, PeriodicBox::cube(20.0), dt, x, v, 0.3);
    sim.w = vec![[0.0, 1.0, 2.0], [-3.0, 0.5, 0.0]];
    sim.eval_forces();
    let ang = |s: &Sim| {
        let mut l = [0.0; 3];
        for i in 0..2 {
            let p = [s.v[i][0] * s.law.m, s.v[i][1] * s.law.m, s.v[i][2] * s.law.m];
            let c = cross(s.x[i], p);
            for a in 0..3 {
                l[a] += c[a] + s.law.inertia() * s.w[i][a];
            }
        }
        l
    };
    let l0 = ang(&sim);
    let p0 = sim.momentum();
    let w0 = sim.w.clone();
    let e0 = sim.energy();
    let mut touched = false;
    for _ in 0..(1.0 / dt) as usize {
        sim.step();
        touched |= sim.sums.contacts > 0;
    }
    let l1 = ang(&sim);
    assert!(touched, "the particles must collide");
    let lmag = (l0[0] * l0[0] + l0[1] * l0[1] + l0[2] * l0[2]).sqrt();
    for a in 0..3 {
        // a lever arm of d/2 instead of r/2 would give |ΔL| ~ δ·J_t ~ 5e-3
        assert!((l1[a] - l0[a]).abs() < 1e-9 * lmag.max(1.0), "L_{a}: {} -> {}", l0[a], l1[a]);
    }
    // friction acted: spins changed and energy was dissipated
    let dw: f64 = (0..2).map(|i| (0..3).map(|a| (sim.w[i][a] - w0[i][a]).abs()).sum::<f64>()).sum();
    assert!(dw > 0.1, "spin change {dw}");
    assert!(sim.energy() < e0);
    // linear momentum is conserved too
    let p = sim.momentum();
    assert!((0..3).all(|a| (p[a] - p0[a]).abs() < 1e-12));
}
