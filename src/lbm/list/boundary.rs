//! Wall links of the fluid-only layout and the pass before each sweep that
//! needs them: interpolated bounce-back values, the mass correction and the
//! momentum exchange (formulas in solver.rs of the dense layout; the same
//! arithmetic).
//!
//! For a link from fluid node x along c_k into the solid (kb = opp(k),
//! back node b = x - c_k), the three post-collision values the wall
//! schemes use sit, in the AA array (layout.rs), at
//! - f*_k(x): slot kb of x in both states (x + c_k is solid);
//! - f*_k(b): state A slot kb of b, state B slot k of x;
//! - f*_kb(x): state A slot k of x, state B slot kb of b (b fluid) or
//!   slot k of x (b solid).
//!
//! The sweep reads the population arriving at x along c_kb from slot kb of x
//! (its own bounce-back address), so this pass writes the interpolated
//! f_kb(x, t+1) there. No other link reads that slot, except that in a
//! two-sided narrow gap (x - c_k solid too) the Bouzidi q >= 1/2 rule of
//! the opposite link (x, kb) reads f*_k(x): the values of one node's links
//! are therefore all computed before any is written, and chunks of links
//! end at node boundaries.
use super::layout::{CH, Layout};
use super::store::Storage;
use super::sweep::Ptr;
use crate::lbm::geometry::Geometry;
use crate::lbm::lattice::{C, Q, W, opp};
use crate::lbm::solver::Boundary;
use rayon::prelude::*;

/// Links per chunk of the parallel pass (rounded up to a node boundary).
const LCHUNK: usize = 4096;

/// How many links ahead the pass prefetches the slots a link reads: they
/// are scattered over the 19 population arrays, and the loads of a link
/// missed the cache one after the other (perf annotate: half the pass's
/// time on the load of f*_k(x) in the fused CLI sweep); the lines are those
/// the sweep of the chunk loads next, so this adds no memory traffic.
const PREFETCH: usize = 24;

/// The wall links, sorted by fluid node and direction (struct of arrays;
/// back and qw only for interpolated walls).
#[derive(Debug, Clone)]
pub struct Links<T: Storage> {
    /// fluid index << 5 | k (k the direction into the solid)
    pub cell_k: Vec<u32>,
    /// owning sphere, u16::MAX for a plate
    pub sphere: Vec<u16>,
    /// fluid index of x - c_k, u32::MAX if that is solid
    pub back: Vec<u32>,
    /// wall fraction along the link, stored in T (f32 rounding of q is far
    /// below the f32 accuracy checks; f64 keeps the dense kernel's values)
    pub qw: Vec<T>,
    /// link chunk starts (and the end), each at a node boundary
    pub chunks: Vec<usize>,
    /// first link of each sweep chunk of the layout (and the end): the
    /// links of chunk c are by_chunk[c]..by_chunk[c + 1]
    pub by_chunk: Vec<u32>,
}

impl<T: Storage> Links<T> {
    /// The links of `geom` in fluid numbering; `interpolated` keeps back and qw.
    pub fn new(geom: &Geometry, lay: &Layout, interpolated: bool) -> Links<T> {
        assert!(geom.spheres.len() < u16::MAX as usize, "{} spheres exceed the u16 link owner", geom.spheres.len());
        let fidx = |i: usize| {
            let (x, y, z) = geom.coords(i);
            lay.fluid_index(x, y, z).expect("a link starts at a fluid node")
        };
        let n = geom.links.len();
        let mut l = Links { cell_k: Vec::with_capacity(n), sphere: Vec::with_capacity(n), back: Vec::new(), qw: Vec::new(), chunks: vec![0], by_chunk: Vec::new() };
        if interpolated {
            l.back.reserve_exact(n);
            l.qw.reserve_exact(n);
        }
        for k in &geom.links {
            let c = fidx(k.cell as usize);
            l.cell_k.push((c as u32) << 5 | k.k as u32);
            l.sphere.push(if k.sphere == u32::MAX { u16::MAX } else { k.sphere as u16 });
            if interpolated {
                l.back.push(if k.back == u32::MAX { u32::MAX } else { fidx(k.back as usize) as u32 });
                l.qw.push(T::store(k.qw, 0.0));
            }
        }
        assert!(lay.nf < 1 << 27, "{} fluid nodes exceed the link encoding", lay.nf);
        let mut s = 0;
        while s < n {
            let mut e = (s + LCHUNK).min(n);
            while e < n && l.cell_k[e] >> 5 == l.cell_k[e - 1] >> 5 {
                e += 1;
            }
            l.chunks.push(e);
            s = e;
        }
        l.by_chunk = (0..=lay.chunks()).map(|c| l.cell_k.partition_point(|&ck| ((ck >> 5) as usize) < c * CH) as u32).collect();
        l
    }

