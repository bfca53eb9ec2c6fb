//! Judging a running episode against a task's stages, with partial credit.
//!
//! Stages are ordered. An intermediate stage is reached the first time all its predicates hold
//! (after the stages before it); the last stage, success, is judged at the episode's end or at
//! first achievement, as the task says. The score is the credit of the last stage reached. A
//! toy resting on its target or in its container counts only when released and still for
//! [`STILL_STEPS`] control steps, so a toy held above the plate is not placed.

use std::collections::BTreeMap;

use nalgebra::{Isometry3, Vector3};
use sinkbench_sim::scene::{SINK_BASIN_CENTER, SINK_BASIN_HALF, SINK_RIM};
use sinkbench_sim::{SimError, World};

use crate::resolve::{Stage, Task};
use crate::spec::{Judge, Predicate};

/// Control steps (0.2 s each) a toy must stay released and still to count as placed.
pub const STILL_STEPS: u32 = 3;
/// Speed under which a toy counts as still (m/s).
const STILL_SPEED: f64 = 0.02;

/// When a stage was first reached, and whether it held at the end.
#[derive(Clone, Debug, PartialEq)]
pub struct StageRecord {
    /// Stage name.
    pub name: String,
    /// Credit of the stage.
    pub credit: f64,
    /// Control step at which it was first reached.
    pub first_step: Option<u32>,
    /// Whether its predicates held at the last step.
    pub held_at_end: bool,
}

/// The outcome of a trial.
#[derive(Clone, Debug, PartialEq)]
pub struct TrialScore {
    /// Credit: 0, a stage's partial credit, or 1.
    pub score: f64,
    /// Whether the last stage counted.
    pub success: bool,
    /// Name of the last stage reached, if any.
    pub stage_reached: Option<String>,
    /// Every stage, for auditing partial credit.
    pub stages: Vec<StageRecord>,
}

#[derive(Clone, Debug, Default)]
struct ObjectTrack {
    start: Option<Isometry3<f64>>,
    start_bottom: f64,
    still_steps: u32,
    touched: bool,
}

/// Scores one trial step by step.
#[derive(Clone, Debug)]
pub struct Scorer {
    stages: Vec<Stage>,
    judge: Judge,
    records: Vec<StageRecord>,
    tracks: BTreeMap<String, ObjectTrack>,
    step: u32,
}

impl Scorer {
    /// A scorer for `task`, reading the objects' start state from `world`.
    pub fn new(task: &Task, world: &World) -> Result<Self, SimError> {
        let mut tracks = BTreeMap::new();
        for o in world.objects() {
            let (lo, _) = world.object_aabb(&o.name)?;
            tracks.insert(
                o.name.clone(),
                ObjectTrack {
                    start: Some(world.object_pose(&o.name)?),
                    start_bottom: lo.z,
                    ..Default::default()
                },
            );
        }
        Ok(Self {
            records: task
                .stages
                .iter()
                .map(|s| StageRecord {
                    name: s.name.clone(),
                    credit: s.credit,
                    first_step: None,
                    held_at_end: false,
                })
                .collect(),
            stages: task.stages.clone(),
            judge: task.judge,
            tracks,
            step: 0,
        })
    }

    /// Updates with the world after a control step; true when the task is done early
    /// (success judged at first achievement).
    pub fn update(&mut self, world: &World) -> Result<bool, SimError> {
        self.step += 1;
        for (name, t) in self.tracks.iter_mut() {
            let contacts = world.finger_contacts(name)?;
            let held = contacts.iter().any(|c| *c);
            t.touched |= held;
            let still = !held && world.object_speed(name)? < STILL_SPEED;
            t.still_steps = if still { t.still_steps + 1 } else { 0 };
        }
        let mut previous_reached = true;
        for i in 0..self.stages.len() {
            let holds = self.stages[i]
                .all
                .iter()
                .map(|p| self.eval(p, world))
                .collect::<Result<Vec<_>, _>>()?
                .into_iter()
                .all(|b| b);
            let r = &mut self.records[i];
            r.held_at_end = holds;
            if holds && previous_reached && r.first_step.is_none() {
                r.first_step = Some(self.step);
            }
            previous_reached = r.first_step.is_some();
        }
        let last = self
            .records
            .last()
            .map(|r| r.first_step.is_some())
            .unwrap_or(false);
        Ok(self.judge == Judge::First && last)
    }

