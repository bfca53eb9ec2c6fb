//! Scores of a reasoning chain against the ground truth, per step and per trial.
//!
//! - GRIPPER POSITION: pixel distance of the first point to the projected end-effector, on
//!   the steps where that point is in the image (a gripper lifted out of view has no pixel to
//!   state, as ECoT's labels, detected in the image, have none; its projection can lie
//!   hundreds of pixels off the frame).
//! - VISIBLE OBJECTS: precision and recall of the boxes at IoU >= 0.5, a predicted box counting
//!   only for an object whose name it mentions (the head noun of the catalog name or of the
//!   instance name: "a blue plastic bottle" names `bottle`).
//! - MOVE: agreement with the primitive the executed motion implies by ECoT's rule.
//! - SUBTASK: agreement of the subtask's kind with the state classifier's.
//! - Parse rate: the fraction of steps whose chain parsed completely.
//!
//! A policy trained on a shorter chain ([`ChainTags`]) is scored on its own tags: its parse
//! rate asks for those, and a score of a tag it does not write is left out (no box scores for a
//! chain without VISIBLE OBJECTS), not counted as zero.

use serde::{Deserialize, Serialize};

use crate::ecot::{ChainTags, NamedBox, Parsed, Primitive, Tag, CHAIN_SIDE};
use crate::observation::{FrameTruth, TruthBox};
use crate::task::SubtaskKind;

/// IoU at which a box counts as found.
pub const IOU_THRESHOLD: f64 = 0.5;

fn in_frame(p: &[i32; 2]) -> bool {
    (0..CHAIN_SIDE).contains(&p[0]) && (0..CHAIN_SIDE).contains(&p[1])
}

/// The truth one step of reasoning is scored against.
#[derive(Clone, Debug)]
pub struct StepTruth<'a> {
    /// The renderer's truth for the frame the policy saw.
    pub frame: &'a FrameTruth,
    /// The primitive the executed motion implies (known once the trial's states are).
    pub executed_move: Option<Primitive>,
    /// The state classifier's subtask.
    pub subtask: Option<SubtaskKind>,
}

/// Scores of one step.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct StepReasoningScore {
    /// Whether every reasoning tag parsed.
    pub parsed: bool,
    /// Gripper pixel error.
    pub gripper_error_px: Option<f64>,
    /// Box precision.
    pub box_precision: Option<f64>,
    /// Box recall.
    pub box_recall: Option<f64>,
    /// MOVE agrees with the executed motion.
    pub move_agrees: Option<bool>,
    /// SUBTASK agrees with the state.
    pub subtask_agrees: Option<bool>,
}

/// Means over a trial's steps (None where no step had the part).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TrialReasoningScore {
    /// Steps scored.
    pub steps: usize,
    /// Fraction of steps that parsed completely.
    pub parse_rate: f64,
    /// Mean gripper pixel error.
    pub gripper_error_px: Option<f64>,
    /// Mean box precision.
    pub box_precision: Option<f64>,
    /// Mean box recall.
    pub box_recall: Option<f64>,
    /// Fraction of MOVEs that agree.
    pub move_agreement: Option<f64>,
    /// Fraction of SUBTASKs that agree.
    pub subtask_agreement: Option<f64>,
}

/// Intersection over union of two `[x0, y0, x1, y1]` boxes (pixel-inclusive corners).
pub fn iou(a: &[i32; 4], b: &[i32; 4]) -> f64 {
    let area = |r: &[i32; 4]| ((r[2] - r[0] + 1).max(0) as f64) * ((r[3] - r[1] + 1).max(0) as f64);
    let ix = (a[2].min(b[2]) - a[0].max(b[0]) + 1).max(0) as f64;
    let iy = (a[3].min(b[3]) - a[1].max(b[1]) + 1).max(0) as f64;
    let inter = ix * iy;
    let union = area(a) + area(b) - inter;
    if union <= 0.0 {
        0.0
    } else {
        inter / union
    }
}

fn words(s: &str) -> Vec<String> {
    s.to_lowercase()
        .split(|c: char| !c.is_alphanumeric())
        .filter(|w| !w.is_empty())
        .map(|w| w.trim_end_matches('s').to_string())
        .collect()
}

/// Whether a predicted name refers to a truth object.
pub fn names_object(predicted: &str, truth: &TruthBox) -> bool {
    let said = words(predicted);
    let heads = [
        words(&truth.label).pop(),
        words(&truth.name.replace('_', " ")).pop(),
    ];
    heads.iter().flatten().any(|h| said.contains(h))
}

/// Precision and recall of predicted boxes (greedy matching by IoU among name matches).
pub fn box_scores(pred: &[NamedBox], truth: &[TruthBox]) -> (Option<f64>, Option<f64>) {
    let mut pairs: Vec<(f64, usize, usize)> = Vec::new();
    for (i, p) in pred.iter().enumerate() {
        for (j, t) in truth.iter().enumerate() {
            if names_object(&p.name, t) {
                let v = iou(&p.bbox, &t.bbox);
                if v >= IOU_THRESHOLD {
                    pairs.push((v, i, j));
                }
            }
        }
    }
    pairs.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)).then(a.2.cmp(&b.2)));
    let (mut used_p, mut used_t) = (vec![false; pred.len()], vec![false; truth.len()]);
    let mut tp = 0usize;
    for (_, i, j) in pairs {
        if !used_p[i] && !used_t[j] {
            used_p[i] = true;
            used_t[j] = true;
            tp += 1;
        }
    }
    let frac = |n: usize| (n > 0).then(|| tp as f64 / n as f64);
    (frac(pred.len()), frac(truth.len()))
}

