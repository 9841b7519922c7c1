//! The fluid-only AA kernel (src/lbm/list/) against the dense two-grid
//! kernel, which tests/lbm_kernel.rs checks against the simple reference
//! step: every collision and boundary, SC, random and bidisperse geometry,
//! both AA step parities, 1 and 2 threads (bitwise equal), momentum exchange.
use calib::lbm::case::{CaseConfig, Lattice, build_geometry};
use calib::lbm::geometry::{Geometry, Sphere};
use calib::lbm::list::ListSolver;
use calib::lbm::solver::{Boundary, Collision, Solver, SolverParams};

fn small_geometry() -> Geometry {
    let spheres = vec![
        Sphere { center: [4.3, 5.1, 3.7], diameter: 5.2, species: 0 },
        Sphere { center: [10.6, 1.2, 9.9], diameter: 6.1, species: 0 },
        Sphere { center: [0.4, 11.0, 0.8], diameter: 4.4, species: 1 },
    ];
    Geometry::new(13, 12, 11, spheres, false)
}

fn case_geometry(lattice: Lattice, phi: f64, d: f64, size_ratio: f64) -> Geometry {
    let mut c = CaseConfig::new(lattice, phi, d, 0.0);
    c.params.n_spheres = 8;
    c.params.size_ratio = size_ratio;
    build_geometry(&c).unwrap().0
}

/// The geometries of the equivalence check: three spheres of two sizes
/// (periodic images across the box edges), SC, a random and a bidisperse array.
fn geometries() -> Vec<(&'static str, Geometry)> {
    vec![
        ("small", small_geometry()),
        ("sc", case_geometry(Lattice::Sc, 0.216, 7.0, 1.0)),
        ("random", case_geometry(Lattice::Random, 0.3, 5.0, 1.0)),
        ("bidisperse", case_geometry(Lattice::Random, 0.3, 5.0, 2.0)),
    ]
}

#[derive(Clone, Copy, Debug)]
struct Scheme {
    boundary: Boundary,
    linear: bool,
    collision: Collision,
    bulk_tau: Option<f64>,
    mass_correction: bool,
}

fn schemes() -> Vec<Scheme> {
    let s = |boundary, linear, collision| Scheme { boundary, linear, collision, bulk_tau: None, mass_correction: false };
    let mut v = Vec::new();
    for b in [Boundary::Bounceback, Boundary::Bouzidi, Boundary::Cli] {
        for lin in [false, true] {
            for c in [Collision::Trt, Collision::Bgk, Collision::Reg, Collision::Rr] {
                v.push(s(b, lin, c));
            }
        }
    }
    // RR with its stress trace at its own rate (bulk viscosity), nonlinear and linear
    v.push(Scheme { bulk_tau: Some(1.0), ..s(Boundary::Bouzidi, false, Collision::Rr) });
    v.push(Scheme { bulk_tau: Some(1.7), ..s(Boundary::Bounceback, false, Collision::Rr) });
    v.push(Scheme { bulk_tau: Some(1.0), ..s(Boundary::Cli, true, Collision::Rr) });
    // the ghost-rate linear TRT of the RR wall calibration
    v.push(Scheme { bulk_tau: Some(0.9), ..s(Boundary::Bounceback, true, Collision::Trt) });
    // interpolated walls with the mass correction
    v.push(Scheme { mass_correction: true, ..s(Boundary::Cli, false, Collision::Trt) });
    v.push(Scheme { mass_correction: true, ..s(Boundary::Bouzidi, false, Collision::Rr) });
    v
}

fn params(sc: Scheme) -> SolverParams {
    SolverParams {
        tau: 0.8,
        magic: 3.0 / 16.0,
        collision: sc.collision,
        boundary: sc.boundary,
        linear: sc.linear,
        mass_correction: sc.mass_correction,
        ghost_tau: if sc.collision == Collision::Trt && sc.bulk_tau.is_some() { Some(1.3) } else { None },
        bulk_tau: sc.bulk_tau,
    }
}

