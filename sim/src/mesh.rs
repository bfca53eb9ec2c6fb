//! Indexed triangle meshes, and the two steps that make them cheap: welding shared corners and
//! simplifying within a fixed geometric error.
//!
//! Where it sits in the data flow: the renderer's `geometry` builds a [`Mesh`] per robot link,
//! fixture and catalog object, welds and simplifies it once, and uploads it (vertices carry
//! positions only: the shader shades each triangle flat from the screen-space derivatives of
//! its world position, so corners need not be duplicated per face). [`crate::shapes`]
//! simplifies convex hulls for collision the same way before the physics sees them.

use std::collections::HashMap;

/// Geometric error allowed when simplifying meshes (m), for drawing and for collision hulls:
/// under half a pixel of the 640x480 sink camera at the arm's distance (one pixel spans about
/// 0.8 mm at 0.5 m).
pub const SIMPLIFY_ERROR: f32 = 0.0003;

/// An indexed triangle mesh.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Mesh {
    /// Vertex positions (m, in the mesh frame).
    pub positions: Vec<[f32; 3]>,
    /// Three indices into `positions` per triangle.
    pub indices: Vec<u32>,
}

impl Mesh {
    /// A mesh of separate triangles (nothing shared).
    pub fn from_triangles(triangles: impl IntoIterator<Item = [[f32; 3]; 3]>) -> Self {
        let mut m = Mesh::default();
        for t in triangles {
            for p in t {
                m.indices.push(m.positions.len() as u32);
                m.positions.push(p);
            }
        }
        m
    }

    /// Number of triangles.
    pub fn triangle_count(&self) -> usize {
        self.indices.len() / 3
    }

    /// Whether there is nothing to draw.
    pub fn is_empty(&self) -> bool {
        self.indices.is_empty()
    }

    /// Centre of the bounding box (the origin when empty).
    pub fn centre(&self) -> nalgebra::Point3<f64> {
        let mut lo = [f32::INFINITY; 3];
        let mut hi = [f32::NEG_INFINITY; 3];
        for p in &self.positions {
            for k in 0..3 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        if self.positions.is_empty() {
            return nalgebra::Point3::origin();
        }
        nalgebra::Point3::new(
            (lo[0] + hi[0]) as f64 / 2.0,
            (lo[1] + hi[1]) as f64 / 2.0,
            (lo[2] + hi[2]) as f64 / 2.0,
        )
    }

    /// Appends `other`'s triangles.
    pub fn append(&mut self, other: &Mesh) {
        let base = self.positions.len() as u32;
        self.positions.extend_from_slice(&other.positions);
        self.indices.extend(other.indices.iter().map(|i| i + base));
    }

    /// Six times the signed volume enclosed (positive when the triangles wind counter-clockwise
    /// seen from outside, the front faces the renderer keeps when it culls back faces).
    pub fn signed_volume6(&self) -> f64 {
        self.triangles()
            .map(|[a, b, c]| {
                let [a, b, c] =
                    [a, b, c].map(|p| nalgebra::Vector3::new(p[0], p[1], p[2]).cast::<f64>());
                a.dot(&b.cross(&c))
            })
            .sum()
    }

    /// This mesh wound so that it encloses positive volume: back-face culling then hides only
    /// faces turned away from the camera, whatever winding the source file used.
    pub fn oriented_outward(mut self) -> Mesh {
        if self.signed_volume6() < 0.0 {
            for t in self.indices.chunks_exact_mut(3) {
                t.swap(1, 2);
            }
        }
        self
    }

    /// The triangles as corner positions.
    pub fn triangles(&self) -> impl Iterator<Item = [[f32; 3]; 3]> + '_ {
        self.indices
            .chunks_exact(3)
            .map(|t| [t[0], t[1], t[2]].map(|i| self.positions[i as usize]))
    }

    /// The same triangles with vertices at the same position merged (and unused ones
    /// dropped), in first-use order.
    pub fn welded(&self) -> Mesh {
        let mut at: HashMap<[u32; 3], u32> = HashMap::new();
        let mut out = Mesh::default();
        for &i in &self.indices {
            let p = self.positions[i as usize];
            let key = p.map(|c| (c + 0.0).to_bits()); // +0.0 folds -0.0 into 0.0
            let next = out.positions.len() as u32;
            let j = *at.entry(key).or_insert_with(|| {
                out.positions.push(p);
                next
            });
            out.indices.push(j);
        }
        out
    }