/// Scores one step's parsed chain, of a policy that writes `tags`.
pub fn score_step(parsed: &Parsed, truth: &StepTruth<'_>, tags: &ChainTags) -> StepReasoningScore {
    let r = &parsed.reasoning;
    let writes = |t: Tag| tags.tags().contains(&t);
    let gripper_error_px = match (
        r.gripper.as_ref().and_then(|g| g.first()),
        truth.frame.gripper.filter(in_frame),
    ) {
        (Some(p), Some(t)) => {
            let dx = (p[0] - t[0]) as f64;
            let dy = (p[1] - t[1]) as f64;
            Some((dx * dx + dy * dy).sqrt())
        }
        _ => None,
    };
    let (box_precision, box_recall) = match &r.visible_objects {
        Some(b) => box_scores(b, &truth.frame.objects),
        None if writes(Tag::VisibleObjects) => {
            (None, (!truth.frame.objects.is_empty()).then_some(0.0))
        }
        None => (None, None),
    };
    let move_agrees = truth.executed_move.filter(|_| writes(Tag::Move)).map(|m| {
        r.movement
            .as_deref()
            .and_then(Primitive::parse)
            .map(|p| p.folded() == m.folded())
            .unwrap_or(false)
    });
    let subtask_agrees = truth
        .subtask
        .filter(|_| writes(Tag::Subtask))
        .map(|k| r.subtask.as_deref().and_then(SubtaskKind::parse) == Some(k));
    StepReasoningScore {
        parsed: tags.complete(parsed),
        gripper_error_px,
        box_precision,
        box_recall,
        move_agrees,
        subtask_agrees,
    }
}

/// Means over steps.
pub fn score_trial(steps: &[StepReasoningScore]) -> TrialReasoningScore {
    let mean = |v: Vec<f64>| (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64);
    let rate = |v: Vec<bool>| mean(v.into_iter().map(|b| b as u8 as f64).collect());
    TrialReasoningScore {
        steps: steps.len(),
        parse_rate: rate(steps.iter().map(|s| s.parsed).collect()).unwrap_or(0.0),
        gripper_error_px: mean(steps.iter().filter_map(|s| s.gripper_error_px).collect()),
        box_precision: mean(steps.iter().filter_map(|s| s.box_precision).collect()),
        box_recall: mean(steps.iter().filter_map(|s| s.box_recall).collect()),
        move_agreement: rate(steps.iter().filter_map(|s| s.move_agrees).collect()),
        subtask_agreement: rate(steps.iter().filter_map(|s| s.subtask_agrees).collect()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ecot::parse_chain;

    fn truth() -> FrameTruth {
        FrameTruth {
            gripper: Some([100, 40]),
            objects: vec![TruthBox {
                name: "carrot".into(),
                label: "an orange carrot".into(),
                bbox: [29, 83, 82, 135],
                visible_fraction: 1.0,
            }],
        }
    }

    #[test]
    fn a_short_chain_is_scored_on_its_own_tags() {
        let frame = truth();
        let t = StepTruth {
            frame: &frame,
            executed_move: Primitive::parse("move left"),
            subtask: Some(SubtaskKind::Reach),
        };
        let chain = parse_chain(
            "TASK: put the carrot SUBTASK: reach the carrot MOVE: move left GRIPPER POSITION: [103, 44]",
        );
        let short = ChainTags::parse_list("task,subtask,move,gripper").unwrap();
        let s = score_step(&chain, &t, &short);
        assert!(s.parsed);
        assert_eq!(s.gripper_error_px, Some(5.0));
        assert_eq!((s.box_precision, s.box_recall), (None, None));
        assert_eq!((s.move_agrees, s.subtask_agrees), (Some(true), Some(true)));

        // The same text from a policy that should write all eight tags.
        let s = score_step(&chain, &t, &ChainTags::full());
        assert!(!s.parsed);
        assert_eq!(
            s.box_recall,
            Some(0.0),
            "a missing box list misses every object"
        );

        // A chain without MOVE or SUBTASK: not scored on them when they are not its tags,
        // a disagreement when they are.
        let chain = parse_chain("TASK: put the carrot GRIPPER POSITION: [103, 44]");
        let s = score_step(&chain, &t, &ChainTags::parse_list("task,gripper").unwrap());
        assert!(s.parsed);
        assert_eq!((s.move_agrees, s.subtask_agrees), (None, None));
        let s = score_step(&chain, &t, &short);
        assert!(!s.parsed);
        assert_eq!(
            (s.move_agrees, s.subtask_agrees),
            (Some(false), Some(false))
        );
    }

    #[test]
    fn a_gripper_out_of_the_image_has_no_pixel_error() {
        let chain = parse_chain("TASK: put the carrot GRIPPER POSITION: [60, 48]");
        let tags = ChainTags::parse_list("task,gripper").unwrap();
        let error_for = |gripper| {
            let frame = FrameTruth { gripper, ..truth() };
            let t = StepTruth {
                frame: &frame,
                executed_move: None,
                subtask: None,
            };
            score_step(&chain, &t, &tags).gripper_error_px
        };
        // Lifted above the top of the frame: projected 300 px off, not scored.
        assert_eq!(error_for(Some([-14, -325])), None);
        assert_eq!(error_for(Some([60, 256])), None);
        // On the frame's last row and first column: scored.
        assert_eq!(error_for(Some([60, 255])), Some(207.0));
        assert_eq!(error_for(Some([0, 48])), Some(60.0));
        assert_eq!(error_for(None), None);
    }
}
