//! The fluid-only layout: fluid nodes numbered in row order (z, then y,
//! then x; the order of `Geometry::segments`), populations stored for fluid
//! nodes only (array q at q * stride + i), and the neighbour structure kept
//! per fluid row segment instead of per link: a segment is (x0, x1, row,
//! first fluid index), 12 bytes for a run of fluid nodes (an 8-byte
//! segment per ~16 nodes at phi = 0.4, d = 16; one per row of an empty
//! box). The neighbour addresses of a chunk of nodes are resolved on the
//! fly into runs ("sub-runs": a range of chunk positions whose addresses
//! are contiguous) by merging the chunk's row segments with those of the
//! neighbour row, so the sweep copies contiguous runs (vectorised) and has
//! no per-link index and no branch on node type.
//!
//! AA pattern (Bailey et al. 2009), one population array. Two states:
//! - state A (even `steps`): slot opp(q) of node x holds f*_q(x), the
//!   post-collision population of x moving along c_q;
//! - state B (odd `steps`): slot q of node x holds the population that
//!   arrives at x along c_q, f*_q(x - c_q), or f*_opp(q)(x) (half-way
//!   bounce-back) when x - c_q is solid.
//!
//! A step gathers the incoming population q of node x from address R(x, q)
//! and, after the collision, writes f*_q(x) back to R(x, opp(q)):
//! - from state A ("remote" step): R(x, q) = slot opp(q) of x - c_q if that
//!   is fluid, else slot q of x (bounce-back for free);
//! - from state B ("local" step): R(x, q) = slot q of x.
//!
//! A step maps state A to B and B to A; each node reads and writes exactly
//! the slots {R(x, q)} and no other node touches them, so any partition of
//! the nodes among threads is race-free and the result does not depend on
//! it. f*_q(x) sits at R(x, opp(q)) of the step that wrote it: the local
//! addresses in state A (also the initial state), the remote ones in state B.
use crate::lbm::geometry::Geometry;
use crate::lbm::lattice::{C, Q, opp};

/// Fluid nodes per chunk, the unit of the sweep (a chunk-local f64 buffer of
/// 19 x 128 values, 19.5 KB, stays in L1).
pub const CH: usize = 128;

/// A range of chunk positions m..m + len whose addresses are addr..addr + len
/// (flat index into the population array).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Sub {
    pub m: u16,
    pub len: u16,
    pub addr: u32,
}

/// One row piece of a chunk: fluid nodes xa..xb of row (y, z) at chunk
/// positions m..m + (xb - xa).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Piece {
    pub y: usize,
    pub z: usize,
    pub xa: usize,
    pub xb: usize,
    pub m: usize,
}

/// Fluid-only numbering and row structure.
#[derive(Debug, Clone)]
pub struct Layout {
    pub nx: usize,
    pub ny: usize,
    pub nz: usize,
    /// fluid nodes
    pub nf: usize,
    /// distance between population arrays (`padded_stride`)
    pub stride: usize,
    seg_x0: Vec<u16>,
    seg_x1: Vec<u16>,
    seg_base: Vec<u32>,
    seg_row: Vec<u32>,
    /// segments of row r = y + ny z: row_start[r]..row_start[r + 1]
    row_start: Vec<u32>,
    /// the segment holding fluid node c * CH, for each chunk c
    chunk_seg: Vec<u32>,
    /// the remote step's sub-runs, resolved once at setup (`remote_subruns`
    /// of every chunk and direction): those of chunk c and direction q are
    /// entries rs_start[c Q + q]..rs_start[c Q + q + 1] of rs_addr and rs_len
    /// (length - 1; the chunk positions follow from the lengths, since the
    /// sub-runs of one direction tile the chunk in order)
    rs_start: Vec<u32>,
    rs_addr: Vec<u32>,
    rs_len: Vec<u8>,
}

impl Layout {
    /// The layout of a geometry's fluid segments, with the remote sub-runs cached.
    pub fn new(geom: &Geometry) -> Layout {
        Layout::with_cache(geom, true)
    }

