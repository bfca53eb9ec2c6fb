//! From the simulator to the policy: builds the plain [`Observation`] a policy sees from a
//! [`World`] and, when rendered, a [`Frame`] with its ground truth. The only place that knows
//! both the simulator's and the policies' types.

use anyhow::Result;
use sinkbench_policies::observation::{ObjectState, TruthBox};
use sinkbench_policies::{CameraImage, FrameTruth, Observation, Privileged, Proprio};
use sinkbench_sim::render::{Annotations, Camera, Frame, OBJECT_ID0};
use sinkbench_sim::{SimAssets, World};
use sinkbench_tasks::spec::ExtraCamera;

/// The robot's own state.
pub fn proprio(world: &World) -> Proprio {
    Proprio {
        ee_pose: world.ee_pose(),
        gripper: (world.gripper_gap() / world.gripper_geometry().open_gap()).clamp(0.0, 1.0),
    }
}

/// The true state of every object, world frame.
pub fn privileged(world: &World) -> Result<Privileged> {
    let mut objects = Vec::new();
    for o in world.objects() {
        let (lo, hi) = world.object_aabb(&o.name)?;
        objects.push(ObjectState {
            name: o.name.clone(),
            pose: world.object_pose(&o.name)?,
            aabb_lo: lo,
            aabb_hi: hi,
            grasped: world.finger_contacts(&o.name)? == [true, true],
        });
    }
    Ok(Privileged {
        base_pose: *world.base_pose(),
        objects,
        truth: None,
    })
}

/// What a person calls a catalog object: its catalog name without the article.
pub fn label(assets: &SimAssets, id: &str) -> String {
    assets
        .catalog
        .get(id)
        .map(|e| e.name.trim_start_matches("the ").to_string())
        .unwrap_or_else(|_| id.replace('_', " "))
}

/// The renderer's truth in ECoT's 256x256 frame.
pub fn frame_truth(
    assets: &SimAssets,
    world: &World,
    frame: &Frame,
    camera: &Camera,
) -> FrameTruth {
    let ids: Vec<(u32, String)> = world
        .objects()
        .iter()
        .enumerate()
        .map(|(k, o)| (OBJECT_ID0 + k as u32, o.name.clone()))
        .collect();
    let a = Annotations::compute(frame, camera, &world.ee_world_position().into(), &ids, 256);
    FrameTruth {
        gripper: a.gripper,
        objects: a
            .objects
            .into_iter()
            .map(|b| {
                let id = world
                    .objects()
                    .iter()
                    .find(|o| o.name == b.name)
                    .map(|o| o.id.clone())
                    .unwrap_or_default();
                TruthBox {
                    label: label(assets, &id),
                    name: b.name,
                    bbox: b.bbox,
                    visible_fraction: b.visible_fraction,
                }
            })
            .collect(),
    }
}

/// The primary camera image of a frame rendered at the policy's size.
pub fn camera_image(frame: &Frame) -> CameraImage {
    named_image(frame, "primary")
}

/// A frame's colour as the policy image called `name`.
pub fn named_image(frame: &Frame, name: &str) -> CameraImage {
    CameraImage {
        name: name.into(),
        width: frame.width,
        height: frame.height,
        rgb: frame.rgb.clone(),
    }
}

/// Where a task's extra view is now (the wrist camera rides on the gripper; the one behind
/// the gripper follows it).
pub fn extra_camera(world: &World, which: ExtraCamera) -> Camera {
    let ee = world.ee_world_pose();
    match which {
        ExtraCamera::Wrist => Camera::wrist(&ee),
        ExtraCamera::BehindGripper => Camera::behind_gripper(
            world.base_pose(),
            &nalgebra::Point3::from(ee.translation.vector),
        ),
    }
}

/// An observation without images (for policies that do not look, and tests).
pub fn observation(
    world: &World,
    step: u32,
    instruction: &str,
    with_privileged: bool,
) -> Result<Observation> {
    Ok(Observation {
        step,
        instruction: instruction.to_string(),
        images: Vec::new(),
        proprio: proprio(world),
        privileged: if with_privileged {
            Some(privileged(world)?)
        } else {
            None
        },
    })
}
