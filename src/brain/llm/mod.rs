//! The language-model backends behind one request type: `openai` (any OpenAI-compatible
//! server), `record`/`replay` (a cassette of recorded exchanges), and `scripted` (a rule-based
//! stand-in that needs no network). One enum, one `match`.

pub mod openai;
pub mod replay;

use std::path::PathBuf;

use serde::{Deserialize, Serialize};

/// Which stage of the brain a request belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Stage {
    /// Task proposal.
    Propose,
    /// Task decomposition.
    Decompose,
    /// Success inference.
    Judge,
    /// Rewordings of a task (instruction augmentation).
    Paraphrase,
}

impl Stage {
    /// The stage's name in files and messages.
    pub fn name(self) -> &'static str {
        match self {
            Stage::Propose => "propose",
            Stage::Decompose => "decompose",
            Stage::Judge => "judge",
            Stage::Paraphrase => "paraphrase",
        }
    }
}

impl std::fmt::Display for Stage {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// One chat message.
#[derive(Clone, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct Message {
    /// `system`, `user` or `assistant`.
    pub role: String,
    /// The text.
    pub content: String,
}

/// The JSON schema an answer must follow (`--llm-format json`): sent as the request's
/// `response_format` in the shape the server takes ([`SchemaShape`]).
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct ResponseFormat {
    /// The schema's name (`proposal`, `decomposition`, `verdict`).
    pub name: String,
    /// The schema, as compact JSON text (its property order is the order the model writes in).
    pub schema: String,
}

/// What the brain asks the model to write (`--llm-format`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum LlmFormat {
    /// The paper's free-text answers (`reasoning:` / `answer:` sections), read by tolerant parsers.
    #[default]
    Text,
    /// One JSON object per answer, with a schema per stage sent as `response_format`.
    Json,
}

impl LlmFormat {
    /// The format's name in files and reports.
    pub fn name(self) -> &'static str {
        match self {
            LlmFormat::Text => "text",
            LlmFormat::Json => "json",
        }
    }
}

/// How a JSON schema is sent as `response_format` (servers differ).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum SchemaShape {
    /// `{"type": "json_schema", "json_schema": {"name", "schema", "strict"}}`: OpenAI, vLLM, llama.cpp's `llama-server`.
    #[default]
    JsonSchema,
    /// `{"type": "json_object", "schema": ...}`: llama-cpp-python's server (it refuses `json_schema`).
    JsonObject,
}

impl SchemaShape {
    /// The shape as the `--llm-schema-shape` flag spells it.
    pub fn flag(self) -> &'static str {
        match self {
            SchemaShape::JsonSchema => "json-schema",
            SchemaShape::JsonObject => "json-object",
        }
    }

    /// The other shape (what to suggest when a server refuses this one).
    pub fn other(self) -> SchemaShape {
        match self {
            SchemaShape::JsonSchema => SchemaShape::JsonObject,
            SchemaShape::JsonObject => SchemaShape::JsonSchema,
        }
    }
}

/// A chat-completion request: what the key of a recording is made of.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ChatRequest {
    /// The stage asking.
    pub stage: Stage,
    /// The model name.
    pub model: String,
    /// The conversation (the paper's prompts are one user message).
    pub messages: Vec<Message>,
    /// Sampling temperature (the paper used 0.2).
    pub temperature: f64,
    /// An upper bound on the answer's length, tokens.
    pub max_tokens: Option<u32>,
    /// The schema the answer must follow, when the brain asks for JSON.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub response_format: Option<ResponseFormat>,
}

impl ChatRequest {
    /// A one-message request.
    pub fn user(stage: Stage, model: &str, prompt: String, temperature: f64, max_tokens: Option<u32>) -> ChatRequest {
        ChatRequest {
            stage,
            model: model.to_string(),
            messages: vec![Message { role: "user".into(), content: prompt }],
            temperature,
            max_tokens,
            response_format: None,
        }
    }

