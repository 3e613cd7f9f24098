//! The flags every command that asks the brain shares, and building the brain from them.
//! The API key is read from `BBSEA_LLM_API_KEY` or `OPENAI_API_KEY`, never from a flag.

use std::path::PathBuf;

use anyhow::Context;
use clap::{Args, ValueEnum};

use crate::brain::{ApiKey, Backend, Brain, BrainConfig, Cassette, OpenAiClient, OpenAiConfig, Prompts};
use crate::graph::Detail;

/// Which backend answers.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum LlmKind {
    /// The rule-based baseline: offline, no key.
    Scripted,
    /// A live OpenAI-compatible server.
    Openai,
    /// A live server, recording every exchange into --cassette.
    Record,
    /// Answers from --cassette only.
    Replay,
}

/// Brain flags.
#[derive(Debug, Args)]
pub struct LlmArgs {
    /// Where answers come from.
    #[arg(long, value_enum, default_value_t = LlmKind::Scripted, env = "BBSEA_LLM")]
    pub llm: LlmKind,
    /// The OpenAI-compatible server (`/v1/chat/completions` is appended).
    #[arg(long, env = "BBSEA_LLM_URL", default_value = "http://127.0.0.1:8080")]
    pub llm_url: String,
    /// The model name sent to the server.
    #[arg(long, env = "BBSEA_LLM_MODEL", default_value = "gpt-4")]
    pub model: String,
    /// Sampling temperature (the paper: 0.2).
    #[arg(long, default_value_t = 0.2)]
    pub temperature: f64,
    /// Longest answer, tokens.
    #[arg(long, default_value_t = 1024)]
    pub max_tokens: u32,
    /// Seconds one request may take.
    #[arg(long, default_value_t = 180.0)]
    pub llm_timeout: f64,
    /// Retries after the first attempt (429, 5xx, timeouts).
    #[arg(long, default_value_t = 4)]
    pub llm_retries: u32,
    /// Requests in flight at once.
    #[arg(long, default_value_t = 4)]
    pub llm_concurrency: usize,
    /// The recordings directory of --llm record / replay.
    #[arg(long, default_value = "cassettes/default")]
    pub cassette: PathBuf,
    /// A directory with task_proposal.txt, task_decomposition.txt, success_inference.txt.
    #[arg(long)]
    pub prompts: Option<PathBuf>,
    /// How much of the graph the prompts carry (paper Table 1).
    #[arg(long, value_enum, default_value_t = Detail::Full)]
    pub detail: Detail,
}

impl LlmArgs {
    /// The brain these flags describe.
    pub fn brain(&self) -> anyhow::Result<Brain> {
        let client = || -> anyhow::Result<OpenAiClient> {
            let key = std::env::var("BBSEA_LLM_API_KEY").or_else(|_| std::env::var("OPENAI_API_KEY")).ok().and_then(ApiKey::new);
            let cfg = OpenAiConfig {
                base_url: self.llm_url.clone(),
                api_key: key,
                timeout_s: self.llm_timeout,
                max_retries: self.llm_retries,
                max_concurrent: self.llm_concurrency,
                ..Default::default()
            };
            Ok(OpenAiClient::new(cfg)?)
        };
        let backend = match self.llm {
            LlmKind::Scripted => Backend::Scripted,
            LlmKind::Openai => Backend::OpenAi(client()?),
            LlmKind::Record => Backend::Record(client()?, Cassette::open(&self.cassette, true)?),
            LlmKind::Replay => Backend::Replay(Cassette::open(&self.cassette, false)?),
        };
        let model = if self.llm == LlmKind::Scripted { "scripted".to_string() } else { self.model.clone() };
        let config = BrainConfig { model, temperature: self.temperature, max_tokens: Some(self.max_tokens), detail: self.detail };
        let prompts = match &self.prompts {
            Some(dir) => Prompts::from_dir(dir).with_context(|| format!("--prompts {}", dir.display()))?,
            None => Prompts::default(),
        };
        Ok(Brain::with_prompts(backend, config, prompts))
    }
}

/// A runtime for the brain's requests.
pub fn runtime() -> anyhow::Result<tokio::runtime::Runtime> {
    Ok(tokio::runtime::Builder::new_multi_thread().worker_threads(2).enable_all().build()?)
}
