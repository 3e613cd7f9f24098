//! The flags every command that asks the brain shares, and building the brain from them.
//! The API key is read from `BBSEA_LLM_API_KEY` or `OPENAI_API_KEY`, never from a flag.

use std::path::PathBuf;

use anyhow::Context;
use clap::Args;

use crate::brain::{ApiKey, BackendKind, Brain, BrainConfig, BrainSpec, LlmFormat, OpenAiConfig, SchemaShape};
use crate::graph::Detail;

/// Brain flags.
#[derive(Debug, Args)]
pub struct LlmArgs {
    /// Where answers come from.
    #[arg(long, value_enum, default_value_t = BackendKind::Scripted, env = "BBSEA_LLM")]
    pub llm: BackendKind,
    /// The OpenAI-compatible server (`/v1/chat/completions` is appended).
    #[arg(long, env = "BBSEA_LLM_URL", default_value = "http://127.0.0.1:8080")]
    pub llm_url: String,
    /// Another server for the judge's requests (default: --llm-url).
    #[arg(long, env = "BBSEA_LLM_JUDGE_URL")]
    pub llm_judge_url: Option<String>,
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
    /// Free-text answers (the paper's prompts) or one JSON object per answer with a schema per
    /// stage (what small local models answer in shape); the scripted brain always writes text.
    #[arg(long, value_enum, default_value_t = LlmFormat::Text, env = "BBSEA_LLM_FORMAT")]
    pub llm_format: LlmFormat,
    /// How the schema is sent as `response_format` (json-object for llama-cpp-python's server).
    #[arg(long, value_enum, default_value_t = SchemaShape::JsonSchema, env = "BBSEA_LLM_SCHEMA_SHAPE")]
    pub llm_schema_shape: SchemaShape,
}

impl LlmArgs {
    /// The brain these flags describe (the key from the environment).
    pub fn brain(&self) -> anyhow::Result<Brain> {
        self.brain_with_format(self.llm_format)
    }

    /// The brain these flags describe, asking for answers in `format`.
    pub fn brain_with_format(&self, format: LlmFormat) -> anyhow::Result<Brain> {
        self.brain_with(format, self.detail)
    }

    /// The brain these flags describe, asking for answers in `format` from graphs rendered with
    /// `detail`.
    pub fn brain_with(&self, format: LlmFormat, detail: Detail) -> anyhow::Result<Brain> {
        let api_key =
            std::env::var("BBSEA_LLM_API_KEY").or_else(|_| std::env::var("OPENAI_API_KEY")).ok().and_then(ApiKey::new);
        let server = OpenAiConfig {
            base_url: self.llm_url.clone(),
            api_key,
            timeout_s: self.llm_timeout,
            max_retries: self.llm_retries,
            max_concurrent: self.llm_concurrency,
            schema_shape: self.llm_schema_shape,
            ..Default::default()
        };
        let config = BrainConfig {
            model: self.model.clone(),
            temperature: self.temperature,
            max_tokens: Some(self.max_tokens),
            detail,
            format,
        };
        let spec = BrainSpec {
            kind: self.llm,
            server,
            judge_url: self.llm_judge_url.clone(),
            cassette: self.cassette.clone(),
            config,
            prompts: self.prompts.clone(),
        };
        Brain::build(spec).with_context(|| format!("the {:?} brain", self.llm).to_lowercase())
    }
}

/// A runtime for the brain's requests.
pub fn runtime() -> anyhow::Result<tokio::runtime::Runtime> {
    Ok(tokio::runtime::Builder::new_multi_thread().worker_threads(2).enable_all().build()?)
}
