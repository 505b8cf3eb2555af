//! The case file: a flat TOML schema with grouped keys, its checks, and the built-in presets.
//!
//! Every key is documented on its field in [`schema`] and in docs/case-reference.md, every option with a
//! fixed set of values in [`options`]. Unknown keys and values are errors, and so are values
//! out of range; each error is one line naming the key.

mod check;
mod load;
pub mod options;
mod presets;
pub mod schema;

pub use load::Overrides;
pub use options::{
    Auto, Dof, GradientForm, MotionKind, Shape, Side, Solver, Start, SurfacePressure, TimeStep,
    WallLayer, WallPressure,
};
pub use presets::{DEFAULT_PRESET, PRESETS, Preset};
pub use schema::{
    Block, BodySpec, Case, CollisionSpec, NeighborSpec, OutputSpec, ParticleSpec, Physics,
    PressureSpec, Probe, SensorSpec, SurfaceSpec, Tank, TimeSpec,
};
