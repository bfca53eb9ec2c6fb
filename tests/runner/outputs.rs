//! What a run writes besides trials.csv: demonstration images, captioned videos, and a
//! manifest that names no machine's folders.

use sinkbench_bench::policy_spec::PolicySpec;
use sinkbench_bench::runner::evaluate;
use sinkbench_bench::trial::TrialConfig;

use crate::common::assets;
use crate::{options, tmp};

#[test]
fn demonstrations_export_with_their_images() {
    let scripted = PolicySpec::new("scripted", None, &[], 30.0).unwrap();
    let out = tmp("images");
    let mut opts = options(out.clone(), 1, 1);
    opts.tasks = vec!["run_pick_cube".into()];
    opts.trial = TrialConfig {
        keep_images: true,
        ..TrialConfig::default()
    };
    let r = evaluate(&opts, &scripted, assets()).unwrap();
    let dir = out.join("images/run_pick_cube/trial000");
    let n = std::fs::read_dir(&dir).unwrap().count();
    assert_eq!(n as u32, r.rows[0].steps, "one image per step");
    let img = image::open(dir.join("step000.png")).unwrap().to_rgb8();
    assert_eq!(img.dimensions(), (256, 256));
    let first = img.get_pixel(0, 0);
    assert!(img.pixels().any(|p| p != first), "a blank image");
    // Each image's step has its record, with the action and the expert's chain.
    let steps = std::fs::read_to_string(out.join("steps.jsonl")).unwrap();
    assert_eq!(steps.lines().count(), n);
    assert!(
        steps.contains("\"subtask\":\"reach the green block\""),
        "{}",
        &steps[..300]
    );
}

#[test]
fn videos_have_one_captioned_frame_per_step() {
    use image::AnimationDecoder;
    let scripted = PolicySpec::new("scripted", None, &[], 30.0).unwrap();
    let out = tmp("video");
    let mut opts = options(out.clone(), 1, 1);
    opts.tasks = vec!["run_pick_cube".into()];
    opts.trial = TrialConfig {
        videos: true,
        ..TrialConfig::default()
    };
    let r = evaluate(&opts, &scripted, assets()).unwrap();
    let gif = out.join("videos/run_pick_cube/trial000.gif");
    let file = std::io::BufReader::new(std::fs::File::open(&gif).unwrap());
    let frames = image::codecs::gif::GifDecoder::new(file)
        .unwrap()
        .into_frames()
        .collect_frames()
        .unwrap();
    assert_eq!(frames.len() as u32, r.rows[0].steps, "one frame per step");
    let (num, den) = frames[0].delay().numer_denom_ms();
    assert_eq!(num / den, 200, "5 Hz");
    let first = frames[0].buffer();
    let last = frames.last().unwrap().buffer();
    assert_eq!(first.dimensions(), (512, 512 + 18 * 7 + 12));
    assert_ne!(first.as_raw(), last.as_raw(), "the arm moved");
    // The caption area holds dark text on white, and it changes with the step.
    let caption = |f: &image::RgbaImage| -> Vec<u8> {
        f.enumerate_pixels()
            .filter(|(_, y, _)| *y >= 512)
            .map(|(_, _, p)| p.0[0])
            .collect()
    };
    assert!(caption(first).iter().any(|&v| v < 80), "no caption text");
    assert_ne!(caption(first), caption(last));
    assert!(
        !out.join("images").exists(),
        "videos do not write the PNGs of --save-images"
    );
}

#[test]
fn the_manifest_records_paths_under_the_working_directory_relative_to_it() {
    use sinkbench_bench::results::manifest::recorded_args;
    let cwd = std::env::temp_dir().join(format!("sinkbench-cwd-{}", std::process::id()));
    std::fs::create_dir_all(&cwd).unwrap();
    let cwd = cwd.canonicalize().unwrap();
    let under = |p: &str| cwd.join(p).to_string_lossy().into_owned();
    let args: Vec<String> = vec![
        under("target/release/sinkbench"),
        "eval".into(),
        "--out".into(),
        under("results/run"),
        format!("--checkpoint={}", under("checkpoints/a")),
        "--suite".into(),
        "/elsewhere/suite.yaml".into(),
        cwd.to_string_lossy().into_owned(),
        "--trials=3".into(),
    ];
    assert_eq!(
        recorded_args(&args, &cwd),
        [
            "target/release/sinkbench",
            "eval",
            "--out",
            "results/run",
            "--checkpoint=checkpoints/a",
            "--suite",
            "/elsewhere/suite.yaml",
            ".",
            "--trials=3",
        ]
    );
}
