//! The brain: proposes tasks that fit a scene graph, decomposes a task into primitive calls, and
//! judges success from the scene graphs before and after — each a prompt of the paper and a
//! parser, over one of four backends (`scripted`, `openai`, `record`, `replay`) — and rewords a
//! task for instruction augmentation ([`Brain::paraphrase`], bbsea's own fourth stage).
//!
//! Knows no rapier type; it reads scene graphs. Async stays here: `commands/` owns the runtime.
//! Identical requests within one [`Brain`] are answered once.

pub mod llm;
pub mod paraphrase;
pub mod parse;
pub mod primitive;
pub mod prompts;
pub mod schema;
pub mod scripted;

use std::collections::HashMap;
use std::path::PathBuf;
use std::sync::Mutex;

use serde::{Deserialize, Serialize};

pub use llm::openai::{ApiKey, OpenAiClient, OpenAiConfig};
pub use llm::replay::Cassette;
pub use llm::{ChatRequest, LlmError, LlmFormat, SchemaShape, Stage};
pub use paraphrase::Rewordings;
pub use parse::{Answer, Plan, PlanError, Step, TaskList, Verdict};
pub use primitive::PrimitiveCall;
pub use prompts::Prompts;

use crate::graph::{Detail, SceneGraph};

/// The one error type of `brain/`.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum BrainError {
    /// The backend gave no answer.
    #[error(transparent)]
    Llm(#[from] LlmError),
    /// A prompts directory is incomplete.
    #[error("prompt file {}: {message}", path.display())]
    Prompts {
        /// The file.
        path: PathBuf,
        /// What failed.
        message: String,
    },
    /// The sentence encoder of the paraphrase stage's file-wide meaning check failed.
    #[error("paraphrase meaning check, sentence encoder: {0}")]
    Paraphrase(String),
}

/// Where answers come from.
#[derive(Debug)]
pub enum Backend {
    /// The rule-based stand-in (offline, no key): the default.
    Scripted,
    /// A live OpenAI-compatible server.
    OpenAi(OpenAiClient),
    /// A live server, with every exchange written to (and reused from) a cassette.
    Record(OpenAiClient, Cassette),
    /// Answers from a cassette only; a miss is an error.
    Replay(Cassette),
}

impl Backend {
    /// The backend's name in reports.
    pub fn name(&self) -> &'static str {
        match self {
            Backend::Scripted => "scripted",
            Backend::OpenAi(_) => "openai",
            Backend::Record(..) => "record",
            Backend::Replay(_) => "replay",
        }
    }
}

/// Which backend answers (the `--llm` flag).
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum BackendKind {
    /// The rule-based baseline: offline, no key.
    Scripted,
    /// A live OpenAI-compatible server.
    Openai,
    /// A live server, recording every exchange into the cassette.
    Record,
    /// Answers from the cassette only.
    Replay,
}

/// Everything a brain is built from.
#[derive(Clone, Debug)]
pub struct BrainSpec {
    /// The backend.
    pub kind: BackendKind,
    /// The server of `openai` and `record`.
    pub server: OpenAiConfig,
    /// Another server for the judge's requests (same settings, another URL), if given: a
    /// second llama.cpp process keeps each stage's long base prompt in its own prompt cache.
    pub judge_url: Option<String>,
    /// The recordings directory of `record` and `replay`.
    pub cassette: PathBuf,
    /// The settings (the scripted backend's model is always `scripted`).
    pub config: BrainConfig,
    /// A directory of base prompts instead of the paper's.
    pub prompts: Option<PathBuf>,
}

/// Settings of a brain.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BrainConfig {
    /// The model name sent to the server (and part of every recording's key).
    pub model: String,
    /// Sampling temperature (the paper: 0.2).
    pub temperature: f64,
    /// Longest answer, tokens.
    pub max_tokens: Option<u32>,
    /// How much of the graph the prompts carry (paper Table 1's ablations).
    pub detail: Detail,
    /// Free-text answers (the paper's) or JSON objects with a schema per stage.
    pub format: LlmFormat,
}

impl Default for BrainConfig {
    fn default() -> Self {
        BrainConfig {
            model: "scripted".into(),
            temperature: 0.2,
            max_tokens: Some(1024),
            detail: Detail::Full,
            format: LlmFormat::Text,
        }
    }
}

