//! Each step's batch: which training frames it holds, drawn from (seed, step) alone
//! (uniformly, or by phase with `--phase-balance`), robot frames first and then the human
//! videos' share of the batch; with `--shift-px`, each drawn frame's shifted image and chain,
//! built as the step draws them.

use anyhow::Result;
use sinkbench_policies::openvla::ActionTokenizer;
use tokenizers::Tokenizer;

use super::augment;
use super::batch::Example;
use super::data::{self, RawFrame};
use super::recipe::{Sequence, SequenceBuilder};
use super::sequences::{frame_sequence, Split};
use super::TrainOptions;

/// One side of the data (robot or human): its frames and their split.
#[derive(Clone, Copy)]
pub struct Side<'a> {
    /// The frames.
    pub frames: &'a [RawFrame],
    /// Their sequences, training and validation.
    pub split: &'a Split,
}

/// Draws the steps' batches of a run.
pub struct Sampler<'a> {
    opts: &'a TrainOptions,
    side: usize,
    robot: Side<'a>,
    human: Side<'a>,
    n_robot: usize,
    n_human: usize,
    /// Cumulative weights of the robot training frames (`--phase-balance`).
    robot_weights: Option<Vec<f64>>,
    builder: SequenceBuilder<'a>,
    action_tok: ActionTokenizer,
}

/// A step's draw: (human?, index into that side's training frames) per row, and the rows'
/// shifted image and sequence where the shift is not zero.
pub struct Drawn {
    picks: Vec<(bool, usize)>,
    shifted: Vec<Option<(Vec<u8>, Sequence)>>,
}

impl<'a> Sampler<'a> {
    /// The sampler of `opts`'s batches over images of `side` pixels, sequences built with
    /// `tokenizer` (for the shifted frames).
    pub fn new(
        opts: &'a TrainOptions,
        side: usize,
        tokenizer: &'a Tokenizer,
        robot: Side<'a>,
        human: Side<'a>,
    ) -> Result<Self> {
        let n_human = if opts.recipe.uses_human() {
            ((opts.batch as f64) * opts.human_fraction).round() as usize
        } else {
            0
        };
        let robot_weights = (opts.phase_balance > 0.0).then(|| {
            let phases: Vec<String> = robot
                .split
                .train
                .iter()
                .map(|(i, _)| data::phase(&robot.frames[*i].chain))
                .collect();
            data::phase_weights(&phases, opts.phase_balance)
        });
        Ok(Sampler {
            opts,
            side,
            robot,
            human,
            n_robot: opts.batch - n_human,
            n_human,
            robot_weights,
            builder: SequenceBuilder::new(tokenizer)?.with_action_weight(opts.action_weight as f32),
            action_tok: ActionTokenizer::new(tokenizer.get_vocab_size(true) as u32),
        })
    }

    /// Step `step`'s rows.
    pub fn draw(&self, step: usize) -> Result<Drawn> {
        let (opts, human_len) = (self.opts, self.human.split.train.len());
        let (ri, hi) = match &self.robot_weights {
            Some(cum) => data::draw_weighted(
                opts.seed,
                step,
                (self.n_robot, cum),
                (self.n_human, human_len),
            ),
            None => data::draw(
                opts.seed,
                step,
                (self.n_robot, self.robot.split.train.len()),
                (self.n_human, human_len),
            ),
        };
        let picks: Vec<(bool, usize)> = ri
            .iter()
            .map(|&k| (false, k))
            .chain(hi.iter().map(|&k| (true, k)))
            .collect();
        let shifts = augment::draw_shifts(opts.seed, step, picks.len(), opts.shift_px);
        let shifted = picks
            .iter()
            .zip(&shifts)
            .map(|(&p, &s)| -> Result<_> {
                if s.is_zero() {
                    return Ok(None);
                }
                let frame = self.frame(p);
                let image = augment::shift_image(&frame.image, self.side, s)?;
                let chain = augment::shift_chain(&frame.chain, s.in_chain(self.side))?;
                let seq =
                    frame_sequence(opts, &self.builder, &self.action_tok, frame, &chain, p.0)?;
                Ok(Some((image, seq)))
            })
            .collect::<Result<_>>()?;
        Ok(Drawn { picks, shifted })
    }

    /// The batch of a draw: each row's image and sequence, shifted or as collected.
    pub fn examples<'b>(&'b self, drawn: &'b Drawn) -> Vec<Example<'b>> {
        drawn
            .picks
            .iter()
            .zip(&drawn.shifted)
            .map(|(&p, sh)| match sh {
                Some((image, seq)) => Example { image, seq },
                None => Example {
                    image: &self.frame(p).image,
                    seq: &self.training(p).1,
                },
            })
            .collect()
    }

    /// A row's (frame index, sequence).
    fn training(&self, (human, k): (bool, usize)) -> &'a (usize, Sequence) {
        let side = if human { self.human } else { self.robot };
        &side.split.train[k]
    }

    /// A row's frame.
    fn frame(&self, p: (bool, usize)) -> &'a RawFrame {
        let side = if p.0 { self.human } else { self.robot };
        &side.frames[self.training(p).0]
    }
}
