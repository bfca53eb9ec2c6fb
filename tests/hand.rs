//! The human hand moves toys as the robot does, by contact and friction alone: every catalog
//! object the robot can grasp is picked by the hand's pinch through the same 7-D plan, lifted
//! 10 cm, held for 2 s and set on the plate; and the truth's gripper pixel lies on the drawn
//! hand, between its fingertips.

mod common;
mod drive;

use anyhow::Result;
use common::*;
use drive::*;
use rayon::prelude::*;
use sinkbench_sim::hand::{Embodiment, HandEntry, HandSpec};
use sinkbench_sim::render::{Camera, Look, RenderOptions, Renderer, ROBOT_ID};
use sinkbench_sim::{Action, SceneSpec, SimSettings, World};

fn hand_scene(id: &str, yaw: f64, entry: HandEntry) -> SceneSpec {
    let mut scene = pick_scene(id, yaw);
    scene.embodiment = Embodiment::Hand(HandSpec {
        entry,
        wobble_phase: [yaw, 1.0 + yaw, 2.0],
        ..Default::default()
    });
    scene
}

#[test]
fn the_hand_lifts_holds_and_places_every_object_the_robot_can() {
    let ids: Vec<String> = assets()
        .catalog
        .iter()
        .filter(|e| e.grasp.is_some())
        .map(|e| e.id.clone())
        .collect();
    assert!(ids.len() >= 20);
    let failures: Vec<String> = ids
        .par_iter()
        .enumerate()
        .filter_map(|(k, id)| {
            let entry = [HandEntry::Front, HandEntry::Left, HandEntry::Right][k % 3];
            let check = || -> Result<Option<String>> {
                let scene = hand_scene(id, 0.3, entry);
                let mut w = World::build(assets(), &scene, &SimSettings::default())?;
                assert!(w.is_hand() && w.robot_link_poses().is_empty());
                w.settle(0.4)?;
                let plate_bottom = w.object_pose("plate")?.translation.z;
                let plate_top = plate_bottom + assets().object("plate")?.height;
                let rec = pick_and_place(&mut w, id, [PLATE_XY[0], PLATE_XY[1], plate_top], 2.0)?;
                w.settle(1.0)?;
                let problems = plate_problems(&w, id, &rec, PLATE_XY, plate_bottom)?;
                Ok((!problems.is_empty())
                    .then(|| format!("{id} ({entry:?}): {}", problems.join("; "))))
            };
            match check() {
                Ok(r) => r,
                Err(e) => Some(format!("{id}: error {e}")),
            }
        })
        .collect();
    assert!(failures.is_empty(), "failures:\n{}", failures.join("\n"));
}

#[test]
fn the_gripper_pixel_lies_on_the_drawn_hand_between_the_fingertips() {
    for (k, entry) in [HandEntry::Front, HandEntry::Left, HandEntry::Right]
        .into_iter()
        .enumerate()
    {
        let mut w = World::build(
            assets(),
            &hand_scene("carrot", 0.0, entry),
            &SimSettings::default(),
        )
        .unwrap();
        w.settle(0.4).unwrap();
        let r = Renderer::new(assets(), &w, RenderOptions::default()).unwrap();
        let camera = Camera::bridge_sink(w.base_pose()).scaled(256, 256);
        // Open, the point lies between the fingers; closed, on the touching fingertips.
        for closed in [false, true] {
            if closed {
                for _ in 0..4 {
                    w.step(&Action::EeDelta([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]))
                        .unwrap();
                }
                assert!(
                    w.gripper_gap() < 1e-3,
                    "closed on nothing: {}",
                    w.gripper_gap()
                );
            }
            let frame = r
                .render_with(assets(), &w, &camera, &Look::default(), false)
                .unwrap();
            image::RgbImage::from_raw(256, 256, frame.rgb.clone())
                .unwrap()
                .save(std::env::temp_dir().join(format!("sinkbench_hand_{k}_{closed}.png")))
                .unwrap();
            let hand: Vec<(i32, i32)> = frame
                .segmentation
                .iter()
                .enumerate()
                .filter(|(_, id)| **id == ROBOT_ID)
                .map(|(k, _)| ((k % 256) as i32, (k / 256) as i32))
                .collect();
            assert!(
                hand.len() > 300,
                "{entry:?}: the hand covers {} pixels",
                hand.len()
            );
            let ([u, v], _) = camera.project(&w.ee_world_position().into()).unwrap();
            let (u, v) = (u.round() as i32, v.round() as i32);
            let near = hand
                .iter()
                .map(|(x, y)| (x - u).pow(2) + (y - v).pow(2))
                .min()
                .unwrap();
            if closed {
                assert!(
                    near <= 4,
                    "{entry:?}: nearest hand pixel {near} px² from the gripper pixel"
                );
            } else {
                // Hand pixels on two opposite sides of it: it is between the fingers.
                let dirs = hand
                    .iter()
                    .filter(|(x, y)| (x - u).pow(2) + (y - v).pow(2) <= 30 * 30);
                let mut sides = [false; 4];
                for (x, y) in dirs {
                    let (dx, dy) = (x - u, y - v);
                    if dx.abs() >= dy.abs() {
                        sides[if dx > 0 { 0 } else { 1 }] = true;
                    } else {
                        sides[if dy > 0 { 2 } else { 3 }] = true;
                    }
                }
                assert!(
                    (sides[0] && sides[1]) || (sides[2] && sides[3]),
                    "{entry:?}: not between the fingers: {sides:?}"
                );
            }
        }
    }
}
