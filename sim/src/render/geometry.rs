//! What there is to draw: triangle meshes of the robot's visual meshes, the fixtures and the
//! objects, with their poses, colours and segmentation ids, read from a [`World`].

use std::collections::BTreeMap;
use std::path::PathBuf;

use nalgebra::{Isometry3, Point3, Vector3};
use rapier3d::prelude::*;

use crate::assets::SimAssets;
use crate::error::{Result, SimError};
use crate::world::World;

/// A triangle mesh: flat-shaded triangles as (positions, per-triangle normal).
#[derive(Clone, Debug, Default)]
pub struct Mesh {
    /// Triangles, three positions each.
    pub triangles: Vec<[[f32; 3]; 3]>,
}

/// Segmentation id of the robot (all links).
pub const ROBOT_ID: u32 = 1;
/// Segmentation id of the fixtures (counter, sink, stove, wall).
pub const FIXTURE_ID: u32 = 2;
/// First object id; object k of the world gets `OBJECT_ID0 + k`.
pub const OBJECT_ID0: u32 = 10;

/// One thing to draw.
#[derive(Clone, Debug)]
pub struct Drawable {
    /// Mesh cache key (meshes are built once per key).
    pub key: String,
    /// World pose of the mesh frame.
    pub pose: Isometry3<f64>,
    /// Colour, sRGB 0..1.
    pub colour: [f64; 3],
    /// Segmentation id.
    pub id: u32,
}

/// Builds a mesh from a convex or primitive collision shape.
pub fn shape_mesh(shape: &SharedShape, pose: &Pose) -> Mesh {
    let (verts, idx): (Vec<Vector>, Vec<[u32; 3]>) = match shape.as_typed_shape() {
        TypedShape::Cuboid(c) => c.to_trimesh(),
        TypedShape::Ball(b) => b.to_trimesh(16, 12),
        TypedShape::Cylinder(c) => c.to_trimesh(24),
        TypedShape::Capsule(c) => c.to_trimesh(16, 8),
        TypedShape::ConvexPolyhedron(p) => p.to_trimesh(),
        TypedShape::Compound(c) => {
            let mut m = Mesh::default();
            for (p, s) in c.shapes() {
                m.triangles.extend(shape_mesh(s, &(*pose * *p)).triangles);
            }
            return m;
        }
        _ => (Vec::new(), Vec::new()),
    };
    let v: Vec<Vector> = verts.iter().map(|p| pose.transform_point(*p)).collect();
    Mesh {
        triangles: idx
            .iter()
            .map(|t| t.map(|i| v[i as usize]).map(|p| [p.x, p.y, p.z]))
            .collect(),
    }
}

/// Loads a Wavefront OBJ visual mesh, scaled and placed at `origin` in its link frame.
pub fn obj_mesh(path: &PathBuf, scale: [f64; 3], origin: &Isometry3<f64>) -> Result<Mesh> {
    let opts = tobj::LoadOptions {
        single_index: true,
        triangulate: true,
        ignore_points: true,
        ignore_lines: true,
    };
    let (models, _) = tobj::load_obj(path, &opts).map_err(|e| SimError::Mesh {
        mesh: path.clone(),
        referenced_by: path.clone(),
        message: e.to_string(),
    })?;
    let mut m = Mesh::default();
    for model in models {
        let p = &model.mesh.positions;
        let at = |i: u32| {
            let i = i as usize * 3;
            let v = origin
                * Point3::new(
                    p[i] as f64 * scale[0],
                    p[i + 1] as f64 * scale[1],
                    p[i + 2] as f64 * scale[2],
                );
            [v.x as f32, v.y as f32, v.z as f32]
        };
        for t in model.mesh.indices.chunks_exact(3) {
            m.triangles.push([at(t[0]), at(t[1]), at(t[2])]);
        }
    }
    Ok(m)
}

/// Per-triangle normal.
pub fn normal(t: &[[f32; 3]; 3]) -> [f32; 3] {
    let a = Vector3::new(t[0][0], t[0][1], t[0][2]);
    let b = Vector3::new(t[1][0], t[1][1], t[1][2]);
    let c = Vector3::new(t[2][0], t[2][1], t[2][2]);
    let n = (b - a).cross(&(c - a));
    let n = if n.norm() > 0.0 {
        n.normalize()
    } else {
        Vector3::z()
    };
    [n.x, n.y, n.z]
}

/// Static meshes of a world, built once per renderer: fixtures, every catalog object, and the
/// robot's visual meshes per link.
pub fn build_meshes(assets: &SimAssets, world: &World) -> Result<BTreeMap<String, Mesh>> {
    let mut out = BTreeMap::new();
    for (key, shape, pose) in world.fixture_shapes() {
        out.insert(key, shape_mesh(&shape, &pose));
    }
    for (id, model) in &assets.objects {
        let mut m = Mesh::default();
        for (p, s) in &model.parts {
            m.triangles.extend(shape_mesh(s, p).triangles);
        }
        out.insert(format!("object/{id}"), m);
    }
    for (link, visuals) in world.robot_visuals() {
        let mut m = Mesh::default();
        for (path, scale, origin) in visuals {
            m.triangles
                .extend(obj_mesh(&path, scale, &origin)?.triangles);
        }
        out.insert(format!("robot/{link}"), m);
    }
    Ok(out)
}

/// What to draw now, with poses from the world.
pub fn drawables(
    assets: &SimAssets,
    world: &World,
    counter: [f64; 3],
    wall: [f64; 3],
) -> Vec<Drawable> {
    let mut d = Vec::new();
    for (key, _, _) in world.fixture_shapes() {
        let colour = if key.starts_with("fixture/sink") {
            [0.62, 0.80, 0.86] // the light-blue toy sink (bridge_sink.png)
        } else if key.starts_with("fixture/stove") {
            [0.18, 0.18, 0.20]
        } else if key.starts_with("fixture/wall") {
            wall
        } else {
            counter
        };
        d.push(Drawable {
            key,
            pose: Isometry3::identity(),
            colour,
            id: FIXTURE_ID,
        });
    }
    for (link, pose) in world.robot_link_poses() {
        d.push(Drawable {
            key: format!("robot/{link}"),
            pose,
            colour: [0.12, 0.12, 0.13],
            id: ROBOT_ID,
        });
    }
    for (k, o) in world.objects().iter().enumerate() {
        let colour = assets
            .objects
            .get(&o.id)
            .map(|m| m.entry.look.colour)
            .unwrap_or([0.5; 3]);
        let pose = world
            .object_pose(&o.name)
            .unwrap_or_else(|_| Isometry3::identity());
        d.push(Drawable {
            key: format!("object/{}", o.id),
            pose,
            colour,
            id: OBJECT_ID0 + k as u32,
        });
    }
    d
}
