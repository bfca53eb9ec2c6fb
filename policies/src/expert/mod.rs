//! The scripted expert: a privileged policy that solves the suites' tasks through the same
//! Bridge 7-D actions a learned policy sends, and reasons in ECoT's format from the truth.
//!
//! It is the benchmark's proof of solvability, its source of demonstrations and the reference
//! for reasoning scores. It plans each [`PlannedMove`] with [`motion::PickPlace`]; its
//! SUBTASK comes from the state classifier in [`subtask`] that also scores other policies; its
//! GRIPPER POSITION and VISIBLE OBJECTS are the renderer's truth; its MOVE is the primitive its
//! own next three steps imply by ECoT's rule.

pub mod motion;
pub mod plan;
pub mod subtask;

pub use plan::{Destination, GraspHint, ObjectInfo, PlannedMove, TaskPlan};
pub use subtask::{SubtaskKind, SubtaskTracker};

use crate::ecot::{classify_movement, NamedBox, Reasoning};
use crate::error::{PolicyError, Result};
use crate::observation::Observation;
use crate::policy::{EpisodeInfo, Policy, PolicyId, Step};

use motion::{PickPlace, PickPlaceGoal, View};

/// Lift above the grasp before carrying (m): clears the sink's rim from inside the basin.
const LIFT: f64 = 0.10;
/// Height a carried toy's bottom keeps over the top of every other toy (m), as over the
/// sink's rim.
const CARRY_MARGIN: f64 = 0.02;

/// The scripted expert.
#[derive(Clone, Debug, Default)]
pub struct ExpertPolicy {
    plan: Option<TaskPlan>,
    instruction: String,
    control_hz: f64,
    index: usize,
    current: Option<PickPlace>,
    tracker: SubtaskTracker,
    /// The gripper command of the last step, the one before its last change, and the steps
    /// since that change (for the MOVE label).
    last_gripper: Option<f64>,
    gripper_from: f64,
    gripper_steps: u32,
    /// [`motion::MotionParams::grip_rise`].
    grip_rise: f64,
    /// Chance that an episode's first grasp is a deliberate miss ([`motion::Miss`]).
    miss_rate: f64,
    /// This episode's miss, drawn from its trial seed at reset.
    miss: Option<motion::Miss>,
    /// Chance that an episode's first approach aims beside the toy ([`motion::MotionParams::misaim`]).
    misaim_rate: f64,
    /// This episode's misaim, drawn from its trial seed at reset.
    misaim: Option<[f64; 2]>,
}

/// The step-info key set (true) on the steps of a deliberate miss, up to the regrasp that
/// recovers from it: a demonstration keeps the recovery and leaves these steps out.
pub const DELIBERATE_MISS_KEY: &str = "deliberate_miss";
/// The step-info key set (true) once a deliberate miss has lifted the toy after all: that
/// episode shows no recovery.
pub const MISS_CAUGHT_KEY: &str = "miss_caught";
/// The step-info key set (true) on the steps of a misaimed first approach, up to its
/// arrival beside the toy: a demonstration keeps the correction that follows and leaves these
/// steps out.
pub const MISAIM_KEY: &str = "misaimed";
/// Range of a misaimed approach's horizontal offset from the true grasp (m): about the
/// 20 to 40 mm by which the small in-tree policies close beside the toy.
const MISAIM_ASIDE: (f64, f64) = (0.015, 0.04);
/// Largest horizontal offset of a deliberate miss from the true grasp (m).
const MISS_ASIDE: f64 = 0.015;
/// Range of the fingertips' height above the toy's top at a deliberate miss (m).
const MISS_ABOVE_TOP: (f64, f64) = (0.005, 0.025);

impl ExpertPolicy {
    /// The expert that rises `metres` a step while it closes or opens the gripper, instead of
    /// standing still ([`motion::MotionParams::grip_rise`]).
    pub fn with_grip_rise(metres: f64) -> Self {
        ExpertPolicy {
            grip_rise: metres,
            ..Default::default()
        }
    }

    /// This expert, whose first grasp of an episode misses on purpose with chance `rate`
    /// (drawn from the trial seed), then recovers by the regrasp rule ([`motion::Miss`]).
    pub fn with_deliberate_miss(mut self, rate: f64) -> Self {
        self.miss_rate = rate;
        self
    }

