//! `bbsea paraphrase`: ask the brain for rewordings of every task of a collection (instruction
//! augmentation), check each one's meaning, and write them beside the episodes
//! (`DIR/rewordings.json`, what `train.rewordings` samples from) or to `--out`.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use clap::Args;

use crate::brain::paraphrase::{Embed, REWORDINGS_PER_TASK, graph_object_names, reword_all};
use crate::data::{REWORDINGS_FILE, summarize};
use crate::policy::SentenceEncoder;

/// Arguments of `bbsea paraphrase`.
#[derive(Debug, Args)]
pub struct ParaphraseArgs {
    #[command(flatten)]
    llm: super::llm_args::LlmArgs,
    /// A collection directory (`bbsea collect --out`): its episodes' tasks are reworded.
    #[arg(long)]
    data: PathBuf,
    /// Rewordings asked for per task.
    #[arg(long, default_value_t = REWORDINGS_PER_TASK)]
    k: usize,
    /// Where the rewordings go (default: DATA/rewordings.json).
    #[arg(long)]
    out: Option<PathBuf>,
    /// The sentence encoder of the meaning check's file-wide rule (a rewording nearer another
    /// task than its own is dropped); without one that rule is skipped, with a warning.
    #[arg(long, env = "BBSEA_TEXT_MODEL", value_name = "DIR")]
    text_model: Option<PathBuf>,
}

/// Runs `bbsea paraphrase`.
pub fn run(a: &ParaphraseArgs) -> anyhow::Result<ExitCode> {
    anyhow::ensure!(a.k >= 1, "--k must be at least 1");
    let mut files = Vec::new();
    collect_mcap(&a.data, &mut files).with_context(|| a.data.display().to_string())?;
    files.sort();
    let mut tasks: Vec<(String, Vec<String>)> = Vec::new();
    for f in &files {
        let s = summarize(f)?;
        if !tasks.iter().any(|(t, _)| *t == s.meta.task) {
            let objects = s.meta.graphs.first().map(|g| graph_object_names(g)).unwrap_or_default();
            tasks.push((s.meta.task.clone(), objects));
        }
    }
    anyhow::ensure!(!tasks.is_empty(), "{}: no episodes to take tasks from", a.data.display());
    let brain = a.llm.brain()?;
    let bar = super::progress::progress_bar("tasks");
    bar.set_length(tasks.len() as u64);
    let on = |done: usize, _: usize| bar.set_position(done as u64);
    let encoder = a.text_model.as_deref().map(SentenceEncoder::load).transpose().context("--text-model")?;
    if encoder.is_none() {
        tracing::warn!("no sentence encoder (--text-model or BBSEA_TEXT_MODEL): the file-wide meaning rule is skipped");
    }
    let embed = |t: &[&str]| encoder.as_ref().map_or(Ok(Vec::new()), |e| e.unit_vectors(t)).map_err(|e| e.to_string());
    let embed: Option<&Embed<'_>> = encoder.is_some().then_some(&embed);
    let run = reword_all(&brain, &tasks, a.k, embed, &on);
    let mut file = super::llm_args::runtime()?.block_on(run).context("paraphrase")?;
    bar.finish_and_clear();
    if !matches!(brain.backend_name(), "scripted" | "replay") {
        file.command = Some(std::env::args().collect::<Vec<_>>().join(" "));
    }
    let out = a.out.clone().unwrap_or_else(|| a.data.join(REWORDINGS_FILE));
    file.write(&out)?;
    let (kept, dropped) = file.counts();
    let seconds = file.tasks.iter().filter_map(|t| t.seconds).fold(0.0, |a, b| a + b);
    outln!(
        "{} tasks: {kept} rewordings kept, {dropped} dropped by the meaning check ({}; {seconds:.0} s of answers)",
        file.tasks.len(),
        brain.label()
    );
    outln!("wrote {}", out.display());
    Ok(ExitCode::SUCCESS)
}

fn collect_mcap(dir: &std::path::Path, out: &mut Vec<PathBuf>) -> std::io::Result<()> {
    for e in std::fs::read_dir(dir)? {
        let p = e?.path();
        if p.is_dir() {
            collect_mcap(&p, out)?;
        } else if p.extension().is_some_and(|x| x == "mcap") {
            out.push(p);
        }
    }
    Ok(())
}