    /// The same request, asking for an answer that follows `schema`.
    pub fn with_schema(mut self, name: &str, schema: String) -> ChatRequest {
        self.response_format = Some(ResponseFormat { name: name.to_string(), schema });
        self
    }

    /// A stable 64-bit FNV-1a hash of the model, the messages and the schema if there is one
    /// (so requests without a schema keep the keys they were recorded under), as 16 hex digits.
    pub fn key(&self) -> String {
        let mut h: u64 = 0xcbf2_9ce4_8422_2325;
        let mut eat = |bytes: &[u8]| {
            for b in bytes {
                h ^= *b as u64;
                h = h.wrapping_mul(0x0000_0100_0000_01b3);
            }
            h ^= 0xff;
            h = h.wrapping_mul(0x0000_0100_0000_01b3);
        };
        eat(self.model.as_bytes());
        for m in &self.messages {
            eat(m.role.as_bytes());
            eat(m.content.as_bytes());
        }
        if let Some(f) = &self.response_format {
            eat(f.schema.as_bytes());
        }
        format!("{h:016x}")
    }

    /// The text of the last user message.
    pub fn prompt(&self) -> &str {
        self.messages.iter().rev().find(|m| m.role == "user").map(|m| m.content.as_str()).unwrap_or("")
    }
}

/// What can go wrong getting an answer. No variant ever holds the API key.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum LlmError {
    /// The server refused the key (401 or 403).
    #[error(
        "{stage}: the server at {url} refused the API key (HTTP {status}); check BBSEA_LLM_API_KEY / OPENAI_API_KEY"
    )]
    Unauthorized {
        /// The stage.
        stage: Stage,
        /// The endpoint.
        url: String,
        /// 401 or 403.
        status: u16,
    },
    /// Every attempt failed with a retryable status or a network error.
    #[error("{stage}: {url} failed {attempts} times; last: {last}")]
    GaveUp {
        /// The stage.
        stage: Stage,
        /// The endpoint.
        url: String,
        /// Attempts made.
        attempts: u32,
        /// The last failure.
        last: String,
    },
    /// The server answered with a status that retrying will not change.
    #[error("{stage}: {url} answered HTTP {status}: {body}")]
    Status {
        /// The stage.
        stage: Stage,
        /// The endpoint.
        url: String,
        /// The status.
        status: u16,
        /// The start of the body.
        body: String,
    },
    /// The server refused the answer schema in the shape it was sent (not retried).
    #[error(
        "{stage}: the server at {url} refused response_format {{\"type\": \"{sent}\"}} (HTTP {status}: {body}); \
         try --llm-schema-shape {other}, or --llm-format text"
    )]
    FormatRefused {
        /// The stage.
        stage: Stage,
        /// The endpoint.
        url: String,
        /// The status.
        status: u16,
        /// The `type` sent (`json_schema` or `json_object`).
        sent: &'static str,
        /// The `--llm-schema-shape` value to try instead.
        other: &'static str,
        /// The start of the body.
        body: String,
    },
    /// The body was not a chat completion.
    #[error("{stage}: {url} sent a body that is not a chat completion ({reason}): {body}")]
    BadBody {
        /// The stage.
        stage: Stage,
        /// The endpoint.
        url: String,
        /// What was wrong.
        reason: String,
        /// The start of the body.
        body: String,
    },
    /// A replay found no recording for the request.
    #[error("{stage}: no recorded answer for request {key} in {}; the unanswered prompt is in {}", cassette.display(), prompt.display())]
    CassetteMiss {
        /// The stage.
        stage: Stage,
        /// The request's key.
        key: String,
        /// The cassette directory.
        cassette: PathBuf,
        /// Where the prompt was written.
        prompt: PathBuf,
    },
    /// Reading or writing the cassette failed.
    #[error("cassette {}: {message}", path.display())]
    Cassette {
        /// The file.
        path: PathBuf,
        /// What failed.
        message: String,
    },
    /// The client could not be built (a bad URL, TLS set-up).
    #[error("LLM client: {0}")]
    Client(String),
}
