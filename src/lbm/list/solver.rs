//! The fluid-only, in-place (AA) stepper: the same public interface and
//! the same physics as the dense `Solver` (solver.rs), one population array
//! of the fluid nodes only, f64 or f32 storage (store.rs).
//!
//! A step is the link pass (interpolated wall values, mass correction,
//! momentum exchange; boundary.rs; skipped for bounce-back unless the force
//! is measured) and one AA sweep (sweep.rs), remote from state A (even
//! `steps`), local from state B (odd `steps`).
use super::boundary::{LinkPass, LinkScratch, Links, link_pass};
use super::layout::{CH, Layout};
use super::store::{AlignedVec, Storage};
use super::fused::{Kind, LinkFuse};
use super::sweep::{Scratch, sweep, sweep_links};
use crate::lbm::geometry::{Geometry, Sphere};
use crate::lbm::kernel::KernelParams;
use crate::lbm::lattice::{C, Q, W, node_velocity, opp};
use crate::lbm::solver::{Boundary, Moments, SolverParams};
use rayon::prelude::*;

/// Chunks per task of the (parallel) moment sums.
const MTASK: usize = 64;

/// The fluid-only AA stepper with storage T (f64 or f32).
pub struct ListSolver<T: Storage> {
    pub params: SolverParams,
    /// body force per unit volume on fluid nodes
    pub g: [f64; 3],
    pub steps: u64,
    /// reference density subtracted in the momentum exchange (as `Solver::rho_ref`)
    pub rho_ref: f64,
    pub spheres: Vec<Sphere>,
    pub layout: Layout,
    links: Links<T>,
    f: AlignedVec<T>,
    scratch: LinkScratch,
    /// per-link copies of f*_kb(x) for the fused link pass (fused.rs
    /// `LinkFuse`), kept by every sweep; empty for bounce-back, for the lean
    /// f32 layout of an interpolated wall and with the link pass kept
    /// separate (`set_fuse_links(false)`)
    side: Vec<T>,
    /// whether `side` holds the copies of the current state (the last
    /// sweep kept them)
    side_ok: bool,
}

impl<T: Storage> ListSolver<T> {
    /// A solver with the fluid at rest (post-collision momentum g/2, as
    /// `Solver::new`). The geometry's dense arrays (solid mask, dense links)
    /// are dropped once the lists are built.
    pub fn new(geom: Geometry, params: SolverParams, g: [f64; 3]) -> ListSolver<T> {
        // f32 with interpolated walls resolves the remote sub-runs on the fly:
        // their cache (~11 B per fluid node at phi = 0.4, d = 16) would take it
        // past the 100 B per fluid node that f32 storage is for (issue 12)
        let lean = T::NAME == "f32" && params.boundary != Boundary::Bounceback;
        let layout = Layout::with_cache(&geom, !lean);
        let links = Links::new(&geom, &layout, params.boundary != Boundary::Bounceback);
        let s = layout.stride;
        let mut f = AlignedVec::filled(Q * s, T::default());
        // state A: slot opp(q) of x holds f*_q(x)
        for q in 0..Q {
            let cg = C[q][0] as f64 * g[0] + C[q][1] as f64 * g[1] + C[q][2] as f64 * g[2];
            let v = T::store(W[q] * (1.0 + 1.5 * cg), W[q]);
            f[opp(q) * s..opp(q) * s + layout.nf].iter_mut().for_each(|x| *x = v);
        }
        let side = if params.boundary != Boundary::Bounceback && !lean { vec![T::default(); links.len()] } else { Vec::new() };
        ListSolver { params, g, steps: 0, rho_ref: 1.0, spheres: geom.spheres, layout, links, f, scratch: LinkScratch::default(), side, side_ok: false }
    }

    /// Whether the link pass of an interpolated wall may run inside the
    /// sweep (on by default where it can: f64, or f32 with its sub-run
    /// cache; the results are bitwise those of the separate pass,
    /// tests/lbm_list.rs). Off: the separate pass before each sweep (the
    /// reference of that test), and no per-link copies.
    pub fn set_fuse_links(&mut self, on: bool) {
        let want = on && self.params.boundary != Boundary::Bounceback && self.layout.cached();
        if want && self.side.is_empty() {
            self.side = vec![T::default(); self.links.len()];
        } else if !want {
            self.side = Vec::new();
        }
        self.side_ok = false;
    }