/// Steps the dense and the list solver side by side from the same perturbed
/// state (the list one entering at AA parity `parity`) and returns the
/// largest population difference, the largest relative difference of the
/// forces, and the list run's final populations and forces.
fn compare(geom: &Geometry, sc: Scheme, parity: u64, steps: usize) -> (f64, f64, Vec<f64>, Vec<[f64; 3]>) {
    let p = params(sc);
    let g = [2e-4, -5e-5, 3e-5];
    let mut dense = Solver::new(geom.clone(), p, g);
    for (i, v) in dense.f.iter_mut().enumerate() {
        *v *= 1.0 + 0.01 * (((i * 7919) % 1000) as f64 / 1000.0 - 0.5);
    }
    let mut list = ListSolver::<f64>::new(geom.clone(), p, g);
    for _ in 0..parity {
        list.step();
    }
    list.steps = parity;
    list.set_post_collision(&dense.f);
    let n = geom.cells();
    let (mut dmax, mut fmax) = (0.0f64, 0.0f64);
    let mut last = Vec::new();
    for k in 0..steps {
        // measure every other step: both kinds of step, both parities
        let measure = k % 3 != 2;
        let (fd, fl) = if measure { (dense.step_measure(), list.step_measure()) } else {
            dense.step();
            list.step();
            (Vec::new(), Vec::new())
        };
        for (a, b) in fd.iter().zip(&fl) {
            let scale = a.iter().map(|x| x.abs()).fold(1e-12, f64::max);
            for c in 0..3 {
                fmax = fmax.max((a[c] - b[c]).abs() / scale);
            }
        }
        if measure {
            last = fl;
        }
        let post = list.post_collision();
        for i in 0..n {
            if geom.is_solid(i) {
                continue;
            }
            for q in 0..19 {
                dmax = dmax.max((post[q * n + i] - dense.f[q * n + i]).abs());
            }
        }
    }
    let md = dense.moments();
    let ml = list.moments();
    for a in 0..3 {
        let d = (md.u_sum[a] - ml.u_sum[a]).abs() / md.u_sum.iter().map(|x| x.abs()).fold(1e-300, f64::max);
        assert!(d < 1e-12, "u_sum {a}: {:?} vs {:?}", md.u_sum, ml.u_sum);
    }
    assert!((md.rho_mean - ml.rho_mean).abs() < 1e-14 && (md.u_max - ml.u_max).abs() < 1e-14);
    let i = (0..n).find(|&i| !geom.is_solid(i)).unwrap();
    let (vd, vl) = (dense.velocity(i), list.velocity(i));
    assert!((0..3).all(|a| (vd[a] - vl[a]).abs() < 1e-15), "{vd:?} vs {vl:?}");
    (dmax, fmax, list.post_collision(), last)
}

/// Every scheme on every geometry, entering at both AA parities: equal to
/// the dense kernel to round-off (populations ~0.03-0.33: 1e-15 absolute),
/// forces to 1e-12 relative (summed in a different order of link chunks).
#[test]
fn list_kernel_matches_dense_kernel() {
    for (name, geom) in geometries() {
        for sc in schemes() {
            for parity in [0, 1] {
                let (d, f, _, _) = compare(&geom, sc, parity, 6);
                assert!(d < 1e-15 && f < 1e-12, "{name} {sc:?} parity {parity}: populations {d:e}, forces {f:e}");
            }
        }
    }
}

