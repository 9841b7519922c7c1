//! Half Verlet lists with a skin (each pair once, stored at its lower
//! index), built from a cell grid in fixed chunks of particles, plus the
//! cell order the stepper sorts particles into at each rebuild.
//!
//! Layout: the lists are split into chunks of `CHUNK` consecutive particles
//! ([`ChunkList`]); a chunk owns its particles' CSR lists, the tangential
//! stretch of each entry and the force loop's scratch, so that the build and
//! the force loop run chunk-parallel without locks, and every sum is taken
//! per chunk and combined in chunk order (bitwise identical results for any
//! thread count).
//!
//! History (Cundall-Strack stretch ξ, one copy per pair, as seen from the
//! lower index), kept compact: per chunk only the entries in contact at the
//! last force evaluation (`touch`, ascending) and their stretch (`xi`, the
//! same order), so the force loop reads and writes history only for the few
//! per cent of listed pairs that touch. A rebuild moves each kept stretch to
//! the pair's new entry, through the sort permutation when the particles
//! were reordered, with the sign flipped when the pair's lower index
//! changed sides (a pair not in contact has ξ = 0, as before).
use super::force::{ForceSums, dist2};
use crate::core::PeriodicBox;
use rayon::prelude::*;

/// Particles per chunk (fixed so that sums do not depend on threads).
pub const CHUNK: usize = 256;

/// Particle count from which the list build uses the rayon pool.
const PAR_BUILD_MIN: usize = 4096;

/// A force on a particle of a later chunk, kept by the force loop and added
/// after all chunks in chunk order (`crate::dpm::force`).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Reverse {
    pub j: u32,
    /// Force on j (−F on the owner).
    pub f: [f64; 3],
    /// Torque on j.
    pub t: [f64; 3],
}

/// The lists of particles `i0 .. i0 + start.len() − 1`.
#[derive(Debug, Clone, Default)]
pub struct ChunkList {
    pub i0: usize,
    /// CSR offsets into `idx`, one per particle plus one.
    pub start: Vec<u32>,
    /// Partners j > i.
    pub idx: Vec<u32>,
    /// Owner i − i0 of each entry (the force loop runs over entries).
    pub own: Vec<u16>,
    /// Entries (indices into `idx`, ascending) in contact at the last force
    /// evaluation with the tangential spring; every other entry has ξ = 0.
    pub touch: Vec<u32>,
    /// Stretch ξ of each `touch` entry as seen from its owner i.
    pub xi: Vec<[f64; 3]>,
    /// Scratch of the force loop: the next `touch` and `xi`.
    pub touch_next: Vec<u32>,
    pub xi_next: Vec<[f64; 3]>,
    /// Scratch of the force loop: forces on particles of later chunks.
    pub rev: Vec<Reverse>,
    /// Bit k set: particle i0 + k got a torque in the last force evaluation
    /// (with friction; from this chunk's pairs or an earlier chunk's `rev`).
    pub spun: [u64; CHUNK / 64],
    /// Contact sums of this chunk's pairs from the last force evaluation.
    pub sums: ForceSums,
}

impl ChunkList {
    /// Entries of particle `i` (global index, inside this chunk).
    pub fn range(&self, i: usize) -> std::ops::Range<usize> {
        let k = i - self.i0;
        self.start[k] as usize..self.start[k + 1] as usize
    }
}

/// Half Verlet lists in chunks, with the cell binning of the last build.
#[derive(Debug, Clone, Default)]
pub struct NeighborList {
    /// Skin added to the contact distance.
    pub skin: f64,
    /// List cut-off d + skin used at the last build.
    pub cutoff: f64,
    pub chunks: Vec<ChunkList>,
    /// Positions at the last build (for the exact half-skin test).
    pub x_ref: Vec<[f64; 3]>,
    /// Upper bound on any particle's displacement since the last build
    /// (Σ over steps of the largest |v| dt, kept by the stepper).
    pub drift: f64,
    /// Number of builds so far.
    pub builds: u64,
    /// Keep a tangential-spring stretch per pair across rebuilds.
    pub history: bool,
    /// Cell order of the last `sort_order`: new index → old index.
    pub perm: Vec<u32>,
    old: Vec<ChunkList>,
    cells: Cells,
    /// Scratch of the history carry: old index → new index, and one chunk's
    /// carried (entry, ξ) before sorting.
    inv: Vec<u32>,
    moved: Vec<(u32, [f64; 3])>,
}

/// Particles binned into a periodic grid of `nc` cells (x fastest).
#[derive(Debug, Clone, Default)]
struct Cells {
    nc: [usize; 3],
    /// Offsets into `items` per cell, plus one.
    start: Vec<u32>,
    /// Particle indices, by cell, ascending within a cell.
    items: Vec<u32>,
    /// Cell of each particle.
    of: Vec<u32>,
}

