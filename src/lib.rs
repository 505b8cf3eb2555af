//! `mps`: the improved Moving Particle Semi-implicit method for violent free-surface flow.
#![warn(missing_docs)]

pub mod pressure;
