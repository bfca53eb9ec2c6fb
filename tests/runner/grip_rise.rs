//! The grip-rise expert: it rises while it closes and opens, and still places the toy.

use std::path::Path;

use sinkbench_bench::policy_spec::{ModelSettings, PolicySpec};
use sinkbench_bench::runner::select_tasks;
use sinkbench_bench::trial::{run_trial, RenderMode, TrialConfig};
use sinkbench_policies::expert::ExpertPolicy;

use crate::common::assets;

/// A gripper stage's name and its steps' actions and end-effector heights.
type StageSteps = (String, Vec<([f64; 7], f64)>);

#[test]
fn the_grip_rise_expert_rises_while_it_closes_and_opens_and_still_places_the_toy() {
    let suite = Path::new(env!("CARGO_MANIFEST_DIR")).join("../tasks/compositional.yaml");
    let tasks = select_tasks(&[suite], &["put_bottle_on_plate".into()], assets()).unwrap();
    let config = TrialConfig {
        render: RenderMode::Never,
        ..TrialConfig::default()
    };
    // The steps of each Close and Release stage, in order.
    let gripping = |expert: &mut ExpertPolicy| {
        let o = run_trial(&tasks[0], assets(), &config, 0, 0, expert).unwrap();
        let mut stages: Vec<StageSteps> = Vec::new();
        for r in &o.records {
            let stage = r.info.get("stage").and_then(|s| s.as_str()).unwrap_or("");
            if stage != "Close" && stage != "Release" {
                continue;
            }
            let entry = (r.action, r.state[2]);
            match stages.last_mut() {
                Some((s, steps)) if s == stage => steps.push(entry),
                _ => stages.push((stage.to_string(), vec![entry])),
            }
        }
        (o.score.success, stages)
    };
    let (still_ok, still) = gripping(&mut ExpertPolicy::default());
    let (rise_ok, rising) = gripping(&mut ExpertPolicy::with_grip_rise(0.002));
    assert!(still_ok && rise_ok, "both experts place the bottle");
    let names = |s: &[StageSteps]| -> Vec<String> { s.iter().map(|(n, _)| n.clone()).collect() };
    assert_eq!(names(&rising), ["Close", "Release"]);
    assert_eq!(names(&still), names(&rising));
    for ((_, a), (stage, b)) in still.iter().zip(&rising) {
        assert!(b.len() >= 4, "{stage}: {} steps", b.len());
        assert!(a.iter().all(|(act, _)| act[..6].iter().all(|x| *x == 0.0)));
        assert!(b
            .iter()
            .all(|(act, _)| act[2] == 0.002 && act[..2] == [0.0, 0.0] && act[3..6] == [0.0; 3]));
        // The arm follows: the end effector is higher at the stage's last step than at its first.
        let risen = b.last().unwrap().1 - b[0].1;
        assert!(risen > 0.003, "{stage}: rose {risen} m");
        let stood = a.last().unwrap().1 - a[0].1;
        assert!(
            stood.abs() < 0.002,
            "{stage}: the standard expert moved {stood} m"
        );
    }
    // The command line's value is checked before any trial runs.
    for bad in [-0.001, 0.05, f64::NAN] {
        let settings = ModelSettings {
            grip_rise: bad,
            ..Default::default()
        };
        let e = PolicySpec::with_model("scripted", None, &[], 30.0, &settings)
            .expect_err("refused")
            .to_string();
        assert!(e.contains("--grip-rise") && e.contains("0.01"), "{e}");
    }
}
