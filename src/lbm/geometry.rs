//! Solid geometry on the lattice: a periodic box of nx*ny*nz nodes at integer
//! positions, spheres (and optionally plates at y = 0 and y = ny - 1 for the
//! Poiseuille check), the solid mask, the fluid row segments that the kernel
//! sweeps, and the precomputed solid-link list with exact wall distances.
use super::lattice::{C, Q, opp};

/// One sphere: centre in lattice units (node positions are integers), diameter.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sphere {
    pub center: [f64; 3],
    pub diameter: f64,
    /// species index (0 for monodisperse; 0 small, 1 large for bidisperse)
    pub species: usize,
}

/// A fluid node `cell` whose neighbour `cell + c_k` is solid.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Link {
    /// the fluid node
    pub cell: u32,
    /// direction pointing into the solid
    pub k: u8,
    /// the solid node cell + c_k, whose slot opp(k) the fluid node pulls
    pub ghost: u32,
    /// fluid node cell - c_k, or u32::MAX if that is solid
    pub back: u32,
    /// wall position along the link, fraction of |c_k| in (0, 1]
    pub qw: f64,
    /// owning sphere, or u32::MAX for a plate
    pub sphere: u32,
}

/// A run of fluid nodes x0..x1 in row (y, z).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Segment {
    pub y: u32,
    pub z: u32,
    pub x0: u32,
    pub x1: u32,
}

/// The lattice geometry.
#[derive(Debug, Clone)]
pub struct Geometry {
    pub nx: usize,
    pub ny: usize,
    pub nz: usize,
    pub spheres: Vec<Sphere>,
    pub plates: bool,
    /// owner of each node: u32::MAX fluid, u32::MAX - 1 plate, else sphere index
    pub owner: Vec<u32>,
    pub links: Vec<Link>,
    pub segments: Vec<Segment>,
    /// segments of each z slab: segments[slab_start[z]..slab_start[z + 1]]
    pub slab_start: Vec<usize>,
    pub n_fluid: usize,
}

pub const FLUID: u32 = u32::MAX;
pub const PLATE: u32 = u32::MAX - 1;

fn wrap(a: i64, n: usize) -> usize {
    a.rem_euclid(n as i64) as usize
}

/// Minimum-image difference a - b in a periodic length n.
fn min_image(d: f64, n: usize) -> f64 {
    let l = n as f64;
    d - l * (d / l).round()
}

impl Geometry {
    /// Node index of (x, y, z).
    pub fn idx(&self, x: usize, y: usize, z: usize) -> usize {
        x + self.nx * (y + self.ny * z)
    }

    /// Coordinates of node index i.
    pub fn coords(&self, i: usize) -> (usize, usize, usize) {
        (i % self.nx, (i / self.nx) % self.ny, i / (self.nx * self.ny))
    }

    /// Neighbour of node i along c_q (periodic).
    pub fn neighbour(&self, i: usize, q: usize) -> usize {
        let (x, y, z) = self.coords(i);
        let c = C[q];
        self.idx(
            wrap(x as i64 + c[0] as i64, self.nx),
            wrap(y as i64 + c[1] as i64, self.ny),
            wrap(z as i64 + c[2] as i64, self.nz),
        )
    }

    /// Whether node i is solid.
    pub fn is_solid(&self, i: usize) -> bool {
        self.owner[i] != FLUID
    }

    /// Builds the geometry: a node is solid if its position lies strictly
    /// inside a sphere (periodic images included), or on the rows y = 0 and
    /// y = ny - 1 when `plates` is set (walls half-way at y = 0.5, ny - 1.5).
    pub fn new(nx: usize, ny: usize, nz: usize, spheres: Vec<Sphere>, plates: bool) -> Geometry {
        let n = nx * ny * nz;
        let mut owner = vec![FLUID; n];
        if plates {
            for z in 0..nz {
                for x in 0..nx {
                    owner[x + nx * (ny * z)] = PLATE;
                    owner[x + nx * ((ny - 1) + ny * z)] = PLATE;
                }
            }
        }
        for (s, sp) in spheres.iter().enumerate() {
            let r = 0.5 * sp.diameter;
            let r2 = r * r;
            let lo: Vec<i64> = (0..3).map(|a| (sp.center[a] - r).floor() as i64).collect();
            let hi: Vec<i64> = (0..3).map(|a| (sp.center[a] + r).ceil() as i64).collect();
            for z in lo[2]..=hi[2] {
                for y in lo[1]..=hi[1] {
                    for x in lo[0]..=hi[0] {
                        let dx = x as f64 - sp.center[0];
                        let dy = y as f64 - sp.center[1];
                        let dz = z as f64 - sp.center[2];
                        if dx * dx + dy * dy + dz * dz < r2 {
                            let i = wrap(x, nx) + nx * (wrap(y, ny) + ny * wrap(z, nz));
                            owner[i] = s as u32;
                        }
                    }
                }
            }
        }
        let mut g = Geometry {
            nx,
            ny,
            nz,
            spheres,
            plates,
            owner,
            links: Vec::new(),
            segments: Vec::new(),
            slab_start: Vec::new(),
            n_fluid: 0,
        };
        g.build_links();
        g.build_segments();
        g
    }

