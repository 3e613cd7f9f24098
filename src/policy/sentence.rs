//! A frozen, pretrained sentence encoder: a BERT-family model (all-MiniLM-L6-v2 is the one the
//! set-up script installs: 6 layers, 384-d) run in tch, tokenised by the `tokenizers` crate,
//! read from a local Hugging Face–layout directory (`config.json`, `tokenizer.json`,
//! `model.safetensors`). A sentence's vector is the mean of its last hidden states over its
//! tokens, L2-normalised (sentence-transformers' pooling for this model).

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use serde::Deserialize;
use tch::{Device, Kind, Tensor};

use super::error::PolicyError;

/// The fields of a BERT `config.json` the forward pass needs.
#[derive(Clone, Debug, Deserialize)]
struct BertConfig {
    hidden_size: i64,
    num_attention_heads: i64,
    num_hidden_layers: i64,
    intermediate_size: i64,
    max_position_embeddings: i64,
    #[serde(default = "default_eps")]
    layer_norm_eps: f64,
    #[serde(default = "default_act")]
    hidden_act: String,
}

fn default_eps() -> f64 {
    1e-12
}

fn default_act() -> String {
    "gelu".into()
}

/// The pretrained encoder, loaded on the CPU, its weights frozen.
pub struct SentenceEncoder {
    dir: PathBuf,
    config: BertConfig,
    tokenizer: tokenizers::Tokenizer,
    weights: HashMap<String, Tensor>,
}

impl std::fmt::Debug for SentenceEncoder {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SentenceEncoder").field("dir", &self.dir).field("dim", &self.config.hidden_size).finish()
    }
}

/// Tokens a sentence is cut to (the model was trained on up to 128 word pieces).
const MAX_TOKENS: usize = 128;
/// Sentences encoded in one forward pass.
pub const BATCH: usize = 64;

impl SentenceEncoder {
    /// Loads the model in `dir`; every error names the file and what is wrong with it.
    pub fn load(dir: &Path) -> Result<SentenceEncoder, PolicyError> {
        let file = |name: &str| dir.join(name);
        let bad = |name: &str, why: String| PolicyError::TextModel(format!("{}: {why}", file(name).display()));
        let text = std::fs::read_to_string(file("config.json")).map_err(|e| {
            bad("config.json", format!("{e} (install the model with scripts/text-model.sh, or pass --text-model DIR)"))
        })?;
        let config: BertConfig = serde_json::from_str(&text).map_err(|e| bad("config.json", e.to_string()))?;
        if config.hidden_act != "gelu" {
            return Err(bad("config.json", format!("hidden_act '{}': only gelu is implemented", config.hidden_act)));
        }
        if config.max_position_embeddings < 2 {
            return Err(bad("config.json", "max_position_embeddings must be at least 2".into()));
        }
        if config.num_attention_heads <= 0 || config.hidden_size % config.num_attention_heads != 0 {
            return Err(bad("config.json", "hidden_size is not a multiple of num_attention_heads".into()));
        }
        let mut tokenizer = tokenizers::Tokenizer::from_file(file("tokenizer.json"))
            .map_err(|e| bad("tokenizer.json", e.to_string()))?;
        tokenizer.with_padding(None);
        tokenizer
            .with_truncation(Some(tokenizers::TruncationParams {
                max_length: MAX_TOKENS.min(config.max_position_embeddings as usize),
                ..Default::default()
            }))
            .map_err(|e| bad("tokenizer.json", e.to_string()))?;
        let weights: HashMap<String, Tensor> = Tensor::read_safetensors(file("model.safetensors"))
            .map_err(|e| bad("model.safetensors", e.to_string()))?
            .into_iter()
            .map(|(name, t)| (name.strip_prefix("bert.").map(str::to_string).unwrap_or(name), t))
            .collect();
        let encoder = SentenceEncoder { dir: dir.to_path_buf(), config, tokenizer, weights };
        encoder.check_shapes().map_err(|why| bad("model.safetensors", why))?;
        Ok(encoder)
    }

    /// Where it was loaded from.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// The size of its sentence vectors.
    pub fn dim(&self) -> i64 {
        self.config.hidden_size
    }

    /// Bytes of its weights.
    pub fn weight_bytes(&self) -> usize {
        self.weights.values().map(|t| t.numel() * t.kind().elt_size_in_bytes()).sum()
    }

    /// The word-piece ids of a sentence, `[CLS]` and `[SEP]` included.
    pub fn token_ids(&self, sentence: &str) -> Result<Vec<u32>, PolicyError> {
        let e = self
            .tokenizer
            .encode(sentence, true)
            .map_err(|e| PolicyError::TextModel(format!("tokenising '{sentence}': {e}")))?;
        Ok(e.get_ids().to_vec())
    }

