//! The fast fused pull stream-collide kernel: two grids, structure of arrays
//! (population q of node i at q*n + i, 64-byte aligned), rayon over z
//! slabs, no branch on node type in the inner loops. Solid links are
//! handled before the sweep by writing the value each fluid node must pull
//! into the solid neighbour's slot ("ghost fill", `Solver::fill_ghosts`), so
//! the sweep itself is uniform.
//!
//! Sweep order (TRT / linear): each row is computed over its whole fluid
//! range (first to last fluid x, solid nodes inside included: their inputs
//! are finite rest or ghost values) and the ranges of a slab are gathered
//! into chunks of up to CHUNK nodes, sized for L1 (the two x-edge nodes of a
//! row become runs of one node whose source offsets carry the periodic
//! wrap). Per chunk, pass 1 streams the 19 source rows once and stores rho,
//! u (and u^2, u.g); pass 2 then handles the rest population and one pair
//! (q, q+9) at a time over the whole chunk, re-reading two source rows from
//! cache; the solid positions are set to the rest weight w_q (a select) and
//! the two destination rows are written in one piece, whole cache lines
//! with non-temporal stores. While a chunk is collided, the source rows of
//! the next one are prefetched. All inner loops are unit-stride over x and
//! vectorise. The regularised collision keeps the per-row LANES path.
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
    /// linear only: omega of the even ghost moments (equals op for TRT; a
    /// different value takes the per-node path, `collide_ghost`)
    pub og: f64,
    /// omega of the trace of the non-equilibrium stress (bulk viscosity
    /// zeta = (2/3) c_s^2 (1/ob - 1/2), lattice units); equals op except for the
    /// RR collision (`bulk_tau`) and the linear ghost path, `collide_ghost`
    pub ob: f64,
    /// body force per unit volume on fluid nodes
    pub g: [f64; 3],
    /// Stokes (linear) equilibrium and forcing
    pub linear: bool,
    /// regularised TRT: the symmetric non-equilibrium is projected on its
    /// second-order Hermite part (Latt & Chopard 2006; even ghost moments
    /// reset) before relaxing with omega+; the antisymmetric part relaxes with
    /// omega- as in TRT, so Lambda keeps its meaning
    pub regularized: bool,
    /// recursive regularised collision (`rr_collide`): the whole
    /// non-equilibrium is rebuilt from its second-order Hermite moments and
    /// their recursive third-order continuation, equilibrium to third order
    pub recursive: bool,
}

impl KernelParams {
    /// collisions that take the per-node path (not the chunked TRT/BGK one)
    pub fn per_node(&self) -> bool {
        self.regularized || self.recursive || (self.linear && (self.og != self.op || self.ob != self.op))
    }
}

/// Pair sums and differences of one node, s_q = f_q + f_(q+9) and
/// d_q = f_q - f_(q+9) (q = 1..=9), rho = sum f and j = sum c f + g/2.
#[inline(always)]
pub(super) fn pair_moments(f: &[f64; Q], g: [f64; 3]) -> (f64, [f64; 10], [f64; 10], [f64; 3]) {
    let mut rho = f[0];
    let mut d = [0.0; 10];
    let mut s = [0.0; 10];
    for q in 1..10 {
        d[q] = f[q] - f[q + 9];
        s[q] = f[q] + f[q + 9];
        rho += s[q];
    }
    let jx = d[1] + d[4] + d[5] + d[6] + d[7] + 0.5 * g[0];
    let jy = d[2] + d[4] - d[5] + d[8] + d[9] + 0.5 * g[1];
    let jz = d[3] + d[6] - d[7] + d[8] - d[9] + 0.5 * g[2];
    (rho, d, s, [jx, jy, jz])
}

