//! One checkpoint directory: `model.safetensors` (the weights), `train_config.json` (the
//! checkpoint format, the architecture and data layout, and the training settings: how it was
//! made, see [`TrainConfigFile`]), `norm.json` (normalisation), `vocab.json` (the text
//! encoder's words), `tasks.json` (the training tasks), `train_state.json` (epochs done, losses)
//! and, for a sentence-encoder policy, `sentences.json` (the encoder's directory and the
//! vectors of the tasks it has met).
//! Files are written aside and renamed, the state last, so a killed save leaves the previous
//! checkpoint whole.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use tch::nn;
use tch::{Device, Tensor};

use super::config::{ACTION, PolicyConfig, release_features};
use super::dataset::proprio_row;
use super::error::PolicyError;
use super::net::PolicyNet;
use super::norm::Norm;
use super::scene::{SceneBatch, SceneObject};
use super::text::TaskText;
use super::train_config::TrainConfig;

/// The checkpoint format this build writes and reads. Checkpoints of another format are
/// refused by name (retrain them with this build).
pub const CHECKPOINT_FORMAT: u32 = 2;

/// The file of a checkpoint that says how it was made.
const TRAIN_CONFIG: &str = "train_config.json";

/// `train_config.json`: the checkpoint's format, its architecture and its training settings —
/// the recipe it was trained with, resolved.
#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrainConfigFile {
    /// [`CHECKPOINT_FORMAT`] when written.
    pub format: u32,
    /// The architecture and data layout.
    pub policy: PolicyConfig,
    /// The training settings.
    pub train: TrainConfig,
}

/// The first setting (`policy.FIELD` or `train.FIELD`) in which two policies' configurations
/// differ, with its value in `a` and in `b`, as JSON.
pub fn first_difference(a: &Policy, b: &Policy) -> Option<(String, String, String)> {
    let value = |p: &Policy| serde_json::json!({ "policy": p.net.config, "train": p.train });
    json_difference(&value(a), &value(b), "")
}

/// The first path at which two JSON values differ, with both values.
fn json_difference(a: &serde_json::Value, b: &serde_json::Value, path: &str) -> Option<(String, String, String)> {
    use serde_json::Value;
    match (a, b) {
        (Value::Object(x), Value::Object(y)) => {
            let keys: std::collections::BTreeSet<&String> = x.keys().chain(y.keys()).collect();
            keys.into_iter().find_map(|k| {
                let sub = if path.is_empty() { k.clone() } else { format!("{path}.{k}") };
                json_difference(x.get(k).unwrap_or(&Value::Null), y.get(k).unwrap_or(&Value::Null), &sub)
            })
        }
        _ if a != b => Some((path.to_string(), a.to_string(), b.to_string())),
        _ => None,
    }
}

/// `sentences.json`: where the sentence encoder was and the vectors it gave.
#[derive(Debug, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct SentenceFile {
    /// The encoder's directory when the checkpoint was written.
    model: Option<PathBuf>,
    /// Sentence vectors by task string.
    vectors: BTreeMap<String, Vec<f32>>,
}

/// The checkpoint file of a sentence-encoder policy's cached vectors.
const SENTENCES: &str = "sentences.json";

/// Progress of the training that wrote a checkpoint.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TrainState {
    /// Epochs finished.
    pub epoch: usize,
    /// Epochs asked for.
    pub epochs: usize,
    /// Mean training loss per finished epoch.
    pub train_loss: Vec<f64>,
    /// Validation loss per finished epoch (empty without validation episodes).
    pub val_loss: Vec<f64>,
    /// The longest training episode, control steps (a rollout horizon).
    pub max_steps: usize,
    /// Training throughput of the last epoch, samples/s.
    pub samples_per_s: f64,
    /// The rollout success (0–1) of each scored epoch's checkpoint on validation seeds, as
    /// (epoch, success), when the run chose its checkpoint.
    #[serde(default)]
    pub selection: Vec<(usize, f64)>,
    /// The epoch whose checkpoint is in `best/` (the highest score; the later one on a tie).
    #[serde(default)]
    pub best_epoch: Option<usize>,
}

impl TrainState {
    /// One line per finished epoch: its training loss, its validation loss, its rollout score
    /// when it was scored.
    pub fn epochs_table(&self) -> String {
        let mut s = String::new();
        for (i, l) in self.train_loss.iter().enumerate() {
            let val = self.val_loss.get(i).map(|v| format!("  val {v:.4}")).unwrap_or_default();
            let scored = self.selection.iter().find(|(e, _)| *e == i + 1);
            let scored = scored.map(|(_, v)| format!("  rollouts {:.1} %", 100.0 * v)).unwrap_or_default();
            s.push_str(&format!("epoch {:>3}: loss {l:.4}{val}{scored}\n", i + 1));
        }
        s
    }

