//! Perturbations of what the policy sees and does, as a wrapper around any [`Env`]: observation
//! delay, action delay and dropped observations (the Real-World RL suite's "delays" and "noise"
//! families; Dulac-Arnold et al. 2021).
//!
//! Only the *policy's* view and effect change. The step's reward, filtered wrench, truth and
//! effort stay the environment's own, so costs are charged on what really happened.

use crate::env::{Action, Env, EnvError, EnvSpec, Observation, Step};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::collections::VecDeque;

/// What to perturb. The default perturbs nothing.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Perturbation {
    /// The policy sees the observation of this many control steps ago (the reset observation
    /// until there is one that old).
    pub observation_delay: usize,
    /// Each action takes effect this many control steps later; until then the joints hold
    /// their set-point (zero action).
    pub action_delay: usize,
    /// Probability that a step's observation is lost, the policy seeing the last one it got.
    pub drop_probability: f64,
}

impl Perturbation {
    /// Checks the probability.
    pub fn validate(&self) -> Result<(), String> {
        if (0.0..=1.0).contains(&self.drop_probability) {
            Ok(())
        } else {
            Err(format!("drop_probability must lie in [0, 1], got {}", self.drop_probability))
        }
    }
}

/// Keeps the drop stream apart from other uses of the episode seed.
const STREAM: u64 = 0xDE1A_7ED0_0B5E_0001;

/// An env whose observations and actions are perturbed by a [`Perturbation`].
#[derive(Debug, Clone)]
pub struct Perturbed<E> {
    inner: E,
    p: Perturbation,
    seen: VecDeque<Observation>,
    pending: VecDeque<Action>,
    last_given: Option<Observation>,
    rng: ChaCha8Rng,
}

impl<E: Env> Perturbed<E> {
    /// `inner` perturbed by `p`.
    pub fn new(inner: E, p: Perturbation) -> Self {
        Perturbed {
            inner,
            p,
            seen: VecDeque::new(),
            pending: VecDeque::new(),
            last_given: None,
            rng: ChaCha8Rng::seed_from_u64(STREAM),
        }
    }

    /// The wrapped env.
    pub fn inner(&self) -> &E {
        &self.inner
    }

    /// What the policy is shown after the env produced `fresh`.
    fn shown(&mut self, fresh: Observation) -> Observation {
        self.seen.push_back(fresh);
        while self.seen.len() > self.p.observation_delay + 1 {
            self.seen.pop_front();
        }
        let delayed = *self.seen.front().expect("just pushed");
        let given = match self.last_given {
            Some(last) if self.p.drop_probability > 0.0 && self.rng.random::<f64>() < self.p.drop_probability => last,
            _ => delayed,
        };
        self.last_given = Some(given);
        given
    }
}

impl<E: Env> Env for Perturbed<E> {
    fn spec(&self) -> EnvSpec {
        self.inner.spec()
    }

    fn reset(&mut self, seed: u64) -> Result<Observation, EnvError> {
        let obs = self.inner.reset(seed)?;
        self.rng = ChaCha8Rng::seed_from_u64(seed ^ STREAM);
        self.seen.clear();
        self.pending.clear();
        self.pending.extend(std::iter::repeat_n(Action::new(0.0, 0.0), self.p.action_delay));
        self.last_given = None;
        Ok(self.shown(obs))
    }

    fn step(&mut self, action: Action) -> Result<Step, EnvError> {
        self.pending.push_back(action);
        let applied = self.pending.pop_front().expect("just pushed");
        let mut step = self.inner.step(applied)?;
        step.observation = self.shown(step.observation);
        Ok(step)
    }

    fn episode_params(&self) -> Vec<(String, f64)> {
        self.inner.episode_params()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::JointState;
    use crate::{Interval, JointLimits, JointPair, Wrench};

    /// An env whose observation is its step count and whose command is the action it got.
    struct Counter {
        k: usize,
    }

    fn obs(k: usize) -> Observation {
        Observation {
            joints: JointState { angle: JointPair::new(k as f64, 0.0), velocity: JointPair::new(0.0, 0.0) },
            phase: [0.0, 1.0],
            wrench: Wrench::ZERO,
        }
    }

    impl Env for Counter {
        fn spec(&self) -> EnvSpec {
            EnvSpec {
                control_rate_hz: 20.0,
                episode_steps: 100,
                max_step: 0.1,
                limits: JointLimits {
                    hip: Interval { min: -10.0, max: 10.0 },
                    knee: Interval { min: -10.0, max: 10.0 },
                },
                phase_clock_hz: 0.5,
            }
        }
        fn reset(&mut self, _seed: u64) -> Result<Observation, EnvError> {
            self.k = 0;
            Ok(obs(0))
        }
        fn step(&mut self, action: Action) -> Result<Step, EnvError> {
            self.k += 1;
            Ok(Step {
                observation: obs(self.k),
                reward: self.k as f64,
                filtered: Wrench::ZERO,
                raw: Wrench::ZERO,
                truth: None,
                command: action,
                effort: None,
                terminated: false,
                truncated: false,
            })
        }
    }

    fn seen(o: &Observation) -> usize {
        o.joints.angle.hip as usize
    }

    #[test]
    fn observations_arrive_late_by_the_delay_and_rewards_do_not() {
        let mut e = Perturbed::new(Counter { k: 0 }, Perturbation { observation_delay: 3, ..Default::default() });
        assert_eq!(seen(&e.reset(0).unwrap()), 0);
        let got: Vec<(usize, f64)> = (0..6)
            .map(|_| {
                let s = e.step(Action::new(0.0, 0.0)).unwrap();
                (seen(&s.observation), s.reward)
            })
            .collect();
        assert_eq!(got, [(0, 1.0), (0, 2.0), (0, 3.0), (1, 4.0), (2, 5.0), (3, 6.0)]);
    }

    #[test]
    fn actions_take_effect_late_by_the_delay() {
        let mut e = Perturbed::new(Counter { k: 0 }, Perturbation { action_delay: 2, ..Default::default() });
        e.reset(0).unwrap();
        let applied: Vec<f64> = (1..=5).map(|k| e.step(Action::new(k as f64, 0.0)).unwrap().command.hip).collect();
        assert_eq!(applied, [0.0, 0.0, 1.0, 2.0, 3.0]);
    }

    #[test]
    fn dropped_observations_repeat_the_last_one_at_the_given_rate_and_seed() {
        let p = Perturbation { drop_probability: 0.3, ..Default::default() };
        let run = |seed: u64| {
            let mut e = Perturbed::new(Counter { k: 0 }, p);
            e.reset(seed).unwrap();
            (0..2000).map(|_| seen(&e.step(Action::new(0.0, 0.0)).unwrap().observation)).collect::<Vec<usize>>()
        };
        let a = run(4);
        let stale = a.windows(2).filter(|w| w[1] == w[0]).count() as f64 / 1999.0;
        assert!((stale - 0.3).abs() < 0.04, "fraction of repeated observations {stale}");
        assert_eq!(a, run(4));
        assert_ne!(a, run(5));
        assert!(Perturbation { drop_probability: 1.5, ..Default::default() }.validate().is_err());
    }

    #[test]
    fn no_perturbation_passes_everything_through() {
        let mut e = Perturbed::new(Counter { k: 0 }, Perturbation::default());
        e.reset(0).unwrap();
        for k in 1..5 {
            let s = e.step(Action::new(k as f64, 0.0)).unwrap();
            assert_eq!((seen(&s.observation), s.command.hip), (k, k as f64));
        }
    }
}
