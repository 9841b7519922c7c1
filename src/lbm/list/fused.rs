//! The fused AA step of a chunk: populations are read from, collided and
//! written back to the population array itself, a lane group at a time
//! (8 nodes, 4 in the AVX2 build; lanes.rs, simd.rs), with a chunk buffer
//! only for the address sets that are not one contiguous run.
//!
//! - Local step (state B to A): R(x, q) of a chunk is the run q * stride + i0
//!   for every q, so node x reads slot q and writes f*_q(x) to slot opp(q)
//!   of itself: no copies at all.
//! - Remote step (state A to B): for each q whose sub-runs (layout.rs) are
//!   one run over the whole chunk the step reads and writes the array at
//!   that run; the other sets are copied into a chunk buffer (stored values,
//!   no conversion), collided there and copied back.
//!
//! Each node loads its 19 values before it stores any, and no two nodes
//! share an address (AA), so reading and writing one array in place is
//! exact. The collisions are those of the buffered path with the same IEEE
//! operations in the same order (TRT / BGK as `sweep::collide_chunk`'s
//! passes, RR as `rr_collide`, ghost-rate linear TRT as `collide_ghost`),
//! so the results are bitwise those of the dense reference kernel.
use super::boundary::{LinkPass, Links, chunk_cli, chunk_pass};
use crate::lbm::solver::Boundary;
use super::layout::{CH, Layout, Sub};
use super::store::Storage;
use crate::lbm::kernel::{GhostScalars, KernelParams, ghost_node, proj};
use super::simd::{AVX2, Group, copy_sub};
use crate::lbm::lanes::{LANES, Lane, V, V4};
use crate::lbm::lattice::{Q, W, opp};
use crate::lbm::rr::rr_node;

/// `$body!(q)` for q = 1..=9, written out.
macro_rules! each_pair {
    ($body:ident) => {
        $body!(1);
        $body!(2);
        $body!(3);
        $body!(4);
        $body!(5);
        $body!(6);
        $body!(7);
        $body!(8);
        $body!(9);
    };
}

/// Chunk-local buffers of the remote step (stored values).
pub(super) struct FusedScratch<T: Storage> {
    buf: [[T; CH]; Q],
    subs: [[Sub; CH]; Q],
    nsub: [usize; Q],
}

impl<T: Storage> FusedScratch<T> {
    pub(super) fn new() -> Self {
        FusedScratch { buf: [[T::default(); CH]; Q], subs: [[Sub::default(); CH]; Q], nsub: [0; Q] }
    }
}

/// Which collision the fused step runs (the ones `KernelParams` selects
/// outside the regularised TRT, which stays node by node in sweep.rs).
#[derive(Clone, Copy, PartialEq, Eq)]
pub(super) enum Kind {
    Trt,
    TrtLinear,
    Rr,
    RrLinear,
    Ghost,
}

impl Kind {
    /// The fused collision of `p`, None for the regularised TRT.
    pub(super) fn of(p: &KernelParams) -> Option<Kind> {
        Some(if p.recursive {
            if p.linear { Kind::RrLinear } else { Kind::Rr }
        } else if p.per_node() {
            if !p.linear {
                return None;
            }
            Kind::Ghost
        } else if p.linear {
            Kind::TrtLinear
        } else {
            Kind::Trt
        })
    }
}

/// The wall links of a sweep with an interpolated wall (boundary.rs).
///
/// The link values of a chunk read slots of the chunk's own nodes
/// (boundary.rs module doc: f*_k(x) in both states, f*_k(b) at slot kb of b
/// in state A, which only x's remote step touches, and at slot k of x in
/// state B), except f*_kb(x) (b = x - c_k fluid): in state A it sits at slot
/// k of x, which b's remote step reads and overwrites with f*_k(b, t+1); in
/// state B at slot kb of b, which b's local step overwrites. Where b's chunk
/// is swept first (earlier in the order, or on another thread) the link
/// would read the new value. Every sweep therefore keeps a copy of f*_kb(x)
/// per link (`side`, taken from the chunk's output) and the next step's
/// link values read it there; so the link pass runs chunk by chunk inside
/// the sweep, on data the sweep is about to load, with bitwise the values
/// of the separate pass (tests/lbm_list.rs).
#[derive(Clone, Copy)]
pub struct LinkFuse<'a, T: Storage> {
    pub links: &'a Links<T>,
    /// the pass of this step (measure and mass correction off), None when
    /// the values are already written (separate pass)
    pub pass: Option<LinkPass>,
    /// per-link copies of f*_kb(x), links.len() values, or null (not kept)
    pub side: *mut T,
}

