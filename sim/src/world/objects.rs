//! The scene's toys: inserted as dynamic bodies of the catalog's convex parts, at the mass,
//! friction and damping the catalog gives them, and asked for their poses, boxes, speeds and
//! contacts (scoring's inputs).

use nalgebra::{Isometry3, Translation3, Vector3};
use rapier3d::prelude::*;

use super::{ObjectInstance, World};
use crate::assets::SimAssets;
use crate::error::{Result, SimError};
use crate::math::{euler_to_rotation, iso_to_pose, pose_to_iso};
use crate::robot::physics::{ROBOT_GROUP, SCENE_GROUP};
use crate::scene::SceneSpec;

/// Inserts the scene's objects, each named once and posed by finite numbers.
pub(super) fn insert(
    assets: &SimAssets,
    scene: &SceneSpec,
    physics: &mut PhysicsWorld,
) -> Result<Vec<ObjectInstance>> {
    let mut objects = Vec::new();
    for placed in &scene.objects {
        let name = if placed.name.is_empty() {
            placed.id.clone()
        } else {
            placed.name.clone()
        };
        if objects.iter().any(|o: &ObjectInstance| o.name == name) {
            return Err(SimError::Scene(format!("two objects are named `{name}`")));
        }
        if placed
            .position
            .iter()
            .chain(&placed.rpy)
            .any(|v| !v.is_finite())
        {
            return Err(SimError::Scene(format!(
                "object `{name}` has a non-finite pose"
            )));
        }
        let model = assets.object(&placed.id)?;
        let pose = Isometry3::from_parts(
            Translation3::new(placed.position[0], placed.position[1], placed.position[2]),
            euler_to_rotation(placed.rpy[0], placed.rpy[1], placed.rpy[2]),
        );
        let body = physics.bodies.insert(
            RigidBodyBuilder::dynamic()
                .pose(iso_to_pose(&pose))
                // Stands in for rolling resistance, which Rapier does not model: without it
                // round toys (corn, bottles on their side) roll off surfaces forever.
                .angular_damping(model.entry.angular_damping as Real)
                .build(),
        );
        let volume: Real = model
            .parts
            .iter()
            .map(|(_, s)| s.mass_properties(1.0).mass())
            .sum();
        let density = model.entry.mass as Real / volume.max(1e-9);
        let colliders = model
            .parts
            .iter()
            .map(|(p, s)| {
                let c = ColliderBuilder::new(s.clone())
                    .position(*p)
                    .density(density)
                    .friction(model.entry.friction as Real)
                    .restitution(0.0)
                    .collision_groups(InteractionGroups::new(
                        SCENE_GROUP,
                        ROBOT_GROUP | SCENE_GROUP,
                        InteractionTestMode::And,
                    ))
                    .build();
                physics
                    .colliders
                    .insert_with_parent(c, body, &mut physics.bodies)
            })
            .collect();
        objects.push(ObjectInstance {
            name,
            id: placed.id.clone(),
            body,
            colliders,
        });
    }
    Ok(objects)
}

impl World {
    /// The object instances.
    pub fn objects(&self) -> &[ObjectInstance] {
        &self.objects
    }

    fn object(&self, name: &str) -> Result<&ObjectInstance> {
        self.objects
            .iter()
            .find(|o| o.name == name)
            .ok_or_else(|| SimError::UnknownObject {
                id: name.to_string(),
                hint: format!(
                    " (objects in this scene: {})",
                    self.objects
                        .iter()
                        .map(|o| o.name.as_str())
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            })
    }

    /// World pose of an object's frame (bottom centre).
    pub fn object_pose(&self, name: &str) -> Result<Isometry3<f64>> {
        let o = self.object(name)?;
        Ok(pose_to_iso(self.physics.bodies[o.body].position()))
    }

    /// World-frame bounding box of an object's colliders: (mins, maxs).
    pub fn object_aabb(&self, name: &str) -> Result<(Vector3<f64>, Vector3<f64>)> {
        let o = self.object(name)?;
        let body = *self.physics.bodies[o.body].position();
        let mut lo = Vector3::repeat(f64::MAX);
        let mut hi = Vector3::repeat(f64::MIN);
        for c in &o.colliders {
            let col = &self.physics.colliders[*c];
            let pose = body * col.position_wrt_parent().copied().unwrap_or(Pose::IDENTITY);
            let a = col.shape().compute_aabb(&pose);
            let (mn, mx) = (a.mins, a.maxs);
            lo = lo.inf(&Vector3::new(mn.x as f64, mn.y as f64, mn.z as f64));
            hi = hi.sup(&Vector3::new(mx.x as f64, mx.y as f64, mx.z as f64));
        }
        Ok((lo, hi))
    }

    /// Linear speed of an object (m/s).
    pub fn object_speed(&self, name: &str) -> Result<f64> {
        let o = self.object(name)?;
        Ok(self.physics.bodies[o.body].linvel().length() as f64)
    }

    /// Whether the left and right finger pads touch the object.
    pub fn finger_contacts(&self, name: &str) -> Result<[bool; 2]> {
        let o = self.object(name)?;
        let np = &self.physics.narrow_phase;
        let touch = |pad: ColliderHandle| {
            o.colliders.iter().any(|c| {
                np.contact_pair(pad, *c)
                    .is_some_and(|p| p.has_any_active_contact())
            })
        };
        let [a, b] = self.pads();
        Ok([touch(a), touch(b)])
    }

    /// Whether two objects touch.
    pub fn objects_touch(&self, a: &str, b: &str) -> Result<bool> {
        let (a, b) = (self.object(a)?, self.object(b)?);
        let np = &self.physics.narrow_phase;
        Ok(a.colliders.iter().any(|ca| {
            b.colliders.iter().any(|cb| {
                np.contact_pair(*ca, *cb)
                    .is_some_and(|p| p.has_any_active_contact())
            })
        }))
    }
}