    /// The layout of a geometry's fluid segments; `cache` keeps the remote
    /// sub-runs resolved at setup (about 5 B per run, ~2 runs per fluid node
    /// at phi = 0.4, d = 16; without it they are resolved on the fly each
    /// remote step).
    pub fn with_cache(geom: &Geometry, cache: bool) -> Layout {
        let (nx, ny, nz) = (geom.nx, geom.ny, geom.nz);
        assert!(nx < u16::MAX as usize, "row length {nx} exceeds the u16 segment coordinates");
        let nseg = geom.segments.len();
        let (mut seg_x0, mut seg_x1, mut seg_base, mut seg_row) =
            (Vec::with_capacity(nseg), Vec::with_capacity(nseg), Vec::with_capacity(nseg), Vec::with_capacity(nseg));
        let mut row_start = vec![0u32; ny * nz + 1];
        let mut base = 0usize;
        for s in &geom.segments {
            let r = s.y as usize + ny * s.z as usize;
            seg_x0.push(s.x0 as u16);
            seg_x1.push(s.x1 as u16);
            seg_base.push(base as u32);
            seg_row.push(r as u32);
            row_start[r + 1] += 1;
            base += (s.x1 - s.x0) as usize;
        }
        assert_eq!(base, geom.n_fluid);
        for r in 0..ny * nz {
            row_start[r + 1] += row_start[r];
        }
        let nf = base;
        let stride = padded_stride(nf);
        assert!((Q * stride) < u32::MAX as usize, "{nf} fluid nodes exceed the u32 addresses");
        let mut chunk_seg = Vec::with_capacity(nf.div_ceil(CH));
        let mut s = 0usize;
        for c in 0..nf.div_ceil(CH) {
            let i0 = c * CH;
            while seg_base[s] as usize + (seg_x1[s] - seg_x0[s]) as usize <= i0 {
                s += 1;
            }
            chunk_seg.push(s as u32);
        }
        let mut lay = Layout {
            nx,
            ny,
            nz,
            nf,
            stride,
            seg_x0,
            seg_x1,
            seg_base,
            seg_row,
            row_start,
            chunk_seg,
            rs_start: Vec::new(),
            rs_addr: Vec::new(),
            rs_len: Vec::new(),
        };
        if cache {
            lay.cache_remote();
        }
        lay
    }

    /// Whether the remote sub-runs are cached.
    pub fn cached(&self) -> bool {
        !self.rs_start.is_empty()
    }

    /// Resolves the remote sub-runs of every chunk and direction into the cache.
    fn cache_remote(&mut self) {
        let nc = self.chunks();
        let mut start = Vec::with_capacity(nc * Q + 1);
        let (mut addr, mut len) = (Vec::new(), Vec::new());
        let mut out = [Sub::default(); CH];
        start.push(0u32);
        for c in 0..nc {
            for q in 0..Q {
                let n = self.remote_subruns(c, q, &mut out);
                let mut m = 0usize;
                for s in &out[..n] {
                    debug_assert_eq!(s.m as usize, m);
                    addr.push(s.addr);
                    len.push((s.len - 1) as u8);
                    m += s.len as usize;
                }
                start.push(u32::try_from(addr.len()).expect("sub-runs exceed the u32 cache index"));
            }
        }
        addr.shrink_to_fit();
        len.shrink_to_fit();
        (self.rs_start, self.rs_addr, self.rs_len) = (start, addr, len);
    }

    /// The remote sub-runs of chunk c and direction q (as `remote_subruns`),
    /// from the cache if there is one, written to `out`; returns their number.
    #[inline(always)]
    pub fn cached_remote_subruns(&self, c: usize, q: usize, out: &mut [Sub; CH]) -> usize {
        if !self.cached() {
            return self.remote_subruns(c, q, out);
        }
        let (a, b) = (self.rs_start[c * Q + q] as usize, self.rs_start[c * Q + q + 1] as usize);
        let mut m = 0u16;
        for (o, (&addr, &l)) in out.iter_mut().zip(self.rs_addr[a..b].iter().zip(&self.rs_len[a..b])) {
            let len = l as u16 + 1;
            *o = Sub { m, len, addr };
            m += len;
        }
        b - a
    }