impl Cells {
    /// Cells per edge for cut-off `rc` (edge ≥ rc and ≥ the mean spacing, so
    /// that the grid has at most about one cell per particle), or `None`
    /// when the box holds fewer than 3 per edge (then lists are all-pairs).
    fn grid(pbox: &PeriodicBox, n: usize, rc: f64) -> Option<[usize; 3]> {
        let edge = rc.max((pbox.volume() / n.max(1) as f64).cbrt());
        let nc: [usize; 3] = std::array::from_fn(|a| (pbox.l[a] / edge).floor() as usize);
        nc.iter().all(|&c| c >= 3).then_some(nc)
    }

    /// The binning after the particles were reordered into the cell order
    /// `perm` (= `items` of the last `bin`): each cell keeps its range of
    /// `items`, now holding the new indices in order, and `of` follows the
    /// particles (what `bin` of the reordered positions gives).
    fn relabel(&mut self, perm: &[u32]) {
        self.items.clear();
        self.items.extend(perm.iter().map(|&p| self.of[p as usize]));
        std::mem::swap(&mut self.items, &mut self.of);
        self.items.clear();
        self.items.extend(0..perm.len() as u32);
    }

    /// Counting sort of the particles into the grid (stable).
    fn bin(&mut self, pbox: &PeriodicBox, x: &[[f64; 3]], nc: [usize; 3]) {
        self.nc = nc;
        let ncell = nc[0] * nc[1] * nc[2];
        self.of.clear();
        self.of.extend(x.iter().map(|p| {
            let c: [usize; 3] = std::array::from_fn(|a| (((p[a] / pbox.l[a]) * nc[a] as f64).floor() as i64).clamp(0, nc[a] as i64 - 1) as usize);
            ((c[2] * nc[1] + c[1]) * nc[0] + c[0]) as u32
        }));
        self.start.clear();
        self.start.resize(ncell + 1, 0);
        for &c in &self.of {
            self.start[c as usize + 1] += 1;
        }
        for c in 0..ncell {
            self.start[c + 1] += self.start[c];
        }
        self.items.clear();
        self.items.resize(x.len(), 0);
        let mut fill = std::mem::take(&mut self.start);
        for (i, &c) in self.of.iter().enumerate() {
            self.items[fill[c as usize] as usize] = i as u32;
            fill[c as usize] += 1;
        }
        // `fill` now holds each cell's end = the next cell's start
        self.start = fill;
        self.start.rotate_right(1);
        self.start[0] = 0;
    }
}

#[inline(always)]
pub(crate) fn min_image(d: f64, l: f64, hl: f64) -> f64 {
    // selects, not jumps (the same values as d − l / d + l when |d| > l/2)
    let (dn, up) = (d - l, d + l);
    if d > hl { dn } else if d < -hl { up } else { d }
}

impl NeighborList {
    /// An empty list with the given skin.
    pub fn new(skin: f64) -> Self {
        NeighborList { skin, ..Default::default() }
    }

    /// Total number of listed pairs.
    pub fn pairs_listed(&self) -> usize {
        self.chunks.iter().map(|c| c.idx.len()).sum()
    }

    /// The particles that got a torque in the last force evaluation (with
    /// friction), ascending, into `out`: every other torque is zero.
    pub fn spinning(&self, out: &mut Vec<u32>) {
        out.clear();
        for c in &self.chunks {
            for (w, &m) in c.spun.iter().enumerate() {
                let mut m = m;
                while m != 0 {
                    out.push((c.i0 + 64 * w + m.trailing_zeros() as usize) as u32);
                    m &= m - 1;
                }
            }
        }
    }

    /// All listed pairs (i, j), i < j, in list order (diagnostics and tests).
    pub fn pairs(&self) -> Vec<(usize, usize)> {
        let mut out = Vec::with_capacity(self.pairs_listed());
        for c in &self.chunks {
            for k in 0..c.start.len().saturating_sub(1) {
                let i = c.i0 + k;
                out.extend(c.idx[c.range(i)].iter().map(|&j| (i, j as usize)));
            }
        }
        out
    }

    /// The stretch of every listed pair, in `pairs()` order (zero for the
    /// pairs not in contact).
    pub fn stretches(&self) -> Vec<[f64; 3]> {
        let mut out = Vec::with_capacity(self.pairs_listed());
        for c in &self.chunks {
            let base = out.len();
            out.resize(base + c.idx.len(), [0.0; 3]);
            for (&e, &h) in c.touch.iter().zip(&c.xi) {
                out[base + e as usize] = h;
            }
        }
        out
    }