    fn check_shapes(&self) -> Result<(), String> {
        let c = &self.config;
        let (h, i) = (c.hidden_size, c.intermediate_size);
        let mut want: Vec<(String, Vec<i64>)> = vec![
            ("embeddings.position_embeddings.weight".into(), vec![c.max_position_embeddings, h]),
            ("embeddings.token_type_embeddings.weight".into(), vec![-1, h]),
            ("embeddings.LayerNorm.weight".into(), vec![h]),
            ("embeddings.LayerNorm.bias".into(), vec![h]),
        ];
        for l in 0..c.num_hidden_layers {
            let p = format!("encoder.layer.{l}.");
            for n in ["attention.self.query", "attention.self.key", "attention.self.value", "attention.output.dense"] {
                want.push((format!("{p}{n}.weight"), vec![h, h]));
                want.push((format!("{p}{n}.bias"), vec![h]));
            }
            want.push((format!("{p}intermediate.dense.weight"), vec![i, h]));
            want.push((format!("{p}intermediate.dense.bias"), vec![i]));
            want.push((format!("{p}output.dense.weight"), vec![h, i]));
            want.push((format!("{p}output.dense.bias"), vec![h]));
            for n in ["attention.output.LayerNorm", "output.LayerNorm"] {
                want.push((format!("{p}{n}.weight"), vec![h]));
                want.push((format!("{p}{n}.bias"), vec![h]));
            }
        }
        let types = self.weights.get("embeddings.token_type_embeddings.weight");
        if types.is_none_or(|t| t.dim() != 2 || t.size()[0] < 1) {
            return Err("embeddings.token_type_embeddings.weight needs at least one row".into());
        }
        let words =
            self.weights.get("embeddings.word_embeddings.weight").ok_or("no embeddings.word_embeddings.weight")?;
        if words.dim() != 2 || words.size()[1] != h {
            return Err(format!("embeddings.word_embeddings.weight is {:?}, not [vocab, {h}]", words.size()));
        }
        for (name, shape) in want {
            let t = self.weights.get(&name).ok_or_else(|| format!("no tensor '{name}'"))?;
            let size = t.size();
            let fits = size.len() == shape.len() && size.iter().zip(&shape).all(|(a, b)| *b < 0 || a == b);
            if !fits || t.kind() != Kind::Float {
                return Err(format!("'{name}' is {size:?} {:?}, config.json asks {shape:?} f32", t.kind()));
            }
        }
        Ok(())
    }

    fn w(&self, name: &str) -> &Tensor {
        // Every name used by the forward pass was checked at load.
        &self.weights[name]
    }

    fn layer_norm(&self, x: &Tensor, prefix: &str) -> Tensor {
        x.layer_norm(
            [self.config.hidden_size].as_slice(),
            Some(self.w(&format!("{prefix}.weight"))),
            Some(self.w(&format!("{prefix}.bias"))),
            self.config.layer_norm_eps,
            false,
        )
    }

    fn dense(&self, x: &Tensor, prefix: &str) -> Tensor {
        x.linear(self.w(&format!("{prefix}.weight")), Some(self.w(&format!("{prefix}.bias"))))
    }

    /// One unit-norm vector per sentence, [N, dim], on the CPU (in batches of [`BATCH`], so
    /// memory stays bounded however many sentences there are).
    pub fn embed(&self, sentences: &[&str]) -> Result<Tensor, PolicyError> {
        if sentences.len() <= BATCH {
            return self.embed_batch(sentences);
        }
        let parts: Vec<Tensor> = sentences.chunks(BATCH).map(|c| self.embed_batch(c)).collect::<Result<_, _>>()?;
        Ok(Tensor::cat(&parts, 0))
    }

    /// [`SentenceEncoder::embed`]'s unit vectors as rows of numbers, one per sentence.
    pub fn unit_vectors(&self, sentences: &[&str]) -> Result<Vec<Vec<f32>>, PolicyError> {
        let t = self.embed(sentences)?;
        (0..sentences.len() as i64)
            .map(|i| Vec::<f32>::try_from(t.get(i).contiguous()).map_err(PolicyError::Torch))
            .collect()
    }

