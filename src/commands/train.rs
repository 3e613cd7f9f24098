//! `bbsea train`: distil demonstrations into a policy checkpoint by a recipe.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::Context;
use clap::Args;

use crate::brain::{Backend, Brain, BrainConfig};
use crate::collect::Judge;
use crate::eval::{VALIDATION_SEED_BASE, policy_success};
use crate::policy::{BEST_DIR, DataSelection, Dataset, DeviceChoice, EpochScorer, Policy, open_loop, train};
use crate::recipe::Recipe;
use crate::tasks::Suite;

/// Arguments of `bbsea train`.
#[derive(Debug, Args)]
pub struct TrainArgs {
    /// A directory of episodes (searched for `*.mcap`); repeat it for several collections.
    #[arg(long, required = true)]
    pub data: Vec<PathBuf>,
    /// The checkpoint directory (a run restarted on it resumes, with the same settings only).
    #[arg(long, default_value = "policy")]
    pub out: PathBuf,
    /// The recipe: a file, or a shipped one by name (main, table3, table45, zero-shot).
    #[arg(long, default_value = "main", value_name = "NAME|FILE")]
    pub recipe: String,
    /// Override a recipe field, e.g. `policy.scene_slots=2` (the value as JSON, or a string).
    #[arg(long, value_name = "PATH=VALUE")]
    pub set: Vec<String>,
    /// `train.seed`: the seed of the weights and of the sampling.
    #[arg(long)]
    pub seed: Option<u64>,
    /// `train.epochs`: passes over the training samples.
    #[arg(long)]
    pub epochs: Option<usize>,
    /// `train.steps_per_epoch`: gradient steps per epoch.
    #[arg(long)]
    pub steps_per_epoch: Option<usize>,
    /// `train.batch`: samples per step.
    #[arg(long)]
    pub batch: Option<usize>,
    /// Fine-tune from this checkpoint (of the same policy configuration).
    #[arg(long)]
    pub init: Option<PathBuf>,
    /// Train on the first N tasks only (in their suite's order).
    #[arg(long)]
    pub tasks_limit: Option<usize>,
    /// Use at most N episodes per task.
    #[arg(long)]
    pub demos_per_task: Option<usize>,
    /// Keep the compressed frames on the heap, not in an unlinked temporary file in `--out`.
    #[arg(long)]
    pub frames_in_memory: bool,
    /// Choose the checkpoint by validation rollouts on this suite's tasks (best in `OUT/best/`).
    #[arg(long, value_name = "SUITE")]
    pub select: Option<PathBuf>,
    /// Rollouts per task and scored epoch (default: the recipe's `select.episodes`, else 5).
    #[arg(long)]
    pub select_episodes: Option<usize>,
    /// Where the network trains: `cpu`, `cuda` or `auto`.
    #[arg(long, value_enum, default_value_t)]
    pub device: DeviceChoice,
    /// The sentence encoder's directory (`config.json`, `tokenizer.json`, `model.safetensors`).
    #[arg(long, env = "BBSEA_TEXT_MODEL", value_name = "DIR")]
    pub text_model: Option<PathBuf>,
}

/// Runs `bbsea train`.
pub fn run(a: &TrainArgs) -> anyhow::Result<ExitCode> {
    let n = |v: Option<usize>| v.map(|v| v.to_string());
    let flags = [("seed", a.seed.map(|v| v.to_string())), ("epochs", n(a.epochs))];
    let flags = flags.into_iter().chain([("steps_per_epoch", n(a.steps_per_epoch)), ("batch", n(a.batch))]);
    let sets = [a.set.clone(), flags.filter_map(|(k, v)| Some(format!("train.{k}={}", v?))).collect()].concat();
    let recipe = Recipe::load(&a.recipe, &sets)?;
    let cfg = crate::policy::TrainConfig {
        init: a.init.clone(),
        device: a.device.device()?,
        text_model: a.text_model.clone(),
        ..recipe.train.clone()
    };
    let select_episodes =
        a.select_episodes.unwrap_or(if recipe.select.episodes == 0 { 5 } else { recipe.select.episodes });
    let sel = DataSelection {
        tasks_limit: a.tasks_limit,
        demos_per_task: a.demos_per_task,
        only_tasks: None,
        frames_dir: (!a.frames_in_memory).then(|| a.out.clone()),
    };
    let suite = a.select.as_ref().map(|p| Suite::scored_from_file(p)).transpose()?;
    anyhow::ensure!(select_episodes >= 1, "--select-episodes must be at least 1");
    let (t0, dirs) = (std::time::Instant::now(), a.data.iter().map(PathBuf::as_path).collect::<Vec<&Path>>());
    let mut data = Dataset::load_all(&dirs, &recipe.policy, &sel, cfg.val_fraction)?;
    outln!("{} read in {:.1} s", data.summary(), t0.elapsed().as_secs_f64());
    if cfg.rewordings {
        outln!("{} of {} tasks read with their rewordings", data.read_wordings(&dirs)?, data.tasks.len());
    }
    // The scored rollouts count ground truth only; the rule-based judge answers beside it.
    let (brain, rt) = (Brain::new(Backend::Scripted, BrainConfig::default()), super::llm_args::runtime()?);
    let judge = Judge { brain: &brain, rt: rt.handle() };
    let mut score = |p: &Policy| -> Result<f64, Box<dyn std::error::Error + Send + Sync>> {
        Ok(policy_success(p, suite.as_ref().ok_or("no suite")?, select_episodes, VALIDATION_SEED_BASE, judge)?)
    };
    let scorer: Option<&mut EpochScorer<'_>> = if suite.is_some() { Some(&mut score) } else { None };
    let bars = super::progress::StageBars::default();
    let policy = train(&data, recipe.policy.clone(), &cfg, &a.out, &|p| bars.train(p), scorer)?;
    bars.finish();
    out!("{}", policy.state.epochs_table());
    outln!("checkpoint: {} ({:.0} samples/s in the last epoch)", a.out.display(), policy.state.samples_per_s);
    if let Some(best) = policy.state.best_epoch {
        outln!("chosen by validation rollouts: epoch {best}, in {}", a.out.join(BEST_DIR).display());
    }
    if !data.val.is_empty() {
        let md = open_loop(&policy, &data)?.to_markdown();
        std::fs::write(a.out.join("open_loop.md"), &md)
            .with_context(|| a.out.join("open_loop.md").display().to_string())?;
        out!("\n{md}");
    }
    Ok(ExitCode::SUCCESS)
}