/// sum H2 f = sum (c c - I/3) f from the pair sums, as [xx, yy, zz, xy, xz, yz].
#[inline(always)]
pub(super) fn h2_moments(s: &[f64; 10], rho: f64) -> [f64; 6] {
    let third = rho / 3.0;
    [
        s[1] + s[4] + s[5] + s[6] + s[7] - third,
        s[2] + s[4] + s[5] + s[8] + s[9] - third,
        s[3] + s[6] + s[7] + s[8] + s[9] - third,
        s[4] - s[5],
        s[6] - s[7],
        s[8] - s[9],
    ]
}

/// H2_q : M = c_q.M.c_q - tr M / 3 for q = 0..=9, M as [xx, yy, zz, xy, xz, yz].
#[inline(always)]
pub(super) fn h2_project(m: [f64; 6]) -> [f64; 10] {
    let [xx, yy, zz, xy, xz, yz] = m;
    let tr = (xx + yy + zz) / 3.0;
    [
        -tr,
        xx - tr,
        yy - tr,
        zz - tr,
        xx + yy + 2.0 * xy - tr,
        xx + yy - 2.0 * xy - tr,
        xx + zz + 2.0 * xz - tr,
        xx + zz - 2.0 * xz - tr,
        yy + zz + 2.0 * yz - tr,
        yy + zz - 2.0 * yz - tr,
    ]
}

/// Linear TRT with a separate rate og for the even ghost moments (the even
/// non-equilibrium minus its second-order Hermite part) and ob for the trace
/// of the stress:
///   f+* = w rho + (1 - w+) w 9/2 H2:N' + (1 - ob) w 9/2 H2:N'' + (1 - og) G,
///   G = f+ - w rho - w 9/2 H2:N,  N = sum H2 f = N' + N'',  N'' = (tr N/3) I;
///   odd part as TRT (e- = 3 w c.j, S- = 3 w c.g).
/// With og = ob = w+ it is `collide`'s linear TRT.
#[inline(always)]
pub fn collide_ghost(f: &mut [f64; Q], p: &KernelParams) {
    let g = p.g;
    let (rho, d, s, [jx, jy, jz]) = pair_moments(f, g);
    let n = h2_moments(&s, rho);
    let cnc = h2_project(n);
    // H2_q : (tr N/3) I = (tr N/3)(c_q^2 - 1): -1 at rest, 0 on the axes, 1 on the diagonals
    let t3 = (n[0] + n[1] + n[2]) / 3.0;
    let (rs, rg, rb) = (1.0 - p.op, 1.0 - p.og, 1.0 - p.ob);
    let om = p.om;
    let fm = 1.0 - 0.5 * om;
    let h0 = W[0] * 4.5 * cnc[0];
    f[0] = W[0] * rho + rs * h0 - (rb - rs) * W[0] * 4.5 * t3 + rg * (f[0] - W[0] * rho - h0);
    let pj = proj([jx, jy, jz]);
    let pg = proj(g);
    for q in 1..10 {
        let w = W[q];
        let h = w * 4.5 * cnc[q];
        let ht = if q > 3 { (rb - rs) * w * 4.5 * t3 } else { 0.0 };
        let a = w * rho + rs * h + ht + rg * (0.5 * s[q] - w * rho - h);
        let b = 0.5 * d[q] - om * (0.5 * d[q] - 3.0 * w * pj[q]) + fm * 3.0 * w * pg[q];
        f[q] = a + b;
        f[q + 9] = a - b;
    }
}

/// A grid pointer shared by parallel tasks that write disjoint slots (the
/// sweep's slabs, the ghost fill's link chunks).
#[derive(Clone, Copy)]
pub(super) struct SyncPtr(pub(super) *mut f64);
unsafe impl Sync for SyncPtr {}
unsafe impl Send for SyncPtr {}

/// c_q . v for the nine positive velocities q = 1..=9 (index 0 unused),
/// written out so that no multiplication by a zero component is executed.
#[inline(always)]
pub(super) fn proj(v: [f64; 3]) -> [f64; 10] {
    let [x, y, z] = v;
    [0.0, x, y, z, x + y, x - y, x + z, x - z, y + z, y - z]
}

