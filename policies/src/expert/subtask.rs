//! Which subtask a state is in: a classifier of the privileged state against the task plan.
//!
//! The scripted expert writes its SUBTASK from it, and the runner scores every policy's SUBTASK
//! against it in the same state, so the expert agrees with itself by construction and a
//! learned policy is judged against the same rule. Free-text subtasks ("approach the bowl",
//! "pick up the green object") are read into a [`SubtaskKind`] by their verbs.

use std::collections::BTreeMap;

use crate::observation::Observation;

use super::plan::release_point;
pub use crate::task::SubtaskKind;
use crate::task::{Destination, TaskPlan};

/// Tracks the plan's progress from the state alone.
#[derive(Clone, Debug, Default)]
pub struct SubtaskTracker {
    move_index: usize,
    start_bottom: BTreeMap<String, f64>,
    start_xy: BTreeMap<String, [f64; 2]>,
}

/// Horizontal distance under which an object is over its destination (m).
const OVER: f64 = 0.03;

impl SubtaskTracker {
    /// The current move and subtask kind; call once per step, in order.
    pub fn update(&mut self, plan: &TaskPlan, obs: &Observation) -> (usize, SubtaskKind) {
        let Some(state) = obs.privileged.as_ref() else {
            return (self.move_index, SubtaskKind::Reach);
        };
        for o in &state.objects {
            self.start_bottom
                .entry(o.name.clone())
                .or_insert(o.aabb_lo.z);
            let c = (o.aabb_lo + o.aabb_hi) / 2.0;
            self.start_xy.entry(o.name.clone()).or_insert([c.x, c.y]);
        }
        let ee = (state.base_pose * obs.proprio.ee_pose).translation.vector;
        loop {
            let Some(m) = plan.moves.get(self.move_index) else {
                return (self.move_index, SubtaskKind::Done);
            };
            let last = self.move_index + 1 == plan.moves.len();
            let Ok(o) = state.object(&m.object) else {
                return (self.move_index, SubtaskKind::Reach);
            };
            let c = (o.aabb_lo + o.aabb_hi) / 2.0;
            let lifted = o.aabb_lo.z > self.start_bottom[&m.object] + 0.02;
            let ee_near = (ee.xy() - c.xy()).norm() < 0.04 && ee.z < o.aabb_hi.z + 0.05;
            let target = release_point(state, plan, &m.object, &m.to).ok().flatten();
            let over = target
                .map(|t| (c.xy() - nalgebra::Vector2::new(t[0], t[1])).norm() < OVER + 0.02)
                .unwrap_or(false);
            let moved = {
                let s = self.start_xy[&m.object];
                (c.xy() - nalgebra::Vector2::new(s[0], s[1])).norm() > 0.03
            };
            if o.grasped {
                if m.to == Destination::Hold || !lifted && !over {
                    return (self.move_index, SubtaskKind::Lift);
                }
                return (
                    self.move_index,
                    if over {
                        SubtaskKind::Place
                    } else {
                        SubtaskKind::Carry
                    },
                );
            }
            if over && moved {
                // Released at the destination: opening, then away, then the next move.
                if ee_near && ee.z < o.aabb_hi.z + 0.03 {
                    return (self.move_index, SubtaskKind::Release);
                }
                if !last {
                    self.move_index += 1;
                    continue;
                }
                let away = ee.z > o.aabb_hi.z + 0.06;
                return (
                    self.move_index,
                    if away {
                        SubtaskKind::Done
                    } else {
                        SubtaskKind::Retreat
                    },
                );
            }
            return (
                self.move_index,
                if ee_near {
                    SubtaskKind::Grasp
                } else {
                    SubtaskKind::Reach
                },
            );
        }
    }
}

/// The subtask's text for move `index` of the plan.
pub fn subtask_text(plan: &TaskPlan, index: usize, kind: SubtaskKind) -> String {
    let Some(m) = plan.moves.get(index) else {
        return "done".into();
    };
    let o = plan.label(&m.object);
    let dest = plan.describe(&m.to);
    match kind {
        SubtaskKind::Reach => format!("reach the {o}"),
        SubtaskKind::Grasp => format!("grasp the {o}"),
        SubtaskKind::Lift => format!("lift the {o}"),
        SubtaskKind::Carry => format!("move the {o} {dest}"),
        SubtaskKind::Place => format!("put the {o} {dest}"),
        SubtaskKind::Release => format!("release the {o}"),
        SubtaskKind::Retreat => "retreat from the object".into(),
        SubtaskKind::Done => "done".into(),
    }
}
