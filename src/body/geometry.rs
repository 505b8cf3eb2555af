//! The body's section and the polygon operations its particles are laid and kept with.
//!
//! A 2D wedge of dead-rise angle β, breadth B and tilt θ: in the body frame the keel is the
//! origin, the left side rises at β − θ and the right side at β + θ above the horizontal (a
//! rotation by θ about the keel of the symmetric wedge, making the left side flatter), and a
//! flat deck closes the section at height (B/2) tan β of the untilted wedge. The outline is laid
//! with particles at spacing ≈ l0 (the keel is a particle): one wall layer on the outline, then
//! dummy layers on outlines offset inward by k·l0, k = 1..⌊r_e/l0⌋ (the paper's Fig. 3).

use crate::math::{Real, Vector};

/// The corners of a wedge in its body frame (keel at the origin), counter-clockwise:
/// keel, right chine, left chine.
pub fn wedge_outline(deadrise_deg: Real, breadth: Real, tilt_deg: Real) -> Vec<Vector> {
    let beta = deadrise_deg.to_radians();
    let half = 0.5 * breadth;
    let h = half * beta.tan();
    let sym = [Vector::ZERO, Vector::new(half, h), Vector::new(-half, h)];
    // Tilt: rotate counter-clockwise by θ about the keel, so the left side becomes flatter.
    sym.iter()
        .map(|p| p.rotated(tilt_deg.to_radians()))
        .collect()
}

/// Area, centroid and polar moment of area about the centroid of a simple polygon.
pub fn polygon_properties(poly: &[Vector]) -> (Real, Vector, Real) {
    let n = poly.len();
    let (mut a, mut cx, mut cy, mut ixx, mut iyy) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for k in 0..n {
        let (p, q) = (poly[k], poly[(k + 1) % n]);
        let c = p.cross(q);
        a += c;
        cx += (p.x + q.x) * c;
        cy += (p.y + q.y) * c;
        ixx += (p.y * p.y + p.y * q.y + q.y * q.y) * c;
        iyy += (p.x * p.x + p.x * q.x + q.x * q.x) * c;
    }
    let a = 0.5 * a;
    let c = Vector::new(cx / (6.0 * a), cy / (6.0 * a));
    let j_origin = (ixx + iyy) / 12.0;
    (a, c, j_origin - a * c.norm2())
}

/// Particles along a closed polygon at spacing ≈ `l0`, every corner included.
pub fn lay_outline(poly: &[Vector], l0: Real) -> Vec<Vector> {
    let mut pts = Vec::new();
    for k in 0..poly.len() {
        let (a, b) = (poly[k], poly[(k + 1) % poly.len()]);
        let n = ((b - a).norm() / l0).round().max(1.0) as usize;
        for i in 0..n {
            pts.push(a + (i as Real / n as Real) * (b - a));
        }
    }
    pts
}