/// Collides one node in place (fin -> post-collision values).
#[inline(always)]
pub fn collide(f: &mut [f64; Q], p: &KernelParams) {
    if p.recursive {
        return super::rr::rr_collide(f, p);
    }
    if p.linear && (p.og != p.op || p.ob != p.op) {
        return collide_ghost(f, p);
    }
    debug_assert!(p.ob == p.op, "a separate bulk rate needs the RR or the linear ghost path");
    let g = p.g;
    let (rho, d, s, [jx, jy, jz]) = pair_moments(f, g);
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
    if p.per_node() {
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

/// One fused pull stream-collide sweep src -> dst over the fluid rows.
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
        // order the non-temporal stores of this slab before the task ends
        #[cfg(target_arch = "x86_64")]
        // SAFETY: sfence has no preconditions (SSE, baseline on x86_64)
        unsafe {
            std::arch::x86_64::_mm_sfence()
        };
    });
}

/// `slab` compiled with AVX2 enabled (no FMA: results stay identical to the
/// generic build and to the reference kernel).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn slab_avx2(geom: &Geometry, src: &[f64], dp: SyncPtr, p: &KernelParams, z: usize) {
    slab(geom, src, dp, p, z)
}

/// `i + d` wrapped into 0..m for |d| <= 1 (no integer division).
#[inline(always)]
fn wrap(i: usize, d: i32, m: usize) -> usize {
    let j = i as isize + d as isize;
    if j < 0 {
        (j + m as isize) as usize
    } else if j >= m as isize {
        (j - m as isize) as usize
    } else {
        j as usize
    }
}

