//! Task text encoders. The shipped one is a bag of learned word embeddings over the training
//! vocabulary: an unseen wording that recombines training words gets the mean of their
//! embeddings, and words never seen in training are left out. A stronger frozen encoder can
//! replace it behind [`TextEncoder`].

use tch::nn;
use tch::{Kind, Tensor};

/// Turns task descriptions into fixed-size vectors.
pub trait TextEncoder {
    /// The vector size.
    fn dim(&self) -> i64;
    /// One row per task.
    fn encode(&self, tasks: &[&str]) -> Tensor;
}

/// Lower-case words of a task description.
pub fn words(task: &str) -> Vec<String> {
    task.to_lowercase().split(|c: char| !c.is_alphanumeric()).filter(|w| !w.is_empty()).map(str::to_string).collect()
}

/// The vocabulary of a set of tasks, sorted.
pub fn vocabulary(tasks: &[String]) -> Vec<String> {
    let mut v: Vec<String> = tasks.iter().flat_map(|t| words(t)).collect();
    v.sort();
    v.dedup();
    v
}

/// Mean of learned word embeddings; unknown words are dropped (all unknown: the zero vector).
#[derive(Debug)]
pub struct WordBag {
    vocab: Vec<String>,
    emb: nn::Embedding,
    dim: i64,
}

impl WordBag {
    /// Embeddings for `vocab` under `path`.
    pub fn new(path: nn::Path, vocab: Vec<String>, dim: i64) -> WordBag {
        let emb = nn::embedding(path / "words", vocab.len().max(1) as i64 + 1, dim, Default::default());
        WordBag { vocab, emb, dim }
    }

    /// The vocabulary.
    pub fn vocab(&self) -> &[String] {
        &self.vocab
    }

    /// The ids of a task's known words.
    pub fn ids(&self, task: &str) -> Vec<i64> {
        words(task).iter().filter_map(|w| self.vocab.binary_search(w).ok()).map(|i| i as i64).collect()
    }

    /// The words of a task this encoder does not know.
    pub fn unknown(&self, task: &str) -> Vec<String> {
        words(task).into_iter().filter(|w| self.vocab.binary_search(w).is_err()).collect()
    }
}

impl TextEncoder for WordBag {
    fn dim(&self) -> i64 {
        self.dim
    }

    fn encode(&self, tasks: &[&str]) -> Tensor {
        let ids: Vec<Vec<i64>> = tasks.iter().map(|t| self.ids(t)).collect();
        let len = ids.iter().map(Vec::len).max().unwrap_or(0).max(1);
        let pad = self.vocab.len() as i64;
        let mut flat = Vec::with_capacity(tasks.len() * len);
        let mut mask = Vec::with_capacity(tasks.len() * len);
        for row in &ids {
            for k in 0..len {
                flat.push(row.get(k).copied().unwrap_or(pad));
                mask.push(if k < row.len() { 1.0f32 } else { 0.0 });
            }
        }
        let b = tasks.len() as i64;
        let dev = self.emb.ws.device();
        let idx = Tensor::from_slice(&flat).view([b, len as i64]).to_device(dev);
        let m = Tensor::from_slice(&mask).view([b, len as i64, 1]).to_device(dev);
        let e = idx.apply(&self.emb) * &m;
        let count = m.sum_dim_intlist([1i64].as_slice(), false, Kind::Float).clamp_min(1.0);
        e.sum_dim_intlist([1i64].as_slice(), false, Kind::Float) / count
    }
}