    /// One line: the loss of the first and last epochs, the last epoch's throughput and the
    /// epoch chosen by rollouts, if any.
    pub fn summary(&self) -> String {
        let (first, last) = (self.train_loss.first().unwrap_or(&0.0), self.train_loss.last().unwrap_or(&0.0));
        let chosen = match (self.best_epoch, self.selection.iter().find(|(e, _)| Some(*e) == self.best_epoch)) {
            (Some(e), Some((_, s))) => format!("; epoch {e} chosen by validation rollouts ({:.1} %)", 100.0 * s),
            _ => String::new(),
        };
        format!("loss {first:.4} -> {last:.4}, {:.0} samples/s{chosen}", self.samples_per_s)
    }
}

fn write_json<T: Serialize>(dir: &Path, name: &str, v: &T) -> Result<(), PolicyError> {
    let tmp = dir.join(format!(".{name}.tmp"));
    let text = serde_json::to_string_pretty(v).map_err(|e| PolicyError::Checkpoint(format!("{name}: {e}")))?;
    std::fs::write(&tmp, text).map_err(|e| PolicyError::Checkpoint(format!("{}: {e}", tmp.display())))?;
    std::fs::rename(&tmp, dir.join(name))
        .map_err(|e| PolicyError::Checkpoint(format!("{}: {e}", dir.join(name).display())))
}

fn read_json<T: for<'de> Deserialize<'de>>(dir: &Path, name: &str) -> Result<T, PolicyError> {
    let p = dir.join(name);
    let text = std::fs::read_to_string(&p).map_err(|e| PolicyError::Checkpoint(format!("{}: {e}", p.display())))?;
    serde_json::from_str(&text).map_err(|e| PolicyError::Checkpoint(format!("{}: {e}", p.display())))
}

/// A trained policy, loaded.
pub struct Policy {
    /// Its variables.
    pub vs: nn::VarStore,
    /// Its network.
    pub net: PolicyNet,
    /// Normalisation.
    pub norm: Norm,
    /// The tasks it was trained on.
    pub tasks: Vec<String>,
    /// How its training went.
    pub state: TrainState,
    /// The sentence encoder's directory recorded in the checkpoint, if any.
    pub text_model: Option<PathBuf>,
    /// The training settings it was (or is being) trained with.
    pub train: TrainConfig,
}

/// What the policy sees at one control step.
#[derive(Clone, Copy, Debug)]
pub struct Observation<'a> {
    /// The cameras' frame [4·cameras, S, S] u8, as recorded.
    pub images: &'a Tensor,
    /// The tool pose history, oldest first.
    pub history: &'a [[f32; 10]],
    /// The objects sensed at the episode's start, read by a policy with a scene attention
    /// (ignored by one without; their names prepared like the task).
    pub scene: &'a [SceneObject],
    /// How many times the gripper has let go so far in the episode
    /// ([`releases_before`](super::releases_before); read with
    /// [`PolicyConfig::release_count`](super::PolicyConfig::release_count)).
    pub releases: usize,
}

impl Policy {
    /// A fresh, untrained policy on the CPU.
    pub fn fresh(config: PolicyConfig, vocab: Vec<String>, norm: Norm, tasks: Vec<String>) -> Policy {
        Policy::fresh_on(config, vocab, norm, tasks, Device::Cpu)
    }

    /// A fresh, untrained policy on `device`.
    pub fn fresh_on(
        config: PolicyConfig,
        vocab: Vec<String>,
        norm: Norm,
        tasks: Vec<String>,
        device: Device,
    ) -> Policy {
        let vs = nn::VarStore::new(device);
        let net = PolicyNet::new(&vs.root(), config, vocab);
        Policy { vs, net, norm, tasks, state: TrainState::default(), text_model: None, train: TrainConfig::default() }
    }

    /// Loads a checkpoint directory onto the CPU.
    pub fn load(dir: &Path) -> Result<Policy, PolicyError> {
        Policy::load_on(dir, Device::Cpu)
    }

    /// The device its weights are on.
    pub fn device(&self) -> Device {
        self.vs.device()
    }