    /// Each sentence's last hidden states over its word pieces, `[CLS]` and `[SEP]` left out,
    /// each row L2-normalised: one [pieces, dim] tensor per sentence (at least one row: an empty
    /// sentence gives `[CLS]`'s), on the CPU.
    pub fn embed_tokens(&self, sentences: &[&str]) -> Result<Vec<Tensor>, PolicyError> {
        let mut out = Vec::with_capacity(sentences.len());
        for chunk in sentences.chunks(BATCH) {
            let (x, lens) = self.hidden_states(chunk)?;
            for (i, &n) in lens.iter().enumerate() {
                let row = x.get(i as i64);
                let t = if n > 2 { row.narrow(0, 1, n as i64 - 2) } else { row.narrow(0, 0, 1) };
                let norm = t.norm_scalaropt_dim(2.0, [1i64].as_slice(), true).clamp_min(1e-12);
                out.push(t / norm);
            }
        }
        Ok(out)
    }

    fn embed_batch(&self, sentences: &[&str]) -> Result<Tensor, PolicyError> {
        let (x, lens) = self.hidden_states(sentences)?;
        let l = x.size()[1];
        let mask: Vec<f32> =
            lens.iter().flat_map(|&n| (0..l as usize).map(move |k| if k < n { 1.0 } else { 0.0 })).collect();
        let m3 = Tensor::from_slice(&mask).view([lens.len() as i64, l, 1]);
        let summed = (x * &m3).sum_dim_intlist([1i64].as_slice(), false, Kind::Float);
        let mean = summed / m3.sum_dim_intlist([1i64].as_slice(), false, Kind::Float).clamp_min(1.0);
        let norm = mean.norm_scalaropt_dim(2.0, [1i64].as_slice(), true).clamp_min(1e-12);
        Ok(mean / norm)
    }

    /// The last hidden states [N, longest, dim] of a batch of sentences and each one's number
    /// of word pieces.
    fn hidden_states(&self, sentences: &[&str]) -> Result<(Tensor, Vec<usize>), PolicyError> {
        let ids: Vec<Vec<u32>> = sentences.iter().map(|s| self.token_ids(s)).collect::<Result<_, _>>()?;
        let len = ids.iter().map(Vec::len).max().unwrap_or(0).max(1);
        let vocab = self.w("embeddings.word_embeddings.weight").size()[0];
        let mut flat = Vec::with_capacity(ids.len() * len);
        let mut mask = Vec::with_capacity(ids.len() * len);
        for row in &ids {
            for k in 0..len {
                let id = row.get(k).map_or(0, |&i| i as i64);
                if id >= vocab {
                    return Err(PolicyError::TextModel(format!(
                        "{}: token id {id} beyond the model's {vocab} word embeddings",
                        self.dir.join("tokenizer.json").display()
                    )));
                }
                flat.push(id);
                mask.push(if k < row.len() { 1.0f32 } else { 0.0 });
            }
        }
        let (b, l) = (ids.len() as i64, len as i64);
        let x = tch::no_grad(|| {
            let idx = Tensor::from_slice(&flat).view([b, l]);
            let m = Tensor::from_slice(&mask).view([b, l]);
            let pos = Tensor::arange(l, (Kind::Int64, Device::Cpu));
            let x = self.w("embeddings.word_embeddings.weight").index_select(0, &idx.view([-1])).view([b, l, -1])
                + self.w("embeddings.position_embeddings.weight").index_select(0, &pos).unsqueeze(0)
                + self.w("embeddings.token_type_embeddings.weight").get(0).view([1, 1, -1]);
            let mut x = self.layer_norm(&x, "embeddings.LayerNorm");
            let heads = self.config.num_attention_heads;
            let d = self.config.hidden_size / heads;
            // Padding keys get a large negative score, so no query attends to them.
            let key_bias = ((m.ones_like() - &m) * -1e9).view([b, 1, 1, l]);
            for layer in 0..self.config.num_hidden_layers {
                let p = format!("encoder.layer.{layer}");
                let split = |t: Tensor| t.view([b, l, heads, d]).transpose(1, 2);
                let q = split(self.dense(&x, &format!("{p}.attention.self.query")));
                let k = split(self.dense(&x, &format!("{p}.attention.self.key")));
                let v = split(self.dense(&x, &format!("{p}.attention.self.value")));
                let scores = q.matmul(&k.transpose(-2, -1)) / (d as f64).sqrt() + &key_bias;
                let ctx = scores.softmax(-1, Kind::Float).matmul(&v).transpose(1, 2).contiguous().view([b, l, -1]);
                let attended = self.dense(&ctx, &format!("{p}.attention.output.dense")) + &x;
                x = self.layer_norm(&attended, &format!("{p}.attention.output.LayerNorm"));
                let inner = self.dense(&x, &format!("{p}.intermediate.dense")).gelu("none");
                let out = self.dense(&inner, &format!("{p}.output.dense")) + &x;
                x = self.layer_norm(&out, &format!("{p}.output.LayerNorm"));
            }
            x
        });
        Ok((x, ids.iter().map(Vec::len).collect()))
    }
}
