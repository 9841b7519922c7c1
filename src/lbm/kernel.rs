//! The fast fused pull stream-collide kernel: two grids, structure of arrays
//! (population q of node i at q*n + i), rayon over z slabs, only fluid row
//! segments swept, no branch on node type inside a segment. Solid links are
//! handled before the sweep by writing the value each fluid node must pull
//! into the solid neighbour's slot ("ghost fill", see `boundary.rs` logic in
//! `Solver::fill_ghosts`), so the sweep itself is uniform.
//!
//! Collision (per node, Guo forcing, TRT with pairs (q, q+9)):
//!   rho = sum f, j = sum c f + g/2, u = j/rho;
//!   e+_q = w rho (1 + 9/2 (c.u)^2 - 3/2 u^2), e-_q = 3 w rho c.u;
//!   S+_q = w (9 (c.u)(c.g) - 3 u.g), S-_q = 3 w c.g;
//!   f*_q = f_q - w+ (f+ - e+) - w- (f- - e-) + (1 - w+/2) S+ + (1 - w-/2) S-.
//! The linear (Stokes) variant drops every term quadratic in u (and u in S+),
//! with e+ = w rho, e- = 3 w c.j (incompressible, rho0 = 1), so Re = 0 exactly.
//! Stored populations are post-collision; the physical velocity of a node is
//! u = (sum c f* - g/2)/rho.
use super::geometry::Geometry;
use super::lattice::{C, Q, W};
use rayon::prelude::*;

/// Relaxation rates, body force and equilibrium choice of one sweep.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KernelParams {
    /// omega+ = 1/tau (viscosity)
    pub op: f64,
    /// omega- (TRT; equals op for BGK)
    pub om: f64,
    /// body force per unit volume on fluid nodes
    pub g: [f64; 3],
    /// Stokes (linear) equilibrium and forcing
    pub linear: bool,
    /// regularised TRT: the symmetric non-equilibrium is projected on its
    /// second-order Hermite part (Latt & Chopard 2006; even ghost moments
    /// reset) before relaxing with omega+; the antisymmetric part relaxes with
    /// omega- as in TRT, so Lambda keeps its meaning
    pub regularized: bool,
}

#[derive(Clone, Copy)]
struct SyncPtr(*mut f64);
unsafe impl Sync for SyncPtr {}
unsafe impl Send for SyncPtr {}

/// c_q . v for the nine positive velocities q = 1..=9 (index 0 unused),
/// written out so that no multiplication by a zero component is executed.
#[inline(always)]
fn proj(v: [f64; 3]) -> [f64; 10] {
    let [x, y, z] = v;
    [0.0, x, y, z, x + y, x - y, x + z, x - z, y + z, y - z]
}

