//! Fluid-only populations with in-place (AA) streaming, f64 or f32 storage
//! (issue 12; numerics-notes.md "Fluid-only lists, in-place streaming,
//! f32"): layout.rs (numbering, row segments, the AA addresses), sweep.rs
//! (gather, collide, scatter per chunk), boundary.rs (wall links:
//! interpolated values, mass correction, momentum exchange), solver.rs (the
//! stepper, the dense `Solver`'s interface), store.rs (precision),
//! select.rs (the layout / precision switch and the common trait),
//! fused.rs (the fused step), simd.rs (its loads, stores and copies per
//! instruction set).
pub mod boundary;
pub mod fused;
pub mod layout;
pub mod select;
mod simd;
pub mod solver;
pub mod store;
pub mod sweep;

pub use select::{LayoutKind, LbmSolver, Precision, new_solver};
pub use solver::ListSolver;