/// One AA step of chunks c0..c1.
///
/// SAFETY: f points to Q * lay.stride values; no other thread works on
/// these chunks; lk's side, if not null, holds links.len() values.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(super) unsafe fn fused_chunks<T: Storage, const X: u8>(lay: &Layout, f: *mut T, c0: usize, c1: usize, remote: bool, p: &KernelParams, kind: Kind, sc: &mut FusedScratch<T>, lk: Option<&LinkFuse<T>>) {
    let ghost = GhostScalars::new(p);
    let pf = prefetch();
    for c in c0..c1 {
        let (i0, len) = lay.chunk_range(c);
        if remote && pf.ahead > 0 {
            if c == c0 {
                for d in 1..pf.ahead {
                    lay.prefetch_remote(c + d, f as *const u8, std::mem::size_of::<T>(), pf.far);
                }
            }
            if c + pf.ahead < c1 {
                lay.prefetch_remote(c + pf.ahead, f as *const u8, std::mem::size_of::<T>(), pf.far);
            }
        }
        let lr = lk.map(|l| (l.links.by_chunk[c] as usize, l.links.by_chunk[c + 1] as usize));
        if let (Some(l), Some((l0, l1))) = (lk, lr)
            && let Some(pass) = &l.pass
        {
            debug_assert!(!l.side.is_null() && !pass.measure && !pass.mass_correction);
            // SAFETY: the links of chunk c write only their own bounce-back
            // slots and read their own side copies, kept by the sweep before
            unsafe {
                if pass.scheme == Boundary::Cli {
                    chunk_cli(lay, l.links, f, l0, l1, remote, l.side as *const T);
                } else {
                    chunk_pass(lay, l.links, f, l0, l1, pass, &mut [], l.side as *const T);
                }
            }
        }
        let mut at = [std::ptr::null_mut::<T>(); Q];
        let mut direct = [true; Q];
        if !remote {
            for q in 0..Q {
                // SAFETY: i0 + len rounded up to LANES <= stride (a multiple of 16)
                at[q] = unsafe { f.add(q * lay.stride + i0) };
            }
        } else {
            for q in 0..Q {
                let n = lay.cached_remote_subruns(c, q, &mut sc.subs[q]);
                sc.nsub[q] = n;
                if n == 1 && len == CH {
                    // SAFETY: a sub-run address of this layout
                    at[q] = unsafe { f.add(sc.subs[q][0].addr as usize) };
                } else {
                    direct[q] = false;
                    let dst = sc.buf[q].as_mut_ptr();
                    for s in &sc.subs[q][..n] {
                        // SAFETY: addr + len <= Q * stride, m + len <= CH
                        unsafe { copy_sub::<T, X>(f.add(s.addr as usize), dst.add(s.m as usize), s.len as usize, pf.masked) };
                    }
                    at[q] = dst;
                }
            }
        }
        // population q is read at set q and written to set opp(q)
        let out: [*mut T; Q] = std::array::from_fn(|q| at[opp(q)]);
        let n = len.next_multiple_of(LANES);
        // SAFETY: every pointer holds n values (array runs: n <= stride - i0
        // locally, n = CH = len for a direct remote run; buffers: CH)
        unsafe {
            match kind {
                Kind::Trt => lanes::<T, TRT, X>(&at, &out, n, p, &ghost),
                Kind::TrtLinear => lanes::<T, TRT_LINEAR, X>(&at, &out, n, p, &ghost),
                Kind::Rr => lanes::<T, RR, X>(&at, &out, n, p, &ghost),
                Kind::RrLinear => lanes::<T, RR_LINEAR, X>(&at, &out, n, p, &ghost),
                Kind::Ghost => lanes::<T, GHOST, X>(&at, &out, n, p, &ghost),
            }
        }
        if let (Some(l), Some((l0, l1))) = (lk, lr)
            && !l.side.is_null()
        {
            let links = l.links;
            for li in l0..l1 {
                if links.back[li] != u32::MAX {
                    let ck = links.cell_k[li];
                    let (m, k) = ((ck >> 5) as usize - i0, (ck & 31) as usize);
                    // SAFETY: f*_kb(x) is population kb's output, written to
                    // set k at chunk position m (R(x, k): slot kb of b from
                    // state A, slot k of x from state B)
                    unsafe { *l.side.add(li) = *at[k].add(m) };
                }
            }
        }
        if remote {
            for q in (0..Q).filter(|&q| !direct[q]) {
                let src = sc.buf[q].as_ptr();
                for s in &sc.subs[q][..sc.nsub[q]] {
                    // SAFETY: as the gather
                    unsafe { copy_sub::<T, X>(src.add(s.m as usize), f.add(s.addr as usize), s.len as usize, pf.masked) };
                }
            }
        }
    }
}