/// Collides one node in place (fin -> post-collision values).
#[inline(always)]
pub fn collide(f: &mut [f64; Q], p: &KernelParams) {
    let mut rho = f[0];
    let mut d = [0.0; 10];
    let mut s = [0.0; 10];
    for q in 1..10 {
        d[q] = f[q] - f[q + 9];
        s[q] = f[q] + f[q + 9];
        rho += s[q];
    }
    let g = p.g;
    let jx = d[1] + d[4] + d[5] + d[6] + d[7] + 0.5 * g[0];
    let jy = d[2] + d[4] - d[5] + d[8] + d[9] + 0.5 * g[1];
    let jz = d[3] + d[6] - d[7] + d[8] - d[9] + 0.5 * g[2];
    let op = p.op;
    let om = p.om;
    let fp = 1.0 - 0.5 * op;
    let fm = 1.0 - 0.5 * om;
    if p.linear {
        // e+ = w rho, e- = 3 w c.j, S+ = 0, S- = 3 w c.g
        f[0] -= op * (f[0] - W[0] * rho);
        let pj = proj([jx, jy, jz]);
        let pg = proj(g);
        for q in 1..10 {
            let cj = pj[q];
            let cg = pg[q];
            let w = W[q];
            let a = -op * (0.5 * s[q] - w * rho);
            let b = -om * (0.5 * d[q] - 3.0 * w * cj) + fm * 3.0 * w * cg;
            f[q] += a + b;
            f[q + 9] += a - b;
        }
    } else if p.regularized {
        let inv = 1.0 / rho;
        let ux = jx * inv;
        let uy = jy * inv;
        let uz = jz * inv;
        let u2 = ux * ux + uy * uy + uz * uz;
        let ug = ux * g[0] + uy * g[1] + uz * g[2];
        // second moments of f from the pair sums
        let third = rho / 3.0;
        let nxx = s[1] + s[4] + s[5] + s[6] + s[7] - rho * ux * ux - third + ux * g[0];
        let nyy = s[2] + s[4] + s[5] + s[8] + s[9] - rho * uy * uy - third + uy * g[1];
        let nzz = s[3] + s[6] + s[7] + s[8] + s[9] - rho * uz * uz - third + uz * g[2];
        let nxy = s[4] - s[5] - rho * ux * uy + 0.5 * (ux * g[1] + uy * g[0]);
        let nxz = s[6] - s[7] - rho * ux * uz + 0.5 * (ux * g[2] + uz * g[0]);
        let nyz = s[8] - s[9] - rho * uy * uz + 0.5 * (uy * g[2] + uz * g[1]);
        let tr3 = (nxx + nyy + nzz) / 3.0;
        let r = 1.0 - op;
        f[0] = W[0] * rho * (1.0 - 1.5 * u2) - r * W[0] * 4.5 * tr3 - fp * 3.0 * W[0] * ug;
        let pu = proj([ux, uy, uz]);
        let pg = proj(g);
        // c_q c_q : N for q = 1..=9
        let pn = [
            0.0,
            nxx,
            nyy,
            nzz,
            nxx + nyy + 2.0 * nxy,
            nxx + nyy - 2.0 * nxy,
            nxx + nzz + 2.0 * nxz,
            nxx + nzz - 2.0 * nxz,
            nyy + nzz + 2.0 * nyz,
            nyy + nzz - 2.0 * nyz,
        ];
        for q in 1..10 {
            let cu = pu[q];
            let cg = pg[q];
            let w = W[q];
            let cnc = pn[q];
            let a = w * rho * (1.0 + 4.5 * cu * cu - 1.5 * u2) + r * w * 4.5 * (cnc - tr3) + fp * w * (9.0 * cu * cg - 3.0 * ug);
            let b = 0.5 * d[q] - om * (0.5 * d[q] - 3.0 * w * rho * cu) + fm * 3.0 * w * cg;
            f[q] = a + b;
            f[q + 9] = a - b;
        }
    } else {
        let inv = 1.0 / rho;
        let ux = jx * inv;
        let uy = jy * inv;
        let uz = jz * inv;
        let u2 = ux * ux + uy * uy + uz * uz;
        let ug = ux * g[0] + uy * g[1] + uz * g[2];
        f[0] -= op * (f[0] - W[0] * rho * (1.0 - 1.5 * u2)) + fp * 3.0 * W[0] * ug;
        let pu = proj([ux, uy, uz]);
        let pg = proj(g);
        for q in 1..10 {
            let cu = pu[q];
            let cg = pg[q];
            let w = W[q];
            let ep = w * rho * (1.0 + 4.5 * cu * cu - 1.5 * u2);
            let em = 3.0 * w * rho * cu;
            let a = -op * (0.5 * s[q] - ep) + fp * w * (9.0 * cu * cg - 3.0 * ug);
            let b = -om * (0.5 * d[q] - em) + fm * 3.0 * w * cg;
            f[q] += a + b;
            f[q + 9] += a - b;
        }
    }
}

/// Lanes of the batched collision (cells x, x+1, ... of one row).
pub const LANES: usize = 4;

