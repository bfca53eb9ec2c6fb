//! How a catalog object looks: its visual mesh (when the catalog names one) placed in the
//! object's frame, with its texture, or else its collision parts in its colour.
//!
//! Where it sits in the data flow: `geometry` asks here for each object a renderer has not
//! drawn yet, and for the key and colour to draw it with each frame.

use std::path::PathBuf;

use nalgebra::Vector3;
use rapier3d::prelude::Pose;

use super::collada::load_dae;
use super::geometry::shape_mesh;
use crate::assets::{ObjectModel, SimAssets};
use crate::catalog::ShapeSpec;
use crate::error::{Result, SimError};
use crate::math::pose_to_iso;
use crate::mesh::Mesh;

/// A mesh ready to upload: triangles, a texture coordinate per vertex (empty when
/// untextured), and the texture image.
#[derive(Clone, Debug, Default)]
pub struct DrawMesh {
    /// The triangles.
    pub mesh: Mesh,
    /// Texture coordinates, one per position, or none.
    pub uvs: Vec<[f32; 2]>,
    /// The texture, if any.
    pub texture: Option<PathBuf>,
}

impl From<Mesh> for DrawMesh {
    fn from(mesh: Mesh) -> Self {
        Self {
            mesh,
            ..Default::default()
        }
    }
}

/// Mesh key of an object's look.
pub fn object_key(model: &ObjectModel) -> String {
    if model.entry.look.mesh.is_some() {
        format!("visual/{}", model.entry.id)
    } else {
        format!("object/{}", model.entry.id)
    }
}

/// The colour an object is drawn in: white under a texture (the texture is the colour), else
/// the catalog's.
pub fn object_colour(model: &ObjectModel) -> [f64; 3] {
    let look = &model.entry.look;
    if look.mesh.is_some() && look.texture.is_some() {
        [1.0; 3]
    } else {
        look.colour
    }
}

/// The object's mesh in its normalised frame (origin at the bottom centre, resting tilt
/// applied). A visual mesh drawn from a collision mesh's file frame gets the same placement
/// as that collision mesh; one beside a primitive shape (a box, a disc) is placed by its own
/// bounding box, bottom centre at the origin, as the primitive is.
pub fn object_mesh(assets: &SimAssets, model: &ObjectModel) -> Result<DrawMesh> {
    let look = &model.entry.look;
    let Some(rel) = &look.mesh else {
        let mut m = Mesh::default();
        for (p, s) in &model.parts {
            m.append(&shape_mesh(s, p));
        }
        return Ok(m.welded().into());
    };
    let dae = load_dae(&assets.dir.join(rel)).map_err(|e| SimError::Mesh {
        mesh: e.path,
        referenced_by: assets.catalog.path.clone(),
        message: e.message,
    })?;
    // Spec frame to object frame: the resting tilt, then the shift to the bottom centre.
    let placed = pose_to_iso(&Pose::from_parts(model.frame_shift, model.rest));
    let (scale, from_file) = match &model.entry.shape {
        ShapeSpec::Mesh { scale, .. } => (*scale, true),
        _ => (1.0, false),
    };
    let turned: Vec<Vector3<f64>> = dae
        .positions
        .iter()
        .map(|p| placed.rotation * (Vector3::new(p[0] as f64, p[1] as f64, p[2] as f64) * scale))
        .collect();
    let shift = if from_file {
        placed.translation.vector
    } else {
        let mut lo = Vector3::repeat(f64::INFINITY);
        let mut hi = Vector3::repeat(f64::NEG_INFINITY);
        for p in &turned {
            lo = lo.inf(p);
            hi = hi.sup(p);
        }
        -Vector3::new((lo.x + hi.x) / 2.0, (lo.y + hi.y) / 2.0, lo.z)
    };
    let mesh = Mesh {
        positions: turned
            .iter()
            .map(|p| p + shift)
            .map(|p| [p.x as f32, p.y as f32, p.z as f32])
            .collect(),
        indices: dae.indices,
    };
    Ok(DrawMesh {
        // Turning triangles outward swaps indices: each corner keeps its coordinates.
        mesh: mesh.oriented_outward(),
        uvs: dae.uvs,
        texture: look.texture.as_ref().map(|t| assets.dir.join(t)),
    })
}
