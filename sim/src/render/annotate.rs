//! Ground truth in ECoT's own frame: pixel integers in the 256x256 policy image.
//!
//! The gripper position is the projected end-effector point; each visible object's box is the
//! bounding box of its segmentation mask, `[x0, y0, x1, y1]`, with the fraction of its pixels
//! that are visible (not hidden by other things).

use super::camera::Camera;
use super::options::Frame;

/// One object's box.
#[derive(Clone, Debug, PartialEq)]
pub struct ObjectBox {
    /// Instance name.
    pub name: String,
    /// `[x0, y0, x1, y1]` in 256x256 pixels.
    pub bbox: [i32; 4],
    /// Visible pixels over the pixels it covers when drawn alone.
    pub visible_fraction: f64,
}

/// What a reasoning policy's GRIPPER POSITION and VISIBLE OBJECTS should say.
#[derive(Clone, Debug, PartialEq)]
pub struct Annotations {
    /// Gripper pixel `[x, y]` in the policy image, if in front of the camera.
    pub gripper: Option<[i32; 2]>,
    /// Boxes of the objects that are visible.
    pub objects: Vec<ObjectBox>,
}

impl Annotations {
    /// Computes annotations for `frame`, scaled to a `size` x `size` policy image; `objects`
    /// lists (segmentation id, instance name).
    pub fn compute(
        frame: &Frame,
        camera: &Camera,
        ee_world: &nalgebra::Point3<f64>,
        objects: &[(u32, String)],
        size: u32,
    ) -> Self {
        let sx = size as f64 / frame.width as f64;
        let sy = size as f64 / frame.height as f64;
        let gripper = camera.project(ee_world).map(|([u, v], _)| {
            [
                ((u + 0.5) * sx).floor() as i32,
                ((v + 0.5) * sy).floor() as i32,
            ]
        });
        let mut out = Vec::new();
        for (id, name) in objects {
            let mut bb = [u32::MAX, u32::MAX, 0, 0];
            let mut n = 0u32;
            for (i, s) in frame.segmentation.iter().enumerate() {
                if s == id {
                    let (x, y) = ((i as u32) % frame.width, (i as u32) / frame.width);
                    bb = [bb[0].min(x), bb[1].min(y), bb[2].max(x), bb[3].max(y)];
                    n += 1;
                }
            }
            if n == 0 {
                continue;
            }
            let alone = frame.unoccluded.get(id).copied().unwrap_or(n).max(n);
            out.push(ObjectBox {
                name: name.clone(),
                bbox: [
                    (bb[0] as f64 * sx).floor() as i32,
                    (bb[1] as f64 * sy).floor() as i32,
                    ((bb[2] + 1) as f64 * sx).ceil() as i32 - 1,
                    ((bb[3] + 1) as f64 * sy).ceil() as i32 - 1,
                ],
                visible_fraction: n as f64 / alone as f64,
            });
        }
        Self {
            gripper,
            objects: out,
        }
    }
}
