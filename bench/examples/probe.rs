use sinkbench_bench::observe;
use sinkbench_bench::plan::task_plan;
use sinkbench_bench::runner::select_tasks;
use sinkbench_policies::expert::ExpertPolicy;
use sinkbench_policies::{EpisodeInfo, Policy};
use sinkbench_sim::{Action, SimAssets, SimSettings, World};
use sinkbench_tasks::{sample_episode, Scorer};

fn main() -> anyhow::Result<()> {
    let a: Vec<String> = std::env::args().collect();
    let assets = SimAssets::load_default()?;
    let dir = sinkbench_tasks::default_dir();
    let tasks = select_tasks(&[dir], &[a[1].clone()], &assets)?;
    let task = &tasks[0];
    let trial: u32 = a[2].parse()?;
    let ep = sample_episode(task, &assets, 0, trial)?;
    let mut world = World::build(&assets, &ep.scene, &SimSettings::default())?;
    world.settle(0.4)?;
    let plan = task_plan(task, &assets, &world)?;
    println!("plan {:?}", plan.moves);
    for o in world.objects() {
        let (lo, hi) = world.object_aabb(&o.name)?;
        let pose = world.object_pose(&o.name)?;
        let g = observe::grasp_hint(assets.object(&o.id)?);
        println!(
            "{} {} lo {:.3?} hi {:.3?} pose {:.3?} z {:.3?} grasp {:?}",
            o.name,
            o.id,
            lo.as_slice(),
            hi.as_slice(),
            pose.translation.vector.as_slice(),
            (pose.rotation * nalgebra::Vector3::z()).as_slice(),
            g
        );
    }
    let movers: Vec<String> = plan.moves.iter().map(|m| m.object.clone()).collect();
    let mut p = ExpertPolicy::default();
    p.reset(&EpisodeInfo {
        task: task.id.clone(),
        instruction: ep.instruction.clone(),
        seed: 0,
        trial,
        trial_seed: ep.seed,
        control_hz: 5.0,
        plan: Some(plan.clone()),
    })?;
    let mut scorer = Scorer::new(task, &world)?;
    for step in 0..task.max_steps {
        let obs = observe::observation(&world, step, &ep.instruction, true)?;
        let s = p.act(&obs)?;
        let info = world.step(&Action::EeDelta(s.action))?;
        scorer.update(&world)?;
        if a.len() > 3 && a[3].split(',').any(|k| k.parse::<u32>().ok() == Some(step)) {
            let r = sinkbench_sim::render::Renderer::new(&assets, &world, Default::default())?;
            let cam = sinkbench_sim::render::Camera::bridge_sink(world.base_pose());
            let f = r.render_with(&assets, &world, &cam, &ep.appearance, false)?;
            image::RgbImage::from_raw(f.width, f.height, f.rgb.clone())
                .unwrap()
                .save(format!("/tmp/probe_{step}.png"))?;
        }
        let ee = world.ee_world_position();
        let name = &movers[0];
        let (lo, hi) = world.object_aabb(name)?;
        let op = world.object_pose(name)?;
        let eew = world.base_pose() * world.ee_pose();
        println!(
            "     ee y-axis {:.3?} x-axis {:.3?}",
            (eew.rotation * nalgebra::Vector3::y()).as_slice(),
            (eew.rotation * nalgebra::Vector3::x()).as_slice()
        );
        println!(
            "     obj ({:.3},{:.3},{:.3}) z {:.3?} aabb-c ({:.3},{:.3})",
            op.translation.x,
            op.translation.y,
            op.translation.z,
            (op.rotation * nalgebra::Vector3::z()).as_slice(),
            (lo.x + hi.x) / 2.0,
            (lo.y + hi.y) / 2.0
        );
        let t = p
            .target()
            .map(|t| world.base_pose() * t)
            .map(|t| t.translation.vector)
            .unwrap_or_default();
        println!("{step:3} {:?} tgt ({:.3},{:.3},{:.3}) ee ({:.3},{:.3},{:.3}) a [{:.3},{:.3},{:.3}] clamp {} ikerr {:.4} {:.3} obj_bottom {:.3} contacts {:?} gap {:.3}",
            p.stage(), t.x, t.y, t.z, ee.x, ee.y, ee.z, s.action[0], s.action[1], s.action[2], info.control.clamped, info.control.ik_position_error, info.control.ik_rotation_error, lo.z, world.finger_contacts(name)?, world.gripper_gap());
    }
    println!("{:?}", scorer.finish());
    Ok(())
}
