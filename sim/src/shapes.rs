//! Turning catalog shape specs into Rapier collision shapes.
//!
//! Meshes are read with tobj, which keeps the `o` groups of an OBJ apart (rapier's mesh loader
//! merges them, and the sink's 82 parts would become one hull that fills the basin); each group
//! becomes one convex hull, as SAPIEN's `add_multiple_collisions_from_file` does.

use std::f64::consts::TAU;
use std::path::Path;

use rapier3d::prelude::*;

use crate::catalog::{Part, ShapeSpec};
use crate::error::{Result, SimError};
use crate::math::{iso_to_pose, urdf_origin};
use crate::mesh::{Mesh, SIMPLIFY_ERROR};

/// Builds the shape as a list of convex parts in the spec's own frame.
pub fn build_parts(
    spec: &ShapeSpec,
    assets_dir: &Path,
    referenced_by: &Path,
) -> Result<Vec<(Pose, SharedShape)>> {
    let f = |x: f64| x as Real;
    Ok(match spec {
        ShapeSpec::Box { size } => vec![(
            Pose::IDENTITY,
            SharedShape::cuboid(f(size[0] / 2.0), f(size[1] / 2.0), f(size[2] / 2.0)),
        )],
        ShapeSpec::Cylinder { radius, height } => vec![(
            // Rapier cylinders are y-up; ours stand on z.
            Pose::rotation(Vector::X * std::f32::consts::FRAC_PI_2),
            SharedShape::cylinder(f(height / 2.0), f(*radius)),
        )],
        ShapeSpec::Sphere { radius } => vec![(Pose::IDENTITY, SharedShape::ball(f(*radius)))],
        ShapeSpec::Capsule { radius, length } => vec![(
            Pose::IDENTITY,
            SharedShape::capsule_x(f((length / 2.0 - radius).max(1e-4)), f(*radius)),
        )],
        ShapeSpec::Ellipsoid { radii } => {
            let mut pts = Vec::new();
            let (nu, nv) = (32, 16);
            for i in 0..nu {
                for j in 0..=nv {
                    let u = TAU * i as f64 / nu as f64;
                    let v = std::f64::consts::PI * j as f64 / nv as f64;
                    pts.push(Vector::new(
                        f(radii[0] * v.sin() * u.cos()),
                        f(radii[1] * v.sin() * u.sin()),
                        f(radii[2] * v.cos()),
                    ));
                }
            }
            vec![(Pose::IDENTITY, hull(&pts, referenced_by)?)]
        }
        ShapeSpec::Mesh { path, scale } => {
            load_obj_hulls(&assets_dir.join(path), *scale, referenced_by)?
        }
        ShapeSpec::Ring {
            outer_radius,
            inner_radius,
            height,
            segments,
        } => ring_segments(
            *outer_radius,
            *inner_radius,
            0.0,
            *height,
            *segments,
            referenced_by,
        )?,
        ShapeSpec::Container {
            radius,
            height,
            wall,
            segments,
        } => {
            let mut parts = ring_segments(
                *radius,
                radius - wall,
                0.0,
                *height,
                *segments,
                referenced_by,
            )?;
            parts.push((
                Pose::from_translation(Vector::new(0.0, 0.0, f(wall / 2.0))),
                SharedShape::cylinder(f(wall / 2.0), f(radius - wall)),
            ));
            // The floor is a y-up cylinder: stand it on z.
            let last = parts.len() - 1;
            parts[last].0 = Pose::from_parts(
                Vector::new(0.0, 0.0, f(wall / 2.0)),
                Rotation::from_axis_angle(Vector::X, std::f32::consts::FRAC_PI_2),
            );
            parts
        }
        ShapeSpec::Compound { parts } => {
            let mut out = Vec::new();
            for Part { shape, offset, rpy } in parts {
                let place = iso_to_pose(&urdf_origin(*offset, *rpy));
                for (p, s) in build_parts(shape, assets_dir, referenced_by)? {
                    out.push((place * p, s));
                }
            }
            out
        }
    })
}

/// Bounding box of parts: (mins, maxs).
pub fn parts_aabb(parts: &[(Pose, SharedShape)]) -> (Vector, Vector) {
    let mut lo = Vector::splat(f32::MAX);
    let mut hi = Vector::splat(f32::MIN);
    for (p, s) in parts {
        let a = s.compute_aabb(p);
        lo = lo.min(a.mins);
        hi = hi.max(a.maxs);
    }
    (lo, hi)
}

/// Shifts parts so that the frame origin is at the centre of the bottom of their bounding box.
/// Returns the shift that was applied (add it to a point in the spec's frame).
pub fn normalise_bottom_centre(parts: &mut [(Pose, SharedShape)]) -> Vector {
    let (lo, hi) = parts_aabb(parts);
    let shift = -Vector::new((lo.x + hi.x) / 2.0, (lo.y + hi.y) / 2.0, lo.z);
    for (p, _) in parts.iter_mut() {
        p.translation += shift;
    }
    shift
}

fn ring_segments(
    outer: f64,
    inner: f64,
    z0: f64,
    height: f64,
    segments: usize,
    referenced_by: &Path,
) -> Result<Vec<(Pose, SharedShape)>> {
    let n = segments.max(6);
    let mut out = Vec::with_capacity(n);
    for i in 0..n {
        let a0 = TAU * i as f64 / n as f64;
        let a1 = TAU * (i + 1) as f64 / n as f64;
        let mut pts = Vec::new();
        for a in [a0, a1] {
            for r in [inner, outer] {
                for z in [z0, z0 + height] {
                    pts.push(Vector::new(
                        (r * a.cos()) as Real,
                        (r * a.sin()) as Real,
                        z as Real,
                    ));
                }
            }
        }
        out.push((Pose::IDENTITY, hull(&pts, referenced_by)?));
    }
    Ok(out)
}

