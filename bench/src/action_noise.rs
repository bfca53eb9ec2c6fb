//! Noise injected into a demonstrator's actions, labelled clean (DART, Laskey et al. 2017).
//!
//! Where it sits in the data flow: `collect --action-noise M` wraps the scripted expert in
//! [`NoisyDemonstrator`]. The world executes the expert's action with Gaussian noise on its
//! translation, so the episode wanders off the expert's own path (a descent a few millimetres
//! deep or aside, a close that drifts), and the expert, which reads the state afresh every
//! step, corrects. The frame's action label is the expert's clean action, kept in the step's
//! info under [`LABEL_KEY`] and read back by `collect::episode_of`. A policy trained on such
//! episodes has seen the states its own small errors lead to and what undoes them, which a
//! noise-free demonstrator never shows.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use sinkbench_policies::error::Result;
use sinkbench_policies::{EpisodeInfo, Observation, Policy, PolicyId, Step};

use crate::collect::gaussian;

/// The step-info key of the clean action a noisy step was labelled with.
pub const LABEL_KEY: &str = "label_action";

/// The largest `--action-noise` (m a step, standard deviation): 1 cm, a quarter of the
/// expert's 4 cm steps.
pub const MAX_ACTION_NOISE: f64 = 0.01;

/// Wraps a demonstrator: its translation is executed with noise, its clean action kept as the
/// label.
pub struct NoisyDemonstrator<P> {
    inner: P,
    sigma: f64,
    rng: ChaCha8Rng,
}

impl<P: Policy> NoisyDemonstrator<P> {
    /// `inner` with `sigma` metres (standard deviation) of noise on each step's x, y and z
    /// (0: `inner` as it is, its steps untouched).
    pub fn new(inner: P, sigma: f64) -> Self {
        NoisyDemonstrator {
            inner,
            sigma,
            rng: ChaCha8Rng::seed_from_u64(0),
        }
    }
}

impl<P: Policy> Policy for NoisyDemonstrator<P> {
    fn id(&self) -> PolicyId {
        let mut id = self.inner.id();
        if self.sigma == 0.0 {
            return id;
        }
        id.checkpoint = Some(match id.checkpoint {
            Some(c) => format!("{c}, action noise {} m", self.sigma),
            None => format!("action noise {} m", self.sigma),
        });
        id
    }

    fn needs_privileged(&self) -> bool {
        self.inner.needs_privileged()
    }

    fn looks(&self) -> bool {
        self.inner.looks()
    }

    fn reasons(&self) -> bool {
        self.inner.reasons()
    }

    fn chain_tags(&self) -> sinkbench_policies::ecot::ChainTags {
        self.inner.chain_tags()
    }

    fn reset(&mut self, episode: &EpisodeInfo) -> Result<()> {
        // Its own stream per trial, apart from the layout's: "dart".
        self.rng = ChaCha8Rng::seed_from_u64(episode.trial_seed ^ 0x6461_7274);
        self.inner.reset(episode)
    }

    fn act(&mut self, obs: &Observation) -> Result<Step> {
        let mut step = self.inner.act(obs)?;
        if self.sigma == 0.0 {
            return Ok(step);
        }
        let clean = step.action;
        for v in &mut step.action[..3] {
            *v += self.sigma * gaussian(&mut self.rng);
        }
        step.info.insert(LABEL_KEY.into(), serde_json::json!(clean));
        Ok(step)
    }
}

/// The action a recorded step is labelled with: the clean one a [`NoisyDemonstrator`] kept,
/// or the executed one.
pub fn label_of(
    executed: &[f64; 7],
    info: &std::collections::BTreeMap<String, serde_json::Value>,
) -> [f64; 7] {
    info.get(LABEL_KEY)
        .and_then(|v| serde_json::from_value::<[f64; 7]>(v.clone()).ok())
        .unwrap_or(*executed)
}

/// Checks an `--action-noise` value.
pub fn check(sigma: f64) -> anyhow::Result<()> {
    if !(0.0..=MAX_ACTION_NOISE).contains(&sigma) {
        anyhow::bail!(
            "--action-noise {sigma}: must be between 0 and {MAX_ACTION_NOISE} m a step\nhint: 0.004 moves each step about 4 mm off the expert's"
        );
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use sinkbench_policies::fakes::ZeroPolicy;
    use sinkbench_policies::CameraImage;

    /// What [`ZeroPolicy`] sends every step: still, the gripper open.
    const CLEAN: [f64; 7] = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0];

    fn episode(trial_seed: u64) -> EpisodeInfo {
        EpisodeInfo {
            task: "t".into(),
            instruction: "pick up the carrot".into(),
            seed: 0,
            trial: 0,
            trial_seed,
            control_hz: 5.0,
            plan: None,
        }
    }

    fn obs() -> Observation {
        let image = CameraImage {
            name: "primary".into(),
            width: 1,
            height: 1,
            rgb: vec![0; 3],
        };
        Observation::from_camera(0, "pick up the carrot", image)
    }

    /// The executed actions of `n` steps of a trial with this seed.
    fn run(sigma: f64, trial_seed: u64, n: usize) -> Vec<Step> {
        let mut p = NoisyDemonstrator::new(ZeroPolicy, sigma);
        p.reset(&episode(trial_seed)).unwrap();
        (0..n).map(|_| p.act(&obs()).unwrap()).collect()
    }

    #[test]
    fn the_world_gets_noisy_translation_and_the_label_stays_clean() {
        let steps = run(0.004, 7, 2000);
        let mut sq = 0.0;
        for s in &steps {
            assert_eq!(label_of(&s.action, &s.info), CLEAN);
            assert_eq!(
                s.action[3..],
                CLEAN[3..],
                "rotation and gripper are not perturbed"
            );
            sq += s.action[..3].iter().map(|v| v * v).sum::<f64>();
        }
        let std = (sq / (3.0 * steps.len() as f64)).sqrt();
        assert!((std - 0.004).abs() < 0.0003, "noise std {std}");
    }

    #[test]
    fn the_noise_follows_the_trial_seed_alone() {
        let a: Vec<[f64; 7]> = run(0.004, 7, 20).iter().map(|s| s.action).collect();
        let b: Vec<[f64; 7]> = run(0.004, 7, 20).iter().map(|s| s.action).collect();
        let c: Vec<[f64; 7]> = run(0.004, 8, 20).iter().map(|s| s.action).collect();
        assert_eq!(a, b);
        assert_ne!(a, c);
    }

    #[test]
    fn no_noise_leaves_the_demonstrator_as_it_is() {
        for s in run(0.0, 7, 5) {
            assert_eq!(s.action, CLEAN);
            assert!(s.info.is_empty());
        }
        assert_eq!(
            NoisyDemonstrator::new(ZeroPolicy, 0.0).id(),
            ZeroPolicy.id()
        );
        assert!(NoisyDemonstrator::new(ZeroPolicy, 0.004)
            .id()
            .checkpoint
            .unwrap()
            .contains("action noise 0.004 m"));
    }

    #[test]
    fn an_out_of_range_noise_is_refused_with_a_hint() {
        assert!(check(0.004).is_ok());
        let e = check(0.05).unwrap_err().to_string();
        assert!(
            e.contains("--action-noise 0.05") && e.contains("hint"),
            "{e}"
        );
        assert!(check(-0.001).is_err() && check(f64::NAN).is_err());
    }
}
