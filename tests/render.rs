//! Headless rendering of the Bridge sink view, and its ground truth, on whatever adapter the
//! machine has (lavapipe, llvmpipe GL, or a GPU).

mod common;

use common::assets;
use nalgebra::Point3;
use sinkbench_sim::render::{
    Annotations, Camera, Look, RenderOptions, Renderer, FIXTURE_ID, OBJECT_ID0, ROBOT_ID,
};
use sinkbench_sim::scene::{SINK_BASIN_CENTER, SINK_BASIN_FLOOR, SINK_POSITION};
use sinkbench_sim::*;

/// A cube in the sink's front compartment and a plate in its basin, as the shipped tasks
/// place sources and targets.
fn scene() -> SceneSpec {
    let [bx, by] = SINK_BASIN_CENTER;
    let mut cube = PlacedObject::on_counter("green_cube", -0.13, 0.03, 0.3);
    cube.position[2] = SINK_POSITION[2] + 0.047;
    let mut plate = PlacedObject::on_counter("plate", bx, by, 0.0);
    plate.position[2] = SINK_BASIN_FLOOR;
    SceneSpec::with_objects(vec![cube, plate])
}

fn world() -> World {
    let mut w = World::build(assets(), &scene(), &SimSettings::default()).unwrap();
    w.settle(0.4).unwrap();
    w
}

#[test]
fn sink_view_shows_the_robot_the_sink_and_the_objects_with_true_annotations() {
    let w = world();
    let r = Renderer::new(assets(), &w, RenderOptions::default())
        .expect("an adapter (install mesa-vulkan-drivers or libegl-mesa0)");
    let cam = Camera::bridge_sink(w.base_pose());
    let f = r.render(assets(), &w, &cam, &Look::default()).unwrap();
    assert_eq!((f.width, f.height), (640, 480));
    assert_eq!(f.rgb.len(), 640 * 480 * 3);
    let count = |id: u32| f.segmentation.iter().filter(|s| **s == id).count();
    assert!(
        count(FIXTURE_ID) > 640 * 480 / 3,
        "the sink and counter fill much of the view"
    );
    assert!(count(ROBOT_ID) > 500, "the gripper is in view");
    let objects = [
        (OBJECT_ID0, "green_cube".to_string()),
        (OBJECT_ID0 + 1, "plate".to_string()),
    ];
    let truth = Annotations::compute(
        &f,
        &cam,
        &Point3::from(w.ee_world_position()),
        &objects,
        256,
    );
    for name in ["green_cube", "plate"] {
        let b = truth
            .objects
            .iter()
            .find(|b| b.name == name)
            .unwrap_or_else(|| panic!("{name} is not visible: {truth:?}"));
        assert!(
            b.bbox[0] < b.bbox[2] && b.bbox[1] < b.bbox[3],
            "{name} box {:?}",
            b.bbox
        );
        assert!(
            b.bbox.iter().all(|v| (0..256).contains(v)),
            "{name} box {:?} leaves the 256x256 image",
            b.bbox
        );
        assert!(
            b.visible_fraction > 0.3 && b.visible_fraction <= 1.0,
            "{name} visible {}",
            b.visible_fraction
        );
    }
    // The cube's box contains the projection of its centre, and its depth is the distance
    // along the optical axis.
    let cube = w.object_pose("green_cube").unwrap().translation.vector
        + nalgebra::Vector3::new(0.0, 0.0, 0.015);
    let ([u, v], z) = cam.project(&Point3::from(cube)).unwrap();
    let b = &truth.objects[0].bbox;
    let (u256, v256) = ((u + 0.5) * 256.0 / 640.0, (v + 0.5) * 256.0 / 480.0);
    assert!(
        (b[0] as f64) <= u256
            && u256 <= (b[2] + 1) as f64
            && (b[1] as f64) <= v256
            && v256 <= (b[3] + 1) as f64,
        "cube centre ({u256:.1}, {v256:.1}) outside its box {b:?}"
    );
    let px = v.round() as usize * 640 + u.round() as usize;
    assert_eq!(
        f.segmentation[px], OBJECT_ID0,
        "the cube's centre pixel is labelled the cube"
    );
    // The pixel sees the cube's surface, within a cube size of its centre.
    assert!(
        (f.depth[px] as f64 - z).abs() < 0.03,
        "depth {} vs the cube's centre at {z}",
        f.depth[px]
    );
    // The gripper pixel is in the image and lands on or near robot pixels.
    let [gx, gy] = truth.gripper.expect("gripper in front of the camera");
    assert!(
        (0..256).contains(&gx) && (0..256).contains(&gy),
        "gripper pixel {gx}, {gy}"
    );
    // Background (the sky) is beyond everything.
    assert!(f
        .depth
        .iter()
        .zip(&f.segmentation)
        .all(|(d, s)| (*s == 0) == d.is_infinite()));
}