    /// Number of links.
    pub fn len(&self) -> usize {
        self.cell_k.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.cell_k.is_empty()
    }

    /// Bytes allocated.
    pub fn bytes(&self) -> usize {
        4 * (self.cell_k.capacity() + self.by_chunk.capacity()) + 2 * self.sphere.capacity() + 4 * self.back.capacity() + std::mem::size_of::<T>() * self.qw.capacity() + 8 * self.chunks.capacity()
    }
}

/// Per-chunk partial sums of the pass, owned by the solver (no allocation
/// per step once sized).
#[derive(Debug, Default, Clone)]
pub struct LinkScratch {
    deficit: Vec<f64>,
    force: Vec<[f64; 3]>,
}

impl LinkScratch {
    /// Mass deficit sum, over the links, of f*_k(x) - f_kb(x, t+1) of the
    /// last pass (per-chunk sums added in chunk order, as the pass's own
    /// mass correction adds them); for a caller that applies the correction
    /// itself, e.g. with the deficit summed over the ranks of a decomposed
    /// box (src/dist/decomp_list.rs).
    pub fn deficit(&self) -> f64 {
        self.deficit.iter().sum()
    }
}

/// What the pass does.
#[derive(Debug, Clone, Copy)]
pub struct LinkPass {
    pub scheme: Boundary,
    /// state A (the next step is remote) or B
    pub remote: bool,
    pub measure: bool,
    pub mass_correction: bool,
    pub rho_ref: f64,
    pub spheres: usize,
}

/// Writes the interpolated wall values into the bounce-back slots (not for
/// bounce-back), applies the mass correction, and returns the momentum
/// exchange force per sphere if `measure` (sum over links of
/// c_k (f*_k(x) + f_kb(x, t+1) - 2 w_k rho_ref)). Partial sums per fixed
/// chunk of links, combined in chunk order: independent of the thread count.
pub fn link_pass<T: Storage>(lay: &Layout, links: &Links<T>, f: &mut [T], pass: &LinkPass, scratch: &mut LinkScratch) -> Vec<[f64; 3]> {
    assert_eq!(f.len(), Q * lay.stride);
    let ns = pass.spheres;
    let nch = links.chunks.len() - 1;
    scratch.deficit.resize(nch, 0.0);
    if pass.measure {
        scratch.force.resize(nch * ns, [0.0; 3]);
        scratch.force.iter_mut().for_each(|v| *v = [0.0; 3]);
    }
    let fp = Ptr(f.as_mut_ptr());
    let sf = Ptr(scratch.force.as_mut_ptr());
    scratch.deficit.par_iter_mut().enumerate().for_each(|(ci, def)| {
        let (fp, sf) = (fp, sf);
        // SAFETY: chunk ci owns rows ci*ns..(ci+1)*ns of the force scratch
        let force = if pass.measure { unsafe { std::slice::from_raw_parts_mut(sf.0.add(ci * ns), ns) } } else { &mut [][..] };
        // SAFETY: links of chunk ci are whole nodes; each writes only its own
        // bounce-back slots and reads slots no other chunk writes (module doc)
        *def = unsafe { chunk_pass(lay, links, fp.0, links.chunks[ci], links.chunks[ci + 1], pass, force, std::ptr::null()) };
    });
    let mut force = if pass.measure { vec![[0.0; 3]; ns] } else { Vec::new() };
    if pass.measure {
        for ci in 0..nch {
            for (a, b) in force.iter_mut().zip(&scratch.force[ci * ns..(ci + 1) * ns]) {
                for c in 0..3 {
                    a[c] += b[c];
                }
            }
        }
    }
    if pass.mass_correction && pass.scheme != Boundary::Bounceback && !links.is_empty() {
        let deficit: f64 = scratch.deficit.iter().sum();
        let share = deficit / links.len() as f64;
        (0..nch).into_par_iter().for_each(|ci| {
            let fp = fp;
            for &ck in &links.cell_k[links.chunks[ci]..links.chunks[ci + 1]] {
                let x = (ck >> 5) as usize;
                // SAFETY: x < nf; the rest slot of x is touched by the links of x only, all in chunk ci
                unsafe { *fp.0.add(x) = T::store((*fp.0.add(x)).load(W[0]) + share, W[0]) };
            }
        });
    }
    force
}

