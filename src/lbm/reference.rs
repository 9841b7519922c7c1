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
        if p.recursive {
            rr_reference(&f, p, &mut |q, v| dst[q * n + i] = v);
            continue;
        }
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

/// The recursive regularised collision written from its definition, with
/// generic Hermite tensors: f* = f_eq(rho, u) + (1 - w) f_neq + (1 - w/2) F
/// projected on the D3Q19 basis {1, c, H2, H+_k, H-_k}, where f_neq has the
/// first-order part -g/2 and the second- and third-order moments N and
/// A = u N + perms, and the force F (Guo) has moments g and u g + g u; the
/// trace parts of N and of u g + g u relax with ob instead of w (bulk), and
/// A is built from the post-collision N.
fn rr_reference(f: &[f64; Q], p: &KernelParams, out: &mut dyn FnMut(usize, f64)) {
    let cf = |q: usize, a: usize| C[q][a] as f64;
    let rho: f64 = f.iter().sum();
    let mut j = [0.0; 3];
    for q in 0..Q {
        for a in 0..3 {
            j[a] += cf(q, a) * f[q];
        }
    }
    for a in 0..3 {
        j[a] += 0.5 * p.g[a];
    }
    let u: [f64; 3] = if p.linear { [0.0; 3] } else { [j[0] / rho, j[1] / rho, j[2] / rho] };
    let g = p.g;
    let w = p.op;
    let h2 = |q: usize, a: usize, b: usize| cf(q, a) * cf(q, b) - if a == b { 1.0 / 3.0 } else { 0.0 };
    // non-equilibrium stress N = sum H2 f - rho u u + (u g + g u)/2 (u = 0 when linear)
    let mut nn = [[0.0; 3]; 3];
    for a in 0..3 {
        for b in 0..3 {
            let m: f64 = (0..Q).map(|q| h2(q, a, b) * f[q]).sum();
            nn[a][b] = m - rho * u[a] * u[b] + 0.5 * (u[a] * g[b] + u[b] * g[a]) * if p.linear { 0.0 } else { 1.0 };
        }
    }
    // post-collision stress: deviatoric part times (1 - w), trace times (1 - ob)
    let delta = |a: usize, b: usize| if a == b { 1.0 } else { 0.0 };
    let tr3 = (nn[0][0] + nn[1][1] + nn[2][2]) / 3.0;
    let mut ns = [[0.0; 3]; 3];
    for a in 0..3 {
        for b in 0..3 {
            ns[a][b] = (1.0 - w) * (nn[a][b] - delta(a, b) * tr3) + (1.0 - p.ob) * delta(a, b) * tr3;
        }
    }
    let ug3 = (u[0] * g[0] + u[1] * g[1] + u[2] * g[2]) * 2.0 / 3.0;
    let force2 = |a: usize, b: usize| {
        let s = u[a] * g[b] + u[b] * g[a];
        (1.0 - 0.5 * w) * (s - delta(a, b) * ug3) + (1.0 - 0.5 * p.ob) * delta(a, b) * ug3
    };
    // full third-order tensor T = rho u u u + u N* + perms
    let t = |a: usize, b: usize, c: usize| rho * u[a] * u[b] * u[c] + u[a] * ns[b][c] + u[b] * ns[a][c] + u[c] * ns[a][b];
    let h3 = |q: usize, a: usize, b: usize, c: usize| {
        let d = |x: usize, y: usize| if x == y { 1.0 / 3.0 } else { 0.0 };
        cf(q, a) * cf(q, b) * cf(q, c) - d(a, b) * cf(q, c) - d(a, c) * cf(q, b) - d(b, c) * cf(q, a)
    };
    // the resolved pairs: (a a b) with (b c c), a, b, c distinct: (xxy, yzz), (xzz, xyy), (yyz, xxz)
    let pairs = [((0, 0, 1), (1, 2, 2)), ((0, 2, 2), (0, 1, 1)), ((1, 1, 2), (0, 0, 2))];
    for q in 0..Q {
        let mut v = rho;
        for a in 0..3 {
            // first order: rho u + (1 - w)(-g/2) + (1 - w/2) g = j + g/2 (j = rho u)
            v += 3.0 * cf(q, a) * (j[a] + 0.5 * g[a]);
        }
        for a in 0..3 {
            for b in 0..3 {
                let fo = if p.linear { 0.0 } else { 1.0 };
                let m = fo * rho * u[a] * u[b] + ns[a][b] + fo * force2(a, b);
                v += 4.5 * h2(q, a, b) * m;
            }
        }
        for &((a1, b1, c1), (a2, b2, c2)) in &pairs {
            let hp = h3(q, a1, b1, c1) + h3(q, a2, b2, c2);
            let hm = h3(q, a1, b1, c1) - h3(q, a2, b2, c2);
            let tp = t(a1, b1, c1) + t(a2, b2, c2);
            let tm = t(a1, b1, c1) - t(a2, b2, c2);
            v += 13.5 * hp * tp + 4.5 * hm * tm;
        }
        out(q, W[q] * v);
    }
}
