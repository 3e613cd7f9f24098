//! Task text encoders. The light one is a bag of learned word embeddings over the training
//! vocabulary (or a GRU over them, which keeps their order): an unseen wording that recombines
//! training words gets a vector from their embeddings, and words never seen in training are
//! left out. The other is a frozen pretrained sentence encoder ([`SentenceEncoder`]) whose
//! vectors, cached per task string, a learned layer projects to the policy's task vector.

use std::collections::BTreeMap;
use std::path::Path;
use std::sync::Mutex;

use tch::nn::{self, Module};
use tch::{Kind, Tensor};

use super::error::PolicyError;
use super::sentence::SentenceEncoder;

/// Which encoder turns the task's words into its vector; saved in the checkpoint's config.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum TextEncoderKind {
    /// Learned word embeddings over the training vocabulary ([`WordBag`]).
    #[default]
    Words,
    /// The frozen pretrained all-MiniLM-L6-v2 sentence encoder, projected by a learned layer.
    Minilm,
    /// The same frozen encoder's word-piece states (one per token, in context): the task vector
    /// pools them by learned attention, and the scene slots attend over them to find the words
    /// that name their objects, which they match to the sensed objects' names in the encoder's
    /// own space (`grounding.rs`), so a synonym finds the object its name means.
    MinilmTokens,
}

/// The size of all-MiniLM-L6-v2's sentence vectors.
pub const MINILM_DIM: i64 = 384;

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

/// The sentence vectors of task strings, computed by a frozen [`SentenceEncoder`] once per
/// string and kept (the checkpoint saves them, so a policy runs its training tasks without the
/// model files), and a learned projection to the policy's task vector.
#[derive(Debug)]
pub struct SentenceText {
    proj: nn::Linear,
    cache: Mutex<BTreeMap<String, Vec<f32>>>,
    encoder: Mutex<Option<SentenceEncoder>>,
    /// With [`TextEncoderKind::MinilmTokens`]: the cache holds each string's word-piece states
    /// (pieces × [`MINILM_DIM`] values), and the task vector pools them with these weights.
    pool: Option<nn::Linear>,
    /// With [`TextEncoderKind::MinilmTokens`] and [`WordOrder::Gru`]: a GRU reads the projected
    /// pieces in order instead, and its state after the last piece is the task vector.
    gru: Option<nn::GRU>,
}

impl SentenceText {
    /// A projection from the sentence vectors to `dim` under `path`, with an empty cache.
    pub fn new(path: nn::Path, dim: i64) -> SentenceText {
        SentenceText {
            proj: nn::linear(&path / "proj", MINILM_DIM, dim, Default::default()),
            cache: Mutex::new(BTreeMap::new()),
            encoder: Mutex::new(None),
            pool: None,
            gru: None,
        }
    }

    /// The word-piece form ([`TextEncoderKind::MinilmTokens`]): the task vector is the
    /// projection of its pieces' states pooled by a learned attention ([`WordOrder::Bag`]), or
    /// a GRU's state after reading the projected pieces in order ([`WordOrder::Gru`]).
    pub fn tokens(path: nn::Path, dim: i64, order: WordOrder) -> SentenceText {
        let gru = (order == WordOrder::Gru)
            .then(|| nn::gru(&path / "gru", dim, dim, nn::RNNConfig { batch_first: true, ..Default::default() }));
        SentenceText {
            pool: Some(nn::linear(&path / "pool", MINILM_DIM, 1, Default::default())),
            gru,
            ..SentenceText::new(path, dim)
        }
    }

    /// Whether it caches word-piece states rather than sentence vectors.
    pub fn is_tokens(&self) -> bool {
        self.pool.is_some()
    }

