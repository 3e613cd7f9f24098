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
}

impl Stage {
    /// The stage's name in files and messages.
    pub fn name(self) -> &'static str {
        match self {
            Stage::Propose => "propose",
            Stage::Decompose => "decompose",
            Stage::Judge => "judge",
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
        }
    }

    /// A stable 64-bit FNV-1a hash of the model and the messages, as 16 hex digits.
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