    /// The miss of the episode with this trial seed, with chance `rate`: the fingers close
    /// up to [`MISS_ASIDE`] beside the grasp and [`MISS_ABOVE_TOP`] over the toy.
    fn draw_miss(rate: f64, trial_seed: u64) -> Option<motion::Miss> {
        use rand::{Rng, SeedableRng};
        if rate <= 0.0 {
            return None;
        }
        // Its own stream, apart from the layout's: "miss".
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(trial_seed ^ 0x6d69_7373);
        if rng.random::<f64>() >= rate {
            return None;
        }
        let r = MISS_ASIDE * rng.random::<f64>().sqrt();
        let a = std::f64::consts::TAU * rng.random::<f64>();
        Some(motion::Miss {
            aside: [r * a.cos(), r * a.sin()],
            above_top: rng.random_range(MISS_ABOVE_TOP.0..MISS_ABOVE_TOP.1),
        })
    }

    /// This expert, whose first approach of an episode aims beside the toy with chance
    /// `rate` (drawn from the trial seed): it arrives above the wrong spot, then moves over
    /// the toy and grasps ([`motion::MotionParams::misaim`]).
    pub fn with_misaim(mut self, rate: f64) -> Self {
        self.misaim_rate = rate;
        self
    }

    /// The misaim of the episode with this trial seed, with chance `rate`: a horizontal
    /// offset of [`MISAIM_ASIDE`] in a direction drawn uniformly.
    fn draw_misaim(rate: f64, trial_seed: u64) -> Option<[f64; 2]> {
        use rand::{Rng, SeedableRng};
        if rate <= 0.0 {
            return None;
        }
        // Its own stream, apart from the layout's and the miss's: "aim".
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(trial_seed ^ 0x0061_696d);
        if rng.random::<f64>() >= rate {
            return None;
        }
        let r = rng.random_range(MISAIM_ASIDE.0..MISAIM_ASIDE.1);
        let a = std::f64::consts::TAU * rng.random::<f64>();
        Some([r * a.cos(), r * a.sin()])
    }

    /// The motion stage of the current move, for tests and logs.
    pub fn stage(&self) -> Option<motion::Stage> {
        self.current.as_ref().map(|c| c.stage())
    }

    /// The base-frame end-effector target of the current waypoint.
    pub fn target(&self) -> Option<nalgebra::Isometry3<f64>> {
        self.current.as_ref().and_then(|c| c.target())
    }

    fn plan(&self) -> Result<&TaskPlan> {
        self.plan
            .as_ref()
            .ok_or_else(|| PolicyError::Plan("the episode carries no task plan".into()))
    }

    fn next_action(&mut self, obs: &Observation) -> Result<[f64; 7]> {
        let state = obs
            .privileged
            .as_ref()
            .ok_or(PolicyError::NeedsPrivileged {
                policy: "scripted".into(),
            })?;
        let view = View {
            proprio: &obs.proprio,
            state,
        };
        loop {
            if self.current.is_none() {
                let plan = self.plan()?;
                let Some(m) = plan.moves.get(self.index).cloned() else {
                    return Ok([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0]);
                };
                let info = plan.object(&m.object)?;
                let grasp = info.grasp.ok_or_else(|| {
                    PolicyError::Plan(format!("`{}` does not fit the gripper", m.object))
                })?;
                let place = plan::release_point(state, plan, &m.object, &m.to)?;
                // The other toys, where they stand now, are obstacles like the fixtures: the
                // fingers keep clear of them at the grasp, and the carry rises over the
                // tallest of them as over the sink's rim.
                let others = state.objects.iter().filter(|o| o.name != m.object);
                let mut obstacles = plan.obstacles.clone();
                let mut clearance = plan.carry_clearance;
                for o in others {
                    let (lo, hi) = (o.aabb_lo, o.aabb_hi);
                    obstacles.push([lo.x, lo.y, lo.z, hi.x, hi.y, hi.z]);
                    clearance = clearance.max(hi.z + CARRY_MARGIN);
                }
                let params = motion::MotionParams {
                    finger_reach: plan.finger_reach,
                    grip_rise: self.grip_rise,
                    // Only the episode's first grasp misses.
                    miss: self.miss.filter(|_| self.index == 0),
                    misaim: self.misaim.filter(|_| self.index == 0),
                    ..Default::default()
                };
                self.current = Some(PickPlace::with_params(
                    grasp,
                    self.control_hz,
                    PickPlaceGoal {
                        object: m.object.clone(),
                        place,
                        lift: LIFT,
                        hold: 0.0,
                        clearance,
                        obstacles,
                    },
                    params,
                )?);
            }
            let Some(pp) = self.current.as_mut() else {
                continue;
            };
            match pp.act(view)? {
                Some(a) => return Ok(a),
                None => {
                    self.current = None;
                    self.index += 1;
                }
            }
        }
    }