fn hull(pts: &[Vector], referenced_by: &Path) -> Result<SharedShape> {
    SharedShape::convex_hull(pts).ok_or_else(|| SimError::Catalog {
        path: referenced_by.to_path_buf(),
        message: "a shape is degenerate (its convex hull is empty)".into(),
    })
}

/// Hulls with more corners than this are simplified for collision.
pub const HULL_CORNERS: usize = 24;

/// A convex hull with at most the corners it needs: the hull of the corners that survive
/// simplifying its surface within about [`SIMPLIFY_ERROR`] (a subset of the original corners,
/// so the new hull lies inside the old one, about the error away at most). Contact queries and
/// bounding boxes scan every corner, so a 300-corner sink part or a 480-corner potato costs
/// several times a 40-corner one. Other shapes, and hulls of up to [`HULL_CORNERS`] corners,
/// are returned as they are.
pub fn simplified_hull(shape: SharedShape) -> SharedShape {
    let Some(poly) = shape.as_convex_polyhedron() else {
        return shape;
    };
    if poly.points().len() <= HULL_CORNERS {
        return shape;
    }
    let (verts, idx) = poly.to_trimesh();
    let mesh = Mesh {
        positions: verts.iter().map(|p| [p.x, p.y, p.z]).collect(),
        indices: idx.into_iter().flatten().collect(),
    }
    .simplified(SIMPLIFY_ERROR);
    let corners: Vec<Vector> = mesh
        .positions
        .iter()
        .map(|p| Vector::new(p[0], p[1], p[2]))
        .collect();
    match SharedShape::convex_hull(&corners) {
        Some(h) if corners.len() >= 4 => h,
        _ => shape,
    }
}

/// One convex hull per OBJ model (`o` group).
pub fn load_obj_hulls(
    path: &Path,
    scale: f64,
    referenced_by: &Path,
) -> Result<Vec<(Pose, SharedShape)>> {
    let mesh_err = |message: String| SimError::Mesh {
        mesh: path.to_path_buf(),
        referenced_by: referenced_by.to_path_buf(),
        message,
    };
    let opts = tobj::LoadOptions {
        single_index: false,
        triangulate: true,
        ignore_points: true,
        ignore_lines: true,
    };
    // Materials are irrelevant for collision; tobj tries to open them, so ignore their errors.
    let (models, _materials) = tobj::load_obj(path, &opts).map_err(|e| mesh_err(e.to_string()))?;
    let mut out = Vec::new();
    for m in &models {
        let pts: Vec<Vector> = m
            .mesh
            .positions
            .chunks_exact(3)
            .map(|c| Vector::new(c[0], c[1], c[2]) * scale as Real)
            .collect();
        if pts.len() < 4 {
            continue;
        }
        if let Some(h) = SharedShape::convex_hull(&pts) {
            out.push((Pose::IDENTITY, h));
        }
    }
    if out.is_empty() {
        return Err(mesh_err(
            "no usable geometry (no group with a 3-D convex hull)".into(),
        ));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The hull of a 3 cm ball sampled at `n` x `n` latitudes and longitudes.
    fn ball(n: usize) -> SharedShape {
        let mut pts = Vec::new();
        for i in 0..=n {
            let lat = std::f32::consts::PI * (i as f32 / n as f32 - 0.5);
            for j in 0..n {
                let lon = std::f32::consts::TAU * j as f32 / n as f32;
                pts.push(
                    Vector::new(lat.cos() * lon.cos(), lat.cos() * lon.sin(), lat.sin()) * 0.015,
                );
            }
        }
        SharedShape::convex_hull(&pts).unwrap()
    }

    fn corners(s: &SharedShape) -> usize {
        s.as_convex_polyhedron().map_or(0, |p| p.points().len())
    }

    #[test]
    fn a_finely_sampled_hull_keeps_its_shape_with_fewer_corners() {
        let fine = ball(40);
        let simple = simplified_hull(fine.clone());
        assert!(corners(&fine) > 1000, "{}", corners(&fine));
        assert!(
            corners(&simple) < corners(&fine) / 4,
            "{} of {} corners",
            corners(&simple),
            corners(&fine)
        );
        // The new hull is inside the old one and reaches to within the error of it in every
        // direction.
        let (a, b) = (
            fine.as_convex_polyhedron().unwrap(),
            simple.as_convex_polyhedron().unwrap(),
        );
        for k in 0..200 {
            let t = k as f32 * 0.731;
            let dir = Vector::new(
                t.cos() * (1.3 * t).sin(),
                t.sin() * (1.3 * t).sin(),
                (1.3 * t).cos(),
            );
            let reach = |p: &rapier3d::parry::shape::ConvexPolyhedron| {
                p.points()
                    .iter()
                    .map(|q| q.dot(dir))
                    .fold(f32::MIN, f32::max)
            };
            let (ra, rb) = (reach(a), reach(b));
            assert!(rb <= ra + 1e-6, "outside the original in {dir:?}");
            // meshoptimizer bounds a quadric estimate of the error, not the distance itself.
            assert!(
                ra - rb < 1.5 * SIMPLIFY_ERROR,
                "{} mm short in {dir:?}",
                (ra - rb) * 1e3
            );
        }
    }

    #[test]
    fn small_hulls_and_primitives_are_left_alone() {
        let cube = SharedShape::cuboid(0.01, 0.01, 0.01);
        assert!(simplified_hull(cube).as_cuboid().is_some());
        let coarse = ball(4);
        assert!(corners(&coarse) <= HULL_CORNERS);
        assert_eq!(corners(&simplified_hull(coarse.clone())), corners(&coarse));
    }
}
