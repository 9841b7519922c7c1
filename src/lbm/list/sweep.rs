//! The AA stream-collide sweep over the fluid-only layout (layout.rs).
//!
//! Per chunk of CH consecutive fluid nodes: (1) gather the 19 incoming
//! populations into a chunk-local SoA buffer (f64) from the sub-runs of
//! R(x, q) (one contiguous run per q in a local step; the merged row runs
//! in a remote step), (2) collide the chunk in unit-stride, vectorised
//! passes (TRT / BGK, the same arithmetic in the same order as the dense
//! kernel's chunked path, so results agree to the last bit) or node by node
//! with `kernel::collide` (RR, regularised, ghost-rate TRT), (3) write
//! f*_q(x) back to R(x, opp(q)). Boundaries are already in the array: a
//! bounce-back link is an address of the node itself (layout.rs), and the
//! interpolated value of a wall link is written into that slot before the
//! sweep (boundary.rs). Rayon over fixed groups of chunks; every node writes
//! only its own slots, so the result is bitwise independent of the
//! thread count.
use super::layout::{CH, Layout, Sub};
use super::fused::{FusedScratch, Kind, LinkFuse, fused_chunks};
use super::simd::{AVX2, AVX512, GENERIC};
use super::store::Storage;
use crate::lbm::kernel::{KernelParams, collide, collide_ghost_chunk, proj};
use crate::lbm::rr::rr_collide_chunk;
use crate::lbm::lattice::{Q, W, opp};
use rayon::prelude::*;

/// Chunks per rayon task (8192 nodes: enough tasks to balance 2 threads on
/// the smallest boxes swept, few enough that the per-task setup is negligible).
const TASK: usize = 64;

/// The population array shared by the tasks of a sweep (each writes only
/// its own nodes' slots).
#[derive(Clone, Copy)]
pub(super) struct Ptr<T>(pub(super) *mut T);
unsafe impl<T> Sync for Ptr<T> {}
unsafe impl<T> Send for Ptr<T> {}

/// A `LinkFuse` shared by the tasks of a sweep (its side copies are written
/// per link by the task owning the link's node only).
struct LinkPtr<'a, T: Storage>(LinkFuse<'a, T>);
unsafe impl<T: Storage> Sync for LinkPtr<'_, T> {}
unsafe impl<T: Storage> Send for LinkPtr<'_, T> {}

/// Per-node moments of a chunk.
pub(super) struct Mom {
    rho: [f64; CH],
    ux: [f64; CH],
    uy: [f64; CH],
    uz: [f64; CH],
    u2: [f64; CH],
    ug: [f64; CH],
}

/// The chunk buffer: population q of chunk position i at [q][i].
pub(super) type Buf = [[f64; CH]; Q];

/// Chunk-local scratch of one task (on the task's stack: nothing allocated).
pub(super) struct Scratch {
    pub(super) buf: Buf,
    pub(super) subs: [[Sub; CH]; Q],
    pub(super) nsub: [usize; Q],
    mom: Mom,
}

impl Scratch {
    pub(super) fn new() -> Scratch {
        let z = [0.0; CH];
        Scratch {
            buf: [[0.0; CH]; Q],
            subs: [[Sub::default(); CH]; Q],
            nsub: [0; Q],
            mom: Mom { rho: z, ux: z, uy: z, uz: z, u2: z, ug: z },
        }
    }

    /// Resolves the sub-runs of R(x, q) of chunk c for the step from state A
    /// (`remote`) or B.
    #[inline(always)]
    pub(super) fn resolve(&mut self, lay: &Layout, c: usize, remote: bool) {
        let (i0, len) = lay.chunk_range(c);
        for q in 0..Q {
            if remote {
                self.nsub[q] = lay.cached_remote_subruns(c, q, &mut self.subs[q]);
            } else {
                self.subs[q][0] = Sub { m: 0, len: len as u16, addr: (q * lay.stride + i0) as u32 };
                self.nsub[q] = 1;
            }
        }
    }

