//! Any OpenAI-compatible `POST {base}/v1/chat/completions` server (OpenAI, vLLM, llama.cpp
//! server, Ollama): timeouts, bounded retries with exponential backoff and jitter on 429, 5xx,
//! timeouts and connection errors, `Retry-After` honoured, a bound on concurrent requests.

use std::sync::Arc;
use std::time::Duration;

use serde::{Deserialize, Serialize};
use tokio::sync::Semaphore;

use super::{ChatRequest, LlmError, SchemaShape};

/// An API key. Its `Debug` prints `***`; it is only ever written into the Authorization header.
#[derive(Clone, PartialEq, Eq)]
pub struct ApiKey(String);

impl ApiKey {
    /// Wraps a key; an empty string is no key.
    pub fn new(key: String) -> Option<ApiKey> {
        let k = key.trim().to_string();
        (!k.is_empty()).then_some(ApiKey(k))
    }
}

impl std::fmt::Debug for ApiKey {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("***")
    }
}

/// How to reach the server.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OpenAiConfig {
    /// The server's base URL, e.g. `http://127.0.0.1:8080` or `https://api.openai.com`
    /// (`/v1/chat/completions` is appended; a trailing `/v1` is accepted).
    pub base_url: String,
    /// The key, if the server needs one.
    #[serde(skip)]
    pub api_key: Option<ApiKey>,
    /// Seconds one request may take before it counts as timed out.
    pub timeout_s: f64,
    /// Retries after the first attempt (on 429, 5xx, timeouts and connection errors).
    pub max_retries: u32,
    /// The first backoff, seconds; it doubles with each retry (with ±50 % jitter).
    pub backoff_s: f64,
    /// `Retry-After` and backoff are capped at this many seconds.
    pub max_wait_s: f64,
    /// At most this many requests in flight at once.
    pub max_concurrent: usize,
    /// How an answer schema is sent as `response_format`.
    #[serde(default)]
    pub schema_shape: SchemaShape,
}

impl Default for OpenAiConfig {
    fn default() -> Self {
        OpenAiConfig {
            base_url: "http://127.0.0.1:8080".into(),
            api_key: None,
            timeout_s: 180.0,
            max_retries: 4,
            backoff_s: 1.0,
            max_wait_s: 60.0,
            max_concurrent: 4,
            schema_shape: SchemaShape::JsonSchema,
        }
    }
}

/// The client.
#[derive(Clone, Debug)]
pub struct OpenAiClient {
    cfg: OpenAiConfig,
    url: String,
    http: reqwest::Client,
    slots: Arc<Semaphore>,
}

#[derive(Deserialize)]
struct Completion {
    choices: Vec<Choice>,
}

#[derive(Deserialize)]
struct Choice {
    message: ChoiceMessage,
}

#[derive(Deserialize)]
struct ChoiceMessage {
    content: Option<String>,
}

#[derive(Serialize)]
struct Body<'a> {
    model: &'a str,
    messages: &'a [super::Message],
    temperature: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    max_tokens: Option<u32>,
    #[serde(skip_serializing_if = "Option::is_none")]
    response_format: Option<Box<serde_json::value::RawValue>>,
}

