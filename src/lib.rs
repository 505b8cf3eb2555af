//! `mps`: the improved Moving Particle Semi-implicit (MPS) method of MLParticle-SJTU for violent
//! free-surface flow, in two dimensions.
//!
//! The modules follow the method: [`kernel`] (eq. 4 and the reference constants), [`neighbors`]
//! (cell-linked list), [`operators`] (eqs. 3, 5–8, 10), [`surface`] (eqs. 10–11),
//! [`pressure`] (eq. 9: assembly and solvers), [`boundary`] (walls), [`step`] (one time step in
//! the method's order), [`case`] (the case file), [`simulation`] (a run), [`output`], and
//! [`parallel`] (where the parallel loops run).
#![warn(missing_docs)]

pub mod bench;
pub mod body;
pub mod boundary;
pub mod case;
pub mod checkpoint;
pub mod collision;
pub mod convergence;
pub mod deflate;
pub mod font;
pub mod kernel;
pub mod math;
pub mod neighbors;
pub mod operators;
pub mod output;
pub mod parallel;
pub mod particles;
pub mod plot;
pub mod pressure;
pub mod simulation;
pub mod step;
pub mod surface;