/// The TRT / linear collision of `collide` for LANES nodes at once, written
/// lane-wise so that the compiler vectorises across nodes. Same arithmetic,
/// in the same order, as `collide` (results identical to the last bit);
/// the regularised variant falls back to `collide` per lane.
#[inline(always)]
pub fn collide_lanes(f: &mut [[f64; LANES]; Q], p: &KernelParams) {
    const L: usize = LANES;
    if p.regularized {
        for l in 0..L {
            let mut g = [0.0; Q];
            for q in 0..Q {
                g[q] = f[q][l];
            }
            collide(&mut g, p);
            for q in 0..Q {
                f[q][l] = g[q];
            }
        }
        return;
    }
    let mut rho = f[0];
    let mut d = [[0.0; L]; 10];
    let mut s = [[0.0; L]; 10];
    for q in 1..10 {
        for l in 0..L {
            d[q][l] = f[q][l] - f[q + 9][l];
            s[q][l] = f[q][l] + f[q + 9][l];
            rho[l] += s[q][l];
        }
    }
    let g = p.g;
    let mut jx = [0.0; L];
    let mut jy = [0.0; L];
    let mut jz = [0.0; L];
    for l in 0..L {
        jx[l] = d[1][l] + d[4][l] + d[5][l] + d[6][l] + d[7][l] + 0.5 * g[0];
        jy[l] = d[2][l] + d[4][l] - d[5][l] + d[8][l] + d[9][l] + 0.5 * g[1];
        jz[l] = d[3][l] + d[6][l] - d[7][l] + d[8][l] - d[9][l] + 0.5 * g[2];
    }
    let op = p.op;
    let om = p.om;
    let fp = 1.0 - 0.5 * op;
    let fm = 1.0 - 0.5 * om;
    let pg = proj(g);
    let projl = |x: &[f64; L], y: &[f64; L], z: &[f64; L]| -> [[f64; L]; 10] {
        let mut r = [[0.0; L]; 10];
        for l in 0..L {
            r[1][l] = x[l];
            r[2][l] = y[l];
            r[3][l] = z[l];
            r[4][l] = x[l] + y[l];
            r[5][l] = x[l] - y[l];
            r[6][l] = x[l] + z[l];
            r[7][l] = x[l] - z[l];
            r[8][l] = y[l] + z[l];
            r[9][l] = y[l] - z[l];
        }
        r
    };
    if p.linear {
        for l in 0..L {
            f[0][l] -= op * (f[0][l] - W[0] * rho[l]);
        }
        let pj = projl(&jx, &jy, &jz);
        for q in 1..10 {
            let w = W[q];
            let cg = pg[q];
            for l in 0..L {
                let a = -op * (0.5 * s[q][l] - w * rho[l]);
                let b = -om * (0.5 * d[q][l] - 3.0 * w * pj[q][l]) + fm * 3.0 * w * cg;
                f[q][l] += a + b;
                f[q + 9][l] += a - b;
            }
        }
    } else {
        let mut ux = [0.0; L];
        let mut uy = [0.0; L];
        let mut uz = [0.0; L];
        let mut u2 = [0.0; L];
        let mut ug = [0.0; L];
        for l in 0..L {
            let inv = 1.0 / rho[l];
            ux[l] = jx[l] * inv;
            uy[l] = jy[l] * inv;
            uz[l] = jz[l] * inv;
            u2[l] = ux[l] * ux[l] + uy[l] * uy[l] + uz[l] * uz[l];
            ug[l] = ux[l] * g[0] + uy[l] * g[1] + uz[l] * g[2];
            f[0][l] -= op * (f[0][l] - W[0] * rho[l] * (1.0 - 1.5 * u2[l])) + fp * 3.0 * W[0] * ug[l];
        }
        let pu = projl(&ux, &uy, &uz);
        for q in 1..10 {
            let w = W[q];
            let cg = pg[q];
            for l in 0..L {
                let cu = pu[q][l];
                let ep = w * rho[l] * (1.0 + 4.5 * cu * cu - 1.5 * u2[l]);
                let em = 3.0 * w * rho[l] * cu;
                let a = -op * (0.5 * s[q][l] - ep) + fp * w * (9.0 * cu * cg - 3.0 * ug[l]);
                let b = -om * (0.5 * d[q][l] - em) + fm * 3.0 * w * cg;
                f[q][l] += a + b;
                f[q + 9][l] += a - b;
            }
        }
    }
}

/// One fused pull stream-collide sweep src -> dst over the fluid segments.
/// `src` must hold the ghost values in the solid slots (Solver::fill_ghosts).
pub fn stream_collide(geom: &Geometry, src: &[f64], dst: &mut [f64], p: &KernelParams) {
    let n = geom.cells();
    assert_eq!(src.len(), Q * n);
    assert_eq!(dst.len(), Q * n);
    let nz = geom.nz;
    let dp = SyncPtr(dst.as_mut_ptr());
    #[cfg(target_arch = "x86_64")]
    let avx2 = std::is_x86_feature_detected!("avx2");
    #[cfg(not(target_arch = "x86_64"))]
    let avx2 = false;
    (0..nz).into_par_iter().for_each(|z| {
        if avx2 {
            #[cfg(target_arch = "x86_64")]
            // SAFETY: the CPU supports AVX2 (checked above)
            unsafe {
                slab_avx2(geom, src, dp, p, z)
            }
        } else {
            slab(geom, src, dp, p, z)
        }
    });
}

/// `slab` compiled with AVX2 enabled (no FMA: results stay identical to the
/// generic build and to the reference kernel).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn slab_avx2(geom: &Geometry, src: &[f64], dp: SyncPtr, p: &KernelParams, z: usize) {
    slab(geom, src, dp, p, z)
}