    /// Wall fraction along the link from fluid node i in direction k, whose
    /// target node is solid: the smallest t in (0, 1] with
    /// |x_i + t c_k - centre|^2 = r^2 for the owning sphere (exact), 0.5 for a plate.
    pub fn wall_fraction(&self, i: usize, k: usize) -> f64 {
        let s = self.neighbour(i, k);
        let o = self.owner[s];
        if o == PLATE || o == FLUID {
            return 0.5;
        }
        let sp = &self.spheres[o as usize];
        let (x, y, z) = self.coords(i);
        let rel = [
            min_image(x as f64 - sp.center[0], self.nx),
            min_image(y as f64 - sp.center[1], self.ny),
            min_image(z as f64 - sp.center[2], self.nz),
        ];
        let c = [C[k][0] as f64, C[k][1] as f64, C[k][2] as f64];
        let a = c[0] * c[0] + c[1] * c[1] + c[2] * c[2];
        let b = rel[0] * c[0] + rel[1] * c[1] + rel[2] * c[2];
        let r = 0.5 * sp.diameter;
        let c0 = rel[0] * rel[0] + rel[1] * rel[1] + rel[2] * rel[2] - r * r;
        let disc = b * b - a * c0;
        if disc < 0.0 {
            return 0.5;
        }
        let t = (-b - disc.sqrt()) / a;
        t.clamp(1e-6, 1.0)
    }

    fn build_links(&mut self) {
        let n = self.owner.len();
        let mut links = Vec::new();
        let mut nf = 0;
        for i in 0..n {
            if self.is_solid(i) {
                continue;
            }
            nf += 1;
            for k in 1..Q {
                let s = self.neighbour(i, k);
                if !self.is_solid(s) {
                    continue;
                }
                let b = self.neighbour(i, opp(k));
                links.push(Link {
                    cell: i as u32,
                    k: k as u8,
                    ghost: s as u32,
                    back: if self.is_solid(b) { u32::MAX } else { b as u32 },
                    qw: self.wall_fraction(i, k),
                    sphere: match self.owner[s] {
                        PLATE => u32::MAX,
                        o => o,
                    },
                });
            }
        }
        self.links = links;
        self.n_fluid = nf;
    }

    fn build_segments(&mut self) {
        let mut segs = Vec::new();
        let mut start = vec![0usize];
        for z in 0..self.nz {
            for y in 0..self.ny {
                let mut x = 0;
                while x < self.nx {
                    if self.is_solid(self.idx(x, y, z)) {
                        x += 1;
                        continue;
                    }
                    let x0 = x;
                    while x < self.nx && !self.is_solid(self.idx(x, y, z)) {
                        x += 1;
                    }
                    segs.push(Segment { y: y as u32, z: z as u32, x0: x0 as u32, x1: x as u32 });
                }
            }
            start.push(segs.len());
        }
        self.segments = segs;
        self.slab_start = start;
    }

    /// Number of nodes.
    pub fn cells(&self) -> usize {
        self.nx * self.ny * self.nz
    }

    /// Exact solid volume fraction of the spheres (sum of sphere volumes / box).
    pub fn phi_exact(&self) -> f64 {
        let v: f64 = self.spheres.iter().map(|s| std::f64::consts::PI * s.diameter.powi(3) / 6.0).sum();
        v / self.cells() as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sphere_links_have_exact_distances() {
        let g = Geometry::new(12, 12, 12, vec![Sphere { center: [5.3, 6.1, 5.7], diameter: 6.4, species: 0 }], false);
        assert!(!g.links.is_empty());
        for l in &g.links {
            let (x, y, z) = g.coords(l.cell as usize);
            let c = C[l.k as usize];
            let p = [x as f64 + l.qw * c[0] as f64, y as f64 + l.qw * c[1] as f64, z as f64 + l.qw * c[2] as f64];
            let r = ((p[0] - 5.3).powi(2) + (p[1] - 6.1).powi(2) + (p[2] - 5.7).powi(2)).sqrt();
            assert!((r - 3.2).abs() < 1e-9, "wall point at radius {r}");
            assert!(l.qw > 0.0 && l.qw <= 1.0);
        }
        // fluid count consistent with segments
        let seg_cells: usize = g.segments.iter().map(|s| (s.x1 - s.x0) as usize).sum();
        assert_eq!(seg_cells, g.n_fluid);
    }

    #[test]
    fn periodic_images_are_solid() {
        let g = Geometry::new(10, 10, 10, vec![Sphere { center: [0.2, 0.0, 9.8], diameter: 4.0, species: 0 }], false);
        assert!(g.is_solid(g.idx(9, 9, 0)) && g.is_solid(g.idx(1, 1, 9)));
    }
}
