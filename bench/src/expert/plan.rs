//! From a task's scoring stages to the scripted expert's plan: every placement predicate
//! (`on`, `in`, `next_to`) becomes a move of its object, in stage order; an object that is only
//! `lifted` is picked and held.

use anyhow::Result;
use sinkbench_policies::expert::{Destination, ObjectInfo, PlannedMove, TaskPlan};
use sinkbench_sim::scene::{
    SINK_BASIN_CENTER, SINK_BASIN_FLOOR, SINK_BASIN_HALF, SINK_POSITION, SINK_SIZE, STOVE_POSITION,
    STOVE_SIZE,
};
use sinkbench_sim::{SimAssets, World};
use sinkbench_tasks::spec::Predicate;
use sinkbench_tasks::Task;

use super::grasp_hint;
use crate::observe::label;

/// The expert's plan for `task` in `world`.
pub fn task_plan(task: &Task, assets: &SimAssets, world: &World) -> Result<TaskPlan> {
    let mut moves: Vec<PlannedMove> = Vec::new();
    let mut lifted: Vec<String> = Vec::new();
    for stage in &task.stages {
        for p in &stage.all {
            let (object, to) = match p {
                Predicate::On { object, target } => (object, Destination::On(target.clone())),
                Predicate::In { object, container } if container == "sink" => (
                    object,
                    Destination::Area {
                        name: "sink".into(),
                        centre: SINK_BASIN_CENTER,
                        half: SINK_BASIN_HALF,
                        floor: SINK_BASIN_FLOOR,
                    },
                ),
                Predicate::In { object, container } => {
                    (object, Destination::Inside(container.clone()))
                }
                Predicate::NextTo {
                    object,
                    reference,
                    max_dist,
                } => (
                    object,
                    Destination::NextTo {
                        reference: reference.clone(),
                        max_dist: *max_dist,
                    },
                ),
                Predicate::Lifted { object, .. } | Predicate::Grasped { object } => {
                    if !lifted.contains(object) {
                        lifted.push(object.clone());
                    }
                    continue;
                }
                _ => continue,
            };
            match moves.iter_mut().find(|m| &m.object == object) {
                Some(m) => m.to = to,
                None => moves.push(PlannedMove {
                    object: object.clone(),
                    to,
                }),
            }
        }
    }
    for object in lifted {
        if !moves.iter().any(|m| m.object == object) {
            moves.push(PlannedMove {
                object,
                to: Destination::Hold,
            });
        }
    }
    let mut objects = Vec::new();
    for o in world.objects() {
        objects.push(ObjectInfo {
            name: o.name.clone(),
            label: label(assets, &o.id),
            grasp: grasp_hint(assets.object(&o.id)?),
        });
    }
    Ok(TaskPlan {
        moves,
        objects,
        // The sink's outer rim is the tallest fixture a carry crosses; 2 cm over it.
        carry_clearance: SINK_POSITION[2] + SINK_SIZE[2] + 0.02,
        keep_out: vec![
            footprint(SINK_POSITION, SINK_SIZE),
            footprint(STOVE_POSITION, STOVE_SIZE),
        ],
        obstacles: world.fixture_aabbs(),
        finger_reach: world.gripper_geometry().finger_reach(),
    })
}

/// The xy rectangle of a fixture centred at `p` with size `s`.
fn footprint(p: [f64; 3], s: [f64; 3]) -> [f64; 4] {
    [
        p[0] - s[0] / 2.0,
        p[1] - s[1] / 2.0,
        p[0] + s[0] / 2.0,
        p[1] + s[1] / 2.0,
    ]
}