/// 1 and 2 threads give bitwise identical populations and forces, on a box
/// with rows longer than a chunk (128 nodes) and more than one chunk of
/// links (4096), where chunks span rows and the parallel split matters.
#[test]
fn list_kernel_independent_of_thread_count_and_matches_on_large_box() {
    let mut spheres = Vec::new();
    for (i, c) in [[10.2, 10.7, 9.9], [30.5, 8.1, 25.3], [20.0, 30.2, 12.4], [5.5, 28.8, 33.1], [38.9, 19.6, 3.2]].iter().enumerate() {
        spheres.push(Sphere { center: *c, diameter: 11.0 + i as f64 * 0.7, species: 0 });
    }
    let geom = Geometry::new(140, 40, 36, spheres, false);
    assert!(geom.links.len() > 3 * 4096, "{} links", geom.links.len());
    for sc in [
        Scheme { boundary: Boundary::Cli, linear: false, collision: Collision::Trt, bulk_tau: None, mass_correction: true },
        Scheme { boundary: Boundary::Bounceback, linear: false, collision: Collision::Rr, bulk_tau: Some(1.0), mass_correction: false },
        Scheme { boundary: Boundary::Bouzidi, linear: true, collision: Collision::Trt, bulk_tau: None, mass_correction: false },
    ] {
        let run = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            pool.install(|| compare(&geom, sc, 0, 5))
        };
        let (d1, f1, p1, m1) = run(1);
        let (d2, f2, p2, m2) = run(2);
        assert!(d1 < 1e-15 && f1 < 1e-12 && d2 < 1e-15 && f2 < 1e-12, "{sc:?}: {d1:e} {f1:e} {d2:e} {f2:e}");
        assert!(p1 == p2, "{sc:?}: populations differ between 1 and 2 threads");
        assert_eq!(m1, m2, "{sc:?}: forces differ between 1 and 2 threads");
    }
}

/// The link pass of an interpolated wall fused into the sweep (the default)
/// equals the separate pass before each sweep bitwise, population by
/// population, over steps of both AA parities, with steps that measure the
/// force (a separate pass) in between and for 1 and 2 threads; on the box
/// with several tasks of chunks, where a link's back node is often swept
/// first (the case that once made the fused Zick & Homsy CLI force 0.5 %
/// off).
#[test]
fn fused_link_pass_equals_separate_pass_bitwise() {
    let mut spheres = Vec::new();
    for (i, c) in [[10.2, 10.7, 9.9], [30.5, 8.1, 25.3], [20.0, 30.2, 12.4], [5.5, 28.8, 33.1], [38.9, 19.6, 3.2]].iter().enumerate() {
        spheres.push(Sphere { center: *c, diameter: 11.0 + i as f64 * 0.7, species: 0 });
    }
    let big = Geometry::new(140, 40, 36, spheres, false);
    for (name, geom) in [("small", small_geometry()), ("large", big)] {
        for (b, lin, c) in [(Boundary::Cli, false, Collision::Trt), (Boundary::Bouzidi, true, Collision::Rr), (Boundary::Cli, true, Collision::Bgk)] {
            let p = params(Scheme { boundary: b, linear: lin, collision: c, bulk_tau: None, mass_correction: false });
            let g = [2e-4, -5e-5, 3e-5];
            let dense = {
                let mut d = Solver::new(geom.clone(), p, g);
                for (i, v) in d.f.iter_mut().enumerate() {
                    *v *= 1.0 + 0.01 * (((i * 7919) % 1000) as f64 / 1000.0 - 0.5);
                }
                d.f
            };
            let run = |fuse: bool, threads: usize| {
                let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
                pool.install(|| {
                    let mut s = ListSolver::<f64>::new(geom.clone(), p, g);
                    s.set_fuse_links(fuse);
                    s.set_post_collision(&dense);
                    let mut out = Vec::new();
                    for k in 0..9 {
                        if k == 5 {
                            out.push(s.step_measure().iter().flatten().copied().collect::<Vec<f64>>());
                        } else {
                            s.step();
                        }
                        out.push(s.post_collision());
                    }
                    out
                })
            };
            let reference = run(false, 1);
            for threads in [1, 2] {
                let fused = run(true, threads);
                for (k, (a, r)) in fused.iter().zip(&reference).enumerate() {
                    if let Some(i) = (0..a.len()).find(|&i| a[i].to_bits() != r[i].to_bits()) {
                        panic!("{name} {b:?} {c:?} threads {threads}: record {k} value {i}: fused {:e} vs separate {:e}", a[i], r[i]);
                    }
                }
            }
        }
    }
}
