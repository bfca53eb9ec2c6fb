//! The renderer's other views and modes: SimplerEnv's visual matching (the real sink photograph
//! behind the robot and objects), the wrist and behind-the-gripper cameras, and renderers
//! shared between trials of different scenes.

mod common;

use std::sync::Arc;

use common::assets;
use nalgebra::Point3;
use sinkbench_sim::render::{
    Camera, Look, Overlay, RenderOptions, RenderPool, Renderer, FIXTURE_ID, OBJECT_ID0, ROBOT_ID,
};
use sinkbench_sim::scene::{SINK_BASIN_CENTER, SINK_BASIN_FLOOR};
use sinkbench_sim::*;

fn world_with(ids: &[&str]) -> World {
    let [bx, by] = SINK_BASIN_CENTER;
    let objects = ids
        .iter()
        .enumerate()
        .map(|(k, id)| {
            let mut o = PlacedObject::on_counter(id, bx - 0.04 + 0.08 * k as f64, by, 0.2);
            o.position[2] = SINK_BASIN_FLOOR;
            o.named(&format!("o{k}"))
        })
        .collect();
    settled(objects)
}

/// A world of `objects`, settled.
fn settled(objects: Vec<PlacedObject>) -> World {
    let mut w = World::build(
        assets(),
        &SceneSpec::with_objects(objects),
        &SimSettings::default(),
    )
    .unwrap();
    w.settle(0.4).unwrap();
    w
}

#[test]
fn visual_matching_puts_the_photograph_behind_the_robot_and_objects_only() {
    let w = world_with(&["green_cube", "eggplant"]);
    let r = Renderer::new(assets(), &w, RenderOptions::default()).unwrap();
    let cam = Camera::bridge_sink(w.base_pose());
    let plain = r
        .render_with(assets(), &w, &cam, &Look::default(), false)
        .unwrap();
    let overlay = Arc::new(Overlay::bridge_sink(&assets().dir).unwrap());
    let look = Look {
        overlay: Some(overlay.clone()),
        ..Look::default()
    };
    let matched = r.render_with(assets(), &w, &cam, &look, false).unwrap();
    let photo = image::open(overlay.path()).unwrap().to_rgb8();
    assert_eq!(
        photo.dimensions(),
        (640, 480),
        "the overlay is the camera's full view"
    );
    let (mut from_photo, mut kept) = (0, 0);
    for (k, s) in matched.segmentation.iter().enumerate() {
        let px = &matched.rgb[3 * k..3 * k + 3];
        if *s == 0 || *s == FIXTURE_ID {
            let p = photo.get_pixel(k as u32 % 640, k as u32 / 640).0;
            assert_eq!(px, &p[..], "pixel {k} (id {s}) is not the photograph's");
            from_photo += 1;
        } else {
            assert_eq!(
                px,
                &plain.rgb[3 * k..3 * k + 3],
                "pixel {k} (id {s}) changed"
            );
            kept += 1;
        }
    }
    assert!(from_photo > 640 * 480 / 2, "{from_photo} photo pixels");
    assert!(
        kept > 2000,
        "the robot and the toys stay drawn: {kept} pixels"
    );
    assert_eq!(
        matched.segmentation, plain.segmentation,
        "the truth is unchanged"
    );
    // At the policy's size the photograph is resized to the frame.
    let small = r
        .render_with(assets(), &w, &cam.scaled(256, 256), &look, false)
        .unwrap();
    assert_eq!(small.rgb.len(), 256 * 256 * 3);
}

