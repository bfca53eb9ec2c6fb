//! ECoT's formats: the formatter and parser round-trip, the parser reads the released
//! checkpoint's real output (objects last, one gripper point, truncation), never panics on any
//! text, and the movement primitives, action tokens and prompts match the reference.

use proptest::prelude::*;
use sinkbench_policies::ecot::format::{format_chain, format_with_action};
use sinkbench_policies::ecot::prompt::{ecot_prompt, openvla_prompt};
use sinkbench_policies::ecot::{
    classify_movement, label_primitives, parse_chain, NamedBox, Primitive, Reasoning, Tag,
};
use sinkbench_policies::geometry::euler_to_rotation;
use sinkbench_policies::openvla::{ActionTokenizer, BRIDGE_ORIG};

fn checkpoint_output() -> String {
    std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../tests/fixtures/ecot/checkpoint_output.txt"
    ))
    .unwrap()
}

fn full_chain() -> Reasoning {
    Reasoning {
        task: Some("put the carrot on the plate".into()),
        plan: Some("pick up the carrot, move the carrot to the plate, release the carrot".into()),
        visible_objects: Some(vec![
            NamedBox {
                name: "a silver bowl".into(),
                bbox: [134, 134, 182, 177],
            },
            NamedBox {
                name: "burners".into(),
                bbox: [92, 94, 127, 120],
            },
        ]),
        subtask_reasoning: Some("The carrot is not grasped yet.".into()),
        subtask: Some("reach the carrot".into()),
        move_reasoning: Some("Move towards the carrot.".into()),
        movement: Some("move left down".into()),
        gripper: Some(vec![
            [157, 89],
            [157, 89],
            [157, 95],
            [159, 100],
            [161, 105],
        ]),
    }
}

#[test]
fn training_format_matches_the_released_code() {
    let text = format_with_action(&full_chain());
    assert_eq!(
        text,
        "TASK: put the carrot on the plate PLAN: pick up the carrot, move the carrot to the plate, \
         release the carrot VISIBLE OBJECTS: a silver bowl [134, 134, 182, 177], burners [92, 94, \
         127, 120] SUBTASK REASONING: The carrot is not grasped yet. SUBTASK: reach the carrot \
         MOVE REASONING: Move towards the carrot. MOVE: move left down GRIPPER POSITION: [157, 89, \
         157, 89, 157, 95, 159, 100, 161, 105] ACTION:"
    );
}

#[test]
fn formatter_then_parser_round_trips() {
    let r = full_chain();
    let p = parse_chain(&format_chain(&r));
    assert_eq!(p.reasoning, r);
    assert!(p.complete(), "{p:?}");
    assert_eq!(p.order, Tag::REASONING.to_vec());
}

#[test]
fn parser_reads_the_released_checkpoint_output() {
    let p = parse_chain(&checkpoint_output());
    let r = &p.reasoning;
    assert_eq!(
        r.task.as_deref(),
        Some("move the green object in the silver bowl.")
    );
    assert_eq!(r.subtask.as_deref(), Some("approach the bowl"));
    assert_eq!(r.movement.as_deref(), Some("move left"));
    assert_eq!(r.gripper, Some(vec![[148, 118]]));
    let boxes = r.visible_objects.as_ref().unwrap();
    let names: Vec<&str> = boxes.iter().map(|b| b.name.as_str()).collect();
    assert_eq!(
        names,
        [
            "a blue plastic fork",
            "a green object a yellow ball",
            "burners",
            "a silver bowl",
            "... the stove"
        ]
    );
    assert_eq!(boxes[3].bbox, [134, 134, 182, 177]);
    // The checkpoint's order: objects after the gripper, as 814 of 817 real outputs have it.
    assert_eq!(
        p.order,
        [
            Tag::Task,
            Tag::Plan,
            Tag::SubtaskReasoning,
            Tag::Subtask,
            Tag::MoveReasoning,
            Tag::Move,
            Tag::GripperPosition,
            Tag::VisibleObjects,
            Tag::Action
        ]
    );
    assert!(p.action_text.is_some());
    assert!(p.complete(), "{p:?}");
}

