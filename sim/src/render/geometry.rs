//! What there is to draw: triangle meshes of the robot's visual meshes (or the hand's parts),
//! the fixtures and the objects, with their poses, colours and segmentation ids, read from a [`World`].

use std::hash::{Hash, Hasher};
use std::path::PathBuf;

use nalgebra::{Isometry3, Point3};
use rapier3d::prelude::*;

use super::look::Look;
use super::visual::{object_colour, object_key, object_mesh, DrawMesh};
use crate::assets::SimAssets;
use crate::error::{Result, SimError};
use crate::mesh::{Mesh, SIMPLIFY_ERROR};
use crate::world::World;

/// Segmentation id of the embodiment: the robot (all links) or the hand (all parts).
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
    /// Whether it is drawn into the shadow map. The counter and the wall only receive
    /// shadows (nothing stands under the counter's top or in front of the wall's face to be
    /// shadowed by them), and leaving them out spares the shadow pass most of its pixels.
    pub casts_shadow: bool,
    /// An image painted on it by world position (tiled every [`PLANAR_TILE`] metres along
    /// the face's plane), for scene variations of the counter and wall.
    pub planar_texture: Option<PathBuf>,
}

/// Tile size of planar textures (m).
pub const PLANAR_TILE: f64 = 0.25;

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
                m.append(&shape_mesh(s, &(*pose * *p)));
            }
            return m;
        }
        _ => (Vec::new(), Vec::new()),
    };
    Mesh {
        positions: verts
            .iter()
            .map(|p| pose.transform_point(*p))
            .map(|p| [p.x, p.y, p.z])
            .collect(),
        indices: idx.into_iter().flatten().collect(),
    }
    .oriented_outward()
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
        let part = Mesh {
            positions: model
                .mesh
                .positions
                .chunks_exact(3)
                .map(|p| {
                    let v = origin
                        * Point3::new(
                            p[0] as f64 * scale[0],
                            p[1] as f64 * scale[1],
                            p[2] as f64 * scale[2],
                        );
                    [v.x as f32, v.y as f32, v.z as f32]
                })
                .collect(),
            indices: model.mesh.indices,
        };
        m.append(&part.oriented_outward());
    }
    Ok(m)
}

/// Mesh key of a fixture: its name and a fingerprint of its pose and extent, so that a renderer
/// shared by trials of different scenes never draws one scene's fixture in another's place.
pub fn fixture_key(name: &str, shape: &SharedShape, pose: &Pose) -> String {
    let aabb = shape.compute_local_aabb();
    let mut h = std::collections::hash_map::DefaultHasher::new();
    for v in [
        pose.translation.x,
        pose.translation.y,
        pose.translation.z,
        pose.rotation.x,
        pose.rotation.y,
        pose.rotation.z,
        pose.rotation.w,
        aabb.mins.x,
        aabb.mins.y,
        aabb.mins.z,
        aabb.maxs.x,
        aabb.maxs.y,
        aabb.maxs.z,
    ] {
        v.to_bits().hash(&mut h);
    }
    format!("{name}#{:016x}", h.finish())
}

/// The meshes `world` draws that `have` says are missing, ready to upload: fixtures and robot
/// links simplified below a pixel ([`SIMPLIFY_ERROR`]); the world's objects as they look
/// ([`object_mesh`]: their textured visual mesh, or their convex parts welded, not simplified,
/// since their silhouettes are the ground truth of boxes).
pub fn build_meshes(
    assets: &SimAssets,
    world: &World,
    have: impl Fn(&str) -> bool,
) -> Result<Vec<(String, DrawMesh)>> {
    let mut out: Vec<(String, DrawMesh)> = Vec::new();
    for (name, shape, pose) in world.fixture_shapes() {
        let key = fixture_key(&name, &shape, &pose);
        if !have(&key) {
            let m = shape_mesh(&shape, &pose).simplified(SIMPLIFY_ERROR);
            out.push((key, m.into()));
        }
    }
    for o in world.objects() {
        let Some(model) = assets.objects.get(&o.id) else {
            continue;
        };
        let key = object_key(model);
        if have(&key) || out.iter().any(|(k, _)| *k == key) {
            continue;
        }
        out.push((key, object_mesh(assets, model)?));
    }
    for part in world.hand_parts() {
        if !have(part.key) && !out.iter().any(|(k, _)| k == part.key) {
            let m = shape_mesh(&part.shape, &Pose::IDENTITY);
            out.push((part.key.to_string(), m.into()));
        }
    }
    for (link, visuals) in world.robot_visuals() {
        let key = format!("robot/{link}");
        if have(&key) {
            continue;
        }
        let mut m = Mesh::default();
        for (path, scale, origin) in visuals {
            m.append(&obj_mesh(&path, scale, &origin)?);
        }
        out.push((key, m.simplified(SIMPLIFY_ERROR).into()));
    }
    Ok(out)
}

/// What to draw now, with poses from the world.
pub fn drawables(assets: &SimAssets, world: &World, look: &Look) -> Vec<Drawable> {
    let mut d = Vec::new();
    for (name, shape, pose) in world.fixture_shapes() {
        let key = fixture_key(&name, &shape, &pose);
        let (colour, texture) = if key.starts_with("fixture/sink") {
            ([0.62, 0.80, 0.86], None) // the light-blue toy sink (bridge_sink.png)
        } else if key.starts_with("fixture/stove") {
            ([0.18, 0.18, 0.20], None)
        } else if key.starts_with("fixture/wall") {
            (look.wall_colour, look.wall_texture.clone())
        } else {
            (look.counter_colour, look.counter_texture.clone())
        };
        let casts_shadow = !(name == "fixture/counter" || name.starts_with("fixture/wall"));
        d.push(Drawable {
            key,
            pose: Isometry3::identity(),
            colour: if texture.is_some() { [1.0; 3] } else { colour },
            id: FIXTURE_ID,
            casts_shadow,
            planar_texture: texture,
        });
    }
    for (link, pose) in world.robot_link_poses() {
        d.push(Drawable {
            key: format!("robot/{link}"),
            pose,
            colour: [0.12, 0.12, 0.13],
            id: ROBOT_ID,
            casts_shadow: true,
            planar_texture: None,
        });
    }
    // The hand is the embodiment, like the robot: same segmentation id.
    for part in world.hand_parts() {
        d.push(Drawable {
            key: part.key.to_string(),
            pose: part.pose,
            colour: part.colour,
            id: ROBOT_ID,
            casts_shadow: true,
            planar_texture: None,
        });
    }
    for (k, o) in world.objects().iter().enumerate() {
        let Some(model) = assets.objects.get(&o.id) else {
            continue;
        };
        let pose = world
            .object_pose(&o.name)
            .unwrap_or_else(|_| Isometry3::identity());
        d.push(Drawable {
            key: object_key(model),
            pose,
            colour: object_colour(model),
            id: OBJECT_ID0 + k as u32,
            casts_shadow: true,
            planar_texture: None,
        });
    }
    d
}
