//! The settings of a training run ([`TrainConfig`]), saved with every checkpoint and written
//! whole in every recipe, with the rules between them and the architecture
//! ([`TrainConfig::validate`]).

use std::path::PathBuf;

use serde::{Deserialize, Serialize};

use super::config::PolicyConfig;
use super::error::PolicyError;
use super::scene::HANDLED;

/// The settings of a training run: written whole in every recipe (`recipes/*.json`, field
/// `train`) and saved with every checkpoint; `init`, `device` and `text_model` say where things
/// are on this machine and are neither.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrainConfig {
    /// Passes over the training samples.
    pub epochs: usize,
    /// Samples per step.
    pub batch: usize,
    /// Peak learning rate (cosine schedule).
    pub lr: f64,
    /// AdamW weight decay.
    pub weight_decay: f64,
    /// Seed of the sampling and of the initial weights.
    pub seed: u64,
    /// Steps per epoch (`null`: the training samples over the batch).
    pub steps_per_epoch: Option<usize>,
    /// Fraction of each task's episodes held out for the validation loss.
    pub val_fraction: f64,
    /// Keep an exponential moving average of the weights with this decay per step and save it
    /// as the checkpoint's weights (the raw ones go to `train_weights.safetensors` to resume;
    /// `null`: none).
    pub ema: Option<f64>,
    /// With a scorer, the last this many epochs' checkpoints are scored and the best is kept
    /// in `OUT/best/`.
    pub select_last: usize,
    /// Standard deviation of a Gaussian offset added to each training sample's tool position
    /// (the same for every step of its history, so its velocity is intact), metres: the
    /// demonstrations' tool is always on its way to the true object, so without it the network
    /// can continue the path it sees instead of finding the object (0: none).
    pub proprio_noise_m: f64,
    /// Weight of the grounding loss: the scene attention's first slot is taught to attend to the
    /// object the demonstration grasps, its second to the one it lets go over (both found
    /// from the recorded gripper changes and the sensed boxes), so each slot means the same in
    /// every task (0: none; needs `policy.scene_slots`).
    pub scene_ground_weight: f64,
    /// How many slots the grounding loss teaches: 2 (the first grasp and where it lets go) or
    /// up to 4 (also the second grasp and its release, for tasks that move two objects).
    pub scene_ground_slots: usize,
    /// The grounding loss also teaches every taught slot that a demonstration gives no object
    /// (a push's release, a one-object task's second grasp and its release) to attend
    /// "nothing", so that slot reads zero instead of whatever object an untaught attention
    /// happens to pick (needs `scene_ground_weight` above 0).
    pub scene_ground_nothing: bool,
    /// Train on the collection's rewordings of its tasks (`DATA/rewordings.json`, the brain's
    /// paraphrase stage): each sample reads one wording of its task, the original or one of
    /// its kept rewordings, each as likely (false: the original only).
    #[serde(default)]
    pub rewordings: bool,
    /// Start from these weights (fine-tuning; not a recipe setting).
    #[serde(skip)]
    pub init: Option<PathBuf>,
    /// Where the network trains (not a recipe setting).
    #[serde(skip, default = "cpu")]
    pub device: tch::Device,
    /// The sentence encoder's directory, for a policy whose `text_encoder` is one (not a recipe
    /// setting).
    #[serde(skip)]
    pub text_model: Option<PathBuf>,
}

fn cpu() -> tch::Device {
    tch::Device::Cpu
}

impl Default for TrainConfig {
    fn default() -> Self {
        TrainConfig {
            epochs: 20,
            batch: 64,
            lr: 1e-3,
            weight_decay: 1e-4,
            seed: 0,
            init: None,
            steps_per_epoch: None,
            val_fraction: 0.1,
            device: tch::Device::Cpu,
            ema: None,
            select_last: 5,
            proprio_noise_m: 0.0,
            scene_ground_weight: 0.0,
            scene_ground_slots: 2,
            scene_ground_nothing: false,
            rewordings: false,
            text_model: None,
        }
    }
}

impl TrainConfig {
    /// Refuses settings that cannot train, naming the field (`train.FIELD`); with `policy`, also
    /// those that need something of the architecture.
    pub fn validate(&self, policy: &PolicyConfig) -> Result<(), PolicyError> {
        let bad = |m: String| Err(PolicyError::Config(format!("train.{m}")));
        if self.epochs == 0 {
            bad("epochs must be at least 1".into())
        } else if self.batch == 0 {
            bad("batch must be at least 1".into())
        } else if self.steps_per_epoch == Some(0) {
            bad("steps_per_epoch must be at least 1 (or null)".into())
        } else if !(0.0..0.5).contains(&self.val_fraction) {
            bad(format!("val_fraction must be in [0, 0.5), not {}", self.val_fraction))
        } else if !(self.lr.is_finite() && self.lr > 0.0) {
            bad(format!("lr must be positive, not {}", self.lr))
        } else if !(self.weight_decay.is_finite() && self.weight_decay >= 0.0) {
            bad(format!("weight_decay must be 0 or more, not {}", self.weight_decay))
        } else if !(0.0..=0.5).contains(&self.proprio_noise_m) {
            bad(format!("proprio_noise_m must be in [0, 0.5] metres, not {}", self.proprio_noise_m))
        } else if !(self.scene_ground_weight.is_finite() && self.scene_ground_weight >= 0.0) {
            bad(format!("scene_ground_weight must be 0 or more, not {}", self.scene_ground_weight))
        } else if self.scene_ground_weight > 0.0 && policy.scene_slots == 0 {
            bad("scene_ground_weight needs policy.scene_slots above 0".into())
        } else if !(1..=HANDLED).contains(&self.scene_ground_slots) {
            bad(format!("scene_ground_slots must be in [1, {}], not {}", HANDLED, self.scene_ground_slots))
        } else if self.scene_ground_nothing && self.scene_ground_weight == 0.0 {
            bad("scene_ground_nothing needs scene_ground_weight above 0".into())
        } else if self.ema.is_some_and(|d| !(0.0..1.0).contains(&d)) {
            bad(format!("ema must be in [0, 1) or null, not {:?}", self.ema))
        } else if self.select_last == 0 {
            bad("select_last must be at least 1".into())
        } else {
            Ok(())
        }
    }
}