#[test]
fn truncated_output_is_read_as_far_as_it_goes() {
    let text = checkpoint_output();
    let cut = &text[..text.find("MOVE: move left").unwrap() + 10];
    let p = parse_chain(cut);
    assert_eq!(p.reasoning.subtask.as_deref(), Some("approach the bowl"));
    assert_eq!(p.reasoning.movement.as_deref(), Some("move"));
    assert_eq!(p.missing, vec![Tag::VisibleObjects, Tag::GripperPosition]);
    assert!(!p.complete());
    // A box cut in the middle is malformed, not a panic.
    let p = parse_chain("VISIBLE OBJECTS: a bowl [1, 2, 3");
    assert!(p.malformed.contains(&Tag::VisibleObjects));
    assert_eq!(p.reasoning.visible_objects, Some(vec![]));
}

#[test]
fn sentence_style_moves_parse_to_primitives() {
    let cases = [
        ("move left", [0, 1, 0, 0, 0, 0, 0]),
        ("Move left.", [0, 1, 0, 0, 0, 0, 0]),
        ("move forward down", [1, 0, -1, 0, 0, 0, 0]),
        ("move up, open gripper", [0, 0, 1, 0, 0, 0, 1]),
        ("close gripper", [0, 0, 0, 0, 0, 0, -1]),
        ("Stop.", [0; 7]),
        (
            "Move right up, while keeping the gripper closed.",
            [0, -1, 1, 0, 0, 0, 0],
        ),
        ("tilt up, rotate counterclockwise", [0, 0, 0, 1, 0, 1, 0]),
        (
            "move down, tilt down, rotate clockwise",
            [0, 0, -1, -1, 0, -1, 0],
        ),
    ];
    for (text, v) in cases {
        assert_eq!(Primitive::parse(text), Some(Primitive(v)), "{text}");
    }
    assert_eq!(Primitive::parse("the weather is nice"), None);
    for (text, _) in cases
        .iter()
        .filter(|(t, _)| t.chars().next().unwrap().is_lowercase())
    {
        assert_eq!(Primitive::parse(text).unwrap().describe(), *text);
    }
}

#[test]
fn ecot_labelling_rule() {
    // Below threshold: stop. Large xyz is rescaled to L1 0.09 first: 0.2 forward, 0.05 left
    // becomes 0.072 / 0.018, so only forward fires.
    assert_eq!(
        classify_movement([0.02, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]).describe(),
        "stop"
    );
    assert_eq!(
        classify_movement([0.2, 0.05, 0.0, 0.0, 0.0, 0.0, 0.0]).describe(),
        "move forward"
    );
    assert_eq!(
        classify_movement([0.04, 0.04, 0.0, 0.0, 0.0, 0.0, 0.0]).describe(),
        "move forward left"
    );
    // The rescaling means three axes never fire together: equal parts land on the threshold.
    assert_eq!(
        classify_movement([0.04, 0.04, -0.04, 0.0, 0.0, 0.0, 0.0]).describe(),
        "stop"
    );
    // Rotations are divided by 10: 0.5 rad of yaw fires, 0.2 does not; pitch reads as tilt.
    assert_eq!(
        classify_movement([0.0, 0.0, 0.0, 0.0, 0.0, 0.5, 0.0]).describe(),
        "rotate counterclockwise"
    );
    assert_eq!(
        classify_movement([0.0, 0.0, 0.0, 0.0, 0.0, 0.2, 0.0]).describe(),
        "stop"
    );
    assert_eq!(
        classify_movement([0.0, 0.0, 0.0, 0.0, -0.4, 0.0, 0.0]).describe(),
        "tilt down"
    );
    assert_eq!(
        classify_movement([0.0, 0.0, 0.05, 0.0, 0.0, 0.0, -1.0]).describe(),
        "move up, close gripper"
    );
    // From states: t+3 minus t, the last label repeated.
    let states: Vec<_> = (0..6)
        .map(|t| {
            let p = nalgebra::Isometry3::from_parts(
                nalgebra::Translation3::new(0.3 + 0.02 * t as f64, 0.0, 0.1),
                euler_to_rotation(0.0, 0.5, 0.0),
            );
            (p, 1.0)
        })
        .collect();
    let labels = label_primitives(&states);
    assert_eq!(labels.len(), 6);
    assert_eq!(labels[0].describe(), "move forward");
    assert_eq!(
        labels[4].describe(),
        "stop",
        "0.02 m over the last window is below threshold"
    );
    assert_eq!(labels[5], labels[4]);
}

