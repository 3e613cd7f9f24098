//! A real HTTP/1.1 server on 127.0.0.1 that speaks the chat-completions format, with a
//! programmed sequence of replies (the last one repeats). It records what it was sent.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::TcpListener;

/// One programmed reply.
#[derive(Clone, Debug)]
pub enum Reply {
    /// 200 with a chat completion whose content is this text.
    Answer(String),
    /// A status, extra headers and a raw body.
    Status(u16, Vec<(&'static str, String)>, String),
    /// Never answer.
    Hang,
}

/// A running server.
pub struct FakeLlm {
    /// Its base URL.
    pub url: String,
    /// Requests received.
    pub hits: Arc<AtomicUsize>,
    /// Authorization headers received.
    pub auth: Arc<Mutex<Vec<String>>>,
    /// Request bodies received.
    pub bodies: Arc<Mutex<Vec<String>>>,
    task: tokio::task::JoinHandle<()>,
}

impl Drop for FakeLlm {
    fn drop(&mut self) {
        self.task.abort();
    }
}

/// A chat-completion body with this content.
pub fn completion(content: &str) -> String {
    serde_json::json!({
        "id": "test", "object": "chat.completion", "created": 0, "model": "test-model",
        "choices": [ { "index": 0, "message": { "role": "assistant", "content": content }, "finish_reason": "stop" } ]
    })
    .to_string()
}

async fn read_request(sock: &mut tokio::net::TcpStream) -> Option<(String, String)> {
    let mut buf = Vec::new();
    let mut chunk = [0u8; 8192];
    loop {
        let n = sock.read(&mut chunk).await.ok()?;
        if n == 0 {
            return None;
        }
        buf.extend_from_slice(&chunk[..n]);
        if let Some(end) = buf.windows(4).position(|w| w == b"\r\n\r\n") {
            let head = String::from_utf8_lossy(&buf[..end]).to_string();
            let len = head
                .lines()
                .find_map(|l| {
                    l.to_ascii_lowercase()
                        .strip_prefix("content-length:")
                        .map(|v| v.trim().parse::<usize>().unwrap_or(0))
                })
                .unwrap_or(0);
            while buf.len() < end + 4 + len {
                let n = sock.read(&mut chunk).await.ok()?;
                if n == 0 {
                    break;
                }
                buf.extend_from_slice(&chunk[..n]);
            }
            let body = String::from_utf8_lossy(&buf[end + 4..]).to_string();
            return Some((head, body));
        }
    }
}

impl FakeLlm {
    /// Starts the server on a free port.
    pub async fn start(replies: Vec<Reply>) -> FakeLlm {
        let listener = TcpListener::bind("127.0.0.1:0").await.expect("bind 127.0.0.1");
        let url = format!("http://{}", listener.local_addr().expect("addr"));
        let hits = Arc::new(AtomicUsize::new(0));
        let auth = Arc::new(Mutex::new(Vec::new()));
        let bodies = Arc::new(Mutex::new(Vec::new()));
        let (h, a, b) = (hits.clone(), auth.clone(), bodies.clone());
        let task = tokio::spawn(async move {
            loop {
                let Ok((mut sock, _)) = listener.accept().await else { return };
                let (h, a, b, replies) = (h.clone(), a.clone(), b.clone(), replies.clone());
                tokio::spawn(async move {
                    let Some((head, body)) = read_request(&mut sock).await else { return };
                    let i = h.fetch_add(1, Ordering::SeqCst);
                    if let Some(v) = head
                        .lines()
                        .find_map(|l| l.strip_prefix("authorization: ").or_else(|| l.strip_prefix("Authorization: ")))
                    {
                        a.lock().unwrap().push(v.to_string());
                    }
                    b.lock().unwrap().push(body);
                    let reply = replies.get(i).or(replies.last()).cloned().unwrap_or(Reply::Hang);
                    let (status, headers, body) = match reply {
                        Reply::Answer(text) => (200, vec![], completion(&text)),
                        Reply::Status(s, hs, body) => (s, hs, body),
                        Reply::Hang => {
                            tokio::time::sleep(Duration::from_secs(30)).await;
                            return;
                        }
                    };
                    let mut out = format!(
                        "HTTP/1.1 {status} X\r\ncontent-type: application/json\r\ncontent-length: {}\r\nconnection: close\r\n",
                        body.len()
                    );
                    for (k, v) in headers {
                        out.push_str(&format!("{k}: {v}\r\n"));
                    }
                    out.push_str("\r\n");
                    out.push_str(&body);
                    let _ = sock.write_all(out.as_bytes()).await;
                    let _ = sock.shutdown().await;
                });
            }
        });
        FakeLlm { url, hits, auth, bodies, task }
    }

    /// Requests received so far.
    pub fn hits(&self) -> usize {
        self.hits.load(Ordering::SeqCst)
    }
}