/// The sweep of the fluid segments of one z slab.
#[inline(always)]
fn slab(geom: &Geometry, src: &[f64], dp: SyncPtr, p: &KernelParams, z: usize) {
    let n = geom.cells();
    let (nx, ny, nz) = (geom.nx, geom.ny, geom.nz);
    {
        let segs = &geom.segments[geom.slab_start[z]..geom.slab_start[z + 1]];
        let mut off = [0isize; Q];
        for seg in segs {
            let y = seg.y as usize;
            for q in 0..Q {
                let ys = (y as isize - C[q][1] as isize).rem_euclid(ny as isize) as usize;
                let zs = (z as isize - C[q][2] as isize).rem_euclid(nz as isize) as usize;
                off[q] = (q * n + nx * (ys + ny * zs)) as isize - C[q][0] as isize;
            }
            let row = nx * (y + ny * z);
            let (x0, x1) = (seg.x0 as usize, seg.x1 as usize);
            let mut f = [0.0f64; Q];
            let edge = |x: usize, f: &mut [f64; Q]| {
                for q in 0..Q {
                    let xs = (x as isize - C[q][0] as isize).rem_euclid(nx as isize);
                    let i = (off[q] + C[q][0] as isize + xs) as usize;
                    f[q] = src[i];
                }
                collide(f, p);
                for q in 0..Q {
                    // SAFETY: each fluid node is written by exactly one slab task
                    unsafe { *dp.0.add(q * n + row + x) = f[q] };
                }
            };
            let start = if x0 == 0 {
                edge(0, &mut f);
                1
            } else {
                x0
            };
            let end = if x1 == nx { nx - 1 } else { x1 };
            let mut x = start;
            if !p.regularized {
                let sp = src.as_ptr();
                while x < end {
                    let len = (end - x).min(BLOCK);
                    let mut sr = [sp; Q];
                    let mut dr = [dp.0; Q];
                    for q in 0..Q {
                        // SAFETY: 1 <= x, x + len - 1 <= nx - 2, so the rows stay inside plane q
                        // of src (row ys, zs) and of dst (row y, z); each fluid node is written
                        // by exactly one slab task, and src and dst are distinct grids
                        unsafe {
                            sr[q] = sp.offset(off[q] + x as isize);
                            dr[q] = dp.0.add(q * n + row + x);
                        }
                    }
                    // SAFETY: see above
                    unsafe { row_block(&sr, &dr, len, p) };
                    x += len;
                }
            }
            let mut fl = [[0.0f64; LANES]; Q];
            while x + LANES <= end {
                for q in 0..Q {
                    for l in 0..LANES {
                        // SAFETY: 1 <= x + l <= nx - 2, so off[q] + x + l lies in row ys, zs of plane q
                        fl[q][l] = unsafe { *src.get_unchecked((off[q] + (x + l) as isize) as usize) };
                    }
                }
                collide_lanes(&mut fl, p);
                for q in 0..Q {
                    for l in 0..LANES {
                        // SAFETY: each fluid node is written by exactly one slab task; index < Q*n
                        unsafe { *dp.0.add(q * n + row + x + l) = fl[q][l] };
                    }
                }
                x += LANES;
            }
            for x in x..end {
                for q in 0..Q {
                    // SAFETY: 1 <= x <= nx - 2 here, so off[q] + x lies in row ys, zs of plane q
                    f[q] = unsafe { *src.get_unchecked((off[q] + x as isize) as usize) };
                }
                collide(&mut f, p);
                for q in 0..Q {
                    // SAFETY: each fluid node is written by exactly one slab task; index < Q*n
                    unsafe { *dp.0.add(q * n + row + x) = f[q] };
                }
            }
            if x1 == nx && nx > 1 {
                edge(nx - 1, &mut f);
            }
        }
    }
}

/// Nodes per block of the row kernel (`row_block`).
const BLOCK: usize = 32;