/// Software prefetch of the remote step: the sub-runs of the chunk `ahead`
/// chunks on are prefetched (0: none), into L2 with `far`.
#[derive(Clone, Copy)]
struct Prefetch {
    ahead: usize,
    far: bool,
    /// sub-runs copied by masked vector moves (`copy_masked`)
    masked: bool,
}

/// The remote step's prefetch: `CALIB_LBM_PREFETCH` = chunks ahead (0 off),
/// optionally `,t1` for L2; default 1 chunk into L1; `CALIB_LBM_MASKED=0`
/// copies the sub-runs with `sweep::copy_run` instead of masked moves.
/// Benchmarking knobs (README, LBM layouts): neither changes a value, only
/// timing.
fn prefetch() -> Prefetch {
    static PF: std::sync::OnceLock<Prefetch> = std::sync::OnceLock::new();
    *PF.get_or_init(|| {
        let v = std::env::var("CALIB_LBM_PREFETCH").unwrap_or_default();
        let mut it = v.split(',');
        let ahead = it.next().and_then(|a| a.trim().parse().ok()).unwrap_or(1).min(8);
        let far = it.next().is_some_and(|h| h.trim() == "t1");
        let masked = std::env::var("CALIB_LBM_MASKED").map_or(true, |m| m.trim() != "0");
        Prefetch { ahead, far, masked }
    })
}

// the collision of `lanes` as a constant (a closure would be compiled
// outside the caller's target features, and not inlined)
const TRT: u8 = 0;
const TRT_LINEAR: u8 = 1;
const RR: u8 = 2;
const RR_LINEAR: u8 = 3;
const GHOST: u8 = 4;

/// For i in 0..n step the lane group: loads population q of the group's
/// nodes from inp[q], collides them with collision K, stores population q to
/// out[q]. The AVX2 build takes groups of 4 (`V4`, one register each), the
/// others of 8 (`V`).
///
/// SAFETY: every pointer valid for n values (n a multiple of 8); out[q]
/// aliases only some inp[q'] at the same positions; X as `fused_chunks`.
#[inline(always)]
unsafe fn lanes<T: Storage, const K: u8, const X: u8>(inp: &[*mut T; Q], out: &[*mut T; Q], n: usize, p: &KernelParams, ghost: &GhostScalars) {
    unsafe {
        if X == AVX2 {
            lanes_of::<T, V4, K, X>(inp, out, n, p, ghost)
        } else {
            lanes_of::<T, V, K, X>(inp, out, n, p, ghost)
        }
    }
}

/// `lanes` with lane group L.
///
/// SAFETY: as `lanes`.
#[inline(always)]
unsafe fn lanes_of<T: Storage, L: Group, const K: u8, const X: u8>(inp: &[*mut T; Q], out: &[*mut T; Q], n: usize, p: &KernelParams, ghost: &GhostScalars)
where
    f64: std::ops::Add<L, Output = L> + std::ops::Sub<L, Output = L> + std::ops::Mul<L, Output = L> + std::ops::Div<L, Output = L>,
{
    for i in (0..n).step_by(L::N) {
        // whole-group loads and stores (one vector each; element by element
        // the compiler kept them scalar)
        let mut v = [L::splat(0.0); Q];
        for q in 0..Q {
            // SAFETY: i + L::N <= n
            v[q] = unsafe { L::load::<T, X>(inp[q].add(i), W[q]) };
        }
        match K {
            TRT => trt::<L, false>(&mut v, p),
            TRT_LINEAR => trt::<L, true>(&mut v, p),
            RR => rr_node::<L, false>(&mut v, p),
            RR_LINEAR => rr_node::<L, true>(&mut v, p),
            _ => ghost_node(&mut v, ghost),
        }
        for q in 0..Q {
            // SAFETY: as the loads
            unsafe { v[q].store::<T, X>(out[q].add(i), W[q]) };
        }
    }
}