    /// Fewer triangles, keeping the surface within `max_error` metres of this one (meshoptimizer's
    /// edge-collapse simplifier, which keeps the mesh's borders and topology). Vertices no
    /// triangle uses are dropped.
    pub fn simplified(&self, max_error: f32) -> Mesh {
        let welded = self.welded();
        if welded.is_empty() {
            return welded;
        }
        let bytes: &[u8] = bytemuck::cast_slice(&welded.positions);
        let Ok(adapter) = meshopt::VertexDataAdapter::new(bytes, 12, 0) else {
            return welded;
        };
        let indices = meshopt::simplify(
            &welded.indices,
            &adapter,
            0,
            max_error,
            meshopt::SimplifyOptions::ErrorAbsolute,
            None,
        );
        Mesh {
            positions: welded.positions,
            indices,
        }
        .welded()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A flat square of `n` x `n` cells, two triangles each.
    fn grid(n: u32) -> Mesh {
        let mut tris = Vec::new();
        for i in 0..n {
            for j in 0..n {
                let (x0, y0) = (i as f32 / n as f32, j as f32 / n as f32);
                let (x1, y1) = (x0 + 1.0 / n as f32, y0 + 1.0 / n as f32);
                tris.push([[x0, y0, 0.0], [x1, y0, 0.0], [x1, y1, 0.0]]);
                tris.push([[x0, y0, 0.0], [x1, y1, 0.0], [x0, y1, 0.0]]);
            }
        }
        Mesh::from_triangles(tris)
    }

    /// A unit cube, wound outward (as parry's `to_trimesh` does).
    fn cube() -> Mesh {
        let (v, i) =
            rapier3d::parry::shape::Cuboid::new(rapier3d::math::Vector::new(0.5, 0.5, 0.5))
                .to_trimesh();
        Mesh {
            positions: v.iter().map(|p| [p.x, p.y, p.z]).collect(),
            indices: i.into_iter().flatten().collect(),
        }
    }

    #[test]
    fn inside_out_meshes_are_turned_outward_and_outward_ones_kept() {
        let c = cube();
        assert!(
            (c.signed_volume6() - 6.0).abs() < 1e-9,
            "{}",
            c.signed_volume6()
        );
        assert_eq!(c.clone().oriented_outward(), c);
        let mut inverted = c.clone();
        for t in inverted.indices.chunks_exact_mut(3) {
            t.swap(0, 1);
        }
        assert!(inverted.signed_volume6() < 0.0);
        assert!((inverted.oriented_outward().signed_volume6() - 6.0).abs() < 1e-9);
    }

    #[test]
    fn welding_shares_corners_and_keeps_triangles() {
        let g = grid(4);
        assert_eq!(g.positions.len(), 96);
        let w = g.welded();
        assert_eq!(w.positions.len(), 25);
        assert_eq!(w.triangle_count(), 32);
        let before: Vec<_> = g.triangles().collect();
        let after: Vec<_> = w.triangles().collect();
        assert_eq!(before, after);
    }

    #[test]
    fn a_flat_grid_simplifies_to_few_triangles_over_the_same_square() {
        let s = grid(8).simplified(1e-4);
        assert!(s.triangle_count() < 20, "{} triangles", s.triangle_count());
        assert!(s.triangle_count() >= 2);
        let area: f32 = s
            .triangles()
            .map(|[a, b, c]| {
                let (u, v) = ([b[0] - a[0], b[1] - a[1]], [c[0] - a[0], c[1] - a[1]]);
                (u[0] * v[1] - u[1] * v[0]).abs() / 2.0
            })
            .sum();
        assert!((area - 1.0).abs() < 1e-5, "area {area}");
    }

    #[test]
    fn a_curved_surface_is_not_flattened_beyond_the_error() {
        // A bent strip: the fold at x = 0.5 rises 1 cm; a 1 mm budget must keep it.
        let mut m = grid(8);
        for p in &mut m.positions {
            p[2] = 0.02 * (0.5 - (p[0] - 0.5).abs());
        }
        let s = m.simplified(0.001);
        let peak = s.positions.iter().map(|p| p[2]).fold(0.0f32, f32::max);
        assert!((peak - 0.01).abs() < 1e-6, "peak {peak}");
    }
}