    /// Kernel parameters of the current state.
    pub fn kernel_params(&self) -> KernelParams {
        self.params.kernel_params(self.g)
    }

    /// Whether the next step is a remote one (state A).
    fn next_remote(&self) -> bool {
        self.steps % 2 == 0
    }

    /// Fluid nodes.
    pub fn n_fluid(&self) -> usize {
        self.layout.nf
    }

    /// Bytes allocated: populations, layout index, links (and their scratch).
    pub fn bytes(&self) -> usize {
        self.f.bytes() + self.layout.bytes() + self.links.bytes() + std::mem::size_of::<T>() * self.side.capacity() + std::mem::size_of::<Sphere>() * self.spheres.capacity()
    }

    fn link_pass(&self, measure: bool) -> LinkPass {
        LinkPass {
            scheme: self.params.boundary,
            remote: self.next_remote(),
            measure,
            mass_correction: self.params.mass_correction,
            rho_ref: self.rho_ref,
            spheres: self.spheres.len(),
        }
    }

    fn pass(&mut self, measure: bool) -> Vec<[f64; 3]> {
        if self.params.boundary == Boundary::Bounceback && !measure {
            return Vec::new();
        }
        let pass = self.link_pass(measure);
        link_pass(&self.layout, &self.links, &mut self.f, &pass, &mut self.scratch)
    }

    /// The AA sweep; `fuse`: with this step's link pass inside it (fused.rs).
    fn sweep(&mut self, fuse: bool) {
        let p = self.kernel_params();
        let remote = self.next_remote();
        let fused = Kind::of(&p).is_some();
        let side = if fused && !self.side.is_empty() { self.side.as_mut_ptr() } else { std::ptr::null_mut() };
        if fused && (fuse || !side.is_null()) {
            let pass = fuse.then(|| self.link_pass(false));
            let lk = LinkFuse { links: &self.links, pass, side };
            sweep_links(&self.layout, &mut self.f, remote, &p, Some(&lk));
        } else {
            sweep(&self.layout, &mut self.f, remote, &p);
        }
        self.side_ok = fused && !side.is_null();
        self.steps += 1;
    }

    /// Whether this step's link pass can run inside the sweep: an
    /// interpolated wall without mass correction (that needs the deficit
    /// summed over all links first), a fused collision, and the side copies
    /// of f*_kb(x) kept by the sweep before (the one value of a link that
    /// sits in a slot another chunk's sweep overwrites, in either state:
    /// fused.rs `LinkFuse`).
    fn can_fuse(&self) -> bool {
        self.side_ok
            && self.params.boundary != Boundary::Bounceback
            && !self.params.mass_correction
            && Kind::of(&self.kernel_params()).is_some()
    }

    /// One time step (link pass where needed, then the AA sweep).
    pub fn step(&mut self) {
        let fuse = self.can_fuse();
        if !fuse {
            self.pass(false);
        }
        self.sweep(fuse);
    }

    /// One time step that also returns the momentum-exchange force per sphere.
    pub fn step_measure(&mut self) -> Vec<[f64; 3]> {
        let fm = self.pass(true);
        self.sweep(false);
        fm
    }

    /// Calls `f(chunk, scratch)` with scratch.buf[q] = f*_opp(q) of the
    /// chunk's nodes, for chunks c0..c1.
    fn read_post<R>(&self, c0: usize, c1: usize, mut f: impl FnMut(usize, &Scratch) -> R) -> Vec<R> {
        let mut sc = Scratch::new();
        let state_b = !self.next_remote();
        let mut out = Vec::with_capacity(c1 - c0);
        for c in c0..c1 {
            sc.resolve(&self.layout, c, state_b);
            // SAFETY: sub-runs of this layout; the array is only read
            unsafe { sc.gather(self.f.as_ptr()) };
            out.push(f(c, &sc));
        }
        out
    }