    /// Loads a checkpoint directory onto `device`.
    pub fn load_on(dir: &Path, device: Device) -> Result<Policy, PolicyError> {
        if !dir.join("model.safetensors").exists() {
            return Err(PolicyError::Checkpoint(format!("{}: not a checkpoint (no model.safetensors)", dir.display())));
        }
        let made = Policy::read_train_config(dir)?;
        let vocab: Vec<String> = read_json(dir, "vocab.json")?;
        let norm: Norm = read_json(dir, "norm.json")?;
        let tasks: Vec<String> = read_json(dir, "tasks.json")?;
        let state: TrainState = read_json(dir, "train_state.json")?;
        let mut p = Policy::fresh_on(made.policy, vocab, norm, tasks, device);
        p.state = state;
        p.train = TrainConfig { device, ..made.train };
        if let TaskText::Sentence(text) = &p.net.text {
            let file: SentenceFile = read_json(dir, SENTENCES)?;
            text.insert_cached(file.vectors)
                .map_err(|e| PolicyError::Checkpoint(format!("{}: {e}", dir.join(SENTENCES).display())))?;
            p.text_model = file.model;
        }
        p.vs.load(dir.join("model.safetensors")).map_err(|e| {
            PolicyError::Checkpoint(format!(
                "{}: the weights do not fit its train_config.json (a checkpoint of another configuration?): {e}",
                dir.display()
            ))
        })?;
        Ok(p)
    }

    /// Writes the checkpoint directory.
    pub fn save(&self, dir: &Path) -> Result<(), PolicyError> {
        std::fs::create_dir_all(dir).map_err(|e| PolicyError::Checkpoint(format!("{}: {e}", dir.display())))?;
        let tmp = dir.join(".model.safetensors.tmp.safetensors");
        self.vs.save(&tmp).map_err(|e| PolicyError::Checkpoint(format!("{}: {e}", tmp.display())))?;
        std::fs::rename(&tmp, dir.join("model.safetensors"))
            .map_err(|e| PolicyError::Checkpoint(format!("{}: {e}", dir.display())))?;
        let made =
            TrainConfigFile { format: CHECKPOINT_FORMAT, policy: self.net.config.clone(), train: self.train.clone() };
        write_json(dir, TRAIN_CONFIG, &made)?;
        write_json(dir, "vocab.json", &self.net.text.vocab().to_vec())?;
        write_json(dir, "norm.json", &self.norm)?;
        write_json(dir, "tasks.json", &self.tasks)?;
        if let TaskText::Sentence(text) = &self.net.text {
            let model = text.model_dir().or_else(|| self.text_model.clone());
            write_json(dir, SENTENCES, &SentenceFile { model, vectors: text.cached() })?;
        }
        write_json(dir, "train_state.json", &self.state)
    }

    /// Makes sure the policy can encode every task: a sentence-encoder policy computes the
    /// vectors of tasks it has not met with the encoder in `model`, else the one its checkpoint
    /// recorded (an error naming the task when neither can be loaded). A no-op for words.
    pub fn prepare_tasks(&self, tasks: &[&str], model: Option<&Path>) -> Result<(), PolicyError> {
        self.net.text.prepare(tasks, model.or(self.text_model.as_deref()))
    }

    /// [`Policy::prepare_tasks`] for everything an episode encodes: the task, as the
    /// configuration rewrites it ([`PolicyConfig::task_text`]), and with a scene attention the
    /// sensed objects' names.
    pub fn prepare_instruction(&self, task: &str, scene: &[SceneObject]) -> Result<(), PolicyError> {
        let mut texts = vec![task.to_string()];
        let names: Vec<&str> = scene.iter().map(|o| o.name.as_str()).collect();
        if self.net.config.rewrites_tasks() {
            texts.push(self.net.config.task_text(task, &names));
        }
        if self.net.config.scene_slots > 0 {
            texts.extend(names.iter().map(|n| n.to_string()));
        }
        self.prepare_tasks(&texts.iter().map(String::as_str).collect::<Vec<_>>(), None)
    }

    /// The closed-loop horizon of an episode: 1.5× the longest training episode, control steps.
    pub fn horizon(&self) -> usize {
        (self.state.max_steps as f64 * 1.5).ceil() as usize
    }