    fn reasoning(&mut self, obs: &Observation, action: &[f64; 7]) -> Result<Reasoning> {
        let plan = self
            .plan
            .clone()
            .ok_or_else(|| PolicyError::Plan("no plan".into()))?;
        let (index, kind) = self.tracker.update(&plan, obs);
        let mut steps: Vec<String> = Vec::new();
        for m in &plan.moves {
            let o = plan.label(&m.object);
            steps.push(format!("pick up the {o}"));
            if m.to != Destination::Hold {
                steps.push(format!("move the {o} {}", plan.describe(&m.to)));
                steps.push(format!("release the {o}"));
            }
        }
        let subtask = subtask::subtask_text(&plan, index, kind);
        let object = plan
            .moves
            .get(index)
            .map(|m| plan.label(&m.object))
            .unwrap_or_default();
        let (why_subtask, why_move) = match kind {
            SubtaskKind::Reach => (
                format!("The {object} is not in the gripper yet. The robot needs to reach it."),
                format!("Move the gripper above the {object}."),
            ),
            SubtaskKind::Grasp => (
                format!("The gripper is at the {object}. It needs to close on it."),
                "Close the gripper around the object.".into(),
            ),
            SubtaskKind::Lift => (
                format!("The {object} is in the gripper. It needs to be lifted."),
                "Move up.".into(),
            ),
            SubtaskKind::Carry | SubtaskKind::Place => (
                format!("The {object} is held. It needs to go to the target location."),
                "Move toward the target location.".into(),
            ),
            SubtaskKind::Release => (
                format!("The {object} is at the target location. It needs to be let go."),
                "Open the gripper.".into(),
            ),
            SubtaskKind::Retreat | SubtaskKind::Done => (
                "The task is complete.".into(),
                "Move away from the object.".into(),
            ),
        };
        // ECoT labels state t+3 - state t. The expert's next three steps head for its
        // waypoint at this step's pace, and stop there.
        let mut diff = [0.0; 7];
        let reach = |a: &[f64], remaining: f64| {
            let step: f64 = a.iter().map(|v| v * v).sum::<f64>().sqrt();
            if step > 1e-9 {
                (remaining / step).min(3.0)
            } else {
                3.0
            }
        };
        let ee = obs.proprio.ee_pose;
        let (kp, kr) = match self.target() {
            Some(t) => (
                reach(
                    &action[..3],
                    (t.translation.vector - ee.translation.vector).norm(),
                ),
                reach(&action[3..6], ee.rotation.angle_to(&t.rotation)),
            ),
            None => (3.0, 3.0),
        };
        for i in 0..6 {
            diff[i] = action[i] * if i < 3 { kp } else { kr };
        }
        // The fingers move for about two steps after the command changes, then rest.
        if self.last_gripper != Some(action[6]) {
            self.gripper_from = self.last_gripper.unwrap_or(obs.proprio.gripper.round());
            self.gripper_steps = 0;
            self.last_gripper = Some(action[6]);
        }
        self.gripper_steps += 1;
        diff[6] = if self.gripper_steps <= 2 {
            action[6] - self.gripper_from
        } else {
            0.0
        };
        let truth = obs.privileged.as_ref().and_then(|p| p.truth.as_ref());
        Ok(Reasoning {
            task: Some(self.instruction.to_lowercase()),
            plan: Some(steps.join(", ")),
            visible_objects: truth.map(|t| {
                t.objects
                    .iter()
                    .map(|b| NamedBox {
                        name: b.label.clone(),
                        bbox: b.bbox,
                    })
                    .collect()
            }),
            subtask_reasoning: Some(why_subtask),
            subtask: Some(subtask),
            move_reasoning: Some(why_move),
            movement: Some(classify_movement(diff).describe()),
            gripper: truth.and_then(|t| t.gripper).map(|g| vec![g]),
        })
    }
}

impl Policy for ExpertPolicy {
    fn id(&self) -> PolicyId {
        PolicyId {
            name: "scripted".into(),
            // The standard expert has no configuration to name; a variant says how it differs.
            checkpoint: {
                let mut parts = Vec::new();
                if self.grip_rise != 0.0 {
                    parts.push(format!("grip-rise {} m", self.grip_rise));
                }
                if self.miss_rate != 0.0 {
                    parts.push(format!("deliberate miss {}", self.miss_rate));
                }
                if self.misaim_rate != 0.0 {
                    parts.push(format!("misaim {}", self.misaim_rate));
                }
                (!parts.is_empty()).then(|| parts.join(", "))
            },
        }
    }

    fn needs_privileged(&self) -> bool {
        true
    }

    fn reasons(&self) -> bool {
        true
    }