    /// Sums over fluid nodes of the physical velocity u = (sum c f* - g/2)/rho
    /// (rho0 = 1 when linear) and the mean density, as `Solver::moments`;
    /// partial sums per fixed group of chunks, combined in order.
    pub fn moments(&self) -> Moments {
        let lin = self.params.linear;
        let gg = self.g;
        let nch = self.layout.chunks();
        let parts: Vec<([f64; 3], f64, f64, bool)> = (0..nch.div_ceil(MTASK))
            .into_par_iter()
            .map(|t| {
                let (mut us, mut rs, mut um, mut fin) = ([0.0; 3], 0.0, 0.0f64, true);
                self.read_post(t * MTASK, ((t + 1) * MTASK).min(nch), |c, sc| {
                    let (_, len) = self.layout.chunk_range(c);
                    for i in 0..len {
                        let (rho, u, u2) = node_velocity(|q| sc.buf[opp(q)][i], lin, gg);
                        for a in 0..3 {
                            us[a] += u[a];
                        }
                        if !rho.is_finite() || !u2.is_finite() {
                            fin = false;
                        }
                        rs += rho;
                        um = um.max(u2.sqrt());
                    }
                });
                (us, rs, um, fin)
            })
            .collect();
        let mut m = Moments { u_sum: [0.0; 3], rho_mean: 0.0, u_max: 0.0, finite: true };
        for (us, rs, um, fin) in parts {
            for a in 0..3 {
                m.u_sum[a] += us[a];
            }
            m.rho_mean += rs;
            m.u_max = m.u_max.max(um);
            m.finite &= fin;
        }
        m.rho_mean /= self.layout.nf.max(1) as f64;
        m
    }

    /// f*_q of the fluid node at dense index i (x + nx (y + ny z)), None if solid.
    fn node_post(&self, i: usize) -> Option<[f64; Q]> {
        let lay = &self.layout;
        let (x, y, z) = (i % lay.nx, (i / lay.nx) % lay.ny, i / (lay.nx * lay.ny));
        let fi = lay.fluid_index(x, y, z)?;
        let state_b = !self.next_remote();
        let mut f = [0.0; Q];
        for q in 0..Q {
            f[q] = self.f[lay.addr(fi, x, y, z, opp(q), state_b)].load(W[q]);
        }
        Some(f)
    }

    /// Velocity of the node at dense index i (physical, Guo-shifted); zero
    /// for a solid node.
    pub fn velocity(&self, i: usize) -> [f64; 3] {
        let Some(f) = self.node_post(i) else { return [0.0; 3] };
        let mut rho = 0.0;
        let mut j = [0.0; 3];
        for q in 0..Q {
            rho += f[q];
            for a in 0..3 {
                j[a] += C[q][a] as f64 * f[q];
            }
        }
        let inv = if self.params.linear { 1.0 } else { 1.0 / rho };
        [(j[0] - 0.5 * self.g[0]) * inv, (j[1] - 0.5 * self.g[1]) * inv, (j[2] - 0.5 * self.g[2]) * inv]
    }

    /// The post-collision populations in the dense layout (population q of
    /// node i at q * cells + i, as `Solver::f`; solid nodes 0).
    pub fn post_collision(&self) -> Vec<f64> {
        let lay = &self.layout;
        let n = lay.nx * lay.ny * lay.nz;
        let mut out = vec![0.0; Q * n];
        self.read_post(0, lay.chunks(), |c, sc| {
            lay.pieces(c, |p| {
                for x in p.xa..p.xb {
                    let (m, d) = (p.m + x - p.xa, x + lay.nx * (p.y + lay.ny * p.z));
                    for q in 0..Q {
                        out[q * n + d] = sc.buf[opp(q)][m];
                    }
                }
            })
        });
        out
    }

    /// Sets the state from post-collision populations in the dense layout
    /// (as `post_collision` returns them), in the form of the current step parity.
    pub fn set_post_collision(&mut self, dense: &[f64]) {
        let lay = &self.layout;
        let n = lay.nx * lay.ny * lay.nz;
        assert_eq!(dense.len(), Q * n);
        self.side_ok = false;
        let mut sc = Scratch::new();
        let state_b = !self.next_remote();
        for c in 0..lay.chunks() {
            sc.resolve(lay, c, state_b);
            lay.pieces(c, |p| {
                for x in p.xa..p.xb {
                    let (m, d) = (p.m + x - p.xa, x + lay.nx * (p.y + lay.ny * p.z));
                    for q in 0..Q {
                        sc.buf[q][m] = dense[q * n + d];
                    }
                }
            });
            debug_assert!(lay.chunk_range(c).1 <= CH);
            // SAFETY: sub-runs of this layout; exclusive borrow of the array
            unsafe { sc.scatter(self.f.as_mut_ptr()) };
        }
    }
}
