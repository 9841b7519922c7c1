//! Level 1 of seed 001: lattice Boltzmann (D3Q19) drag on fixed arrays of
//! spheres, extrapolated in the sphere diameter d. Conventions: conventions.md
//! ("From a lattice Boltzmann run").
pub mod bench;
pub mod case;
pub mod extrap;
pub mod geometry;
pub mod kernel;
pub mod lattice;
pub mod packing;
pub mod reference;
pub mod solver;
pub mod stage;


pub use geometry::{Geometry, Sphere};
pub use solver::{Boundary, Collision, Solver, SolverParams};
pub use case::{CaseConfig, CaseResult, Lattice, run_case};
pub mod tables;