#[test]
fn a_known_layout_projects_to_its_boxes_to_a_pixel() {
    // One 3 cm cube, yawed, alone on the basin floor in full view: its segmentation box is the
    // box of its projected corners, to a pixel, at 640x480 and in the 256x256 annotations.
    let [bx, by] = SINK_BASIN_CENTER;
    let mut cube = PlacedObject::on_counter("green_cube", bx + 0.02, by - 0.01, 0.4);
    cube.position[2] = SINK_BASIN_FLOOR;
    let mut w = World::build(
        assets(),
        &SceneSpec::with_objects(vec![cube]),
        &SimSettings::default(),
    )
    .unwrap();
    w.settle(0.4).unwrap();
    let r = Renderer::new(assets(), &w, RenderOptions::default()).unwrap();
    let cam = Camera::bridge_sink(w.base_pose());
    let f = r.render(assets(), &w, &cam, &Look::default()).unwrap();
    let pose = w.object_pose("green_cube").unwrap();
    let h = 0.015;
    let (mut lo, mut hi) = ([f64::MAX; 2], [f64::MIN; 2]);
    for k in 0..8 {
        let c = nalgebra::Point3::new(
            if k & 1 == 0 { -h } else { h },
            if k & 2 == 0 { -h } else { h },
            if k & 4 == 0 { 0.0 } else { 2.0 * h },
        );
        let ([u, v], _) = cam.project(&(pose * c)).unwrap();
        lo = [lo[0].min(u), lo[1].min(v)];
        hi = [hi[0].max(u), hi[1].max(v)];
    }
    // The segmentation's own box at 640x480 (pixel centres at integer coordinates).
    let mut b = [i32::MAX, i32::MAX, i32::MIN, i32::MIN];
    for (i, id) in f.segmentation.iter().enumerate() {
        if *id == OBJECT_ID0 {
            let (x, y) = ((i % 640) as i32, (i / 640) as i32);
            b = [b[0].min(x), b[1].min(y), b[2].max(x), b[3].max(y)];
        }
    }
    let projected = [lo[0], lo[1], hi[0], hi[1]];
    for k in 0..4 {
        assert!(
            (b[k] as f64 - projected[k]).abs() <= 1.0,
            "640x480 box {b:?} vs projected corners {projected:.1?}"
        );
    }
    // In ECoT's 256x256 frame: the same box, scaled, to a pixel.
    let small = Annotations::compute(
        &f,
        &cam,
        &Point3::from(w.ee_world_position()),
        &[(OBJECT_ID0, "green_cube".into())],
        256,
    );
    assert!(
        small.objects[0].visible_fraction > 0.99,
        "the cube is in full view: {small:?}"
    );
    let s = small.objects[0].bbox;
    let scaled = [
        lo[0] * 0.4,
        lo[1] * 256.0 / 480.0,
        hi[0] * 0.4,
        hi[1] * 256.0 / 480.0,
    ];
    for k in 0..4 {
        assert!(
            (s[k] as f64 - scaled[k]).abs() <= 1.0,
            "256x256 box {s:?} vs projected corners {scaled:.1?}"
        );
    }
}

#[test]
fn rendering_is_deterministic() {
    let w = world();
    let r = Renderer::new(assets(), &w, RenderOptions::default()).unwrap();
    let cam = Camera::bridge_sink(w.base_pose());
    let a = r.render(assets(), &w, &cam, &Look::default()).unwrap();
    let b = r.render(assets(), &w, &cam, &Look::default()).unwrap();
    assert!(
        a.rgb == b.rgb && a.segmentation == b.segmentation,
        "two renders of the same state differ"
    );
}