    /// Whether the lists must be rebuilt before a force evaluation for `n`
    /// particles of diameter `d`, judged by the displacement bound `drift`:
    /// not built for n, or possibly moved more than half the remaining skin.
    pub fn stale(&self, n: usize, d: f64) -> bool {
        self.x_ref.len() != n || self.drift > 0.5 * (self.cutoff - d)
    }

    /// Squared displacement since the last build that triggers a rebuild:
    /// (half the remaining skin)², negative when a rebuild is due anyway.
    pub fn trigger2(&self, n: usize, d: f64) -> f64 {
        let margin = self.cutoff - d;
        if self.x_ref.len() != n || margin <= 0.0 { -1.0 } else { 0.25 * margin * margin }
    }

    /// Whether some particle moved more than half the remaining skin
    /// (cut-off − d, d the current contact diameter) since the last build.
    pub fn needs_rebuild(&self, pbox: &PeriodicBox, x: &[[f64; 3]], d: f64) -> bool {
        let lim = self.trigger2(x.len(), d);
        if lim < 0.0 {
            return true;
        }
        let (l, hl) = (pbox.l, pbox.l.map(|a| 0.5 * a));
        let moved = |(a, b): (&[f64; 3], &[f64; 3])| {
            let r: [f64; 3] = std::array::from_fn(|q| min_image(a[q] - b[q], l[q], hl[q]));
            r[0] * r[0] + r[1] * r[1] + r[2] * r[2] > lim
        };
        if x.len() >= PAR_BUILD_MIN {
            x.par_iter().zip(self.x_ref.par_iter()).with_min_len(CHUNK).any(moved)
        } else {
            x.iter().zip(&self.x_ref).any(moved)
        }
    }

    /// The cell order for contact diameter `d` into `self.perm` (new index →
    /// old index; row order of the cells, particles ascending within a cell).
    /// Returns false (and leaves `perm` empty) when the lists are all-pairs.
    /// The caller permutes its arrays and then calls `build_permuted`.
    pub fn sort_order(&mut self, pbox: &PeriodicBox, x: &[[f64; 3]], d: f64) -> bool {
        self.perm.clear();
        let Some(nc) = Cells::grid(pbox, x.len(), d + self.skin) else { return false };
        self.cells.bin(pbox, x, nc);
        self.perm.extend_from_slice(&self.cells.items);
        true
    }

    /// Rebuilds the lists for contact diameter `d` at positions `x` that
    /// keep their indices since the last build.
    pub fn build(&mut self, pbox: &PeriodicBox, x: &[[f64; 3]], d: f64) {
        self.perm.clear();
        self.build_inner(pbox, x, d, false);
    }

    /// Rebuilds after the particles were reordered by `self.perm` (from
    /// `sort_order`): the history follows the particles.
    pub fn build_permuted(&mut self, pbox: &PeriodicBox, x: &[[f64; 3]], d: f64) {
        assert_eq!(self.perm.len(), x.len(), "build_permuted needs sort_order first");
        self.build_inner(pbox, x, d, true);
    }

    fn build_inner(&mut self, pbox: &PeriodicBox, x: &[[f64; 3]], d: f64, permuted: bool) {
        let n = x.len();
        let rc = d + self.skin;
        self.cutoff = rc;
        std::mem::swap(&mut self.chunks, &mut self.old);
        let old_n = self.x_ref.len();
        let grid = Cells::grid(pbox, n, rc);
        if let Some(nc) = grid {
            if permuted && self.cells.nc == nc && self.cells.of.len() == n {
                // binned by `sort_order` just before: relabel instead of binning again
                self.cells.relabel(&self.perm);
            } else {
                self.cells.bin(pbox, x, nc);
            }
        }
        let nch = n.div_ceil(CHUNK);
        self.chunks.resize_with(nch, ChunkList::default);
        let cells: &Cells = &self.cells;
        let ctx = BuildCtx { pbox, x, rc2: rc * rc, cells: grid.map(|_| cells), sorted: permuted };
        if n >= PAR_BUILD_MIN {
            self.chunks.par_iter_mut().enumerate().for_each(|(c, ch)| ctx.fill(ch, c));
        } else {
            self.chunks.iter_mut().enumerate().for_each(|(c, ch)| ctx.fill(ch, c));
        }
        if self.history && old_n == n {
            self.carry(permuted);
        }
        self.x_ref.clear();
        self.x_ref.extend_from_slice(x);
        self.drift = 0.0;
        self.builds += 1;
    }