/// The scalars of `trt` (non-generic: inside a function generic over the
/// lane type, `f64 * f64` would resolve to the `f64: Mul<L>` bound), each
/// the same expression as before, so the same bits.
struct TrtScalars {
    /// 0.5 g
    hg: [f64; 3],
    /// fp 3 w_0, with fp = 1 - ω+/2 (fm = 1 - ω-/2 below)
    fp3w0: f64,
    /// per pair q = 1..=9 (index q): 3 w_q, fp w_q, fm 3 w_q (c_q·g)
    tw: [f64; 10],
    fpw: [f64; 10],
    sb: [f64; 10],
    /// c_q·g
    pg: [f64; 10],
}

impl TrtScalars {
    #[inline(always)]
    fn new(p: &KernelParams) -> TrtScalars {
        let g = p.g;
        let fp = 1.0 - 0.5 * p.op;
        let fm = 1.0 - 0.5 * p.om;
        let pg = proj(p.g);
        let (mut tw, mut fpw, mut sb) = ([0.0; 10], [0.0; 10], [0.0; 10]);
        for q in 1..10 {
            let w = W[q];
            tw[q] = 3.0 * w;
            fpw[q] = fp * w;
            sb[q] = fm * 3.0 * w * pg[q];
        }
        TrtScalars { hg: [0.5 * g[0], 0.5 * g[1], 0.5 * g[2]], fp3w0: fp * 3.0 * W[0], tw, fpw, sb, pg }
    }
}

/// TRT / BGK with Guo forcing (nonlinear) or its linear Stokes form, in
/// place on a lane group: `sweep::collide_chunk`'s moments and pair passes
/// with the same expressions.
#[inline(always)]
fn trt<L: Lane, const LINEAR: bool>(b: &mut [L; Q], p: &KernelParams)
where
    f64: std::ops::Add<L, Output = L> + std::ops::Sub<L, Output = L> + std::ops::Mul<L, Output = L> + std::ops::Div<L, Output = L>,
{
    let g = p.g;
    let k = TrtScalars::new(p);
    let mut rr = b[0];
    let mut dd = [L::splat(0.0); 10];
    // the loops over q are written out (`each_pair!`): as loops, the
    // compiler vectorised them across q, with gathers, instead of across
    // the lanes
    macro_rules! moment {
        ($q:expr) => {{
            let (x, y) = (b[$q], b[$q + 9]);
            dd[$q] = x - y;
            rr = rr + (x + y);
        }};
    }
    each_pair!(moment);
    let jx = dd[1] + dd[4] + dd[5] + dd[6] + dd[7] + k.hg[0];
    let jy = dd[2] + dd[4] - dd[5] + dd[8] + dd[9] + k.hg[1];
    let jz = dd[3] + dd[6] - dd[7] + dd[8] - dd[9] + k.hg[2];
    let (op, om) = (p.op, p.om);
    if LINEAR {
        let f0 = b[0];
        b[0] = f0 - op * (f0 - W[0] * rr);
        let pj = [jx, jx, jy, jz, jx + jy, jx - jy, jx + jz, jx - jz, jy + jz, jy - jz];
        macro_rules! lin {
            ($q:expr) => {{
                let q = $q;
                let w = W[q];
                let (x, y) = (b[q], b[q + 9]);
                let a = -op * (0.5 * (x + y) - w * rr);
                let c = -om * (0.5 * (x - y) - k.tw[q] * pj[q]) + k.sb[q];
                b[q] = x + (a + c);
                b[q + 9] = y + (a - c);
            }};
        }
        each_pair!(lin);
    } else {
        let inv = 1.0 / rr;
        let (x, y, z) = (jx * inv, jy * inv, jz * inv);
        let u2 = x * x + y * y + z * z;
        let ug = x * g[0] + y * g[1] + z * g[2];
        let f0 = b[0];
        b[0] = f0 - (op * (f0 - W[0] * rr * (1.0 - 1.5 * u2)) + k.fp3w0 * ug);
        let pu = [x, x, y, z, x + y, x - y, x + z, x - z, y + z, y - z];
        macro_rules! nonlin {
            ($q:expr) => {{
            let q = $q;
            let w = W[q];
            let cg = k.pg[q];
            let (fa, fb) = (b[q], b[q + 9]);
            let cu = pu[q];
            let ep = w * rr * (1.0 + 4.5 * cu * cu - 1.5 * u2);
            let em = k.tw[q] * rr * cu;
            let a = -op * (0.5 * (fa + fb) - ep) + k.fpw[q] * (9.0 * cu * cg - 3.0 * ug);
            let c = -om * (0.5 * (fa - fb) - em) + k.sb[q];
            b[q] = fa + (a + c);
            b[q + 9] = fb + (a - c);
            }};
        }
        each_pair!(nonlin);
    }
}