/// A proposal: the tasks read from the answer, and the answer.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Proposal {
    /// Accepted and rejected tasks.
    pub tasks: TaskList,
    /// The model's answer, as sent.
    pub raw: String,
}

/// A decomposition: the plan (or why there is none), and the answer.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Decomposition {
    /// The plan, or why the answer gave none.
    pub plan: Result<Plan, PlanError>,
    /// The model's answer, as sent.
    pub raw: String,
}

/// How long one answer took (a live request, or the time recorded with a replayed one).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Timing {
    /// The stage.
    pub stage: Stage,
    /// Seconds; absent for a scripted answer or a recording made without a clock.
    pub seconds: Option<f64>,
}

/// The brain of one run.
#[derive(Debug)]
pub struct Brain {
    backend: Backend,
    prompts: Prompts,
    config: BrainConfig,
    answered: Mutex<HashMap<String, String>>,
    timings: Mutex<Vec<Timing>>,
    judge_client: Option<OpenAiClient>,
}

impl Brain {
    /// A brain over a backend with the paper's prompts (or their JSON versions, by the config's format).
    pub fn new(backend: Backend, config: BrainConfig) -> Brain {
        let prompts = Prompts::builtin(config.format);
        Brain::with_prompts(backend, config, prompts)
    }

    /// The brain a spec describes.
    pub fn build(spec: BrainSpec) -> Result<Brain, BrainError> {
        let client = || OpenAiClient::new(spec.server.clone());
        let backend = match spec.kind {
            BackendKind::Scripted => Backend::Scripted,
            BackendKind::Openai => Backend::OpenAi(client()?),
            BackendKind::Record => Backend::Record(client()?, Cassette::open(&spec.cassette, true)?),
            BackendKind::Replay => Backend::Replay(Cassette::open(&spec.cassette, false)?),
        };
        let mut config = spec.config;
        if spec.kind == BackendKind::Scripted {
            // The rule-based brain reads and writes the paper's text.
            config.model = "scripted".into();
            config.format = LlmFormat::Text;
        }
        let prompts = match &spec.prompts {
            Some(dir) => Prompts::from_dir(dir, config.format)?,
            None => Prompts::builtin(config.format),
        };
        let mut brain = Brain::with_prompts(backend, config, prompts);
        if let (Some(url), BackendKind::Openai | BackendKind::Record) = (&spec.judge_url, spec.kind) {
            brain.judge_client = Some(OpenAiClient::new(OpenAiConfig { base_url: url.clone(), ..spec.server })?);
        }
        Ok(brain)
    }

    /// A brain with other base prompts (their format is the brain's).
    pub fn with_prompts(backend: Backend, config: BrainConfig, prompts: Prompts) -> Brain {
        let config = BrainConfig { format: prompts.format, ..config };
        Brain {
            backend,
            prompts,
            config,
            answered: Mutex::new(HashMap::new()),
            timings: Mutex::new(Vec::new()),
            judge_client: None,
        }
    }

