//! `sinkbench tasks validate`: parse, resolve, sample and settle every task, and report what
//! a task author needs to fix: layouts that cannot be sampled, objects that fall, slide, or
//! start touching each other.

use rayon::prelude::*;
use sinkbench_sim::{SimAssets, SimSettings, World};

use crate::resolve::{StartPlace, Task};
use crate::sample::sample_episode;

/// Layouts sampled per task.
pub const LAYOUTS: u32 = 20;
/// Simulated time each layout settles for (s).
pub const SETTLE_S: f64 = 1.0;

/// Problems found in one task (empty when it is fine).
#[derive(Clone, Debug)]
pub struct TaskReport {
    /// Task id.
    pub task: String,
    /// One line per problem.
    pub problems: Vec<String>,
}

/// Validates tasks in parallel; the report order follows the task order.
pub fn validate(tasks: &[Task], assets: &SimAssets, layouts: u32) -> Vec<TaskReport> {
    tasks
        .par_iter()
        .map(|t| TaskReport {
            task: t.id.clone(),
            problems: check(t, assets, layouts),
        })
        .collect()
}

fn check(task: &Task, assets: &SimAssets, layouts: u32) -> Vec<String> {
    let mut problems = Vec::new();
    for trial in 0..layouts {
        let ep = match sample_episode(task, assets, 0, trial) {
            Ok(e) => e,
            Err(e) => {
                problems.push(format!("layout {trial}: {e}"));
                break;
            }
        };
        let settled = (|| -> Result<Vec<String>, sinkbench_sim::SimError> {
            let mut w = World::build(assets, &ep.scene, &SimSettings::default())?;
            let start: Vec<_> = ep
                .scene
                .objects
                .iter()
                .map(|o| w.object_pose(&o.name).map(|p| (o.name.clone(), p)))
                .collect::<Result<_, _>>()?;
            let mut found = Vec::new();
            // Objects that start in contact with each other (and are not meant to be stacked).
            for (i, a) in ep.scene.objects.iter().enumerate() {
                for b in &ep.scene.objects[i + 1..] {
                    let stacked = task.objects.iter().any(|o| {
                        (o.name == a.name && o.place == StartPlace::On(b.name.clone()))
                            || (o.name == b.name && o.place == StartPlace::On(a.name.clone()))
                    });
                    if !stacked && w.objects_touch(&a.name, &b.name)? {
                        found.push(format!("`{}` and `{}` overlap", a.name, b.name));
                    }
                }
            }
            w.settle(SETTLE_S)?;
            for (name, p0) in start {
                let p1 = w.object_pose(&name)?;
                let drop = p0.translation.z - p1.translation.z;
                let slide = (p1.translation.vector - p0.translation.vector).xy().norm();
                if drop > 0.02 {
                    found.push(format!(
                        "`{name}` falls {:.0} mm while settling",
                        drop * 1e3
                    ));
                } else if slide > 0.03 {
                    found.push(format!(
                        "`{name}` slides {:.0} mm while settling",
                        slide * 1e3
                    ));
                }
            }
            Ok(found)
        })();
        match settled {
            Ok(found) => problems.extend(found.into_iter().map(|f| format!("layout {trial}: {f}"))),
            Err(e) => problems.push(format!("layout {trial}: {e}")),
        }
    }
    problems
}