    /// The action chunk for `task` (prepared, see [`Policy::prepare_tasks`]) from one
    /// observation: positions in the world frame, rotation rows as predicted (orthonormalised
    /// at use), the gripper as a probability.
    pub fn act(&self, task: &str, obs: &Observation<'_>) -> Vec<[f64; 10]> {
        let cfg = &self.net.config;
        let v = self.output_rows(task, obs);
        v.chunks(ACTION as usize)
            .take(cfg.chunk as usize)
            .map(|a| {
                let mut out = [0.0; 10];
                for j in 0..9 {
                    let (offset, scale) = self.norm.action_affine(j, cfg.action_scaling);
                    out[j] = (a[j] * scale + offset) as f64;
                }
                out[9] = 1.0 / (1.0 + (-(a[9] as f64)).exp());
                out
            })
            .collect()
    }

    /// Reads how the checkpoint in `dir` was made (`train_config.json`), refusing one of
    /// another format by name.
    pub fn read_train_config(dir: &Path) -> Result<TrainConfigFile, PolicyError> {
        if !dir.join(TRAIN_CONFIG).exists() {
            let old = if dir.join("config.json").exists() {
                " (it has config.json: an older bbsea wrote it, format 1)"
            } else {
                ""
            };
            return Err(PolicyError::Checkpoint(format!(
                "{}: no {TRAIN_CONFIG}{old}; this bbsea reads checkpoint format {CHECKPOINT_FORMAT}: retrain it",
                dir.display()
            )));
        }
        let text = std::fs::read_to_string(dir.join(TRAIN_CONFIG))
            .map_err(|e| PolicyError::Checkpoint(format!("{}: {e}", dir.join(TRAIN_CONFIG).display())))?;
        let format = serde_json::from_str::<serde_json::Value>(&text)
            .ok()
            .and_then(|v| v.get("format").and_then(serde_json::Value::as_u64));
        if format != Some(u64::from(CHECKPOINT_FORMAT)) {
            return Err(PolicyError::Checkpoint(format!(
                "{}: checkpoint format {}, this bbsea reads format {CHECKPOINT_FORMAT}: retrain it",
                dir.join(TRAIN_CONFIG).display(),
                format.map_or("unknown".to_string(), |f| f.to_string())
            )));
        }
        let de = &mut serde_json::Deserializer::from_str(&text);
        serde_path_to_error::deserialize(de).map_err(|e| {
            PolicyError::Checkpoint(format!(
                "{}: field `{}`: {}",
                dir.join(TRAIN_CONFIG).display(),
                e.path(),
                e.inner()
            ))
        })
    }

    /// Each scene slot's attention for a task and scene: per slot, the weight of "nothing"
    /// and of each object in `scene`'s order (`None` without a scene attention).
    pub fn scene_attention(&self, task: &str, scene: &[SceneObject]) -> Option<Vec<Vec<f64>>> {
        tch::no_grad(|| {
            self.net.scene_attention(task, &SceneBatch::new(&[scene], &self.norm, self.net.config.action_scaling))
        })
    }

    /// Per camera, how many cells of its keypoint map each softmax spreads over for one
    /// observation (the median over keypoints, see [`PolicyNet::keypoint_spread`]) and the map's
    /// cells.
    pub fn keypoint_spread(&self, images: &Tensor, task: &str) -> Vec<(f64, i64)> {
        let x = self.network_input(images);
        tch::no_grad(|| self.net.keypoint_spread(&x, &[task]))
    }

    /// A recorded frame [4·cameras, S, S] u8 as the network's input: the central crop, a batch
    /// of one in [0, 1], on the policy's device.
    fn network_input(&self, images: &Tensor) -> Tensor {
        let cfg = &self.net.config;
        let (s, c) = (cfg.image_size, cfg.crop);
        let off = (s - c) / 2;
        if cfg.cameras.is_empty() {
            return Tensor::zeros([1, 0, c, c], (tch::Kind::Float, self.device()));
        }
        images.narrow(1, off, c).narrow(2, off, c).to_device(self.device()).to_kind(tch::Kind::Float).unsqueeze(0)
            / 255.0
    }

    /// Every output row of the network for one observation, flattened (normalised values).
    fn output_rows(&self, task: &str, obs: &Observation<'_>) -> Vec<f32> {
        let dev = self.device();
        let x = self.network_input(obs.images);
        let mut p = proprio_row(&self.norm, obs.history);
        if self.net.config.release_count {
            p.extend(release_features(obs.releases));
        }
        let p = Tensor::from_slice(&p).view([1, -1]).to_device(dev);
        let scene = SceneBatch::new(&[obs.scene], &self.norm, self.net.config.action_scaling);
        let y = tch::no_grad(|| self.net.forward(&x, &p, &[task], Some(&scene))).to_device(Device::Cpu);
        y.view([-1]).try_into().unwrap_or_default()
    }
}