    /// buf[q] = populations at R(x, q) (f64).
    ///
    /// SAFETY: the sub-runs are those of `resolve` for this chunk and f holds
    /// Q * stride values.
    #[inline(always)]
    pub(super) unsafe fn gather<T: Storage>(&mut self, f: *const T) {
        for q in 0..Q {
            let w = W[q];
            let dst = self.buf[q].as_mut_ptr();
            for s in &self.subs[q][..self.nsub[q]] {
                let (m, len) = (s.m as usize, s.len as usize);
                debug_assert!(m + len <= CH);
                // SAFETY: addr + len <= Q * stride (layout addresses), m + len <= CH
                unsafe { copy_run(f.add(s.addr as usize), dst.add(m), len, |v: T| v.load(w)) };
            }
        }
    }

    /// Writes buf[opp(q)] to R(x, q), i.e. f*_q(x) to R(x, opp(q)).
    ///
    /// SAFETY: as gather; the slots are this chunk's nodes' own (AA), written
    /// by no other task.
    #[inline(always)]
    pub(super) unsafe fn scatter<T: Storage>(&self, f: *mut T) {
        for q in 0..Q {
            let w = W[q];
            let src = self.buf[opp(q)].as_ptr();
            for s in &self.subs[q][..self.nsub[q]] {
                let (m, len) = (s.m as usize, s.len as usize);
                // SAFETY: as gather
                unsafe { copy_run(src.add(m), f.add(s.addr as usize), len, |v: f64| T::store(v, w)) };
            }
        }
    }
}

/// d[k] = conv(s[k]) for k < len: groups of 4 (one vector), the last group
/// overlapping the one before it (the same values read and written twice)
/// instead of a remainder loop, runs shorter than 4 by three overlapping
/// single copies. The
/// runs of a random array are a few nodes long, so the remainder handling
/// is a large part of a copy; only the run's own values are read and written.
///
/// SAFETY: s and d valid for len > 0 values, not overlapping.
#[inline(always)]
pub(super) unsafe fn copy_run<S: Copy, D>(s: *const S, d: *mut D, len: usize, conv: impl Fn(S) -> D) {
    unsafe {
        if len < 4 {
            // 1 to 3 values as three fixed copies (0, len/2, len - 1 cover
            // them): a loop here becomes a memcpy call per run
            debug_assert!(len > 0);
            let (a, b, c) = (*s, *s.add(len / 2), *s.add(len - 1));
            *d = conv(a);
            *d.add(len / 2) = conv(b);
            *d.add(len - 1) = conv(c);
            return;
        }
        let mut k = 0;
        loop {
            let v: [S; 4] = std::array::from_fn(|j| *s.add(k + j));
            for j in 0..4 {
                *d.add(k + j) = conv(v[j]);
            }
            k += 4;
            if k >= len {
                break;
            }
            k = k.min(len - 4);
        }
    }
}

/// The widest instruction set the sweep is compiled for on this CPU.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Isa {
    Generic,
    #[cfg(target_arch = "x86_64")]
    Avx2,
    #[cfg(target_arch = "x86_64")]
    Avx512,
}

fn isa() -> Isa {
    #[cfg(target_arch = "x86_64")]
    {
        let avx2 = std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma");
        if avx2 && std::is_x86_feature_detected!("avx512f") && std::is_x86_feature_detected!("avx512vl") {
            return Isa::Avx512;
        }
        if avx2 {
            return Isa::Avx2;
        }
    }
    Isa::Generic
}

/// One AA step over all fluid nodes: from state A (`remote`) to B, or from B
/// to A. `f` holds Q * stride values of the layout.
pub fn sweep<T: Storage>(lay: &Layout, f: &mut [T], remote: bool, p: &KernelParams) {
    sweep_links(lay, f, remote, p, None)
}