/// The TRT / linear collision of `collide` for `len <= BLOCK` consecutive
/// nodes of one x row, in two unit-stride passes: (1) read the 19 source
/// rows, form rho, j (and u, u^2, u.g) into small stack arrays; (2) for the
/// rest population and each pair (q, q+9), re-read the two source rows (now
/// in L1) and write the two destination rows. Every inner loop runs over x
/// with plain loads/stores, so it vectorises across nodes. Same arithmetic
/// as `collide` (per node, same order of operations).
///
/// SAFETY: `s[q]` must be valid for `len` reads and `d[q]` for `len` writes
/// that no other thread touches; `d` must not overlap `s`.
#[inline(always)]
unsafe fn row_block(s: &[*const f64; Q], d: &[*mut f64; Q], len: usize, p: &KernelParams) {
    debug_assert!(len <= BLOCK);
    let len = len.min(BLOCK);
    let g = p.g;
    let (op, om) = (p.op, p.om);
    let fp = 1.0 - 0.5 * op;
    let fm = 1.0 - 0.5 * om;
    let pg = proj(g);
    let mut rho = [0.0f64; BLOCK];
    let mut ux = [0.0f64; BLOCK];
    let mut uy = [0.0f64; BLOCK];
    let mut uz = [0.0f64; BLOCK];
    let mut u2 = [0.0f64; BLOCK];
    let mut ug = [0.0f64; BLOCK];
    let linear = p.linear;
    unsafe {
        for i in 0..len {
            let f = |q: usize| *s[q].add(i);
            let mut r = f(0);
            let mut dd = [0.0; 10];
            for q in 1..10 {
                let a = f(q);
                let b = f(q + 9);
                dd[q] = a - b;
                r += a + b;
            }
            let jx = dd[1] + dd[4] + dd[5] + dd[6] + dd[7] + 0.5 * g[0];
            let jy = dd[2] + dd[4] - dd[5] + dd[8] + dd[9] + 0.5 * g[1];
            let jz = dd[3] + dd[6] - dd[7] + dd[8] - dd[9] + 0.5 * g[2];
            rho[i] = r;
            if linear {
                ux[i] = jx;
                uy[i] = jy;
                uz[i] = jz;
            } else {
                let inv = 1.0 / r;
                let (x, y, z) = (jx * inv, jy * inv, jz * inv);
                ux[i] = x;
                uy[i] = y;
                uz[i] = z;
                u2[i] = x * x + y * y + z * z;
                ug[i] = x * g[0] + y * g[1] + z * g[2];
            }
        }
        macro_rules! pairs {
            ($body:ident) => {
                $body!(1, |i: usize| ux[i]);
                $body!(2, |i: usize| uy[i]);
                $body!(3, |i: usize| uz[i]);
                $body!(4, |i: usize| ux[i] + uy[i]);
                $body!(5, |i: usize| ux[i] - uy[i]);
                $body!(6, |i: usize| ux[i] + uz[i]);
                $body!(7, |i: usize| ux[i] - uz[i]);
                $body!(8, |i: usize| uy[i] + uz[i]);
                $body!(9, |i: usize| uy[i] - uz[i]);
            };
        }
        if linear {
            let (s0, d0) = (s[0], d[0]);
            for i in 0..len {
                let f0 = *s0.add(i);
                *d0.add(i) = f0 - op * (f0 - W[0] * rho[i]);
            }
            macro_rules! lin {
                ($q:expr, $cj:expr) => {{
                    let q = $q;
                    let cjf = $cj;
                    let w = W[q];
                    let cg = pg[q];
                    let sb = fm * 3.0 * w * cg;
                    let (sa, sb2, da, db) = (s[q], s[q + 9], d[q], d[q + 9]);
                    for i in 0..len {
                        let fa = *sa.add(i);
                        let fb = *sb2.add(i);
                        let a = -op * (0.5 * (fa + fb) - w * rho[i]);
                        let b = -om * (0.5 * (fa - fb) - 3.0 * w * cjf(i)) + sb;
                        *da.add(i) = fa + (a + b);
                        *db.add(i) = fb + (a - b);
                    }
                }};
            }
            pairs!(lin);
        } else {
            let (s0, d0) = (s[0], d[0]);
            for i in 0..len {
                let f0 = *s0.add(i);
                *d0.add(i) = f0 - (op * (f0 - W[0] * rho[i] * (1.0 - 1.5 * u2[i])) + fp * 3.0 * W[0] * ug[i]);
            }
            macro_rules! nonlin {
                ($q:expr, $cu:expr) => {{
                    let q = $q;
                    let cuf = $cu;
                    let w = W[q];
                    let cg = pg[q];
                    let sb = fm * 3.0 * w * cg;
                    let (sa, sb2, da, db) = (s[q], s[q + 9], d[q], d[q + 9]);
                    for i in 0..len {
                        let fa = *sa.add(i);
                        let fb = *sb2.add(i);
                        let cu = cuf(i);
                        let r = rho[i];
                        let ep = w * r * (1.0 + 4.5 * cu * cu - 1.5 * u2[i]);
                        let em = 3.0 * w * r * cu;
                        let a = -op * (0.5 * (fa + fb) - ep) + fp * w * (9.0 * cu * cg - 3.0 * ug[i]);
                        let b = -om * (0.5 * (fa - fb) - em) + sb;
                        *da.add(i) = fa + (a + b);
                        *db.add(i) = fb + (a - b);
                    }
                }};
            }
            pairs!(nonlin);
        }
    }
}