/// The `response_format` value for a schema in a server's shape. The schema is spliced in as
/// written, so its property order (the order a grammar makes the model write in) survives.
fn response_format(shape: SchemaShape, name: &str, schema: &str) -> Result<Box<serde_json::value::RawValue>, String> {
    let name = serde_json::to_string(name).map_err(|e| e.to_string())?;
    let text = match shape {
        SchemaShape::JsonSchema => {
            format!(r#"{{"type":"json_schema","json_schema":{{"name":{name},"strict":true,"schema":{schema}}}}}"#)
        }
        SchemaShape::JsonObject => format!(r#"{{"type":"json_object","schema":{schema}}}"#),
    };
    serde_json::value::RawValue::from_string(text).map_err(|e| format!("the answer schema is not JSON: {e}"))
}

/// Whether an error status (sent with a schema) means the server refused the schema's shape:
/// a 400/422 that is not about the prompt's length, or a 500 that names the field (as
/// llama-cpp-python's "Input should be 'text' or 'json_object'" does).
fn refuses_format(status: u16, body: &str) -> bool {
    let b = body.to_ascii_lowercase();
    let names_it = ["response_format", "json_schema", "json_object", "schema", "grammar"].iter().any(|w| b.contains(w));
    match status {
        400 | 422 => names_it || !(b.contains("context") || b.contains("token")),
        500..=599 => names_it,
        _ => false,
    }
}

fn snippet(s: &str) -> String {
    let one: String = s.chars().take(200).collect();
    one.replace('\n', " ")
}

impl OpenAiClient {
    /// Builds the client (no request is sent).
    pub fn new(cfg: OpenAiConfig) -> Result<OpenAiClient, LlmError> {
        // reqwest is built without a TLS provider of its own; ring is installed once per process.
        #[allow(deprecated)]
        let _ = rustls::crypto::ring::default_provider().install_default();
        let base = cfg.base_url.trim_end_matches('/');
        if !(base.starts_with("http://") || base.starts_with("https://")) {
            return Err(LlmError::Client(format!("the LLM URL must start with http:// or https://, got `{base}`")));
        }
        let url = if base.ends_with("/v1") {
            format!("{base}/chat/completions")
        } else {
            format!("{base}/v1/chat/completions")
        };
        if cfg.timeout_s.is_nan() || cfg.timeout_s <= 0.0 || cfg.max_concurrent == 0 {
            return Err(LlmError::Client("timeout and concurrency must be positive".into()));
        }
        let http = reqwest::Client::builder()
            .timeout(Duration::from_secs_f64(cfg.timeout_s))
            .connect_timeout(Duration::from_secs_f64(cfg.timeout_s.min(10.0)))
            .build()
            .map_err(|e| LlmError::Client(e.to_string()))?;
        let slots = Arc::new(Semaphore::new(cfg.max_concurrent));
        Ok(OpenAiClient { cfg, url, http, slots })
    }

    /// The endpoint requests go to.
    pub fn url(&self) -> &str {
        &self.url
    }

    /// Sends one request, retrying as configured, and returns the answer's text.
    pub async fn chat(&self, req: &ChatRequest) -> Result<String, LlmError> {
        let _slot = self.slots.acquire().await.map_err(|e| LlmError::Client(e.to_string()))?;
        let shape = self.cfg.schema_shape;
        let format = match &req.response_format {
            Some(f) => Some(response_format(shape, &f.name, &f.schema).map_err(LlmError::Client)?),
            None => None,
        };
        let sent_schema = format.is_some();
        let body = Body {
            model: &req.model,
            messages: &req.messages,
            temperature: req.temperature,
            max_tokens: req.max_tokens,
            response_format: format,
        };
        let body = serde_json::to_vec(&body).map_err(|e| LlmError::Client(e.to_string()))?;
        let stage = req.stage;
        let url = self.url.clone();
        let attempts = self.cfg.max_retries + 1;
        let mut last = String::new();
        for attempt in 0..attempts {
            let mut rb =
                self.http.post(&self.url).header(reqwest::header::CONTENT_TYPE, "application/json").body(body.clone());
            if let Some(k) = &self.cfg.api_key {
                rb = rb.bearer_auth(&k.0);
            }
            let mut wait = None;
            match rb.send().await {
                Ok(resp) => {
                    let status = resp.status().as_u16();
                    let retry_after = resp
                        .headers()
                        .get(reqwest::header::RETRY_AFTER)
                        .and_then(|v| v.to_str().ok())
                        .and_then(|v| v.trim().parse::<f64>().ok());
                    let text = match resp.bytes().await {
                        Ok(t) => String::from_utf8_lossy(&t).into_owned(),
                        Err(e) => {
                            last = format!("reading the body failed: {}", describe(&e, self.cfg.timeout_s));
                            tracing::warn!(%stage, attempt, "{last}");
                            self.pause(req, attempt, None).await;
                            continue;
                        }
                    };
                    match status {
                        200..=299 => {
                            return parse_completion(&text).map_err(|reason| LlmError::BadBody {
                                stage,
                                url,
                                reason,
                                body: snippet(&text),
                            });
                        }
                        401 | 403 => return Err(LlmError::Unauthorized { stage, url, status }),
                        _ if sent_schema && refuses_format(status, &text) => {
                            let sent = match shape {
                                SchemaShape::JsonSchema => "json_schema",
                                SchemaShape::JsonObject => "json_object",
                            };
                            let other = shape.other().flag();
                            return Err(LlmError::FormatRefused {
                                stage,
                                url,
                                status,
                                sent,
                                other,
                                body: snippet(&text),
                            });
                        }
                        429 | 500..=599 => {
                            last = format!("HTTP {status}: {}", snippet(&text));
                            wait = retry_after;
                        }
                        _ => return Err(LlmError::Status { stage, url, status, body: snippet(&text) }),
                    }
                }
                Err(e) => last = describe(&e, self.cfg.timeout_s),
            }
            tracing::warn!(%stage, attempt, "LLM request failed: {last}");
            if attempt + 1 < attempts {
                self.pause(req, attempt, wait).await;
            }
        }
        Err(LlmError::GaveUp { stage, url, attempts, last })
    }

    async fn pause(&self, req: &ChatRequest, attempt: u32, retry_after: Option<f64>) {
        let backoff = self.cfg.backoff_s * 2f64.powi(attempt as i32) * jitter(&req.key(), attempt);
        let s = retry_after.unwrap_or(backoff).clamp(0.0, self.cfg.max_wait_s);
        tokio::time::sleep(Duration::from_secs_f64(s)).await;
    }
}

/// A factor in [0.5, 1.5) drawn from the request and the attempt (seeded, not random).
fn jitter(key: &str, attempt: u32) -> f64 {
    let mut h: u64 = 0x9e37_79b9_7f4a_7c15 ^ attempt as u64;
    for b in key.bytes() {
        h = (h ^ b as u64).wrapping_mul(0x0000_0100_0000_01b3);
    }
    0.5 + (h >> 11) as f64 / (1u64 << 53) as f64
}

fn describe(e: &reqwest::Error, timeout_s: f64) -> String {
    if e.is_timeout() {
        format!("timed out after {timeout_s} s")
    } else if e.is_connect() {
        "could not connect".to_string()
    } else {
        // reqwest's message names the URL, never the headers.
        e.to_string()
    }
}

fn parse_completion(text: &str) -> Result<String, String> {
    let c: Completion = serde_json::from_str(text).map_err(|e| format!("not JSON of a chat completion: {e}"))?;
    c.choices
        .into_iter()
        .next()
        .and_then(|ch| ch.message.content)
        .ok_or_else(|| "no choices[0].message.content".to_string())
}
