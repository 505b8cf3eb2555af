//! The pressure Poisson equation: assembly and solvers.

pub mod amg;
pub mod csr;
pub mod precond;