/// The pass over links l0..l1; returns the mass deficit sum of f*_k - f_kb(t+1).
/// With `side` (not null) f*_kb(x) of link l (b fluid) is side[l], the copy
/// the sweep before kept (fused.rs), instead of its slot in the array (slot
/// k of x in state A, slot kb of b in state B), so that the pass reads only
/// slots no other chunk's sweep writes.
///
/// SAFETY: f holds Q * stride values; l0..l1 are whole nodes' links; side
/// null or holding links.len() values.
#[allow(clippy::too_many_arguments)]
pub(super) unsafe fn chunk_pass<T: Storage>(lay: &Layout, links: &Links<T>, f: *mut T, l0: usize, l1: usize, pass: &LinkPass, force: &mut [[f64; 3]], side: *const T) -> f64 {
    let s = lay.stride;
    let get = |a: usize, w: f64| {
        debug_assert!(a < Q * s);
        // SAFETY: a < Q * stride (fluid indices of the layout)
        unsafe { (*f.add(a)).load(w) }
    };
    let interp = pass.scheme != Boundary::Bounceback;
    let mut deficit = 0.0;
    let mut vals = [0.0f64; Q];
    let mut l = l0;
    for li in l0..(l0 + PREFETCH).min(l1) {
        prefetch_link(lay, links, f, li, pass.remote, interp);
    }
    while l < l1 {
        let x = (links.cell_k[l] >> 5) as usize;
        let mut e = l;
        while e < l1 && (links.cell_k[e] >> 5) as usize == x {
            e += 1;
        }
        for (j, li) in (l..e).enumerate() {
            if li + PREFETCH < links.len() {
                prefetch_link(lay, links, f, li + PREFETCH, pass.remote, interp);
            }
            let k = (links.cell_k[li] & 31) as usize;
            let kb = opp(k);
            let w = W[k];
            let fk = get(kb * s + x, w);
            let v = if interp {
                let b = links.back[li];
                let qw = links.qw[li].load(0.0);
                // f*_k(b) and f*_kb(x) in this state
                let fb = || if pass.remote { get(kb * s + b as usize, w) } else { get(k * s + x, w) };
                let fo = || {
                    if b == u32::MAX {
                        get(k * s + x, w)
                    } else if !side.is_null() {
                        // SAFETY: li < links.len()
                        unsafe { (*side.add(li)).load(w) }
                    } else if pass.remote {
                        get(k * s + x, w)
                    } else {
                        get(kb * s + b as usize, w)
                    }
                };
                match pass.scheme {
                    Boundary::Cli if b != u32::MAX => {
                        let kap = (1.0 - 2.0 * qw) / (1.0 + 2.0 * qw);
                        fk + kap * (fb() - fo())
                    }
                    Boundary::Bouzidi if qw < 0.5 && b != u32::MAX => 2.0 * qw * fk + (1.0 - 2.0 * qw) * fb(),
                    Boundary::Bouzidi if qw >= 0.5 => {
                        let inv = 0.5 / qw;
                        inv * fk + (1.0 - inv) * fo()
                    }
                    _ => fk,
                }
            } else {
                fk
            };
            vals[j] = v;
            deficit += fk - v;
            let sp = links.sphere[li];
            if pass.measure && sp != u16::MAX {
                let m = fk + v - 2.0 * w * pass.rho_ref;
                for a in 0..3 {
                    force[sp as usize][a] += C[k][a] as f64 * m;
                }
            }
        }
        if interp {
            for (j, li) in (l..e).enumerate() {
                let kb = opp((links.cell_k[li] & 31) as usize);
                // SAFETY: the bounce-back slot of link li, written by it only
                unsafe { *f.add(kb * s + x) = T::store(vals[j], W[kb]) };
            }
        }
        l = e;
    }
    deficit
}