/// `sweep` with the wall links of an interpolated wall (fused.rs
/// `LinkFuse`: the link pass inside the sweep and / or the per-link copies
/// kept for it); the fused collisions only (`Kind::of(p)` not None).
pub fn sweep_links<T: Storage>(lay: &Layout, f: &mut [T], remote: bool, p: &KernelParams, lk: Option<&LinkFuse<T>>) {
    assert_eq!(f.len(), Q * lay.stride);
    assert!(lk.is_none() || Kind::of(p).is_some(), "links fused into a sweep of the regularised TRT");
    if let Some(l) = lk {
        assert_eq!(l.links.by_chunk.len(), lay.chunks() + 1);
        assert!(l.side.is_null() || l.links.back.len() == l.links.len());
    }
    let fp = Ptr(f.as_mut_ptr());
    let nch = lay.chunks();
    let isa = isa();
    if let Some(kind) = Kind::of(p) {
        let lk = lk.map(|l| LinkPtr(*l));
        (0..nch.div_ceil(TASK)).into_par_iter().for_each(|t| {
            let fp = fp;
            let lk = lk.as_ref().map(|l| &l.0);
            let mut sc = FusedScratch::<T>::new();
            let (c0, c1) = (t * TASK, ((t + 1) * TASK).min(nch));
            // SAFETY: as below
            unsafe {
                match isa {
                    #[cfg(target_arch = "x86_64")]
                    Isa::Avx512 => fused_avx512(lay, fp.0, c0, c1, remote, p, kind, &mut sc, lk),
                    #[cfg(target_arch = "x86_64")]
                    Isa::Avx2 => fused_avx2(lay, fp.0, c0, c1, remote, p, kind, &mut sc, lk),
                    Isa::Generic => fused_chunks::<T, GENERIC>(lay, fp.0, c0, c1, remote, p, kind, &mut sc, lk),
                }
            }
        });
        return;
    }
    (0..nch.div_ceil(TASK)).into_par_iter().for_each(|t| {
        let fp = fp;
        let mut sc = Scratch::new();
        let (c0, c1) = (t * TASK, ((t + 1) * TASK).min(nch));
        // SAFETY: f has Q * stride values; chunks c0..c1 are this
        // task's only; the CPU has the instruction set (checked by `isa`)
        unsafe {
            match isa {
                #[cfg(target_arch = "x86_64")]
                Isa::Avx512 => chunks_avx512(lay, fp.0, c0, c1, remote, p, &mut sc),
                #[cfg(target_arch = "x86_64")]
                Isa::Avx2 => chunks_avx2(lay, fp.0, c0, c1, remote, p, &mut sc),
                Isa::Generic => chunks(lay, fp.0, c0, c1, remote, p, &mut sc),
            }
        }
    });
}

/// `chunks` compiled for AVX2 + FMA (Rust never fuses a multiply and an add
/// on its own, so the results are those of the generic build).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
#[allow(clippy::too_many_arguments)]
unsafe fn chunks_avx2<T: Storage>(lay: &Layout, f: *mut T, c0: usize, c1: usize, remote: bool, p: &KernelParams, sc: &mut Scratch) {
    unsafe { chunks(lay, f, c0, c1, remote, p, sc) }
}

/// `chunks` compiled for AVX-512 (8 f64 lanes; the same IEEE operations in
/// the same order, so the results are again those of the generic build).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma,avx512f,avx512vl")]
#[allow(clippy::too_many_arguments)]
unsafe fn chunks_avx512<T: Storage>(lay: &Layout, f: *mut T, c0: usize, c1: usize, remote: bool, p: &KernelParams, sc: &mut Scratch) {
    unsafe { chunks(lay, f, c0, c1, remote, p, sc) }
}

