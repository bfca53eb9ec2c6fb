//! `sinkbench sim-demo`: one scripted pick and place, printed stage by stage.

use anyhow::{bail, Result};
use clap::Args;
use sinkbench_bench::expert::drive;
use sinkbench_policies::expert::motion::PickPlaceGoal;
use sinkbench_sim::scene::{SINK_BASIN_CENTER, SINK_RIM};
use sinkbench_sim::{PlacedObject, SceneSpec, SimAssets, SimSettings, World};

/// Options of the demo.
#[derive(Args, Debug, Clone)]
pub struct DemoArgs {
    /// Catalog id of the object to pick.
    #[arg(long, default_value = "carrot")]
    pub object: String,
    /// Where to put it: `plate` or `sink`.
    #[arg(long, default_value = "plate")]
    pub target: String,
}

impl Default for DemoArgs {
    fn default() -> Self {
        Self {
            object: "carrot".into(),
            target: "plate".into(),
        }
    }
}

/// Runs the demo and prints what happened.
pub fn run(args: &DemoArgs) -> Result<()> {
    let assets = SimAssets::load_default()?;
    let (plate_x, plate_y) = (-0.04, -0.22);
    let scene = SceneSpec::with_objects(vec![
        PlacedObject::on_counter(&args.object, 0.0, -0.13, 0.3),
        PlacedObject::on_counter("plate", plate_x, plate_y, 0.0),
    ]);
    let settings = SimSettings::default();
    let mut world = World::build(&assets, &scene, &settings)?;
    world.settle(0.4)?;
    let place = match args.target.as_str() {
        "plate" => {
            let top = world.object_pose("plate")?.translation.z + assets.object("plate")?.height;
            [plate_x, plate_y, top]
        }
        "sink" => [SINK_BASIN_CENTER[0], SINK_BASIN_CENTER[1], SINK_RIM + 0.02],
        other => bail!("unknown target `{other}`\nhint: use --target plate or --target sink"),
    };
    let start = world.object_pose(&args.object)?.translation.vector;
    println!(
        "sinkbench sim-demo: pick {} at ({:.3}, {:.3}, {:.3}) and put it {} ({} Hz physics, {} Hz control)",
        args.object,
        start.x,
        start.y,
        start.z,
        if args.target == "sink" { "in the sink" } else { "on the plate" },
        settings.physics_hz,
        settings.control_hz
    );
    let mut driver = drive::pick_place(
        &world,
        &assets,
        PickPlaceGoal {
            object: args.object.clone(),
            place: Some(place),
            lift: 0.10,
            hold: 1.0,
            clearance: 0.0,
            obstacles: Vec::new(), // drive::pick_place knows the scene's
        },
    )?;
    let wall = std::time::Instant::now();
    let mut physics_s = 0.0;
    let mut stage = driver.stage();
    let mut max_z = start.z;
    while let Some(action) = drive::next_action(&mut driver, &world)? {
        let info = world.step(&action)?;
        physics_s += info.timings.physics;
        let p = world.object_pose(&args.object)?.translation.vector;
        max_z = max_z.max(p.z);
        if driver.stage() != stage {
            let c = world.finger_contacts(&args.object)?;
            println!(
                "  t={:5.1}s  {:<8} object at ({:.3}, {:.3}, {:.3})  finger contacts {:?}  gap {:.1} mm",
                world.time(),
                format!("{stage:?}"),
                p.x,
                p.y,
                p.z,
                c,
                world.gripper_gap() * 1e3
            );
            stage = driver.stage();
        }
    }
    world.settle(1.0)?;
    let end = world.object_pose(&args.object)?.translation.vector;
    let on_plate = world.objects_touch(&args.object, "plate")?;
    println!(
        "result: lifted {:.1} cm; rests at ({:.3}, {:.3}, {:.3}); touching the plate: {on_plate}",
        (max_z - start.z) * 100.0,
        end.x,
        end.y,
        end.z
    );
    println!(
        "{} control steps, {:.2} s simulated in {:.2} s wall ({:.1} ms physics per control step)",
        world.steps(),
        world.time(),
        wall.elapsed().as_secs_f64(),
        physics_s * 1e3 / world.steps().max(1) as f64
    );
    Ok(())
}