#[test]
fn the_wrist_camera_rides_on_the_gripper_and_sees_its_fingers_and_the_toy_below() {
    let mut w = world_with(&["green_cube"]);
    let r = Renderer::new(assets(), &w, RenderOptions::default()).unwrap();
    let cube = w.object_pose("o0").unwrap().translation.vector;
    // Hover 12 cm over the cube, fingers down (targets in the robot base frame).
    let above = nalgebra::Vector3::new(cube.x, cube.y, cube.z + 0.12);
    let local = w.base_pose().inverse() * Point3::from(above);
    let (roll, pitch, yaw) = sinkbench_sim::math::top_down(local.coords, 0.0)
        .rotation
        .euler_angles();
    for _ in 0..15 {
        w.step(&Action::EePose {
            position: [local.x, local.y, local.z],
            rpy: [roll, pitch, yaw],
            gripper: 1.0,
        })
        .unwrap();
    }
    let ee = w.ee_world_pose();
    assert!(
        (ee.translation.vector - above).norm() < 0.01,
        "reached {:?}",
        ee.translation.vector
    );
    let cam = Camera::wrist(&ee).scaled(256, 256);
    let f = r
        .render_with(assets(), &w, &cam, &Look::default(), false)
        .unwrap();
    let count = |id: u32| f.segmentation.iter().filter(|s| **s == id).count();
    assert!(
        count(ROBOT_ID) > 300,
        "fingers in view: {}",
        count(ROBOT_ID)
    );
    assert!(
        count(OBJECT_ID0) > 100,
        "the cube below: {}",
        count(OBJECT_ID0)
    );
    // The cube lies near the optical axis: the camera looks along the approach axis.
    let ([u, v], _) = cam.project(&Point3::from(cube)).unwrap();
    assert!(
        (u - 127.5).abs() < 60.0 && (v - 127.5).abs() < 80.0,
        "cube at ({u:.0}, {v:.0})"
    );
    // The camera moves with the gripper.
    let moved = Camera::wrist(&(nalgebra::Translation3::new(0.0, 0.05, 0.0) * ee));
    assert!((moved.pose.translation.vector - cam.pose.translation.vector).norm() > 0.049);
}

#[test]
fn the_behind_gripper_camera_looks_at_the_gripper_from_the_robots_side() {
    let w = world_with(&["green_cube"]);
    let r = Renderer::new(assets(), &w, RenderOptions::default()).unwrap();
    let ee = Point3::from(w.ee_world_position());
    let cam = Camera::behind_gripper(w.base_pose(), &ee).scaled(256, 256);
    let ([u, v], depth) = cam.project(&ee).unwrap();
    assert!(
        (u - 127.5).abs() < 1e-6 && (v - 127.5).abs() < 1e-6,
        "the gripper is centred: ({u}, {v})"
    );
    assert!((depth - (0.25f64.powi(2) + 0.15f64.powi(2)).sqrt()).abs() < 1e-9);
    // Nearer the base than the gripper is, horizontally, and above it.
    let eye = cam.pose.translation.vector;
    let base = w.base_pose().translation.vector;
    let flat = |p: nalgebra::Vector3<f64>| (p - base).xy().norm();
    assert!(flat(eye) < flat(ee.coords) && eye.z > ee.z + 0.1);
    // Up in the world is up in the image: a point above the gripper projects above it.
    let ([_, v_up], _) = cam.project(&(ee + nalgebra::Vector3::z() * 0.02)).unwrap();
    assert!(v_up < v, "{v_up} vs {v}");
    let f = r
        .render_with(assets(), &w, &cam, &Look::default(), false)
        .unwrap();
    // The end-effector point lies between the fingers: the gripper fills the middle of the
    // view around it.
    let middle = (96..160)
        .flat_map(|y| (96..160).map(move |x| y * 256 + x))
        .filter(|k| f.segmentation[*k] == ROBOT_ID)
        .count();
    assert!(
        middle > 64 * 64 / 5,
        "{middle} gripper pixels in the middle"
    );
}

#[test]
fn a_pooled_renderer_draws_a_new_scene_exactly_as_a_fresh_renderer_does() {
    let pool = RenderPool::new();
    let a = world_with(&["green_cube"]);
    let b = world_with(&["eggplant", "yellow_cube"]);
    let options = RenderOptions::default();
    let cam = Camera::bridge_sink(a.base_pose()).scaled(256, 256);
    let look = Look::default();
    {
        let r = pool.take(assets(), &a, &options).unwrap();
        r.render_with(assets(), &a, &cam, &look, false).unwrap();
    }
    assert_eq!(pool.idle(), 1, "the renderer came back");
    let reused = {
        let r = pool.take(assets(), &b, &options).unwrap();
        assert_eq!(
            pool.idle(),
            0,
            "the idle renderer was reused, not a new one made"
        );
        r.render_with(assets(), &b, &cam, &look, false).unwrap()
    };
    let fresh = Renderer::new(assets(), &b, options)
        .unwrap()
        .render_with(assets(), &b, &cam, &look, false)
        .unwrap();
    assert_eq!(reused.segmentation, fresh.segmentation);
    assert_eq!(reused.rgb, fresh.rgb);
    assert!(
        reused.segmentation.contains(&(OBJECT_ID0 + 1)),
        "the second scene's new toy is drawn"
    );
}