    fn cache(&self) -> std::sync::MutexGuard<'_, BTreeMap<String, Vec<f32>>> {
        self.cache.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
    }

    /// A copy of the cached sentence vectors, by task string.
    pub fn cached(&self) -> BTreeMap<String, Vec<f32>> {
        self.cache().clone()
    }

    /// Adds sentence vectors (from a checkpoint); each must have the encoder's size.
    pub fn insert_cached(&self, vectors: BTreeMap<String, Vec<f32>>) -> Result<(), PolicyError> {
        let fits = |n: usize| match self.is_tokens() {
            true => n > 0 && n as i64 % MINILM_DIM == 0,
            false => n as i64 == MINILM_DIM,
        };
        if let Some((task, v)) = vectors.iter().find(|(_, v)| !fits(v.len())) {
            return Err(PolicyError::Checkpoint(format!(
                "the cached vector of '{task}' has {} values, not {}{MINILM_DIM}",
                v.len(),
                if self.is_tokens() { "a multiple of " } else { "" }
            )));
        }
        self.cache().extend(vectors);
        Ok(())
    }

    /// The directory of the encoder in use, if one is loaded.
    pub fn model_dir(&self) -> Option<std::path::PathBuf> {
        let slot = self.encoder.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
        slot.as_ref().map(|e| e.dir().to_path_buf())
    }

    /// Makes sure every task has its vector, encoding the missing ones with the encoder in
    /// `model` (loaded the first time it is needed).
    pub fn prepare(&self, tasks: &[&str], model: Option<&Path>) -> Result<(), PolicyError> {
        let missing: Vec<&str> = {
            let cache = self.cache();
            let mut m: Vec<&str> = tasks.iter().copied().filter(|t| !cache.contains_key(*t)).collect();
            m.sort_unstable();
            m.dedup();
            m
        };
        if missing.is_empty() {
            return Ok(());
        }
        let mut slot = self.encoder.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
        if slot.is_none() {
            let dir = model.ok_or_else(|| {
                PolicyError::TextModel(format!(
                    "'{}' is not among the tasks this policy has sentence vectors for, and no sentence encoder is \
                     given (--text-model DIR or BBSEA_TEXT_MODEL; scripts/text-model.sh installs one)",
                    missing[0]
                ))
            })?;
            let e = SentenceEncoder::load(dir)?;
            if e.dim() != MINILM_DIM {
                return Err(PolicyError::TextModel(format!(
                    "{}: a {}-d encoder; the policy takes {MINILM_DIM}-d sentence vectors",
                    dir.display(),
                    e.dim()
                )));
            }
            *slot = Some(e);
        }
        let Some(encoder) = slot.as_ref() else { return Ok(()) };
        let rows: Vec<Tensor> = match self.is_tokens() {
            true => encoder.embed_tokens(&missing)?,
            false => {
                let vectors = encoder.embed(&missing)?;
                (0..missing.len() as i64).map(|i| vectors.get(i)).collect()
            }
        };
        let mut cache = self.cache();
        for (task, t) in missing.iter().zip(rows) {
            let row: Vec<f32> = Vec::try_from(t.contiguous().view([-1])).map_err(PolicyError::Torch)?;
            cache.insert((*task).to_string(), row);
        }
        Ok(())
    }

    /// The word-piece states of strings, padded: [B, longest, [`MINILM_DIM`]] and the mask
    /// [B, longest] (1 on a piece), on the projection's device. A string not prepared gets one
    /// zero piece, and an error is logged. In the sentence form each string is one piece.
    pub fn pieces(&self, texts: &[&str]) -> (Tensor, Tensor) {
        let cache = self.cache();
        let d = MINILM_DIM as usize;
        let rows: Vec<&[f32]> = texts
            .iter()
            .map(|t| match cache.get(*t) {
                Some(v) => v.as_slice(),
                None => {
                    tracing::error!("no sentence vector for '{t}' (not prepared): the zero vector is used");
                    &[]
                }
            })
            .collect();
        let len = rows.iter().map(|r| r.len() / d).max().unwrap_or(0).max(1);
        let mut flat = vec![0.0f32; texts.len() * len * d];
        let mut mask = vec![0.0f32; texts.len() * len];
        for (b, r) in rows.iter().enumerate() {
            flat[b * len * d..b * len * d + r.len()].copy_from_slice(r);
            for k in 0..r.len() / d {
                mask[b * len + k] = 1.0;
            }
        }
        let dev = self.proj.ws.device();
        let b = texts.len() as i64;
        (
            Tensor::from_slice(&flat).view([b, len as i64, MINILM_DIM]).to_device(dev),
            Tensor::from_slice(&mask).view([b, len as i64]).to_device(dev),
        )
    }

    /// Each string's pieces pooled by their mean, unit length: [B, [`MINILM_DIM`]] (in the
    /// sentence form, its sentence vector).
    pub fn mean_pieces(&self, texts: &[&str]) -> Tensor {
        let (x, m) = self.pieces(texts);
        let m3 = m.unsqueeze(-1);
        let mean = (x * &m3).sum_dim_intlist([1i64].as_slice(), false, Kind::Float)
            / m3.sum_dim_intlist([1i64].as_slice(), false, Kind::Float).clamp_min(1.0);
        let norm = mean.norm_scalaropt_dim(2.0, [1i64].as_slice(), true).clamp_min(1e-12);
        mean / norm
    }
}