#[test]
fn action_tokens_and_unnormalization_match_openvla() {
    let t = ActionTokenizer::default();
    assert_eq!(t.centres().len(), 255);
    assert_eq!(t.decode(t.encode(0.0)), 0.0);
    assert!((t.decode(t.encode(1.0)) - 0.996078431372549).abs() < 1e-15);
    // Every token decodes to a centre that encodes back to the same token, but the first: a
    // value of exactly 1 digitizes past the last bin and decodes to the last centre.
    assert_eq!(t.decode(t.first_id()), t.decode(t.first_id() + 1));
    for id in t.first_id() + 1..t.vocab_size {
        let v = t.decode(id);
        assert_eq!(t.encode(v), id, "token {id} -> {v}");
    }
    // 0.5 (a + 1)(q99 - q01) + q01 on the arm, the gripper raw.
    let ids = [
        t.encode(-1.0),
        t.encode(1.0),
        t.encode(0.0),
        t.encode(0.0),
        t.encode(0.0),
        t.encode(0.0),
        t.encode(1.0),
    ];
    let a = BRIDGE_ORIG.decode_tokens(&t, &ids);
    let expect0 = 0.5 * (t.decode(ids[0]) + 1.0) * (BRIDGE_ORIG.q99[0] - BRIDGE_ORIG.q01[0])
        + BRIDGE_ORIG.q01[0];
    assert_eq!(a[0], expect0);
    assert!(a[0] < BRIDGE_ORIG.q01[0] + 0.001 && a[1] > BRIDGE_ORIG.q99[1] - 0.001);
    assert_eq!(a[6], 0.996078431372549);
}

#[test]
fn prompts_match_the_reference_strings() {
    assert_eq!(
        openvla_prompt("Put the Carrot on the plate"),
        "In: What action should the robot take to put the carrot on the plate?\nOut:"
    );
    assert_eq!(
        ecot_prompt("move the green object in the silver bowl"),
        "A chat between a curious user and an artificial intelligence assistant. The assistant \
         gives helpful, detailed, and polite answers to the user's questions. USER: What action \
         should the robot take to move the green object in the silver bowl? ASSISTANT: TASK:"
    );
    assert!(checkpoint_output()
        .contains(&ecot_prompt("move the green object in the silver bowl")[..200]));
}

fn value() -> impl Strategy<Value = String> {
    // Values the formatter can write: words without tags or brackets.
    "[a-z][a-z ,.]{0,30}[a-z.]".prop_map(|s| s)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 2000, ..ProptestConfig::default() })]

    /// The parser never panics, whatever the text (a bounded fuzz run in CI).
    #[test]
    fn parser_never_panics(s in "\\PC{0,300}") {
        let _ = parse_chain(&s);
        let _ = Primitive::parse(&s);
    }

    /// Nor on text built from tag fragments, brackets and digits, which reach the odd paths.
    #[test]
    fn parser_never_panics_on_tag_soup(parts in prop::collection::vec(prop::sample::select(vec![
        "TASK:", "SUBTASK:", "SUBTASK REASONING:", "MOVE:", "GRIPPER POSITION:", "VISIBLE OBJECTS:",
        "ACTION:", "[", "]", ",", " ", "12", "-3", "99999999999999999999", "a bowl", "é", "ASSISTANT:",
    ]), 0..40)) {
        let s: String = parts.concat();
        let p = parse_chain(&s);
        prop_assert!(p.order.len() <= Tag::ALL.len());
    }

    /// Any chain the formatter writes parses back to itself.
    #[test]
    fn any_formatted_chain_round_trips(
        task in value(), plan in value(), sub in value(), mv in value(),
        boxes in prop::collection::vec(("[a-z]{1,8}( [a-z]{1,8})?", prop::array::uniform4(0i32..256)), 0..5),
        pts in prop::collection::vec(prop::array::uniform2(0i32..256), 1..6),
    ) {
        let r = Reasoning {
            task: Some(task), plan: Some(plan),
            visible_objects: Some(boxes.into_iter().map(|(name, bbox)| NamedBox { name, bbox }).collect()),
            subtask_reasoning: Some(sub.clone()), subtask: Some(sub),
            move_reasoning: Some(mv.clone()), movement: Some(mv),
            gripper: Some(pts),
        };
        let back = parse_chain(&format_chain(&r)).reasoning;
        prop_assert_eq!(back, r);
    }
}
