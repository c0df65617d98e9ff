//! Closed-form and semi-analytic results of radiative transfer theory, for tests and for
//! the accuracy notes.
//!
//! - [`HFunction`]: Chandrasekhar's H-function for isotropic scattering, the exact
//!   reflection of a semi-infinite isotropic medium.
//! - [`adding_doubling`]: an adding-doubling solution of the transfer equation in a
//!   homogeneous plane-parallel slab (any phase function given by its Legendre
//!   moments), lit by a collimated beam: reflected and transmitted radiance in any
//!   direction, and the flux reflectance and transmittance.

pub mod adding_doubling;
mod h_function;

pub use adding_doubling::{Slab, SlabSolution, SolveOptions};
pub use h_function::HFunction;

pub(crate) use voltrace_core::quadrature::gauss_legendre_01;