/// The wall particles of a body whose wall layer is the polygon `wall`, either `outline` itself
/// or its offset inward by `depth` ([`offset_inward`], corner k of the one facing corner k of
/// the other), laid as [`lay_outline`] lays `wall`. Each is returned with the outline point s it
/// stands for, the outline's outward normal n there and the length Δs of outline it stands for:
///
/// - a particle inside an edge stands for its normal projection s = r + depth·n onto the
///   outline's edge, a corner particle for the outline's corner;
/// - n Δs are the weights of the trapezoidal rule over those points of each edge (at a corner
///   the sum of its halves of the two edges, n Δs = ½(h n + h' n')), so that Σ n_j Δs_j = 0
///   around the outline and −Σ P(s_j) n_j Δs_j is exact for a pressure linear along each edge,
///   such as a body's buoyancy.
///
/// With the wall on the outline (depth 0) the points are those of [`lay_outline`] and every
/// edge's points are evenly spaced.
pub fn wall_elements(outline: &[Vector], wall: &[Vector], depth: Real, l0: Real) -> Vec<WallPoint> {
    let n = outline.len();
    // Edge k of the wall polygon: its start, direction, outward normal, particle spacing and
    // count, and the outline's stretch beyond it at each end: the distance along outline edge
    // k from its corner to the projection of the wall's corner (the same at both corners of
    // the outline when depth = 0: none).
    let edge = |k: usize| {
        let next = (k + 1) % n;
        let (a, b) = (wall[k], wall[next]);
        let t = b - a;
        let segs = (t.norm() / l0).round().max(1.0);
        let u = (1.0 / t.norm()) * t;
        let head = (a - outline[k]).dot(u);
        let tail = (outline[next] - b).dot(u);
        (
            a,
            t,
            Vector::new(u.y, -u.x),
            t.norm() / segs,
            segs as usize,
            head,
            tail,
        )
    };
    // The gaps between consecutive points of an edge: the first from the corner, the last to
    // the next corner (one gap, corner to corner, for an edge of one segment).
    let first_gap = |ds: Real, segs: usize, head: Real, tail: Real| {
        if segs == 1 {
            head + ds + tail
        } else {
            head + ds
        }
    };
    let last_gap = |ds: Real, segs: usize, head: Real, tail: Real| {
        if segs == 1 {
            head + ds + tail
        } else {
            ds + tail
        }
    };
    let mut out = Vec::new();
    for (k, &corner) in outline.iter().enumerate() {
        let (a, t, normal, ds, segs, head, tail) = edge(k);
        let (_, _, prev_normal, prev_ds, prev_segs, prev_head, prev_tail) = edge((k + n - 1) % n);
        let h = first_gap(ds, segs, head, tail);
        let h_prev = last_gap(prev_ds, prev_segs, prev_head, prev_tail);
        for i in 0..segs {
            let q = a + (i as Real / segs as Real) * t;
            if i == 0 {
                let m = 0.5 * (h * normal + h_prev * prev_normal);
                out.push(WallPoint {
                    wall: q,
                    surface: corner,
                    normal: (1.0 / m.norm()) * m,
                    ds: m.norm(),
                });
            } else {
                let before = if i == 1 { h } else { ds };
                let after = if i == segs - 1 {
                    last_gap(ds, segs, head, tail)
                } else {
                    ds
                };
                out.push(WallPoint {
                    wall: q,
                    surface: q + depth * normal,
                    normal,
                    ds: 0.5 * (before + after),
                });
            }
        }
    }
    out
}

/// The wall layer of a body `depth` inside its `outline` (0: on it), laid by [`wall_elements`];
/// `None` when the outline has no room for it.
pub fn wall_layer(outline: &[Vector], depth: Real, l0: Real) -> Option<Vec<WallPoint>> {
    let wall = if depth > 0.0 {
        offset_inward(outline, depth)?
    } else {
        outline.to_vec()
    };
    Some(wall_elements(outline, &wall, depth, l0))
}

/// A wall particle of [`wall_elements`]: where it lies, the outline point it stands for, the
/// outline's outward normal there and the length of outline it stands for.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WallPoint {
    /// The particle (m).
    pub wall: Vector,
    /// The outline point s (m).
    pub surface: Vector,
    /// Outward normal n.
    pub normal: Vector,
    /// Length Δs (m).
    pub ds: Real,
}

/// The polygon offset inward by `d` (each edge moved along its inward normal, corners where
/// neighbouring offset edges meet), for a counter-clockwise polygon. `None` when it collapses
/// or folds onto itself.
pub fn offset_inward(poly: &[Vector], d: Real) -> Option<Vec<Vector>> {
    let n = poly.len();
    // Edge k from poly[k] to poly[k+1]; its inward normal for a CCW polygon is the left normal.
    let lines: Vec<(Vector, Vector)> = (0..n)
        .map(|k| {
            let (a, b) = (poly[k], poly[(k + 1) % n]);
            let t = b - a;
            let t = (1.0 / t.norm()) * t;
            (a + d * t.perp(), t)
        })
        .collect();
    let mut out = Vec::with_capacity(n);
    for k in 0..n {
        let (p1, t1) = lines[(k + n - 1) % n];
        let (p2, t2) = lines[k];
        let den = t1.cross(t2);
        if den.abs() < 1e-12 {
            return None;
        }
        let s = (p2 - p1).cross(t2) / den;
        out.push(p1 + s * t1);
    }
    // Collapsed if an edge turned round (a convex polygon offset past its inradius comes out
    // point-reflected, with its orientation kept), the orientation flipped or the area
    // vanished; folded where a thin part of a non-convex section has no room for it (its edges
    // cross).
    if (0..n).any(|k| (out[(k + 1) % n] - out[k]).dot(lines[k].1) <= 0.0) {
        return None;
    }
    let (a, _, _) = polygon_properties(&out);
    let (a0, _, _) = polygon_properties(poly);
    if a <= 0.0 || a > a0 || (!convex(poly) && crossing_edges(&out).is_some()) {
        None
    } else {
        Some(out)
    }
}

