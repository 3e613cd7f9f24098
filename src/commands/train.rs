//! `bbsea train`: distil demonstrations into a policy checkpoint.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Args;

use anyhow::Context;

use crate::policy::{
    ActionScaling, DataSelection, Dataset, DeviceChoice, PolicyConfig, RegressionLoss, TrainConfig, open_loop, train,
};

/// Arguments of `bbsea train`.
#[derive(Debug, Args)]
pub struct TrainArgs {
    /// A directory of episodes (searched recursively for `*.mcap`).
    #[arg(long)]
    pub data: PathBuf,
    /// The checkpoint directory (a run restarted on it resumes).
    #[arg(long, default_value = "policy")]
    pub out: PathBuf,
    /// Passes over the training samples.
    #[arg(long, default_value_t = TrainConfig::default().epochs)]
    pub epochs: usize,
    /// Samples per step.
    #[arg(long, default_value_t = TrainConfig::default().batch)]
    pub batch: usize,
    /// Peak learning rate (cosine schedule).
    #[arg(long, default_value_t = TrainConfig::default().lr)]
    pub lr: f64,
    /// Fine-tune from this checkpoint.
    #[arg(long)]
    pub init: Option<PathBuf>,
    /// Train on the first N tasks only (in their suite's order).
    #[arg(long)]
    pub tasks_limit: Option<usize>,
    /// Use at most N episodes per task.
    #[arg(long)]
    pub demos_per_task: Option<usize>,
    /// Fraction of each task's episodes held out for the validation loss.
    #[arg(long, default_value_t = TrainConfig::default().val_fraction)]
    pub val_fraction: f64,
    /// Steps per epoch (default: the training samples over the batch).
    #[arg(long)]
    pub steps_per_epoch: Option<usize>,
    /// Tool poses the policy sees, this step's and the ones before it (1: no velocity to copy).
    #[arg(long, default_value_t = PolicyConfig::default().history)]
    pub history: i64,
    /// How the regressed action values are scaled: `standard` (zero mean, unit spread) or
    /// `range` (the training range to [−1, 1]).
    #[arg(long, value_enum, default_value_t = PolicyConfig::default().action_scaling)]
    pub action_scaling: ActionScaling,
    /// The loss on the regressed action values: `mse` or `l1`.
    #[arg(long = "loss", value_enum, default_value_t = PolicyConfig::default().regression_loss)]
    pub regression_loss: RegressionLoss,
    /// Also feed the policy the wrist camera (the demonstrations must have been collected with
    /// `--wrist`).
    #[arg(long)]
    pub wrist: bool,
    /// Future actions predicted per step (the chunk).
    #[arg(long, default_value_t = PolicyConfig::default().chunk)]
    pub chunk: i64,
    /// Actions of each predicted chunk executed before predicting again at run time.
    #[arg(long, default_value_t = PolicyConfig::default().execute)]
    pub execute: i64,
    /// Keep an exponential moving average of the weights (decay per step, e.g. 0.999) and
    /// save it as the checkpoint.
    #[arg(long)]
    pub ema: Option<f64>,
    /// Where the network trains: `cpu`, `cuda` or `auto`.
    #[arg(long, value_enum, default_value_t)]
    pub device: DeviceChoice,
    /// Seed of the weights and of the sampling.
    #[arg(long, default_value_t = TrainConfig::default().seed)]
    pub seed: u64,
}

/// Runs `bbsea train`.
pub fn run(a: &TrainArgs) -> anyhow::Result<ExitCode> {
    let cfg = TrainConfig {
        epochs: a.epochs,
        batch: a.batch,
        lr: a.lr,
        seed: a.seed,
        init: a.init.clone(),
        steps_per_epoch: a.steps_per_epoch,
        val_fraction: a.val_fraction,
        device: a.device.device()?,
        ema: a.ema,
        ..TrainConfig::default()
    };
    cfg.validate()?;
    anyhow::ensure!((1..=8).contains(&a.history), "--history must be in 1..=8");
    let base = PolicyConfig::default();
    anyhow::ensure!((1..=64).contains(&a.chunk), "--chunk must be in 1..=64");
    anyhow::ensure!((1..=a.chunk).contains(&a.execute), "--execute must be in 1..=--chunk ({})", a.chunk);
    let config = PolicyConfig {
        history: a.history,
        action_scaling: a.action_scaling,
        regression_loss: a.regression_loss,
        chunk: a.chunk,
        execute: a.execute,
        cameras: base.cameras.iter().cloned().chain(a.wrist.then(|| "wrist".to_string())).collect(),
        ..base
    };
    let sel = DataSelection { tasks_limit: a.tasks_limit, demos_per_task: a.demos_per_task, only_tasks: None };
    let t0 = std::time::Instant::now();
    let data = Dataset::load(&a.data, &config, &sel, cfg.val_fraction)?;
    outln!(
        "{} episodes of {} tasks ({} training samples, {} validation episodes; frames {:.0} MB compressed) read in {:.1} s",
        data.demos.len(),
        data.tasks.len(),
        data.train_samples(),
        data.val.len(),
        data.frame_bytes() as f64 / 1e6,
        t0.elapsed().as_secs_f64()
    );
    let bars = super::progress::StageBars::default();
    let policy = train(&data, config, &cfg, &a.out, &|p| bars.train(p))?;
    bars.finish();
    let s = &policy.state;
    for (i, l) in s.train_loss.iter().enumerate() {
        let val = s.val_loss.get(i).map(|v| format!("  val {v:.4}")).unwrap_or_default();
        outln!("epoch {:>3}: loss {l:.4}{val}", i + 1);
    }
    outln!("checkpoint: {} ({:.0} samples/s in the last epoch)", a.out.display(), s.samples_per_s);
    if !data.val.is_empty() {
        let report = open_loop(&policy, &data);
        let md = report.to_markdown();
        std::fs::write(a.out.join("open_loop.md"), &md)
            .and_then(|_| std::fs::write(a.out.join("open_loop.json"), serde_json::to_string_pretty(&report)?))
            .with_context(|| format!("{}: writing the open-loop report", a.out.display()))?;
        out!("\n{md}");
    }
    Ok(ExitCode::SUCCESS)
}