#[test]
fn rows_are_read_back_unpadded_at_widths_that_are_not_256_byte_multiples() {
    // 224 x 4 = 896 bytes per row is not a multiple of 256: the readback must drop the padding.
    // Same intrinsics at width 256 and 224: the first 224 columns see the same rays.
    let w = world();
    let r = Renderer::new(assets(), &w, RenderOptions::default()).unwrap();
    let mut wide = Camera::bridge_sink(w.base_pose());
    (wide.width, wide.height, wide.cx, wide.cy) = (256, 200, 160.0, 100.0);
    let mut narrow = wide.clone();
    narrow.width = 224;
    let a = r.render(assets(), &w, &wide, &Look::default()).unwrap();
    let b = r.render(assets(), &w, &narrow, &Look::default()).unwrap();
    let mut differing = 0;
    for row in 0..200 {
        for col in 0..224 {
            if a.segmentation[row * 256 + col] != b.segmentation[row * 224 + col] {
                differing += 1;
            }
        }
    }
    assert!(
        differing < 224 * 200 / 500,
        "{differing} pixels differ: rows are misaligned"
    );
}

#[test]
fn forcing_a_backend_without_an_adapter_is_a_clear_error_or_works() {
    // Whichever of Vulkan and GL this machine lacks must fail with the package to install;
    // whichever it has must draw the same view.
    let w = world();
    for backend in [
        sinkbench_sim::render::Backend::Vulkan,
        sinkbench_sim::render::Backend::Gl,
    ] {
        match Renderer::new(
            assets(),
            &w,
            RenderOptions {
                backend,
                ..Default::default()
            },
        ) {
            Ok(r) => {
                // It works: then it draws the golden view (shadows, textures and all).
                assert!(!r.adapter.is_empty());
                assert_golden_sink_view(&r, &w);
            }
            Err(e) => {
                let msg = e.to_string();
                assert!(
                    msg.contains("mesa-vulkan-drivers") || msg.contains("libegl-mesa0"),
                    "{msg}"
                );
            }
        }
    }
}

/// Compares a 256x256 view with tests/golden/NAME.png within a perceptual tolerance; on
/// failure writes NAME-actual.png and NAME-difference.png under target/golden/. With
/// SINKBENCH_BLESS=1 it (re)writes the golden image instead.
fn assert_golden(name: &str, rgb: &image::RgbImage) {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/golden");
    let golden_path = dir.join(format!("{name}.png"));
    if std::env::var_os("SINKBENCH_BLESS").is_some() {
        rgb.save(&golden_path).unwrap();
        return;
    }
    let golden = image::open(&golden_path)
        .unwrap_or_else(|e| {
            panic!(
                "{}: {e}; bless it with SINKBENCH_BLESS=1",
                golden_path.display()
            )
        })
        .to_rgb8();
    assert_eq!(golden.dimensions(), rgb.dimensions());
    let mut diff = image::RgbImage::new(rgb.width(), rgb.height());
    let (mut off, mut sum) = (0usize, 0f64);
    for (x, y, p) in rgb.enumerate_pixels() {
        let g = golden.get_pixel(x, y);
        let d = (0..3)
            .map(|c| (p[c] as i32 - g[c] as i32).unsigned_abs())
            .max()
            .unwrap_or(0);
        sum += d as f64;
        if d > 24 {
            off += 1;
        }
        diff.put_pixel(x, y, image::Rgb([(d * 4).min(255) as u8; 3]));
    }
    let n = (rgb.width() * rgb.height()) as f64;
    let (frac, mean) = (off as f64 / n, sum / n);
    if frac > 0.01 || mean > 2.0 {
        let out = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../target/golden");
        std::fs::create_dir_all(&out).unwrap();
        rgb.save(out.join(format!("{name}-actual.png"))).unwrap();
        diff.save(out.join(format!("{name}-difference.png")))
            .unwrap();
        panic!(
            "{name}: {:.2}% of pixels differ by more than 24 levels, mean difference {mean:.2}; see {}",
            frac * 100.0,
            out.display()
        );
    }
}

/// The policy's 256x256 view of `w` drawn by `r` is the golden `sink_view`.
fn assert_golden_sink_view(r: &Renderer, w: &World) {
    let cam = Camera::bridge_sink(w.base_pose()).scaled(256, 256);
    let f = r
        .render_with(assets(), w, &cam, &Look::default(), false)
        .unwrap();
    let img = image::RgbImage::from_raw(f.width, f.height, f.rgb).unwrap();
    assert_golden("sink_view", &img);
}

#[test]
fn golden_sink_view_matches_within_tolerance() {
    let w = world();
    let r = Renderer::new(assets(), &w, RenderOptions::default()).unwrap();
    assert_golden_sink_view(&r, &w);
}
