//! Reasoning scores: perfect for the expert, and tracking a known shift of its chain.

use std::path::Path;

use sinkbench_bench::runner::select_tasks;
use sinkbench_bench::trial::{run_trial, TrialConfig};
use sinkbench_policies::expert::ExpertPolicy;
use sinkbench_policies::{EpisodeInfo, Observation, Policy, PolicyId, Step};

use crate::common::assets;

/// The expert with its gripper point and boxes moved 20 px to the right.
struct Shifted(ExpertPolicy);

impl Policy for Shifted {
    fn id(&self) -> PolicyId {
        PolicyId {
            name: "shifted".into(),
            checkpoint: None,
        }
    }
    fn needs_privileged(&self) -> bool {
        true
    }
    fn reasons(&self) -> bool {
        true
    }
    fn reset(&mut self, ep: &EpisodeInfo) -> sinkbench_policies::error::Result<()> {
        self.0.reset(ep)
    }
    fn act(&mut self, obs: &Observation) -> sinkbench_policies::error::Result<Step> {
        let mut s = self.0.act(obs)?;
        let r = s.reasoning.as_mut().unwrap();
        for g in r.gripper.iter_mut().flatten() {
            g[0] += 20;
        }
        for b in r.visible_objects.iter_mut().flatten() {
            b.bbox[0] += 20;
            b.bbox[2] += 20;
        }
        s.raw_text = None;
        Ok(s)
    }
}

#[test]
fn reasoning_scores_are_perfect_for_the_expert_and_track_a_shift() {
    // A suite task whose objects the camera sees: the bottle in front of the sink, the plate in it.
    let suite = Path::new(env!("CARGO_MANIFEST_DIR")).join("../tasks/compositional.yaml");
    let tasks = select_tasks(&[suite], &["put_bottle_on_plate".into()], assets()).unwrap();
    let config = TrialConfig::default();
    let mut expert = ExpertPolicy::default();
    let e = run_trial(&tasks[0], assets(), &config, 0, 0, &mut expert).unwrap();
    let er = e.reasoning.unwrap();
    assert_eq!(er.parse_rate, 1.0);
    assert_eq!(er.gripper_error_px, Some(0.0));
    assert_eq!((er.box_precision, er.box_recall), (Some(1.0), Some(1.0)));
    assert_eq!(er.subtask_agreement, Some(1.0));
    assert!(er.move_agreement.unwrap() > 0.5, "{er:?}");
    // The bottle is about 45 px wide in the policy image: shifted by 20 px its box no longer
    // overlaps by half; the wider plate's still does.
    let mut shifted = Shifted(ExpertPolicy::default());
    let s = run_trial(&tasks[0], assets(), &config, 0, 0, &mut shifted).unwrap();
    let sr = s.reasoning.unwrap();
    assert_eq!(sr.gripper_error_px, Some(20.0));
    assert!(
        sr.box_recall.unwrap() < 1.0 && sr.box_precision.unwrap() < 1.0,
        "{sr:?}"
    );
    assert_eq!(
        sr.subtask_agreement,
        Some(1.0),
        "the subtask is not shifted"
    );
    assert_eq!(s.score.score, e.score.score, "the actions are the expert's");
}