#[test]
fn a_toy_casts_its_shadow_along_the_light_and_not_toward_it() {
    // The same basin with and without a cube in its middle.
    let [bx, by] = SINK_BASIN_CENTER;
    let mut cube = PlacedObject::on_counter("green_cube", bx, by, 0.3);
    cube.position[2] = SINK_BASIN_FLOOR;
    let (with, without) = (settled(vec![cube]), settled(Vec::new()));
    let cam = Camera::bridge_sink(with.base_pose());
    let c = with.object_pose("green_cube").unwrap().translation.vector;
    // Light from the side as the camera sees it, so the shadow falls in view.
    let to_cam = (cam.pose.translation.vector - c).xy().normalize();
    let look = Look {
        light_azimuth: to_cam.x.atan2(-to_cam.y).to_degrees(),
        ..Look::default()
    };
    let d = nalgebra::Vector3::from(look.light_direction());
    assert!(d.xy().normalize().dot(&to_cam).abs() < 1e-6);
    let frames = |shadows: bool| {
        let options = RenderOptions {
            shadows,
            ..RenderOptions::default()
        };
        [&with, &without].map(|w| {
            Renderer::new(assets(), w, options.clone())
                .unwrap()
                .render_with(assets(), w, &cam, &look, false)
                .unwrap()
        })
    };
    let brightness = |f: &sinkbench_sim::render::Frame, p: Point3<f64>| {
        let ([u, v], _) = cam.project(&p).unwrap();
        let k = (v.round() as usize) * 640 + u.round() as usize;
        assert_eq!(f.segmentation[k], FIXTURE_ID, "the basin floor at {p:?}");
        f.rgb[3 * k..3 * k + 3]
            .iter()
            .map(|c| *c as i32)
            .sum::<i32>()
    };
    // Where the ray past the cube's top centre meets the floor, and as far toward the light.
    let top = Point3::new(c.x, c.y, c.z + 0.03);
    let shadow = top + d * ((top.z - c.z) / -d.z);
    let sunny = Point3::new(2.0 * c.x - shadow.x, 2.0 * c.y - shadow.y, shadow.z);
    let [lit_with, lit_without] = frames(false);
    let [with_cube, no_cube] = frames(true);
    assert_eq!(
        brightness(&lit_with, shadow),
        brightness(&lit_without, shadow),
        "without shadows the cube darkens nothing"
    );
    let (dark, bright) = (brightness(&with_cube, shadow), brightness(&no_cube, shadow));
    assert!(
        dark < bright - 60,
        "the cube's shadow: {dark} vs {bright} without it"
    );
    assert_eq!(
        brightness(&with_cube, sunny),
        brightness(&no_cube, sunny),
        "toward the light the cube casts nothing"
    );
}

#[test]
fn a_textured_toy_is_painted_with_its_texture_where_its_collision_shape_is() {
    // SimplerEnv's carrot: an orange body and green leaves in one texture.
    let w = world_with(&["carrot"]);
    let r = Renderer::new(assets(), &w, RenderOptions::default()).unwrap();
    let cam = Camera::bridge_sink(w.base_pose());
    let f = r
        .render_with(assets(), &w, &cam, &Look::default(), false)
        .unwrap();
    let (mut orange, mut green) = (0, 0);
    let mut b = [i32::MAX, i32::MAX, i32::MIN, i32::MIN];
    for (k, s) in f.segmentation.iter().enumerate() {
        if *s != OBJECT_ID0 {
            continue;
        }
        let [r, g, bl] = [0, 1, 2].map(|c| f.rgb[3 * k + c] as i32);
        if r > g + 40 && r > bl + 40 {
            orange += 1;
        }
        if g > r + 10 && g > bl {
            green += 1;
        }
        let (x, y) = ((k % 640) as i32, (k / 640) as i32);
        b = [b[0].min(x), b[1].min(y), b[2].max(x), b[3].max(y)];
    }
    assert!(orange > 300, "{orange} orange pixels");
    assert!(
        green > 20,
        "{green} green pixels: the leaves are drawn from the texture"
    );
    // The visual mesh sits inside the projection of the collision shape's bounding box and
    // fills most of it.
    let (lo, hi) = w.object_aabb("o0").unwrap();
    let (mut plo, mut phi) = ([f64::MAX; 2], [f64::MIN; 2]);
    for k in 0..8 {
        let c = Point3::new(
            if k & 1 == 0 { lo.x } else { hi.x },
            if k & 2 == 0 { lo.y } else { hi.y },
            if k & 4 == 0 { lo.z } else { hi.z },
        );
        let ([u, v], _) = cam.project(&c).unwrap();
        plo = [plo[0].min(u), plo[1].min(v)];
        phi = [phi[0].max(u), phi[1].max(v)];
    }
    assert!(
        b[0] as f64 >= plo[0] - 3.0
            && b[1] as f64 >= plo[1] - 3.0
            && b[2] as f64 <= phi[0] + 3.0
            && b[3] as f64 <= phi[1] + 3.0,
        "drawn {b:?} outside the collision box {plo:.0?}..{phi:.0?}"
    );
    assert!(
        (b[2] - b[0]) as f64 > 0.6 * (phi[0] - plo[0]),
        "drawn {b:?} vs collision box {plo:.0?}..{phi:.0?}"
    );
}