/// Whether the closed segments a–b and c–d share a point.
pub fn segments_meet(a: Vector, b: Vector, c: Vector, d: Vector) -> bool {
    let side = |p: Vector, q: Vector, r: Vector| (q - p).cross(r - p);
    let (d1, d2) = (side(c, d, a), side(c, d, b));
    let (d3, d4) = (side(a, b, c), side(a, b, d));
    if ((d1 > 0.0 && d2 < 0.0) || (d1 < 0.0 && d2 > 0.0))
        && ((d3 > 0.0 && d4 < 0.0) || (d3 < 0.0 && d4 > 0.0))
    {
        return true;
    }
    // Touching or collinear overlap: a point of one segment on the other.
    let on = |p: Vector, q: Vector, r: Vector, s: Real| {
        s == 0.0
            && r.x >= p.x.min(q.x)
            && r.x <= p.x.max(q.x)
            && r.y >= p.y.min(q.y)
            && r.y <= p.y.max(q.y)
    };
    on(c, d, a, d1) || on(c, d, b, d2) || on(a, b, c, d3) || on(a, b, d, d4)
}

/// The first pair of edges (k, m) of a closed polygon that meet other than at the corner two
/// neighbouring edges share; `None` for a simple polygon.
pub fn crossing_edges(poly: &[Vector]) -> Option<(usize, usize)> {
    let n = poly.len();
    let edge = |k: usize| (poly[k], poly[(k + 1) % n]);
    for k in 0..n {
        for m in k + 1..n {
            let (a, b) = edge(k);
            let (c, d) = edge(m);
            let neighbours = m == k + 1 || (k == 0 && m == n - 1);
            if neighbours {
                // Neighbours share one corner; they must not fold back onto each other.
                let (shared, p, q) = if m == k + 1 { (b, a, d) } else { (a, b, c) };
                let (u, v) = (p - shared, q - shared);
                if u.cross(v) == 0.0 && u.dot(v) > 0.0 {
                    return Some((k, m));
                }
            } else if segments_meet(a, b, c, d) {
                return Some((k, m));
            }
        }
    }
    None
}

/// Whether a counter-clockwise polygon is convex (no corner turns clockwise); the inward
/// offset of a convex polygon cannot fold.
pub fn convex(poly: &[Vector]) -> bool {
    let n = poly.len();
    (0..n).all(|k| {
        let (a, b, c) = (poly[k], poly[(k + 1) % n], poly[(k + 2) % n]);
        (b - a).cross(c - b) >= 0.0
    })
}

/// Whether `p` lies inside the polygon (even–odd rule).
pub fn inside(poly: &[Vector], p: Vector) -> bool {
    let mut c = false;
    let n = poly.len();
    for k in 0..n {
        let (a, b) = (poly[k], poly[(k + 1) % n]);
        if (a.y > p.y) != (b.y > p.y) && p.x < a.x + (p.y - a.y) / (b.y - a.y) * (b.x - a.x) {
            c = !c;
        }
    }
    c
}

/// The point of the polygon's boundary nearest to `p`, and the index k of its side
/// (from corner k to corner k + 1).
pub fn nearest_on_outline(poly: &[Vector], p: Vector) -> (Vector, usize) {
    let n = poly.len();
    let mut best = (p, 0, Real::MAX);
    for k in 0..n {
        let (a, b) = (poly[k], poly[(k + 1) % n]);
        let t = b - a;
        let s = ((p - a).dot(t) / t.norm2()).clamp(0.0, 1.0);
        let foot = a + s * t;
        let d2 = (p - foot).norm2();
        if d2 < best.2 {
            best = (foot, k, d2);
        }
    }
    (best.0, best.1)
}

