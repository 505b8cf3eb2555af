//! Free-surface detection by the asymmetry of neighbours, eqs. (10)–(11).
//!
//! A particle is on the free surface when |⟨F⟩_i| > α with α = `alpha`·|F|⁰ (the paper's 0.9),
//! |F|⁰ being |F| of a particle on a flat surface of the initial lattice.
//!
//! Pre-filter (documented choice): a particle whose number density is below
//! `density_threshold`·n⁰ (default 0.8) is a surface particle whatever its F. Such a particle has
//! lost a fifth of its support: it is a splash or a particle at a thin sheet, where F can be small
//! by accident (neighbours on two opposite sides) while no pressure can be supported. Dummy
//! particles are never surface particles.
//!
//! Post-filter (documented choice): a particle whose number density is at least n⁰ is never a
//! surface particle, whatever its F. A compressed particle is inside the fluid; but when the
//! fluid crowds on one side of it — a wall particle at the spray root of an entering wedge, where
//! the fluid is squeezed against the body — F is large. Without this filter those wall particles
//! got P = 0 exactly where the impact pressure peaks, and fluid piled up against them.

use crate::kernel::Reference;
use crate::math::{Real, Vector};
use crate::particles::Kind;
use rayon::prelude::*;

/// Settings of the free-surface detection.
#[derive(Clone, Copy, Debug)]
pub struct SurfaceDetector {
    /// α / |F|⁰ (eq. 11); 0.9 in the paper.
    pub alpha: Real,
    /// Number-density pre-filter: n < threshold·n⁰ marks a surface particle.
    pub density_threshold: Real,
}

impl SurfaceDetector {
    /// Flags the free-surface particles from number densities `n` and asymmetry vectors `f`.
    pub fn detect(&self, r: &Reference, kind: &[Kind], n: &[Real], f: &[Vector]) -> Vec<bool> {
        let alpha = self.alpha * r.f0;
        let nmin = self.density_threshold * r.n0;
        (0..kind.len())
            .into_par_iter()
            .with_min_len(1024)
            .map(|i| {
                kind[i] != Kind::Dummy
                    && (n[i] < nmin
                        || ((kind[i] == Kind::Fluid || n[i] < r.n0) && f[i].norm() > alpha))
            })
            .collect()
    }
}
