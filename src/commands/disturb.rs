//! The flags of `eval` that make the world harder than the one collection ran in: a camera that
//! errs, a perturbation mid-episode, and the data-collection policy's retries.

use anyhow::Context;
use clap::{Args, ValueEnum};

use crate::eval::EvalConfig;
use crate::sense::DepthNoise;
use crate::sim::PerturbKind;

/// A perturbation on the command line.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum PerturbArg {
    /// The task's object moved 4–10 cm on the table as the tool comes for it (or mid-push).
    Displace,
    /// The held object taken out of the gripper once, after the lift.
    Knock,
}

impl From<PerturbArg> for PerturbKind {
    fn from(a: PerturbArg) -> PerturbKind {
        match a {
            PerturbArg::Displace => PerturbKind::Displace,
            PerturbArg::Knock => PerturbKind::Knock,
        }
    }
}

/// Depth noise, perturbations and retries of an evaluation.
#[derive(Debug, Args)]
pub struct DisturbArgs {
    /// Depth noise on the sensing cameras: `realsense` or a JSON file (docs/sensing.md).
    #[arg(long, value_name = "MODEL")]
    pub depth_noise: Option<String>,
    /// Perturb each task's first object in every episode, for every controller alike:
    /// `displace` or `knock` (seeded by the episode; recorded in it).
    #[arg(long, value_enum)]
    pub perturb: Option<PerturbArg>,
    /// The data-collection policy plans again from what it sees and retries this often after a
    /// failed primitive or the judge's no.
    #[arg(long, default_value_t = 0)]
    pub retries: usize,
    /// The data-collection policy senses what each Pick and Push comes for every N control
    /// steps and plans again from what it sees when it moved; a distilled policy that re-reads
    /// the scene senses it every N control steps and predicts again when an object is seen
    /// moved by something other than the tool (0: they do not watch).
    #[arg(long, value_name = "N", default_value_t = 0)]
    pub watch: usize,
}

impl DisturbArgs {
    /// The distilled policy's watch (`--watch`), as the rollout takes it.
    pub fn policy_watch(&self) -> Option<usize> {
        (self.watch > 0).then_some(self.watch)
    }

    /// `cfg` with these settings, checked.
    pub fn apply(&self, cfg: EvalConfig) -> anyhow::Result<EvalConfig> {
        let depth_noise = self.depth_noise.as_deref().map(DepthNoise::load).transpose().context("--depth-noise")?;
        let cfg = EvalConfig {
            depth_noise,
            perturb: self.perturb.map(Into::into),
            retries: self.retries,
            watch_every: self.watch,
            ..cfg
        };
        cfg.validate()?;
        Ok(cfg)
    }
}