    /// The backend's name.
    pub fn backend_name(&self) -> &'static str {
        self.backend.name()
    }

    /// The backend and model (and `(json)` when it answers in JSON), as reports, episode files
    /// and a collect run's identity name the brain.
    pub fn label(&self) -> String {
        match self.config.format {
            LlmFormat::Text => format!("{} {}", self.backend.name(), self.config.model),
            LlmFormat::Json => format!("{} {} (json)", self.backend.name(), self.config.model),
        }
    }

    /// The settings.
    pub fn config(&self) -> &BrainConfig {
        &self.config
    }

    /// The base prompts.
    pub fn prompts(&self) -> &Prompts {
        &self.prompts
    }

    fn client_for<'a>(&'a self, stage: Stage, main: &'a OpenAiClient) -> &'a OpenAiClient {
        match (&self.judge_client, stage) {
            (Some(j), Stage::Judge) => j,
            _ => main,
        }
    }

    /// Every answer's time so far, in the order they came (repeated requests are not asked again).
    pub fn timings(&self) -> Vec<Timing> {
        self.timings.lock().map(|t| t.clone()).unwrap_or_default()
    }

    async fn ask(&self, stage: Stage, prompt: String, schema: impl FnOnce() -> String) -> Result<String, BrainError> {
        let c = &self.config;
        let mut req = ChatRequest::user(stage, &c.model, prompt, c.temperature, c.max_tokens);
        if c.format == LlmFormat::Json {
            req = req.with_schema(stage_schema_name(stage), schema());
        }
        let key = format!("{}-{}", stage.name(), req.key());
        if let Some(a) = self.answered.lock().ok().and_then(|m| m.get(&key).cloned()) {
            return Ok(a);
        }
        let live = |started: std::time::Instant| Some(started.elapsed().as_secs_f64());
        let (answer, seconds) = match &self.backend {
            Backend::Scripted => (scripted::answer(&req), None),
            Backend::OpenAi(client) => {
                let client = self.client_for(stage, client);
                let t = std::time::Instant::now();
                (client.chat(&req).await?, live(t))
            }
            Backend::Record(client, cassette) => match cassette.exchange(&req)? {
                Some(ex) => (ex.response, ex.seconds),
                None => {
                    let client = self.client_for(stage, client);
                    let t = std::time::Instant::now();
                    let a = client.chat(&req).await?;
                    let s = live(t);
                    cassette.put(&req, &a, s)?;
                    (a, s)
                }
            },
            Backend::Replay(cassette) => {
                let ex = cassette.exchange(&req)?.ok_or_else(|| cassette.miss(&req))?;
                (ex.response, ex.seconds)
            }
        };
        if let Ok(mut m) = self.answered.lock() {
            m.insert(key, answer.clone());
        }
        if let Ok(mut t) = self.timings.lock() {
            t.push(Timing { stage, seconds });
        }
        Ok(answer)
    }

    /// Asks for tasks that fit the scene.
    pub async fn propose(&self, graph: &SceneGraph) -> Result<Proposal, BrainError> {
        let prompt = self.prompts.proposal_prompt(&graph.to_text(self.config.detail));
        let raw = self.ask(Stage::Propose, prompt, schema::proposal).await?;
        let tasks = match self.config.format {
            LlmFormat::Text => parse::parse_tasks(&raw),
            LlmFormat::Json => parse::parse_tasks_json(&raw),
        };
        Ok(Proposal { tasks, raw })
    }

    /// Asks how to do a task with the primitives, and checks the plan against the graph.
    pub async fn decompose(&self, task: &str, graph: &SceneGraph) -> Result<Decomposition, BrainError> {
        let prompt = self.prompts.decomposition_prompt(task, &graph.to_text(self.config.detail));
        let raw = self.ask(Stage::Decompose, prompt, || schema::decomposition(graph)).await?;
        let plan = match self.config.format {
            LlmFormat::Text => parse::parse_plan(&raw, graph),
            LlmFormat::Json => parse::parse_plan_json(&raw, graph),
        };
        Ok(Decomposition { plan, raw })
    }

    /// Asks whether a task succeeded, from the graphs in time order (first: before).
    pub async fn judge(&self, task: &str, graphs: &[SceneGraph]) -> Result<Verdict, BrainError> {
        let texts: Vec<String> = graphs.iter().map(|g| g.to_text(self.config.detail)).collect();
        self.judge_texts(task, &texts).await
    }

    /// Asks whether a task succeeded, from graphs already in text (as episode files keep them).
    pub async fn judge_texts(&self, task: &str, texts: &[String]) -> Result<Verdict, BrainError> {
        let prompt = self.prompts.inference_prompt(task, texts);
        let raw = self.ask(Stage::Judge, prompt, schema::verdict).await?;
        Ok(match self.config.format {
            LlmFormat::Text => parse::parse_verdict(&raw),
            LlmFormat::Json => parse::parse_verdict_json(&raw),
        })
    }
}

impl Brain {
    /// Asks for `k` rewordings of a task that keep its meaning and checks each against the
    /// scene's objects, given by name ([`paraphrase::meaning_check`]). The scripted backend answers from
    /// the rewordings a real model gave, recorded in `rewordings/` ([`scripted::recorded_rewordings`]).
    pub async fn paraphrase(&self, task: &str, objects: &[String], k: usize) -> Result<Rewordings, BrainError> {
        let prompt = self.prompts.paraphrase_prompt(task, k);
        let raw = self.ask(Stage::Paraphrase, prompt, schema::rewordings).await?;
        Ok(paraphrase::check_all(task, parse::parse_rewordings(&raw), objects, raw))
    }
}

/// The name a stage's answer schema is sent under.
fn stage_schema_name(stage: Stage) -> &'static str {
    match stage {
        Stage::Propose => "proposal",
        Stage::Decompose => "decomposition",
        Stage::Judge => "verdict",
        Stage::Paraphrase => "rewordings",
    }
}