/// `chunk_pass` for CLI inside the fused sweep (no force, no mass
/// correction, f*_kb(x) from the side copies): the same values with the
/// same operations, each written as soon as it is computed. That is exact
/// for CLI: the one slot a link writes (kb of x) is read by another link
/// only in a two-sided gap (x - c_k solid), where this link takes f*_k(x)
/// alone and reads nothing else.
///
/// SAFETY: as `chunk_pass`; side holds links.len() values.
pub(super) unsafe fn chunk_cli<T: Storage>(lay: &Layout, links: &Links<T>, f: *mut T, l0: usize, l1: usize, remote: bool, side: *const T) {
    let s = lay.stride;
    for li in l0..(l0 + PREFETCH).min(l1) {
        prefetch_link(lay, links, f, li, remote, true);
    }
    for li in l0..l1 {
        if li + PREFETCH < links.len() {
            prefetch_link(lay, links, f, li + PREFETCH, remote, true);
        }
        let b = links.back[li];
        if b == u32::MAX {
            // v = f*_k(x), already in its slot (f64: stored values are the
            // values; f32 rounds through the shift, so the value is stored again)
            if std::mem::size_of::<T>() == 8 {
                continue;
            }
        }
        let ck = links.cell_k[li];
        let (x, k) = ((ck >> 5) as usize, (ck & 31) as usize);
        let kb = opp(k);
        let w = W[k];
        // SAFETY: addresses of fluid indices of the layout; li < links.len()
        unsafe {
            let fk = (*f.add(kb * s + x)).load(w);
            let v = if b == u32::MAX {
                fk
            } else {
                let qw = links.qw[li].load(0.0);
                let kap = (1.0 - 2.0 * qw) / (1.0 + 2.0 * qw);
                let fb = (*f.add(if remote { kb * s + b as usize } else { k * s + x })).load(w);
                fk + kap * (fb - (*side.add(li)).load(w))
            };
            *f.add(kb * s + x) = T::store(v, W[kb]);
        }
    }
}

/// Prefetches the slots link li reads: f*_k(x) (slot kb of x, also the slot
/// it writes) and, for an interpolated wall, f*_k(b) (slot kb of b in state
/// A, slot k of x in state B). A hint only: no value changes.
#[inline(always)]
fn prefetch_link<T: Storage>(lay: &Layout, links: &Links<T>, f: *const T, li: usize, remote: bool, interp: bool) {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{_MM_HINT_T0, _mm_prefetch};
        let s = lay.stride;
        let ck = links.cell_k[li];
        let (x, k) = ((ck >> 5) as usize, (ck & 31) as usize);
        let kb = opp(k);
        // wrapping: a prefetch of any address is harmless, none is dereferenced
        let at = |a: usize| f.wrapping_add(a) as *const i8;
        // SAFETY: prefetch never faults
        unsafe { _mm_prefetch::<_MM_HINT_T0>(at(kb * s + x)) };
        if interp {
            let b = links.back[li];
            let a = if !remote { k * s + x } else if b != u32::MAX { kb * s + b as usize } else { return };
            // SAFETY: as above
            unsafe { _mm_prefetch::<_MM_HINT_T0>(at(a)) };
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = (lay, links, f, li, remote, interp);
}