    /// Prefetches the lines of the cached remote sub-runs of chunk c (all
    /// directions) of a population array of `size`-byte values at f: the
    /// remote step's loads of a random array land on short runs scattered
    /// over the 19 arrays, which the hardware prefetcher does not follow.
    /// Without the cache, nothing (resolving the runs twice costs more).
    /// `far`: into L2 (T1) instead of L1. Values are never changed.
    #[inline(always)]
    pub fn prefetch_remote(&self, c: usize, f: *const u8, size: usize, far: bool) {
        if !self.cached() || c >= self.chunks() {
            return;
        }
        #[cfg(target_arch = "x86_64")]
        {
            use std::arch::x86_64::{_MM_HINT_T0, _MM_HINT_T1, _mm_prefetch};
            let (a, b) = (self.rs_start[c * Q] as usize, self.rs_start[c * Q + Q] as usize);
            for (&addr, &l) in self.rs_addr[a..b].iter().zip(&self.rs_len[a..b]) {
                let first = f.wrapping_add(addr as usize * size) as usize & !63;
                let last = f.wrapping_add((addr as usize + l as usize) * size) as usize;
                let mut line = first;
                while line <= last {
                    // SAFETY: a prefetch never faults (wrapping arithmetic, nothing dereferenced)
                    unsafe {
                        if far {
                            _mm_prefetch::<_MM_HINT_T1>(line as *const i8);
                        } else {
                            _mm_prefetch::<_MM_HINT_T0>(line as *const i8);
                        }
                    }
                    line += 64;
                }
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        let _ = (f, size, far);
    }

    /// Number of chunks of CH consecutive fluid nodes (the last may be shorter).
    pub fn chunks(&self) -> usize {
        self.chunk_seg.len()
    }

    /// First fluid index and length of chunk c.
    pub fn chunk_range(&self, c: usize) -> (usize, usize) {
        let i0 = c * CH;
        (i0, CH.min(self.nf - i0))
    }

    /// Bytes held by the layout's index (segments, rows, chunks).
    pub fn bytes(&self) -> usize {
        2 * 2 * self.seg_x0.capacity()
            + 4 * (self.seg_base.capacity() + self.seg_row.capacity() + self.row_start.capacity() + self.chunk_seg.capacity())
            + 4 * (self.rs_start.capacity() + self.rs_addr.capacity())
            + self.rs_len.capacity()
    }

    /// Fluid index of node (x, y, z), None if it is solid.
    pub fn fluid_index(&self, x: usize, y: usize, z: usize) -> Option<usize> {
        let r = y + self.ny * z;
        let (a, b) = (self.row_start[r] as usize, self.row_start[r + 1] as usize);
        let t = a + self.seg_x1[a..b].partition_point(|&x1| (x1 as usize) <= x);
        (t < b && self.seg_x0[t] as usize <= x).then(|| self.seg_base[t] as usize + x - self.seg_x0[t] as usize)
    }

    /// Calls `f` for the row pieces of chunk c, in chunk order.
    #[inline(always)]
    pub fn pieces(&self, c: usize, mut f: impl FnMut(Piece)) {
        let (i0, len) = self.chunk_range(c);
        let end = i0 + len;
        let mut s = self.chunk_seg[c] as usize;
        while s < self.seg_base.len() && (self.seg_base[s] as usize) < end {
            let base = self.seg_base[s] as usize;
            let (x0, x1) = (self.seg_x0[s] as usize, self.seg_x1[s] as usize);
            let a = base.max(i0);
            let b = (base + x1 - x0).min(end);
            let r = self.seg_row[s] as usize;
            f(Piece { y: r % self.ny, z: r / self.ny, xa: x0 + a - base, xb: x0 + b - base, m: a - i0 });
            s += 1;
        }
    }

    /// The sub-runs of R(x, q) for the nodes of chunk c in state A (remote
    /// step): slot opp(q) of the fluid node x - c_q, or slot q of x itself
    /// where x - c_q is solid. Written to `out`; returns their number.
    /// Adjacent sub-runs contiguous in both position and address are merged.
    #[inline(always)]
    pub fn remote_subruns(&self, c: usize, q: usize, out: &mut [Sub; CH]) -> usize {
        let (i0, _) = self.chunk_range(c);
        let mut n = 0usize;
        if q == 0 {
            self.pieces(c, |p| push(out, &mut n, p.m, p.xb - p.xa, (i0 + p.m) as u32));
            return n;
        }
        let [cx, cy, cz] = C[q];
        let nx = self.nx;
        let src_slot = opp(q) * self.stride;
        let own_slot = q * self.stride + i0;
        self.pieces(c, |p| {
            let ys = wrap(p.y, -cy, self.ny);
            let zs = wrap(p.z, -cz, self.nz);
            let r = ys + self.ny * zs;
            let (ra, rb) = (self.row_start[r] as usize, self.row_start[r + 1] as usize);
            // source x of node x is x - cx (periodic): contiguous ranges
            let mut range = |u0: usize, u1: usize, m: usize| {
                self.merge_row(ra, rb, u0, u1, m, src_slot, own_slot, out, &mut n);
            };
            match cx {
                0 => range(p.xa, p.xb, p.m),
                1 if p.xa == 0 => {
                    range(nx - 1, nx, p.m);
                    range(0, p.xb - 1, p.m + 1);
                }
                1 => range(p.xa - 1, p.xb - 1, p.m),
                _ if p.xb == nx => {
                    range(p.xa + 1, nx, p.m);
                    range(0, 1, p.m + nx - 1 - p.xa);
                }
                _ => range(p.xa + 1, p.xb + 1, p.m),
            }
        });
        n
    }

    /// Sub-runs of the source positions u0..u1 of row segments ra..rb, for
    /// chunk positions m..: fluid parts at src_slot + their fluid index,
    /// solid parts at own_slot + chunk position (bounce-back).
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn merge_row(&self, ra: usize, rb: usize, u0: usize, u1: usize, m: usize, src_slot: usize, own_slot: usize, out: &mut [Sub; CH], n: &mut usize) {
        let mut t = ra + self.seg_x1[ra..rb].partition_point(|&x1| (x1 as usize) <= u0);
        let mut pos = u0;
        while pos < u1 {
            let mm = m + pos - u0;
            if t < rb && self.seg_x0[t] as usize <= pos {
                let e = u1.min(self.seg_x1[t] as usize);
                let a = src_slot + self.seg_base[t] as usize + pos - self.seg_x0[t] as usize;
                push(out, n, mm, e - pos, a as u32);
                pos = e;
                t += 1;
            } else {
                let e = u1.min(if t < rb { self.seg_x0[t] as usize } else { self.nx });
                push(out, n, mm, e - pos, (own_slot + mm) as u32);
                pos = e;
            }
        }
    }

    /// Address R(x, q) of a single fluid node (index i, position x, y, z)
    /// in state A (`remote`) or B.
    pub fn addr(&self, i: usize, x: usize, y: usize, z: usize, q: usize, remote: bool) -> usize {
        if !remote || q == 0 {
            return q * self.stride + i;
        }
        let [cx, cy, cz] = C[q];
        match self.fluid_index(wrap(x, -cx, self.nx), wrap(y, -cy, self.ny), wrap(z, -cz, self.nz)) {
            Some(j) => opp(q) * self.stride + j,
            None => q * self.stride + i,
        }
    }
}

/// The distance between population arrays for nf fluid nodes: the smallest
/// value >= nf that is 16 modulo 32. A multiple of 16 keeps every array
/// 64-byte aligned in f32 and f64; being an odd multiple of 16 puts array q
/// 2q (f64) or q (f32) cache lines modulo 64 off array 0, so the 19 arrays
/// fall into distinct sets of the 64-set L1 and of L2. With a stride of a
/// multiple of 4 KiB (200^3 = 8 000 000 nodes in f64) all 19 streams of a
/// sweep map to one 8-way set and evict each other's lines.
pub fn padded_stride(nf: usize) -> usize {
    let s = nf.div_ceil(16) * 16;
    if s % 32 == 0 { s + 16 } else { s }
}

/// Appends a sub-run, merged into the previous one when contiguous.
#[inline(always)]
fn push(out: &mut [Sub; CH], n: &mut usize, m: usize, len: usize, addr: u32) {
    if len == 0 {
        return;
    }
    if *n > 0 {
        let l = &mut out[*n - 1];
        if l.m as usize + l.len as usize == m && l.addr + l.len as u32 == addr {
            l.len += len as u16;
            return;
        }
    }
    out[*n] = Sub { m: m as u16, len: len as u16, addr };
    *n += 1;
}

/// i + d wrapped into 0..n for |d| <= 1.
#[inline(always)]
pub(super) fn wrap(i: usize, d: i32, n: usize) -> usize {
    let j = i as isize + d as isize;
    if j < 0 {
        (j + n as isize) as usize
    } else if j >= n as isize {
        (j - n as isize) as usize
    } else {
        j as usize
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lbm::geometry::Sphere;

    fn geom() -> Geometry {
        let spheres = vec![Sphere { center: [4.3, 5.1, 3.7], diameter: 5.2, species: 0 }, Sphere { center: [0.4, 9.0, 0.8], diameter: 4.4, species: 0 }];
        Geometry::new(11, 10, 9, spheres, false)
    }

    /// Every sub-run address equals the node-by-node definition of R(x, q),
    /// and the sub-runs of a chunk tile its positions exactly once.
    #[test]
    fn subruns_match_pointwise_addresses() {
        let g = geom();
        let lay = Layout::new(&g);
        assert_eq!(lay.nf, g.n_fluid);
        let mut out = [Sub::default(); CH];
        for c in 0..lay.chunks() {
            let (i0, len) = lay.chunk_range(c);
            let mut pos = vec![(0, 0, 0); len];
            lay.pieces(c, |p| {
                for x in p.xa..p.xb {
                    pos[p.m + x - p.xa] = (x, p.y, p.z);
                }
            });
            for q in 0..Q {
                let n = lay.remote_subruns(c, q, &mut out);
                let mut seen = vec![false; len];
                for s in &out[..n] {
                    for k in 0..s.len as usize {
                        let m = s.m as usize + k;
                        assert!(!seen[m]);
                        seen[m] = true;
                        let (x, y, z) = pos[m];
                        assert_eq!(lay.fluid_index(x, y, z), Some(i0 + m));
                        assert_eq!(s.addr as usize + k, lay.addr(i0 + m, x, y, z, q, true), "chunk {c} q {q} m {m}");
                    }
                }
                assert!(seen.iter().all(|&v| v));
            }
        }
    }

    /// The stride keeps the arrays aligned and off a common L1 set.
    #[test]
    fn stride_is_aligned_and_off_set() {
        for nf in [1, 15, 16, 17, 31, 32, 33, 8_000_000, 530_849] {
            let s = padded_stride(nf);
            assert!(s >= nf && s < nf + 48 && s % 16 == 0 && (s / 16) % 2 == 1, "nf {nf}: {s}");
            for size in [4, 8] {
                let sets: std::collections::BTreeSet<usize> = (0..Q).map(|q| (q * s * size / 64) % 64).collect();
                assert_eq!(sets.len(), Q, "nf {nf}, {size}-byte values");
            }
        }
    }

    /// The cached sub-runs are those resolved on the fly.
    #[test]
    fn cached_subruns_equal_resolved() {
        let lay = Layout::new(&geom());
        assert!(lay.cached() && !Layout::with_cache(&geom(), false).cached());
        let (mut a, mut b) = ([Sub::default(); CH], [Sub::default(); CH]);
        for c in 0..lay.chunks() {
            for q in 0..Q {
                let n = lay.remote_subruns(c, q, &mut a);
                assert_eq!(lay.cached_remote_subruns(c, q, &mut b), n);
                assert_eq!(a[..n], b[..n], "chunk {c} q {q}");
            }
        }
    }

    /// The addresses R(x, q) of a remote step are a permutation of all slots
    /// (each slot read and written by exactly one node: the in-place property).
    #[test]
    fn remote_addresses_are_a_permutation() {
        let g = geom();
        let lay = Layout::new(&g);
        let mut hit = vec![0u8; Q * lay.stride];
        for i in 0..g.cells() {
            if g.is_solid(i) {
                continue;
            }
            let (x, y, z) = g.coords(i);
            let f = lay.fluid_index(x, y, z).unwrap();
            for q in 0..Q {
                hit[lay.addr(f, x, y, z, q, true)] += 1;
            }
        }
        for q in 0..Q {
            assert!(hit[q * lay.stride..q * lay.stride + lay.nf].iter().all(|&h| h == 1));
        }
    }
}