/// Distance from `p` to the polygon's boundary.
pub fn distance_to_outline(poly: &[Vector], p: Vector) -> Real {
    (p - nearest_on_outline(poly, p).0).norm()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wedge_geometry_and_tilt() {
        let w = wedge_outline(30.0, 0.5, 10.0);
        // Left side (keel → left chine) rises at β − θ = 20°, right side at β + θ = 40°.
        let left = w[2] - w[0];
        let right = w[1] - w[0];
        assert!(((left.y / -left.x).atan().to_degrees() - 20.0).abs() < 1e-9);
        assert!(((right.y / right.x).atan().to_degrees() - 40.0).abs() < 1e-9);
        let (a, c, j) = polygon_properties(&wedge_outline(30.0, 0.5, 0.0));
        let h = 0.25 * 30f64.to_radians().tan();
        assert!((a - 0.5 * 0.5 * h).abs() < 1e-12);
        assert!((c.y - 2.0 * h / 3.0).abs() < 1e-12 && c.x.abs() < 1e-12);
        assert!(j > 0.0);
    }

    #[test]
    fn offsets_shrink_and_points_are_spaced() {
        let w = wedge_outline(30.0, 0.5, 0.0);
        let pts = lay_outline(&w, 0.005);
        for k in 0..pts.len() {
            let d = (pts[(k + 1) % pts.len()] - pts[k]).norm();
            assert!(d > 0.9 * 0.005 && d < 1.1 * 0.005, "{d}");
        }
        let inner = offset_inward(&w, 0.01).unwrap();
        for q in &inner {
            assert!(inside(&w, *q));
            assert!((distance_to_outline(&w, *q) - 0.01).abs() < 1e-9);
        }
        assert!(offset_inward(&w, 1.0).is_none());
        // A square offset past its inradius would come out point-reflected: refused.
        let sq = [
            Vector::new(0.0, 0.0),
            Vector::new(1.0, 0.0),
            Vector::new(1.0, 1.0),
            Vector::new(0.0, 1.0),
        ];
        assert!(offset_inward(&sq, 0.4).is_some());
        assert!(offset_inward(&sq, 0.6).is_none());
        // On the outline the wall points are lay_outline's; half a spacing inside, each stands
        // for a point of the outline, and the rule integrates a linear pressure exactly: the
        // buoyancy ρ g A and the zero of a uniform pressure.
        let on = wall_elements(&w, &w, 0.0, 0.005);
        assert_eq!(on.iter().map(|e| e.wall).collect::<Vec<_>>(), pts);
        assert!(on.iter().all(|e| e.surface == e.wall));
        let (area, _, _) = polygon_properties(&w);
        for depth in [0.0, 0.0025, 0.004] {
            let inner = offset_inward(&w, depth).unwrap();
            let els = wall_elements(&w, &inner, depth, 0.005);
            let (mut f, mut uniform) = (Vector::ZERO, Vector::ZERO);
            for e in &els {
                assert!((distance_to_outline(&w, e.surface)).abs() < 1e-12);
                assert!((distance_to_outline(&w, e.wall) - depth).abs() < 1e-9);
                let p = 9800.0 * (1.0 - e.surface.y); // water to y = 1 m over the section
                f += (-p * e.ds) * e.normal;
                uniform += e.ds * e.normal;
            }
            assert!(
                (f.y - 9800.0 * area).abs() < 1e-9 * 9800.0 * area,
                "{depth}: {f:?}"
            );
            assert!(f.x.abs() < 1e-9 && uniform.norm() < 1e-12, "{depth}");
        }
    }

    #[test]
    fn crossing_and_folding_outlines_are_found() {
        let v = |p: &[(Real, Real)]| {
            p.iter()
                .map(|&(x, y)| Vector::new(x, y))
                .collect::<Vec<_>>()
        };
        let square = v(&[(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)]);
        assert_eq!(crossing_edges(&square), None);
        // A bow tie: edges 0 and 2 cross.
        let bow = v(&[(0.0, 0.0), (1.0, 1.0), (1.0, 0.0), (0.0, 1.0)]);
        assert_eq!(crossing_edges(&bow), Some((0, 2)));
        // A spike folding back on its edge.
        let fold = v(&[(0.0, 0.0), (2.0, 0.0), (1.0, 0.0), (1.0, 1.0)]);
        assert!(crossing_edges(&fold).is_some());
        // A non-convex but simple outline (a flared section).
        let flare = v(&[(0.0, 0.0), (1.0, 0.5), (2.0, 2.0), (-2.0, 2.0), (-1.0, 0.5)]);
        assert_eq!(crossing_edges(&flare), None);
    }
}