#[test]
fn a_scene_texture_paints_the_counter_and_nothing_else() {
    let w = world_with(&["green_cube"]);
    let r = Renderer::new(assets(), &w, RenderOptions::default()).unwrap();
    let cam = Camera::bridge_sink(w.base_pose()).scaled(256, 256);
    let plain = r
        .render_with(assets(), &w, &cam, &Look::default(), false)
        .unwrap();
    let cloth = assets()
        .dir
        .join("simpler_bridge/models/table_cloth_generated_shorter/Image_0.001.jpg");
    let look = Look {
        counter_texture: Some(cloth),
        ..Look::default()
    };
    let painted = r.render_with(assets(), &w, &cam, &look, false).unwrap();
    assert_eq!(plain.segmentation, painted.segmentation);
    // Counter pixels: the bottom-left corner of the view, left of the sink.
    let changed = |ids: &[u32]| {
        (0..256 * 256)
            .filter(|k| ids.contains(&plain.segmentation[*k]))
            .filter(|k| plain.rgb[3 * k..3 * k + 3] != painted.rgb[3 * k..3 * k + 3])
            .count()
    };
    let counter_corner: usize = (200..256)
        .flat_map(|y| (0..20).map(move |x| y * 256 + x))
        .filter(|k| plain.rgb[3 * k..3 * k + 3] != painted.rgb[3 * k..3 * k + 3])
        .count();
    assert!(
        counter_corner > 500,
        "{counter_corner} counter pixels repainted"
    );
    // The texture varies across the counter, unlike a colour.
    let shades: std::collections::BTreeSet<[u8; 3]> = (200..256)
        .flat_map(|y| (0..20).map(move |x| y * 256 + x))
        .map(|k| [0, 1, 2].map(|c| painted.rgb[3 * k + c] / 16))
        .collect();
    assert!(shades.len() > 4, "{} shades", shades.len());
    assert_eq!(
        changed(&[ROBOT_ID, OBJECT_ID0]),
        0,
        "the robot and the toy are untouched"
    );
}

/// A frame drawn for its truth alone (for policies that do not look) holds exactly the
/// segmentation and depth of the full frame, with no picture; and the visible fractions that
/// `render` counts from truth-only draws of each object agree with its pixels in the frame.
#[test]
fn a_truth_only_frame_has_the_full_frames_segmentation_and_depth() {
    let w = world_with(&["green_cube", "eggplant", "carrot"]);
    let r = Renderer::new(assets(), &w, RenderOptions::default()).unwrap();
    let cam = Camera::bridge_sink(w.base_pose()).scaled(256, 256);
    let full = r.render(assets(), &w, &cam, &Look::default()).unwrap();
    let truth = r.render_truth(assets(), &w, &cam).unwrap();
    assert!(truth.rgb.is_empty());
    assert_eq!(full.rgb.len(), 256 * 256 * 3);
    assert_eq!(truth.segmentation, full.segmentation);
    let bits = |d: &[f32]| d.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&truth.depth), bits(&full.depth));
    for k in 0..3 {
        let id = OBJECT_ID0 + k;
        let seen = full.segmentation.iter().filter(|v| **v == id).count() as u32;
        let alone = full.unoccluded[&id];
        assert!(seen > 0, "object {k} is in view");
        assert!(
            alone >= seen,
            "object {k}: {alone} pixels alone, {seen} in the scene"
        );
    }
}
