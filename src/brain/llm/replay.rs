//! The recorded-response store (a "cassette"): a directory of pretty-printed JSON files, one per
//! exchange, named `<stage>-<key>.json`, that a user can inspect, diff and commit. A miss
//! writes the unanswered prompt to `misses/<stage>-<key>.txt` and says so.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::{ChatRequest, LlmError, Message, ResponseFormat, Stage};

/// One recorded exchange.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Exchange {
    /// The request's key (a hash of the model and the messages).
    pub key: String,
    /// The stage that asked.
    pub stage: Stage,
    /// The model.
    pub model: String,
    /// The sampling temperature it was asked with.
    pub temperature: f64,
    /// The request.
    pub messages: Vec<Message>,
    /// The answer schema it was asked with (`--llm-format json`); absent for free text.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub response_format: Option<ResponseFormat>,
    /// How long the live server took to answer, seconds (absent in older recordings).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seconds: Option<f64>,
    /// The answer.
    pub response: String,
}

/// A cassette directory.
#[derive(Clone, Debug)]
pub struct Cassette {
    dir: PathBuf,
}

impl Cassette {
    /// Opens (and for recording, creates) a cassette directory.
    pub fn open(dir: &Path, create: bool) -> Result<Cassette, LlmError> {
        if create {
            std::fs::create_dir_all(dir)
                .map_err(|e| LlmError::Cassette { path: dir.to_path_buf(), message: e.to_string() })?;
        } else if !dir.is_dir() {
            return Err(LlmError::Cassette {
                path: dir.to_path_buf(),
                message: "no such directory (record one with --llm record)".into(),
            });
        }
        Ok(Cassette { dir: dir.to_path_buf() })
    }

    /// The directory.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    fn path(&self, req: &ChatRequest) -> PathBuf {
        self.dir.join(format!("{}-{}.json", req.stage.name(), req.key()))
    }

    /// The recorded answer to `req`, if there is one.
    pub fn get(&self, req: &ChatRequest) -> Result<Option<String>, LlmError> {
        Ok(self.exchange(req)?.map(|ex| ex.response))
    }

    /// The whole recorded exchange for `req`, if there is one.
    pub fn exchange(&self, req: &ChatRequest) -> Result<Option<Exchange>, LlmError> {
        let path = self.path(req);
        let text = match std::fs::read_to_string(&path) {
            Ok(t) => t,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
            Err(e) => return Err(LlmError::Cassette { path, message: e.to_string() }),
        };
        let ex: Exchange = serde_json::from_str(&text)
            .map_err(|e| LlmError::Cassette { path: path.clone(), message: e.to_string() })?;
        Ok(Some(ex))
    }

    /// Records an exchange and how long it took (written to a temporary file, then renamed into place).
    pub fn put(&self, req: &ChatRequest, response: &str, seconds: Option<f64>) -> Result<(), LlmError> {
        let path = self.path(req);
        let ex = Exchange {
            key: req.key(),
            stage: req.stage,
            model: req.model.clone(),
            temperature: req.temperature,
            messages: req.messages.clone(),
            response_format: req.response_format.clone(),
            seconds,
            response: response.to_string(),
        };
        let text = serde_json::to_string_pretty(&ex)
            .map_err(|e| LlmError::Cassette { path: path.clone(), message: e.to_string() })?;
        let tmp = path.with_extension("json.partial");
        std::fs::write(&tmp, text + "\n")
            .and_then(|_| std::fs::rename(&tmp, &path))
            .map_err(|e| LlmError::Cassette { path, message: e.to_string() })
    }

    /// The error for a request with no recording, after writing its prompt where a user can read it.
    pub fn miss(&self, req: &ChatRequest) -> LlmError {
        let misses = self.dir.join("misses");
        let prompt = misses.join(format!("{}-{}.txt", req.stage.name(), req.key()));
        if let Err(e) = std::fs::create_dir_all(&misses).and_then(|_| std::fs::write(&prompt, req.prompt())) {
            return LlmError::Cassette {
                path: prompt,
                message: format!("replay miss, and writing the prompt failed: {e}"),
            };
        }
        LlmError::CassetteMiss { stage: req.stage, key: req.key(), cassette: self.dir.clone(), prompt }
    }
}