impl TextEncoder for SentenceText {
    fn dim(&self) -> i64 {
        self.proj.ws.size()[0]
    }

    /// Tasks not prepared (see [`SentenceText::prepare`]) get the zero sentence vector, and an
    /// error is logged: the policy's callers prepare every task first.
    fn encode(&self, tasks: &[&str]) -> Tensor {
        if let Some(gru) = &self.gru {
            use tch::nn::RNN;
            let (x, m) = self.pieces(tasks);
            let (out, _) = gru.seq(&self.proj.forward(&x));
            let (b, dim) = (tasks.len() as i64, self.dim());
            let last = (m.sum_dim_intlist([1i64].as_slice(), false, Kind::Int64) - 1).clamp_min(0);
            return out.gather(1, &last.view([b, 1, 1]).expand([b, 1, dim], false), false).squeeze_dim(1);
        }
        if let Some(pool) = &self.pool {
            let (x, m) = self.pieces(tasks);
            let logits = x.apply(pool).squeeze_dim(-1).masked_fill(&m.eq(0.0), -1e9);
            let w = logits.softmax(-1, Kind::Float).unsqueeze(-1);
            return self.proj.forward(&(x * w).sum_dim_intlist([1i64].as_slice(), false, Kind::Float));
        }
        let cache = self.cache();
        let mut flat = Vec::with_capacity(tasks.len() * MINILM_DIM as usize);
        for t in tasks {
            match cache.get(*t) {
                Some(v) => flat.extend_from_slice(v),
                None => {
                    tracing::error!("no sentence vector for '{t}' (not prepared): the zero vector is used");
                    flat.extend(std::iter::repeat_n(0.0f32, MINILM_DIM as usize));
                }
            }
        }
        let x = Tensor::from_slice(&flat).view([tasks.len() as i64, MINILM_DIM]).to_device(self.proj.ws.device());
        self.proj.forward(&x)
    }
}

/// The policy's task encoder, of the kind its configuration names.
#[derive(Debug)]
pub enum TaskText {
    /// Learned word embeddings.
    Words(Box<WordBag>),
    /// A frozen sentence encoder's cached vectors, projected.
    Sentence(Box<SentenceText>),
}

impl TaskText {
    /// The word vocabulary (empty for a sentence encoder).
    pub fn vocab(&self) -> &[String] {
        match self {
            TaskText::Words(w) => w.vocab(),
            TaskText::Sentence(_) => &[],
        }
    }

    /// Makes sure every task can be encoded: a no-op for words (unknown words are dropped), the
    /// sentence vectors of missing tasks for a sentence encoder (see [`SentenceText::prepare`]).
    pub fn prepare(&self, tasks: &[&str], model: Option<&Path>) -> Result<(), PolicyError> {
        match self {
            TaskText::Words(_) => Ok(()),
            TaskText::Sentence(s) => s.prepare(tasks, model),
        }
    }
}

impl TextEncoder for TaskText {
    fn dim(&self) -> i64 {
        match self {
            TaskText::Words(w) => w.dim(),
            TaskText::Sentence(s) => s.dim(),
        }
    }

    fn encode(&self, tasks: &[&str]) -> Tensor {
        match self {
            TaskText::Words(w) => w.encode(tasks),
            TaskText::Sentence(s) => s.encode(tasks),
        }
    }
}