    fn reset(&mut self, ep: &EpisodeInfo) -> Result<()> {
        let plan = ep
            .plan
            .clone()
            .ok_or_else(|| PolicyError::Plan(format!("task `{}` came without a plan", ep.task)))?;
        *self = ExpertPolicy {
            plan: Some(plan),
            instruction: ep.instruction.clone(),
            control_hz: ep.control_hz,
            grip_rise: self.grip_rise,
            miss_rate: self.miss_rate,
            miss: Self::draw_miss(self.miss_rate, ep.trial_seed),
            misaim_rate: self.misaim_rate,
            misaim: Self::draw_misaim(self.misaim_rate, ep.trial_seed),
            ..Default::default()
        };
        Ok(())
    }

    fn act(&mut self, obs: &Observation) -> Result<Step> {
        let action = self.next_action(obs)?;
        let reasoning = self.reasoning(obs, &action)?;
        let mut step = Step::action(action);
        if let Some(stage) = self.stage() {
            step.info
                .insert("stage".into(), serde_json::json!(format!("{stage:?}")));
        }
        // Only the first move's plan has a miss (`next_action`), so only it can flag one.
        if let Some(pp) = &self.current {
            if pp.missing() {
                step.info.insert(DELIBERATE_MISS_KEY.into(), true.into());
            }
            if pp.miss_caught() {
                step.info.insert(MISS_CAUGHT_KEY.into(), true.into());
            }
            if pp.misaiming() {
                step.info.insert(MISAIM_KEY.into(), true.into());
            }
        }
        step.raw_text = Some(crate::ecot::format::format_chain(&reasoning));
        step.reasoning = Some(reasoning);
        Ok(step)
    }
}

#[cfg(test)]
mod tests {
    //! The deliberate miss's and the misaim's draws: their chances, bounds and seeds.
    use super::*;

    #[test]
    fn a_miss_is_drawn_with_its_chance_within_its_bounds() {
        assert!((0..200).all(|s| ExpertPolicy::draw_miss(0.0, s).is_none()));
        for s in 0..200 {
            let m = ExpertPolicy::draw_miss(1.0, s).expect("a chance of 1 always misses");
            let r = m.aside[0].hypot(m.aside[1]);
            assert!(r <= MISS_ASIDE, "aside {r}");
            assert!((MISS_ABOVE_TOP.0..MISS_ABOVE_TOP.1).contains(&m.above_top));
        }
        let n = (0..2000)
            .filter(|&s| ExpertPolicy::draw_miss(0.3, s).is_some())
            .count();
        assert!((520..680).contains(&n), "{n} of 2000 at 0.3");
    }

    #[test]
    fn a_misaim_is_drawn_with_its_chance_within_its_ring() {
        assert!((0..200).all(|s| ExpertPolicy::draw_misaim(0.0, s).is_none()));
        let mut quadrants = [0; 4];
        for s in 0..400 {
            let o = ExpertPolicy::draw_misaim(1.0, s).expect("a chance of 1 always misaims");
            let r = o[0].hypot(o[1]);
            assert!((MISAIM_ASIDE.0..MISAIM_ASIDE.1).contains(&r), "aside {r}");
            quadrants[usize::from(o[0] > 0.0) + 2 * usize::from(o[1] > 0.0)] += 1;
        }
        assert!(
            quadrants.iter().all(|&n| n > 70),
            "directions {quadrants:?}"
        );
        let n = (0..2000)
            .filter(|&s| ExpertPolicy::draw_misaim(0.5, s).is_some())
            .count();
        assert!((900..1100).contains(&n), "{n} of 2000 at 0.5");
        // Its own stream: whether an episode misaims does not decide whether it misses.
        let both = (0..2000)
            .filter(|&s| {
                ExpertPolicy::draw_misaim(0.5, s).is_some()
                    && ExpertPolicy::draw_miss(0.5, s).is_some()
            })
            .count();
        assert!((400..600).contains(&both), "{both} of 2000 both");
    }

    #[test]
    fn a_miss_and_a_misaim_follow_their_trial_seed() {
        let miss = |s| ExpertPolicy::draw_miss(1.0, s);
        let aim = |s| ExpertPolicy::draw_misaim(1.0, s);
        assert_eq!(miss(7), miss(7));
        assert_ne!(miss(7), miss(8));
        assert_eq!(aim(7), aim(7));
        assert_ne!(aim(7), aim(8));
    }

    #[test]
    fn the_id_names_a_deliberate_miss() {
        assert_eq!(ExpertPolicy::default().id().checkpoint, None);
        let id = ExpertPolicy::with_grip_rise(0.002)
            .with_deliberate_miss(0.5)
            .with_misaim(0.25)
            .id();
        assert_eq!(
            id.checkpoint.as_deref(),
            Some("grip-rise 0.002 m, deliberate miss 0.5, misaim 0.25")
        );
    }
}
