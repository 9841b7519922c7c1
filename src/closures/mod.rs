//! Pure closure laws (drag, radial distribution, solids pressure and
//! viscosity), the registry, and closure-file read/write with expression
//! evaluation. Normalisations: `../shared/design/conventions.md`.
pub mod convert;
pub mod drag;
pub mod expr;
pub mod rdf;
pub mod solids;
pub mod sphere;
pub mod law;
pub mod registry;

pub use law::{Kind, Law};
pub mod file;