/// The sweep of the fluid rows of one z slab.
#[inline(always)]
fn slab(geom: &Geometry, src: &[f64], dp: SyncPtr, p: &KernelParams, z: usize) {
    let n = geom.cells();
    let (nx, ny, nz) = (geom.nx, geom.ny, geom.nz);
    let segs = &geom.segments[geom.slab_start[z]..geom.slab_start[z + 1]];
    let mut off = [0isize; Q];
    // the regularised collision takes the per-node path (collide); the
    // chunked fast path is plain TRT/BGK
    if p.per_node() {
        for seg in segs {
            let y = seg.y as usize;
            for q in 0..Q {
                let ys = wrap(y, -C[q][1], ny);
                let zs = wrap(z, -C[q][2], nz);
                off[q] = (q * n + nx * (ys + ny * zs)) as isize - C[q][0] as isize;
            }
            let row = nx * (y + ny * z);
            slab_row_lanes(src, dp, n, nx, &off, row, seg.x0 as usize, seg.x1 as usize, p);
        }
        return;
    }
    let mut mom = Mom { fluid: [false; CHUNK], rho: [0.0; CHUNK], ux: [0.0; CHUNK], uy: [0.0; CHUNK], uz: [0.0; CHUNK], u2: [0.0; CHUNK], ug: [0.0; CHUNK] };
    let mut out = Out { a: [0.0; CHUNK], b: [0.0; CHUNK] };
    // Each row is computed over its whole fluid range [first fluid x, last
    // fluid x], solid nodes inside included (their inputs are finite: initial
    // or ghost values), so that short fluid segments between spheres do not
    // each pay the per-run overhead; only the fluid segments are written
    // (write list), so the solid slots keep what the ghost fill needs.
    // Two buffers: the chunk being gathered and the complete one before it,
    // which is collided while the gathered one's source rows are prefetched
    // (so that memory traffic overlaps the collision arithmetic).
    let mut bufs = [[Run { off, x: 0, dst: 0, len: 0, m: 0 }; MAXRUNS]; 2];
    let mut wbufs = [[Wseg { m: 0, len: 0 }; MAXW]; 2];
    let (mut cur, mut nprev, mut nwprev) = (0usize, 0usize, 0usize);
    let (mut nruns, mut nw, mut used) = (0usize, 0usize, 0usize);
    // SAFETY (for every chunk_collide below): each run's source rows are
    // row ys, zs of plane q (x wrapped for the edge nodes), in bounds; every
    // write segment is a fluid segment of row y, z of this slab, written by
    // this task only; src and dst are distinct grids.
    // the gathered chunk is complete: collide the one before it
    macro_rules! close {
        () => {{
            if nprev > 0 {
                let (prev, next) = if cur == 1 { (&bufs[0], &bufs[1]) } else { (&bufs[1], &bufs[0]) };
                let wprev = if cur == 1 { &wbufs[0] } else { &wbufs[1] };
                unsafe { chunk_collide(src.as_ptr(), dp.0, n, &prev[..nprev], &wprev[..nwprev], &next[..nruns], &mut mom, &mut out, p) };
            }
            nprev = nruns;
            nwprev = nw;
            cur = 1 - cur;
            nruns = 0;
            nw = 0;
            used = 0;
        }};
    }
    let mut k = 0;
    while k < segs.len() {
        // the segments of one row
        let y = segs[k].y as usize;
        let mut k1 = k;
        while k1 < segs.len() && segs[k1].y as usize == y {
            k1 += 1;
        }
        let row_segs = &segs[k..k1];
        k = k1;
        for q in 0..Q {
            let ys = wrap(y, -C[q][1], ny);
            let zs = wrap(z, -C[q][2], nz);
            off[q] = (q * n + nx * (ys + ny * zs)) as isize - C[q][0] as isize;
        }
        let row_of = nx * (y + ny * z);
        let (xa, xb) = (row_segs[0].x0 as usize, row_segs[row_segs.len() - 1].x1 as usize);
        // edge nodes: source x wrapped periodically, folded into the offsets
        let edge_off = |x: usize| -> [isize; Q] {
            let mut o = off;
            for q in 0..Q {
                let xs = wrap(x, -C[q][0], nx);
                o[q] += C[q][0] as isize + xs as isize - x as isize;
            }
            o
        };
        let mut x = xa;
        while x < xb {
            if used > 0 && (nruns + 3 > MAXRUNS || nw + row_segs.len() > MAXW) {
                close!();
            }
            // a row range that does not fit is split at an x that is a
            // multiple of 8 (a cache-line boundary of the destination when
            // the row length is a multiple of 8), or starts a new chunk
            let mut pb = (x + (CHUNK - used)).min(xb);
            if pb < xb {
                let al = pb & !7;
                if al > x {
                    pb = al;
                } else {
                    close!();
                    continue;
                }
            }
            let take = pb - x;
            let pa = x;
            let m0 = used;
            if pa == 0 {
                bufs[cur][nruns] = Run { off: edge_off(0), x: 0, dst: row_of, len: 1, m: m0 };
                nruns += 1;
            }
            let (ia, ib) = (pa.max(1), pb.min(nx - 1));
            if ia < ib {
                bufs[cur][nruns] = Run { off, x: ia, dst: row_of + ia, len: ib - ia, m: m0 + (ia - pa) };
                nruns += 1;
            }
            if pb == nx && nx > 1 {
                bufs[cur][nruns] = Run { off: edge_off(nx - 1), x: nx - 1, dst: row_of + nx - 1, len: 1, m: m0 + (nx - 1 - pa) };
                nruns += 1;
            }
            for sg in row_segs {
                let (s0, s1) = ((sg.x0 as usize).max(pa), (sg.x1 as usize).min(pb));
                if s0 < s1 {
                    wbufs[cur][nw] = Wseg { m: m0 + (s0 - pa), len: s1 - s0 };
                    nw += 1;
                }
            }
            used += take;
            x = pb;
            if used == CHUNK {
                close!();
            }
        }
    }
    if nprev > 0 {
        let (prev, next) = if cur == 1 { (&bufs[0], &bufs[1]) } else { (&bufs[1], &bufs[0]) };
        let wprev = if cur == 1 { &wbufs[0] } else { &wbufs[1] };
        unsafe { chunk_collide(src.as_ptr(), dp.0, n, &prev[..nprev], &wprev[..nwprev], &next[..nruns], &mut mom, &mut out, p) };
    }
    if nruns > 0 {
        unsafe { chunk_collide(src.as_ptr(), dp.0, n, &bufs[cur][..nruns], &wbufs[cur][..nw], &[], &mut mom, &mut out, p) };
    }
}

