//! Task text encoders. The shipped one is a bag of learned word embeddings over the training
//! vocabulary (or a GRU over them, which keeps their order): an unseen wording that recombines
//! training words gets a vector from their embeddings, and words never seen in training are
//! left out. A stronger frozen encoder can replace it behind [`TextEncoder`].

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

/// How the learned word embeddings of a task become its vector.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum WordOrder {
    /// Their mean: order is lost, so "move the red block onto the blue block" and its swap get
    /// the same vector.
    #[default]
    Bag,
    /// A GRU reads them in order; its state after the last known word is the vector.
    Gru,
}

/// Learned word embeddings, averaged or read in order (see [`WordOrder`]); unknown words are
/// dropped (all unknown: the zero vector).
#[derive(Debug)]
pub struct WordBag {
    vocab: Vec<String>,
    emb: nn::Embedding,
    dim: i64,
    gru: Option<nn::GRU>,
}

impl WordBag {
    /// Embeddings for `vocab` under `path`, combined by `order`.
    pub fn new(path: nn::Path, vocab: Vec<String>, dim: i64, order: WordOrder) -> WordBag {
        let emb = nn::embedding(&path / "words", vocab.len().max(1) as i64 + 1, dim, Default::default());
        let gru = (order == WordOrder::Gru)
            .then(|| nn::gru(&path / "gru", dim, dim, nn::RNNConfig { batch_first: true, ..Default::default() }));
        WordBag { vocab, emb, dim, gru }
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
        let count = m.sum_dim_intlist([1i64].as_slice(), false, Kind::Float);
        match &self.gru {
            None => e.sum_dim_intlist([1i64].as_slice(), false, Kind::Float) / count.clamp_min(1.0),
            Some(gru) => {
                use tch::nn::RNN;
                let (out, _) = gru.seq(&e);
                let last: Vec<i64> = ids.iter().map(|r| r.len().saturating_sub(1) as i64).collect();
                let at = Tensor::from_slice(&last).to_device(dev).view([b, 1, 1]).expand([b, 1, self.dim], false);
                out.gather(1, &at, false).squeeze_dim(1) * count.clamp_max(1.0)
            }
        }
    }
}
