//! Camera views: the task's extra views reach the policy, and visual matching changes only
//! the sink view's picture.

use sinkbench_bench::runner::select_tasks;
use sinkbench_bench::trial::{run_trial, TrialConfig};
use sinkbench_policies::expert::ExpertPolicy;
use sinkbench_policies::{EpisodeInfo, Observation, Policy, PolicyId, Step};

use crate::common::assets;
use crate::fixture;

/// The expert, recording the images it is shown at each step: (name, width, height, digest).
struct Looking {
    expert: ExpertPolicy,
    seen: Vec<Vec<(String, u32, u32, u64)>>,
}

impl Policy for Looking {
    fn id(&self) -> PolicyId {
        PolicyId {
            name: "looking".into(),
            checkpoint: None,
        }
    }
    fn needs_privileged(&self) -> bool {
        true
    }
    fn looks(&self) -> bool {
        true
    }
    fn reasons(&self) -> bool {
        true
    }
    fn reset(&mut self, ep: &EpisodeInfo) -> sinkbench_policies::error::Result<()> {
        self.seen.clear();
        self.expert.reset(ep)
    }
    fn act(&mut self, obs: &Observation) -> sinkbench_policies::error::Result<Step> {
        use std::hash::{Hash, Hasher};
        let digest = |rgb: &[u8]| {
            let mut h = std::collections::hash_map::DefaultHasher::new();
            rgb.hash(&mut h);
            h.finish()
        };
        self.seen.push(
            obs.images
                .iter()
                .map(|i| (i.name.clone(), i.width, i.height, digest(&i.rgb)))
                .collect(),
        );
        self.expert.act(obs)
    }
}

#[test]
fn tasks_add_wrist_and_behind_gripper_views_and_visual_matching_changes_only_the_picture() {
    let tasks = select_tasks(&[fixture("runner_cameras.yaml")], &[], assets()).unwrap();
    let mut looking = Looking {
        expert: ExpertPolicy::default(),
        seen: Vec::new(),
    };
    let plain = run_trial(
        &tasks[0],
        assets(),
        &TrialConfig::default(),
        0,
        0,
        &mut looking,
    )
    .unwrap();
    let seen = std::mem::take(&mut looking.seen);
    assert_eq!(seen.len(), plain.steps as usize);
    for step in &seen {
        let names: Vec<&str> = step.iter().map(|s| s.0.as_str()).collect();
        assert_eq!(names, ["primary", "wrist", "behind_gripper"]);
        assert!(step.iter().all(|s| (s.1, s.2) == (256, 256)));
    }
    let wrist: std::collections::BTreeSet<u64> = seen.iter().map(|s| s[1].3).collect();
    assert!(
        wrist.len() > seen.len() / 2,
        "the wrist view moves with the gripper"
    );
    // The file's default: the wrist view alone.
    run_trial(
        &tasks[1],
        assets(),
        &TrialConfig::default(),
        0,
        0,
        &mut looking,
    )
    .unwrap();
    assert!(looking
        .seen
        .iter()
        .all(|s| s.len() == 2 && s[1].0 == "wrist"));

    // Visual matching: the sink photograph behind the scene changes the sink view, not the
    // other views, and not what happens.
    let config = TrialConfig {
        overlay: Some(std::sync::Arc::new(
            sinkbench_sim::render::Overlay::bridge_sink(&assets().dir).unwrap(),
        )),
        ..TrialConfig::default()
    };
    let matched = run_trial(&tasks[0], assets(), &config, 0, 0, &mut looking).unwrap();
    let seen_matched = std::mem::take(&mut looking.seen);
    assert_eq!(matched.steps, plain.steps);
    assert_eq!(matched.score.score, plain.score.score);
    for (a, b) in seen.iter().zip(&seen_matched) {
        assert_ne!(a[0].3, b[0].3, "the sink view shows the photograph");
        assert_eq!(a[1].3, b[1].3, "the wrist view is unchanged");
    }
}