/// One fluid segment x0..x1 of a row, LANES nodes at a time (the
/// regularised collision).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn slab_row_lanes(src: &[f64], dp: SyncPtr, n: usize, nx: usize, off: &[isize; Q], row: usize, x0: usize, x1: usize, p: &KernelParams) {
    let mut f = [0.0f64; Q];
    let edge = |x: usize, f: &mut [f64; Q]| {
        for q in 0..Q {
            let xs = wrap(x, -C[q][0], nx) as isize;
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

/// Nodes per chunk of the chunked kernel (several x runs of one slab;
/// 96 measured fastest: 1024 was about 30 % slower, 48 and 128 slower too).
const CHUNK: usize = 96;
/// Runs per chunk.
const MAXRUNS: usize = 64;
/// Write segments per chunk.
const MAXW: usize = 96;

/// One contiguous x run of computed nodes: source index of node x of plane q
/// is off[q] + x; moments and collided values at chunk position m + i.
#[derive(Clone, Copy)]
struct Run {
    off: [isize; Q],
    x: usize,
    /// grid index of node x in plane 0
    dst: usize,
    len: usize,
    m: usize,
}

/// The chunk positions m..m+len of one fluid segment (the rest of a
/// computed row range is solid).
#[derive(Clone, Copy)]
struct Wseg {
    m: usize,
    len: usize,
}

/// Per-node moments of one chunk.
struct Mom {
    /// whether chunk position m is a fluid node (written) or solid (blended)
    fluid: [bool; CHUNK],
    rho: [f64; CHUNK],
    ux: [f64; CHUNK],
    uy: [f64; CHUNK],
    uz: [f64; CHUNK],
    u2: [f64; CHUNK],
    ug: [f64; CHUNK],
}

/// Collided values of one population (pair) of a chunk, before they are
/// streamed out to the destination grid.
struct Out {
    a: [f64; CHUNK],
    b: [f64; CHUNK],
}

/// Copies the chunk values `v` (indexed by run.m) to the destination plane
/// starting at `base` (index base + run.dst), merging runs that are
/// contiguous both in the chunk and in the grid (the edge nodes of a row join
/// its interior); whole destination lines go out with non-temporal stores
/// (see stream_out).
///
/// SAFETY: as chunk_collide; base + run.dst + run.len <= grid length.
#[inline(always)]
unsafe fn flush(dp: *mut f64, base: usize, v: &[f64; CHUNK], runs: &[Run]) {
    let mut k = 0;
    while k < runs.len() {
        let (m, dst) = (runs[k].m, runs[k].dst);
        let mut len = runs[k].len;
        k += 1;
        while k < runs.len() && runs[k].m == m + len && runs[k].dst == dst + len {
            len += runs[k].len;
            k += 1;
        }
        unsafe { stream_out(dp.add(base + dst), v.as_ptr().add(m), len) };
    }
}

/// Writes the collided pair (q, q + 9) of a chunk: solid positions blended
/// to the rest weight, the runs streamed out, and the same planes of the
/// next chunk prefetched.
///
/// SAFETY: as chunk_collide.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
unsafe fn write_pair(sp: *const f64, dp: *mut f64, n: usize, q: usize, out: &mut Out, fluid: &[bool; CHUNK], mend: usize, runs: &[Run], next: &[Run]) {
    blend(&mut out.a, fluid, W[q], mend);
    blend(&mut out.b, fluid, W[q], mend);
    unsafe {
        flush(dp, q * n, &out.a, runs);
        flush(dp, (q + 9) * n, &out.b, runs);
    }
    prefetch(sp, q, next);
    prefetch(sp, q + 9, next);
}

/// v[i] = w at the chunk positions of solid nodes (mask false), so that the
/// whole computed range of a row can be written in one piece: the solid
/// slots then hold the rest value w_q (finite), and the ghost fill overwrites
/// the ones the fluid pulls. A select, so fluid values are unchanged bitwise.
#[inline(always)]
fn blend(v: &mut [f64; CHUNK], mask: &[bool; CHUNK], w: f64, end: usize) {
    for (x, &f) in v[..end].iter_mut().zip(&mask[..end]) {
        *x = if f { *x } else { w };
    }
}

/// Prefetches (into L2) the source row of population q of every run of the
/// next chunk. A hint only: no effect on the values.
#[inline(always)]
fn prefetch(sp: *const f64, q: usize, next: &[Run]) {
    #[cfg(target_arch = "x86_64")]
    for r in next {
        let a = sp.wrapping_offset(r.off[q] + r.x as isize) as usize;
        let mut line = a & !63;
        while line < a + 8 * r.len {
            // SAFETY: prefetch never faults and does not change memory
            unsafe { std::arch::x86_64::_mm_prefetch::<{ std::arch::x86_64::_MM_HINT_T1 }>(line as *const i8) };
            line += 64;
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = (sp, q, next);
}

/// dst[i] = src[i] for i < len: the whole 64-byte lines inside the range
/// with non-temporal 16-byte stores, the partial lines at its ends with
/// ordinary stores (a partial non-temporal line costs a read-modify-write in
/// memory, which made short fluid runs of random arrays several times slower).
#[inline(always)]
unsafe fn stream_out(dst: *mut f64, src: *const f64, len: usize) {
    unsafe {
        #[cfg(target_arch = "x86_64")]
        {
            use std::arch::x86_64::{_mm_loadu_pd, _mm_stream_pd};
            let a = dst as usize;
            // first whole line at or after dst, end of the last whole line
            let l0 = ((a + 63) & !63).min(a + 8 * len);
            let l1 = ((a + 8 * len) & !63).max(l0);
            let (h, e) = ((l0 - a) / 8, (l1 - a) / 8);
            // (volatile: at most 7 values, and a plain loop here is turned
            // into a memcpy call, whose overhead dominated short segments)
            for i in 0..h {
                std::ptr::write_volatile(dst.add(i), *src.add(i));
            }
            let mut i = h;
            while i + 2 <= e {
                _mm_stream_pd(dst.add(i), _mm_loadu_pd(src.add(i)));
                i += 2;
            }
            for i in e..len {
                std::ptr::write_volatile(dst.add(i), *src.add(i));
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        std::ptr::copy_nonoverlapping(src, dst, len);
    }
}

/// The TRT / linear collision of `collide` for a chunk of x runs, in
/// unit-stride passes: (1) read the 19 source rows of every run, form rho, j
/// (and u, u^2, u.g) into the chunk's moment arrays; (2) for the rest
/// population and then each pair (q, q+9), re-read the two source rows (now
/// in cache) and write the two destination rows of every run. Pass 2 thus
/// streams only four arrays at a time. Same arithmetic as `collide` (per node,
/// same order of operations).
///
/// SAFETY: every run must lie inside the grids (source reads and destination
/// writes in bounds), the destination nodes are written by this task only,
/// and src and dst are distinct grids.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
unsafe fn chunk_collide(sp: *const f64, dp: *mut f64, n: usize, runs: &[Run], writes: &[Wseg], next: &[Run], mom: &mut Mom, out: &mut Out, p: &KernelParams) {
    let g = p.g;
    let (op, om) = (p.op, p.om);
    let fp = 1.0 - 0.5 * op;
    let fm = 1.0 - 0.5 * om;
    let pg = proj(g);
    let linear = p.linear;
    let mut mend = 0;
    let (mut computed, mut fluid) = (0, 0);
    for r in runs {
        mom.fluid[r.m..r.m + r.len].iter_mut().for_each(|f| *f = false);
        mend = mend.max(r.m + r.len);
        computed += r.len;
    }
    for w in writes {
        mom.fluid[w.m..w.m + w.len].iter_mut().for_each(|f| *f = true);
        fluid += w.len;
    }
    // all computed nodes fluid: nothing to blend
    if fluid == computed {
        mend = 0;
    }
    unsafe {
        for r in runs {
            let len = r.len;
            let mut s = [sp; Q];
            for q in 0..Q {
                s[q] = sp.offset(r.off[q] + r.x as isize);
            }
            let rho = &mut mom.rho[r.m..r.m + len];
            let ux = &mut mom.ux[r.m..r.m + len];
            let uy = &mut mom.uy[r.m..r.m + len];
            let uz = &mut mom.uz[r.m..r.m + len];
            let u2 = &mut mom.u2[r.m..r.m + len];
            let ug = &mut mom.ug[r.m..r.m + len];
            for i in 0..len {
                let f = |q: usize| *s[q].add(i);
                let mut rr = f(0);
                let mut dd = [0.0; 10];
                for q in 1..10 {
                    let a = f(q);
                    let b = f(q + 9);
                    dd[q] = a - b;
                    rr += a + b;
                }
                let jx = dd[1] + dd[4] + dd[5] + dd[6] + dd[7] + 0.5 * g[0];
                let jy = dd[2] + dd[4] - dd[5] + dd[8] + dd[9] + 0.5 * g[1];
                let jz = dd[3] + dd[6] - dd[7] + dd[8] - dd[9] + 0.5 * g[2];
                rho[i] = rr;
                if linear {
                    ux[i] = jx;
                    uy[i] = jy;
                    uz[i] = jz;
                } else {
                    let inv = 1.0 / rr;
                    let (x, y, z) = (jx * inv, jy * inv, jz * inv);
                    ux[i] = x;
                    uy[i] = y;
                    uz[i] = z;
                    u2[i] = x * x + y * y + z * z;
                    ug[i] = x * g[0] + y * g[1] + z * g[2];
                }
            }
        }
        let mom = &*mom;
        macro_rules! pairs {
            ($body:ident) => {
                $body!(1, |ux: &[f64], _uy: &[f64], _uz: &[f64], i: usize| ux[i]);
                $body!(2, |_ux: &[f64], uy: &[f64], _uz: &[f64], i: usize| uy[i]);
                $body!(3, |_ux: &[f64], _uy: &[f64], uz: &[f64], i: usize| uz[i]);
                $body!(4, |ux: &[f64], uy: &[f64], _uz: &[f64], i: usize| ux[i] + uy[i]);
                $body!(5, |ux: &[f64], uy: &[f64], _uz: &[f64], i: usize| ux[i] - uy[i]);
                $body!(6, |ux: &[f64], _uy: &[f64], uz: &[f64], i: usize| ux[i] + uz[i]);
                $body!(7, |ux: &[f64], _uy: &[f64], uz: &[f64], i: usize| ux[i] - uz[i]);
                $body!(8, |_ux: &[f64], uy: &[f64], uz: &[f64], i: usize| uy[i] + uz[i]);
                $body!(9, |_ux: &[f64], uy: &[f64], uz: &[f64], i: usize| uy[i] - uz[i]);
            };
        }
        if linear {
            for r in runs {
                let len = r.len;
                let s0 = sp.offset(r.off[0] + r.x as isize);
                let o = &mut out.a[r.m..r.m + len];
                let rho = &mom.rho[r.m..r.m + len];
                for i in 0..len {
                    let f0 = *s0.add(i);
                    o[i] = f0 - op * (f0 - W[0] * rho[i]);
                }
            }
            blend(&mut out.a, &mom.fluid, W[0], mend);
            flush(dp, 0, &out.a, runs);
            prefetch(sp, 0, next);
            macro_rules! lin {
                ($q:expr, $cj:expr) => {{
                    let q = $q;
                    let cjf = $cj;
                    let w = W[q];
                    let cg = pg[q];
                    let sb = fm * 3.0 * w * cg;
                    for r in runs {
                        let len = r.len;
                        let sa = sp.offset(r.off[q] + r.x as isize);
                        let sb2 = sp.offset(r.off[q + 9] + r.x as isize);
                        let oa = &mut out.a[r.m..r.m + len];
                        let ob = &mut out.b[r.m..r.m + len];
                        let rho = &mom.rho[r.m..r.m + len];
                        let ux = &mom.ux[r.m..r.m + len];
                        let uy = &mom.uy[r.m..r.m + len];
                        let uz = &mom.uz[r.m..r.m + len];
                        for i in 0..len {
                            let fa = *sa.add(i);
                            let fb = *sb2.add(i);
                            let a = -op * (0.5 * (fa + fb) - w * rho[i]);
                            let b = -om * (0.5 * (fa - fb) - 3.0 * w * cjf(ux, uy, uz, i)) + sb;
                            oa[i] = fa + (a + b);
                            ob[i] = fb + (a - b);
                        }
                    }
                    write_pair(sp, dp, n, q, out, &mom.fluid, mend, runs, next);
                }};
            }
            pairs!(lin);
        } else {
            for r in runs {
                let len = r.len;
                let s0 = sp.offset(r.off[0] + r.x as isize);
                let o = &mut out.a[r.m..r.m + len];
                let rho = &mom.rho[r.m..r.m + len];
                let u2 = &mom.u2[r.m..r.m + len];
                let ug = &mom.ug[r.m..r.m + len];
                for i in 0..len {
                    let f0 = *s0.add(i);
                    o[i] = f0 - (op * (f0 - W[0] * rho[i] * (1.0 - 1.5 * u2[i])) + fp * 3.0 * W[0] * ug[i]);
                }
            }
            blend(&mut out.a, &mom.fluid, W[0], mend);
            flush(dp, 0, &out.a, runs);
            prefetch(sp, 0, next);
            macro_rules! nonlin {
                ($q:expr, $cu:expr) => {{
                    let q = $q;
                    let cuf = $cu;
                    let w = W[q];
                    let cg = pg[q];
                    let sb = fm * 3.0 * w * cg;
                    for r in runs {
                        let len = r.len;
                        let sa = sp.offset(r.off[q] + r.x as isize);
                        let sb2 = sp.offset(r.off[q + 9] + r.x as isize);
                        let oa = &mut out.a[r.m..r.m + len];
                        let ob = &mut out.b[r.m..r.m + len];
                        let rho = &mom.rho[r.m..r.m + len];
                        let ux = &mom.ux[r.m..r.m + len];
                        let uy = &mom.uy[r.m..r.m + len];
                        let uz = &mom.uz[r.m..r.m + len];
                        let u2 = &mom.u2[r.m..r.m + len];
                        let ug = &mom.ug[r.m..r.m + len];
                        for i in 0..len {
                            let fa = *sa.add(i);
                            let fb = *sb2.add(i);
                            let cu = cuf(ux, uy, uz, i);
                            let rr = rho[i];
                            let ep = w * rr * (1.0 + 4.5 * cu * cu - 1.5 * u2[i]);
                            let em = 3.0 * w * rr * cu;
                            let a = -op * (0.5 * (fa + fb) - ep) + fp * w * (9.0 * cu * cg - 3.0 * ug[i]);
                            let b = -om * (0.5 * (fa - fb) - em) + sb;
                            oa[i] = fa + (a + b);
                            ob[i] = fb + (a - b);
                        }
                    }
                    write_pair(sp, dp, n, q, out, &mom.fluid, mend, runs, next);
                }};
            }
            pairs!(nonlin);
        }
    }
}
