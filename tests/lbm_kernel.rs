//! The fast kernel (ghost fill + fused sweep) against the simple reference
//! step, and Poiseuille flow between plates (TRT, Lambda = 3/16, half-way
//! bounce-back: exact to round-off for any tau).
use calib::lbm::geometry::{Geometry, Sphere};
use calib::lbm::reference::reference_step;
use calib::lbm::solver::{Boundary, Collision, Solver, SolverParams};

fn compare(boundary: Boundary, linear: bool, collision: Collision) -> f64 {
    let spheres = vec![
        Sphere { center: [4.3, 5.1, 3.7], diameter: 5.2, species: 0 },
        Sphere { center: [10.6, 1.2, 9.9], diameter: 6.1, species: 0 },
        Sphere { center: [0.4, 11.0, 0.8], diameter: 4.4, species: 1 },
    ];
    let geom = Geometry::new(13, 12, 11, spheres, false);
    let params = SolverParams { tau: 0.8, magic: 3.0 / 16.0, collision, boundary, linear, mass_correction: false };
    let mut s = Solver::new(geom.clone(), params, [2e-4, -5e-5, 3e-5]);
    // perturb the state so that every term matters
    let n = geom.cells();
    for (i, v) in s.f.iter_mut().enumerate() {
        *v *= 1.0 + 0.01 * (((i * 7919) % 1000) as f64 / 1000.0 - 0.5);
    }
    let _ = n;
    let mut max = 0.0f64;
    for _ in 0..20 {
        let src = s.f.clone();
        let mut want = src.clone();
        let p = s.kernel_params();
        reference_step(&geom, boundary, &p, &src, &mut want);
        s.step();
        for i in 0..geom.cells() {
            if geom.is_solid(i) {
                continue;
            }
            for q in 0..19 {
                let d = (s.f[q * n + i] - want[q * n + i]).abs();
                max = max.max(d);
            }
        }
        // continue both from the fast state
    }
    max
}

#[test]
fn fast_kernel_matches_reference() {
    for (b, lin, c) in [
        (Boundary::Bounceback, false, Collision::Trt),
        (Boundary::Bouzidi, false, Collision::Trt),
        (Boundary::Bouzidi, true, Collision::Trt),
        (Boundary::Bounceback, true, Collision::Bgk),
        (Boundary::Cli, false, Collision::Trt),
        (Boundary::Bouzidi, false, Collision::Reg),
    ] {
        let d = compare(b, lin, c);
        // populations are ~0.03..0.33; 1e-15 absolute is round-off
        assert!(d < 1e-15, "{b:?} linear={lin} {c:?}: max diff {d:e}");
    }
}

/// Steady Poiseuille flow between plates at y = 0.5 and y = ny - 1.5 (half-way
/// bounce-back), driven by g along x. Exact solution of the Stokes problem:
/// u(y) = g/(2 nu) (y - 0.5)(ny - 1.5 - y). TRT with Lambda = 3/16 reproduces
/// it to round-off for any tau (Ginzburg 2008).
fn poiseuille(tau: f64, linear: bool, collision: Collision) -> f64 {
    let ny = 12;
    let geom = Geometry::new(4, ny, 3, vec![], true);
    let g = 1e-6;
    let params = SolverParams { tau, magic: 3.0 / 16.0, collision, boundary: Boundary::Bounceback, linear, mass_correction: false };
    let mut s = Solver::new(geom, params, [g, 0.0, 0.0]);
    let nu = (tau - 0.5) / 3.0;
    let h = (ny - 2) as f64;
    // relax for many viscous times h^2/nu
    let steps = (40.0 * h * h / nu.min(1.0 / 6.0).max(0.01)) as usize;
    for _ in 0..steps.min(60_000) {
        s.step();
    }
    let umax = g / (8.0 * nu) * h * h;
    let mut err = 0.0f64;
    for y in 1..ny - 1 {
        let i = s.geom.idx(1, y, 1);
        let u = s.velocity(i)[0];
        let yy = y as f64;
        let exact = g / (2.0 * nu) * (yy - 0.5) * (ny as f64 - 1.5 - yy);
        err = err.max((u - exact).abs() / umax);
    }
    err
}

#[test]
fn poiseuille_trt_exact_for_any_tau() {
    for tau in [0.6, 1.0, 2.0] {
        for linear in [true, false] {
            let e = poiseuille(tau, linear, Collision::Trt);
            eprintln!("poiseuille TRT tau {tau} linear {linear}: max rel error {e:e}");
            assert!(e < 1e-9, "tau {tau} linear {linear}: max rel error {e:e}");
        }
    }
    // the check can fail: BGK puts the bounce-back wall off mid-link (error ~ (tau-1/2)^2 / h^2)
    let e = poiseuille(2.0, true, Collision::Bgk);
    eprintln!("poiseuille BGK tau 2: max rel error {e:e}");
    assert!(e > 1e-3, "BGK unexpectedly exact: {e:e}");
}
