//! Level 1 of seed 001: lattice Boltzmann (D3Q19) drag on fixed arrays of
//! spheres, extrapolated in the sphere diameter d. Conventions: conventions.md
//! ("From a lattice Boltzmann run").
//!
//! Scheme choices (measured, see tests/lbm_validation.rs and the report):
//! - TRT with Lambda = 3/16 makes the drag tau-independent for half-way
//!   bounce-back and for the central linear interpolation (CLI); Bouzidi
//!   linear interpolation is tau-dependent (best near tau = 0.6-0.7).
//! - At tau -> 1/2 (high Re) TRT with fixed Lambda has omega- -> 0 and goes
//!   unstable; BGK stays stable there but its wall position depends on tau.
//!   The optional tau- cap (CaseConfig::tau_minus_max) lowers Lambda to keep
//!   the odd modes damped and corrects F by the Stokes ratio of the same
//!   geometry (measured: phi 0.4, Re 50, 16 spheres, -4 % from Beetstra).
//! - Small periodic boxes (8 spheres) put each sphere in the wake of its
//!   image at finite Re and under-predict the inertial drag (-20 to -30 % at
//!   Re 50); finite-Re groups need 16-32 spheres.
pub mod bench;
pub mod case;
pub mod extrap;
pub mod geometry;
pub mod grid;
pub mod kernel;
pub mod lattice;
pub mod packing;
pub mod reference;
pub mod rr;
pub mod solver;
pub mod stage;


pub use geometry::{Geometry, Sphere};
pub use solver::{Boundary, Collision, Solver, SolverParams};
pub use case::{CaseConfig, CaseResult, Lattice, run_case};
pub mod tables;
