//! A deliberately simple reference step (one node at a time, modulo
//! indexing, boundary decided from the solid mask and the geometry's wall
//! distance on the fly, full per-velocity collision formula). The fast
//! kernel plus ghost fill must match it to round-off (tests/lbm_kernel.rs).
use super::geometry::Geometry;
use super::kernel::KernelParams;
use super::lattice::{C, Q, W, opp};
use super::solver::Boundary;

/// One reference step src -> dst (post-collision storage, like the solver).
pub fn reference_step(geom: &Geometry, boundary: Boundary, p: &KernelParams, src: &[f64], dst: &mut [f64]) {
    let n = geom.cells();
    for i in 0..n {
        if geom.is_solid(i) {
            continue;
        }
        let mut f = [0.0; Q];
        for q in 0..Q {
            let j = geom.neighbour(i, opp(q));
            if !geom.is_solid(j) {
                f[q] = src[q * n + j];
                continue;
            }
            let k = opp(q); // link from i along c_k into the solid
            let fk = src[k * n + i];
            f[q] = match boundary {
                Boundary::Bounceback => fk,
                Boundary::Cli => {
                    let qw = geom.wall_fraction(i, k);
                    let back = geom.neighbour(i, q);
                    if geom.is_solid(back) {
                        fk
                    } else {
                        fk + (1.0 - 2.0 * qw) / (1.0 + 2.0 * qw) * (src[k * n + back] - src[q * n + i])
                    }
                }
                Boundary::Bouzidi => {
                    let qw = geom.wall_fraction(i, k);
                    let back = geom.neighbour(i, q);
                    if qw < 0.5 {
                        if geom.is_solid(back) { fk } else { 2.0 * qw * fk + (1.0 - 2.0 * qw) * src[k * n + back] }
                    } else {
                        fk / (2.0 * qw) + (1.0 - 1.0 / (2.0 * qw)) * src[q * n + i]
                    }
                }
            };
        }
        let rho: f64 = f.iter().sum();
        let mut j = [0.0; 3];
        for q in 0..Q {
            for a in 0..3 {
                j[a] += C[q][a] as f64 * f[q];
            }
        }
        let u: Vec<f64> = (0..3).map(|a| (j[a] + 0.5 * p.g[a]) / if p.linear { 1.0 } else { rho }).collect();
        let jj: Vec<f64> = (0..3).map(|a| j[a] + 0.5 * p.g[a]).collect();
        let eq = |q: usize| -> f64 {
            let c = C[q];
            if p.linear {
                W[q] * (rho + 3.0 * (c[0] as f64 * jj[0] + c[1] as f64 * jj[1] + c[2] as f64 * jj[2]))
            } else {
                let cu = c[0] as f64 * u[0] + c[1] as f64 * u[1] + c[2] as f64 * u[2];
                let u2 = u[0] * u[0] + u[1] * u[1] + u[2] * u[2];
                W[q] * rho * (1.0 + 3.0 * cu + 4.5 * cu * cu - 1.5 * u2)
            }
        };
        let src_term = |q: usize| -> f64 {
            // Guo et al. (2002): w [3 (c - u).g + 9 (c.u)(c.g)]
            let c = C[q];
            let cg = c[0] as f64 * p.g[0] + c[1] as f64 * p.g[1] + c[2] as f64 * p.g[2];
            if p.linear {
                3.0 * W[q] * cg
            } else {
                let cu = c[0] as f64 * u[0] + c[1] as f64 * u[1] + c[2] as f64 * u[2];
                let ug = u[0] * p.g[0] + u[1] * p.g[1] + u[2] * p.g[2];
                W[q] * (3.0 * (cg - ug) + 9.0 * cu * cg)
            }
        };
        if p.regularized {
            // regularised TRT: f* = e+ + (1 - w+) w_q 9/2 Q_q:N + (1 - w+/2) S+ + f- - w- (f- - e-) + (1 - w-/2) S-
            let mut nn = [[0.0; 3]; 3];
            for a in 0..3 {
                for b in 0..3 {
                    let mut m = 0.0;
                    for q in 0..Q {
                        m += (C[q][a] * C[q][b]) as f64 * f[q];
                    }
                    let d = if a == b { rho / 3.0 } else { 0.0 };
                    nn[a][b] = m - rho * u[a] * u[b] - d + 0.5 * (u[a] * p.g[b] + u[b] * p.g[a]);
                }
            }
            for q in 0..Q {
                let o = opp(q);
                let mut qn = 0.0;
                for a in 0..3 {
                    for b in 0..3 {
                        let d = if a == b { 1.0 / 3.0 } else { 0.0 };
                        qn += ((C[q][a] * C[q][b]) as f64 - d) * nn[a][b];
                    }
                }
                let sp = 0.5 * (src_term(q) + src_term(o));
                let sm = 0.5 * (src_term(q) - src_term(o));
                let ep = 0.5 * (eq(q) + eq(o));
                let em = 0.5 * (eq(q) - eq(o));
                let fm = 0.5 * (f[q] - f[o]);
                dst[q * n + i] = ep + (1.0 - p.op) * W[q] * 4.5 * qn + (1.0 - 0.5 * p.op) * sp + fm - p.om * (fm - em) + (1.0 - 0.5 * p.om) * sm;
            }
            continue;
        }
        for q in 0..Q {
            let o = opp(q);
            let fp = 0.5 * (f[q] + f[o]);
            let fm = 0.5 * (f[q] - f[o]);
            let ep = 0.5 * (eq(q) + eq(o));
            let em = 0.5 * (eq(q) - eq(o));
            let sp = 0.5 * (src_term(q) + src_term(o));
            let sm = 0.5 * (src_term(q) - src_term(o));
            dst[q * n + i] = f[q] - p.op * (fp - ep) - p.om * (fm - em) + (1.0 - 0.5 * p.op) * sp + (1.0 - 0.5 * p.om) * sm;
        }
    }
}