/// `fused_chunks` compiled for AVX2 + FMA (no fused multiply-adds: the results are those of the generic build).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
#[allow(clippy::too_many_arguments)]
unsafe fn fused_avx2<T: Storage>(lay: &Layout, f: *mut T, c0: usize, c1: usize, remote: bool, p: &KernelParams, kind: Kind, sc: &mut FusedScratch<T>, lk: Option<&LinkFuse<T>>) {
    unsafe { fused_chunks::<T, AVX2>(lay, f, c0, c1, remote, p, kind, sc, lk) }
}

/// `fused_chunks` compiled for AVX-512.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma,avx512f,avx512vl")]
#[allow(clippy::too_many_arguments)]
unsafe fn fused_avx512<T: Storage>(lay: &Layout, f: *mut T, c0: usize, c1: usize, remote: bool, p: &KernelParams, kind: Kind, sc: &mut FusedScratch<T>, lk: Option<&LinkFuse<T>>) {
    unsafe { fused_chunks::<T, AVX512>(lay, f, c0, c1, remote, p, kind, sc, lk) }
}

/// Gather, collide, scatter of chunks c0..c1 (the regularised TRT).
///
/// SAFETY: f points to Q * stride values; no other thread works on these chunks.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
unsafe fn chunks<T: Storage>(lay: &Layout, f: *mut T, c0: usize, c1: usize, remote: bool, p: &KernelParams, sc: &mut Scratch) {
    for c in c0..c1 {
        let (_, len) = lay.chunk_range(c);
        sc.resolve(lay, c, remote);
        unsafe { sc.gather(f) };
        collide_chunk(&mut sc.buf, &mut sc.mom, len, p);
        unsafe { sc.scatter(f) };
    }
}

/// Collides the first `len` nodes of a chunk buffer in place.
#[inline(always)]
pub(super) fn collide_chunk(b: &mut Buf, mom: &mut Mom, len: usize, p: &KernelParams) {
    if p.recursive {
        return rr_collide_chunk(b, len, p);
    }
    if p.per_node() && p.linear {
        // linear TRT with its own ghost / bulk rates (`collide` would take `collide_ghost`)
        return collide_ghost_chunk(b, len, p);
    }
    if p.per_node() {
        let mut col = [0.0; Q];
        for i in 0..len {
            for q in 0..Q {
                col[q] = b[q][i];
            }
            collide(&mut col, p);
            for q in 0..Q {
                b[q][i] = col[q];
            }
        }
        return;
    }
    moments(b, mom, p);
    if p.linear { linear_pairs(b, mom, p) } else { nonlinear_pairs(b, mom, p) }
}

/// rho and u (j when linear), u^2 and u.g of every position, as the dense
/// chunked kernel forms them.
#[inline(always)]
fn moments(b: &Buf, mom: &mut Mom, p: &KernelParams) {
    let g = p.g;
    for i in 0..CH {
        let mut rr = b[0][i];
        let mut dd = [0.0; 10];
        for q in 1..10 {
            let (x, y) = (b[q][i], b[q + 9][i]);
            dd[q] = x - y;
            rr += x + y;
        }
        let jx = dd[1] + dd[4] + dd[5] + dd[6] + dd[7] + 0.5 * g[0];
        let jy = dd[2] + dd[4] - dd[5] + dd[8] + dd[9] + 0.5 * g[1];
        let jz = dd[3] + dd[6] - dd[7] + dd[8] - dd[9] + 0.5 * g[2];
        mom.rho[i] = rr;
        if p.linear {
            mom.ux[i] = jx;
            mom.uy[i] = jy;
            mom.uz[i] = jz;
        } else {
            let inv = 1.0 / rr;
            let (x, y, z) = (jx * inv, jy * inv, jz * inv);
            mom.ux[i] = x;
            mom.uy[i] = y;
            mom.uz[i] = z;
            mom.u2[i] = x * x + y * y + z * z;
            mom.ug[i] = x * g[0] + y * g[1] + z * g[2];
        }
    }
}