    /// Moves every kept stretch of the previous lists (`old`) to its pair's
    /// entry in the new ones: old indices through the inverse of `perm` when
    /// `permuted`, sign flipped when the lower index changed sides. Serial
    /// (only the pairs in contact carry a stretch); each chunk's entries end
    /// ascending.
    fn carry(&mut self, permuted: bool) {
        let NeighborList { chunks, old, perm, inv, moved, .. } = self;
        if permuted {
            inv.resize(perm.len(), 0);
            for (k, &p) in perm.iter().enumerate() {
                inv[p as usize] = k as u32;
            }
        }
        for och in old.iter() {
            for (&e, &h) in och.touch.iter().zip(&och.xi) {
                let e = e as usize;
                let (a, b) = (och.i0 + och.own[e] as usize, och.idx[e] as usize);
                let (a, b) = if permuted { (inv[a] as usize, inv[b] as usize) } else { (a, b) };
                let (lo, hi, sign) = if a < b { (a, b, 1.0) } else { (b, a, -1.0) };
                let ch = &mut chunks[lo / CHUNK];
                let r = ch.range(lo);
                if let Some(p) = ch.idx[r.clone()].iter().position(|&o| o as usize == hi) {
                    ch.touch.push((r.start + p) as u32);
                    ch.xi.push(h.map(|c| sign * c));
                }
            }
        }
        for ch in chunks.iter_mut() {
            if ch.touch.is_sorted() {
                continue;
            }
            moved.clear();
            moved.extend(ch.touch.iter().copied().zip(ch.xi.iter().copied()));
            moved.sort_unstable_by_key(|m| m.0);
            ch.touch.clear();
            ch.xi.clear();
            for &(e, h) in moved.iter() {
                ch.touch.push(e);
                ch.xi.push(h);
            }
        }
    }
}

struct BuildCtx<'a> {
    pbox: &'a PeriodicBox,
    x: &'a [[f64; 3]],
    rc2: f64,
    cells: Option<&'a Cells>,
    /// The particles are in cell order (`build_permuted`): a cell before
    /// i's holds only lower indices and is skipped.
    sorted: bool,
}

impl BuildCtx<'_> {
    /// Lists of chunk `c`: partners j > i within the cut-off, from the 27
    /// cells around i's (all particles when there is no grid).
    fn fill(&self, ch: &mut ChunkList, c: usize) {
        let (x, pbox) = (self.x, self.pbox);
        let n = x.len();
        let i0 = c * CHUNK;
        let i1 = (i0 + CHUNK).min(n);
        ch.i0 = i0;
        ch.start.clear();
        ch.idx.clear();
        ch.own.clear();
        ch.rev.clear();
        ch.touch.clear();
        ch.xi.clear();
        let (l, hl) = (pbox.l, pbox.l.map(|a| 0.5 * a));
        for i in i0..i1 {
            ch.start.push(ch.idx.len() as u32);
            let xi = x[i];
            match self.cells {
                Some(cells) => {
                    let nc = cells.nc;
                    let ci = cells.of[i] as usize;
                    let c0 = [ci % nc[0], (ci / nc[0]) % nc[1], ci / (nc[0] * nc[1])];
                    // the neighbour cells −1, 0, +1 per axis, wrapped (no
                    // division in the stencil loop)
                    let around: [[usize; 3]; 3] = std::array::from_fn(|a| [if c0[a] == 0 { nc[a] - 1 } else { c0[a] - 1 }, c0[a], if c0[a] + 1 == nc[a] { 0 } else { c0[a] + 1 }]);
                    for cz in around[2] {
                        for cy in around[1] {
                            let row = (cz * nc[1] + cy) * nc[0];
                            for cx in around[0] {
                                let cc = row + cx;
                                if self.sorted && cc < ci {
                                    continue;
                                }
                                for &j in &cells.items[cells.start[cc] as usize..cells.start[cc + 1] as usize] {
                                    if (j as usize) <= i {
                                        continue;
                                    }
                                    if dist2(xi, x[j as usize], l, hl) < self.rc2 {
                                        ch.idx.push(j);
                                    }
                                }
                            }
                        }
                    }
                }
                None => {
                    for (j, &xj) in x.iter().enumerate().skip(i + 1) {
                        let r = pbox.delta(xj, xi);
                        if r[0] * r[0] + r[1] * r[1] + r[2] * r[2] < self.rc2 {
                            ch.idx.push(j as u32);
                        }
                    }
                }
            }
        }
        ch.start.push(ch.idx.len() as u32);
        for k in 0..i1 - i0 {
            let len = (ch.start[k + 1] - ch.start[k]) as usize;
            ch.own.extend(std::iter::repeat_n(k as u16, len));
        }
    }
}