    /// The score after the last step.
    pub fn finish(&self) -> TrialScore {
        let n = self.records.len();
        let mut best: Option<usize> = None;
        for (i, r) in self.records.iter().enumerate() {
            let ordered = self.records[..i].iter().all(|p| p.first_step.is_some());
            let counts = if i + 1 == n && self.judge == Judge::End {
                r.held_at_end && ordered
            } else {
                r.first_step.is_some()
            };
            if counts {
                best = Some(i);
            }
        }
        TrialScore {
            score: best.map(|i| self.records[i].credit).unwrap_or(0.0),
            success: best == Some(n - 1),
            stage_reached: best.map(|i| self.records[i].name.clone()),
            stages: self.records.clone(),
        }
    }

    fn eval(&self, p: &Predicate, w: &World) -> Result<bool, SimError> {
        let track = |name: &str| self.tracks.get(name).cloned().unwrap_or_default();
        let still = |name: &str| track(name).still_steps >= STILL_STEPS;
        Ok(match p {
            Predicate::Grasped { object } => w.finger_contacts(object)? == [true, true],
            Predicate::Lifted { object, height } => {
                w.object_aabb(object)?.0.z >= track(object).start_bottom + height
            }
            Predicate::On { object, target } => {
                let (olo, _) = w.object_aabb(object)?;
                let (tlo, thi) = w.object_aabb(target)?;
                let c = w.object_pose(object)?.translation.vector;
                w.objects_touch(object, target)?
                    && olo.z > tlo.z + 0.5 * (thi.z - tlo.z).min(0.02)
                    && inside_xy(c, tlo, thi, 0.0)
                    && still(object)
            }
            Predicate::In { object, container } => {
                let (olo, ohi) = w.object_aabb(object)?;
                let c = (olo + ohi) / 2.0;
                let inside = if container == "sink" {
                    let [bx, by] = SINK_BASIN_CENTER;
                    let [hx, hy] = SINK_BASIN_HALF;
                    (c.x - bx).abs() < hx + 0.02
                        && (c.y - by).abs() < hy + 0.02
                        && olo.z < SINK_RIM - 0.015
                } else {
                    let (clo, chi) = w.object_aabb(container)?;
                    inside_xy(c, clo, chi, 0.005) && olo.z < chi.z && olo.z >= clo.z - 0.005
                };
                inside && still(object)
            }
            Predicate::NextTo {
                object,
                reference,
                max_dist,
            } => {
                let (alo, ahi) = w.object_aabb(object)?;
                let (blo, bhi) = w.object_aabb(reference)?;
                let gap_x = (blo.x - ahi.x).max(alo.x - bhi.x).max(0.0);
                let gap_y = (blo.y - ahi.y).max(alo.y - bhi.y).max(0.0);
                (gap_x * gap_x + gap_y * gap_y).sqrt() <= *max_dist && still(object)
            }
            Predicate::Upright { object } => {
                let up = w.object_pose(object)?.rotation * Vector3::z();
                up.z >= 15f64.to_radians().cos()
            }
            Predicate::Moved { object } => displacement(&track(object), w, object)? > 0.02,
            Predicate::Untouched { object } => {
                !track(object).touched && displacement(&track(object), w, object)? < 0.01
            }
        })
    }
}

fn inside_xy(c: Vector3<f64>, lo: Vector3<f64>, hi: Vector3<f64>, shrink: f64) -> bool {
    c.x > lo.x + shrink && c.x < hi.x - shrink && c.y > lo.y + shrink && c.y < hi.y - shrink
}

fn displacement(t: &ObjectTrack, w: &World, name: &str) -> Result<f64, SimError> {
    let now = w.object_pose(name)?.translation.vector;
    Ok(t.start
        .map(|s| (now - s.translation.vector).norm())
        .unwrap_or(0.0))
}
