//! Bad input gets a typed error that names the file or value, never a panic.

mod common;

use std::path::Path;

use common::*;
use sinkbench_sim::robot::RobotDescription;
use sinkbench_sim::*;

fn scratch(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("sinkbench-errors-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn missing_urdf_names_the_file() {
    let e = RobotDescription::load(Path::new("/nonexistent/wx250s.urdf")).unwrap_err();
    assert!(matches!(e, SimError::Io { .. }), "{e:?}");
    assert!(e.to_string().contains("/nonexistent/wx250s.urdf"), "{e}");
}

#[test]
fn malformed_urdf_names_the_file() {
    let d = scratch("malformed");
    let p = d.join("bad.urdf");
    std::fs::write(&p, "<robot name='x'><link name='a'></robot").unwrap();
    let e = RobotDescription::load(&p).unwrap_err();
    assert!(matches!(e, SimError::Urdf { .. }), "{e:?}");
    assert!(e.to_string().contains("bad.urdf"), "{e}");
}

#[test]
fn missing_mesh_names_the_mesh_and_the_urdf() {
    let d = scratch("mesh");
    let src = std::fs::read_to_string(assets().dir.join("widowx250s/wx250s.urdf")).unwrap();
    let p = d.join("wx250s.urdf");
    std::fs::write(&p, &src).unwrap(); // meshes_wx250s/ is not copied next to it
    let e = RobotDescription::load(&p).unwrap_err();
    let msg = e.to_string();
    assert!(matches!(e, SimError::Mesh { .. }), "{e:?}");
    assert!(
        msg.contains("WXSA-250-M-1-Base") && msg.contains("wx250s.urdf"),
        "{msg}"
    );
}

#[test]
fn urdf_without_the_end_effector_link_is_rejected() {
    let src = std::fs::read_to_string(assets().dir.join("widowx250s/wx250s.urdf")).unwrap();
    let renamed = src.replace("ee_gripper_link", "some_other_link");
    let e = RobotDescription::from_str(
        &renamed,
        Path::new("edited.urdf"),
        &assets().dir.join("widowx250s"),
    )
    .unwrap_err();
    assert!(
        e.to_string().contains("ee_gripper_link") && e.to_string().contains("edited.urdf"),
        "{e}"
    );
}

#[test]
fn unknown_object_id_suggests_the_nearest() {
    let scene = SceneSpec::with_objects(vec![PlacedObject::on_counter("carot", 0.0, -0.13, 0.0)]);
    let e = World::build(assets(), &scene, &SimSettings::default())
        .err()
        .unwrap();
    let msg = e.to_string();
    assert!(
        msg.contains("`carot`") && msg.contains("did you mean `carrot`"),
        "{msg}"
    );
}

#[test]
fn non_finite_action_is_an_error_naming_the_value() {
    let mut w = World::build(assets(), &SceneSpec::default(), &SimSettings::default()).unwrap();
    let e = w
        .step(&Action::EeDelta([0.0, f64::NAN, 0.0, 0.0, 0.0, 0.0, 1.0]))
        .unwrap_err();
    assert!(
        matches!(e, SimError::NonFiniteAction { index: 1, .. }),
        "{e:?}"
    );
    let e = w
        .step(&Action::Joints {
            q: [0.0, 0.0, f64::INFINITY, 0.0, 0.0, 0.0],
            gripper: 1.0,
        })
        .unwrap_err();
    assert!(
        e.to_string().contains("inf") && e.to_string().contains("index 2"),
        "{e}"
    );
    // The world is unharmed and steps on.
    w.step(&Action::HOLD_OPEN).unwrap();
}

#[test]
fn malformed_catalog_names_file_line_and_field() {
    let d = scratch("catalog");
    let p = d.join("objects.yaml");
    std::fs::write(
        &p,
        "version: 1\nobjects:\n  - id: cube\n    name: a cube\n    mas: 0.1\n",
    )
    .unwrap();
    let e = sinkbench_sim::catalog::Catalog::load(&p, &assets().dir).unwrap_err();
    let msg = e.to_string();
    assert!(
        msg.contains("objects.yaml") && msg.contains("line 5") && msg.contains("mas"),
        "{msg}"
    );
}

#[test]
fn every_asset_folder_has_a_readme_and_a_licence() {
    let mut checked = 0;
    for entry in std::fs::read_dir(&assets().dir).unwrap() {
        let dir = entry.unwrap().path();
        if !dir.is_dir() {
            continue;
        }
        let names: Vec<String> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        assert!(
            names.iter().any(|n| n == "README.md"),
            "{} has no README.md",
            dir.display()
        );
        assert!(
            names.iter().any(|n| n.starts_with("LICENSE")),
            "{} has no LICENSE file",
            dir.display()
        );
        let readme = std::fs::read_to_string(dir.join("README.md")).unwrap();
        assert!(
            readme.contains("ource") && readme.contains("icence"),
            "{} README lacks source or licence",
            dir.display()
        );
        checked += 1;
    }
    assert!(checked >= 3, "only {checked} asset folders found");
}

#[test]
fn malformed_robot_mesh_is_an_error_naming_the_link() {
    // A copy of the robot folder whose base mesh is garbage: the URDF parses, the mesh exists,
    // and the loader can make nothing of it.
    let d = scratch("badmesh");
    let src = assets().dir.join("widowx250s");
    std::fs::create_dir_all(d.join("meshes_wx250s")).unwrap();
    std::fs::copy(src.join("wx250s.urdf"), d.join("wx250s.urdf")).unwrap();
    for e in std::fs::read_dir(src.join("meshes_wx250s")).unwrap() {
        let p = e.unwrap().path();
        std::fs::copy(&p, d.join("meshes_wx250s").join(p.file_name().unwrap())).unwrap();
    }
    std::fs::write(
        d.join("meshes_wx250s/WXSA-250-M-1-Base.stl"),
        b"not an stl at all",
    )
    .unwrap();
    let mut bad = assets().clone();
    bad.robot = RobotDescription::load(&d.join("wx250s.urdf")).unwrap();
    let e = World::build(&bad, &SceneSpec::default(), &SimSettings::default())
        .err()
        .unwrap();
    let msg = e.to_string();
    assert!(matches!(e, SimError::Mesh { .. }), "{e:?}");
    assert!(
        msg.contains("base_link") && msg.contains("wx250s.urdf"),
        "{msg}"
    );
}

#[test]
fn malformed_object_mesh_names_the_catalog_and_the_mesh() {
    let d = scratch("badobj");
    std::fs::write(d.join("broken.obj"), "v 0 0 0\nv 1 0 0\nf 1 2\n").unwrap();
    let p = d.join("objects.yaml");
    std::fs::write(
        &p,
        "version: 1\nobjects:\n  - id: broken\n    name: a broken toy\n    mass: 0.1\n    shape: { mesh: { path: broken.obj } }\n    look: { colour: [1, 0, 0] }\n",
    )
    .unwrap();
    let catalog = sinkbench_sim::catalog::Catalog::load(&p, &d).unwrap();
    let entry = catalog.get("broken").unwrap();
    let e = sinkbench_sim::shapes::build_parts(&entry.shape, &d, &p).unwrap_err();
    let msg = e.to_string();
    assert!(
        msg.contains("broken.obj") && msg.contains("objects.yaml"),
        "{msg}"
    );
}