/// Calls `$body!(q, |ux, uy, uz| c_q . u)` for the nine pairs.
macro_rules! pairs {
    ($body:ident) => {
        $body!(1, |x: f64, _y: f64, _z: f64| x);
        $body!(2, |_x: f64, y: f64, _z: f64| y);
        $body!(3, |_x: f64, _y: f64, z: f64| z);
        $body!(4, |x: f64, y: f64, _z: f64| x + y);
        $body!(5, |x: f64, y: f64, _z: f64| x - y);
        $body!(6, |x: f64, _y: f64, z: f64| x + z);
        $body!(7, |x: f64, _y: f64, z: f64| x - z);
        $body!(8, |_x: f64, y: f64, z: f64| y + z);
        $body!(9, |_x: f64, y: f64, z: f64| y - z);
    };
}

/// Linear (Stokes) TRT of a chunk: e+ = w rho, e- = 3 w c.j, S- = 3 w c.g.
#[inline(always)]
fn linear_pairs(b: &mut Buf, mom: &Mom, p: &KernelParams) {
    let (op, om) = (p.op, p.om);
    let fm = 1.0 - 0.5 * om;
    let pg = proj(p.g);
    for i in 0..CH {
        let f0 = b[0][i];
        b[0][i] = f0 - op * (f0 - W[0] * mom.rho[i]);
    }
    macro_rules! lin {
        ($q:expr, $cj:expr) => {{
            let q = $q;
            let cjf = $cj;
            let w = W[q];
            let sb = fm * 3.0 * w * pg[q];
            let (lo, hi) = b.split_at_mut(q + 9);
            let (fa, fb) = (&mut lo[q], &mut hi[0]);
            for i in 0..CH {
                let (x, y) = (fa[i], fb[i]);
                let a = -op * (0.5 * (x + y) - w * mom.rho[i]);
                let c = -om * (0.5 * (x - y) - 3.0 * w * cjf(mom.ux[i], mom.uy[i], mom.uz[i])) + sb;
                fa[i] = x + (a + c);
                fb[i] = y + (a - c);
            }
        }};
    }
    pairs!(lin);
}

/// Nonlinear TRT / BGK with Guo forcing of a chunk (kernel.rs formulas).
#[inline(always)]
fn nonlinear_pairs(b: &mut Buf, mom: &Mom, p: &KernelParams) {
    let (op, om) = (p.op, p.om);
    let fp = 1.0 - 0.5 * op;
    let fm = 1.0 - 0.5 * om;
    let pg = proj(p.g);
    for i in 0..CH {
        let f0 = b[0][i];
        b[0][i] = f0 - (op * (f0 - W[0] * mom.rho[i] * (1.0 - 1.5 * mom.u2[i])) + fp * 3.0 * W[0] * mom.ug[i]);
    }
    macro_rules! nonlin {
        ($q:expr, $cu:expr) => {{
            let q = $q;
            let cuf = $cu;
            let w = W[q];
            let cg = pg[q];
            let sb = fm * 3.0 * w * cg;
            let (lo, hi) = b.split_at_mut(q + 9);
            let (fa, fb) = (&mut lo[q], &mut hi[0]);
            for i in 0..CH {
                let (x, y) = (fa[i], fb[i]);
                let cu = cuf(mom.ux[i], mom.uy[i], mom.uz[i]);
                let rr = mom.rho[i];
                let ep = w * rr * (1.0 + 4.5 * cu * cu - 1.5 * mom.u2[i]);
                let em = 3.0 * w * rr * cu;
                let a = -op * (0.5 * (x + y) - ep) + fp * w * (9.0 * cu * cg - 3.0 * mom.ug[i]);
                let c = -om * (0.5 * (x - y) - em) + sb;
                fa[i] = x + (a + c);
                fb[i] = y + (a - c);
            }
        }};
    }
    pairs!(nonlin);
}
