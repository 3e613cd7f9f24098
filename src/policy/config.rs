//! The policy's architecture and data layout ([`PolicyConfig`]), saved with every checkpoint
//! and written whole in every recipe, with the rules between its settings
//! ([`PolicyConfig::validate`]). A leaf of `policy/`: it reads nothing of its siblings but the
//! text encoder's kinds.

use serde::{Deserialize, Serialize};

use super::error::PolicyError;
use super::text::{TextEncoderKind, WordOrder};

/// Proprioception per history step: the measured tool pose as 10-D (gap last).
pub const PROPRIO: i64 = 10;
/// Action size.
pub const ACTION: i64 = 10;
/// Features of one sensed object's box for the scene attention: its centre, then its size.
pub const OBJECT_GEOMETRY: usize = 6;
/// Anchors per scene slot with [`PolicyConfig::scene_faces`]: the box's centre, then its sides
/// at +x, −x, +y and −y.
pub const FACE_ANCHORS: i64 = 5;
/// The classes of [`PolicyConfig::release_count`]: none, one, two, three or more releases.
pub const RELEASE_CLASSES: i64 = 4;

/// The architecture and the data layout it expects; saved with every checkpoint and written
/// whole in every recipe (`recipes/*.json`, field `policy`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PolicyConfig {
    /// Recorded image side, pixels (`collect --image-size`).
    pub image_size: i64,
    /// Side of the square crop the encoders see (random at training: the shift augmentation,
    /// `image_size − crop` pixels of play; central at run time).
    pub crop: i64,
    /// Camera names, in input order (`front`, `top`, `wrist`; none: the policy reads the scene
    /// slots and its own pose only).
    pub cameras: Vec<String>,
    /// Depth is scaled by this before use, metres.
    pub depth_max_m: f64,
    /// Tool poses the policy sees, this step's and the ones before it (1: no velocity to copy).
    pub history: i64,
    /// Future actions predicted per step (the chunk).
    pub chunk: i64,
    /// Actions of each predicted chunk executed before predicting again at run time.
    pub execute: i64,
    /// Spatial-softmax keypoints per camera (the encoder's last convolution's channels).
    pub keypoints: i64,
    /// Task vector size.
    pub text_dim: i64,
    /// Width of the head's two hidden layers.
    pub hidden: i64,
    /// The control rate of the data, Hz.
    pub control_hz: f64,
    /// How the regressed action values are scaled for the network.
    pub action_scaling: ActionScaling,
    /// The loss on the regressed action values (the gripper is always a logistic loss).
    pub regression_loss: RegressionLoss,
    /// FiLM: the task vector scales and shifts the channels of every camera encoder's first two
    /// layers, so what the keypoints track can depend on the task.
    pub film: bool,
    /// Stride of the encoder's second convolution: 2 gives a 10×10 keypoint map on a 56 crop,
    /// 1 a 22×22 one (finer localisation, about 3× the encoder's work).
    pub conv2_stride: i64,
    /// How the task's word embeddings are combined, for the `words` encoder: `bag` (their mean)
    /// or `gru` (read in order, so "the red block onto the blue block" differs from its swap);
    /// for `minilm_tokens`, `bag` pools the word pieces by a learned attention and `gru` reads
    /// them in order.
    pub word_order: WordOrder,
    /// The task encoder: `words` (learned word embeddings), `minilm` (the frozen pretrained
    /// all-MiniLM-L6-v2 sentence encoder, installed by `scripts/text-model.sh`) or
    /// `minilm_tokens` (its word-piece states, with grounding learned over them).
    pub text_encoder: TextEncoderKind,
    /// Channels of each camera encoder's first two convolutions; the third has one per keypoint.
    pub encoder_channels: [i64; 2],
    /// Object slots of the scene attention (0: none): each slot's query, from the task vector,
    /// attends over the objects of the scene graph the senses built at the episode's start
    /// (keys from their names through the task encoder), and gives the head the attended box
    /// centre and size, so where the task's objects are comes from sensing rather than from
    /// keypoints that must find a 4 cm block in a 64-pixel frame.
    pub scene_slots: i64,
    /// Anchored positions: every predicted position is a learned mixture, per row, of the scene
    /// slots' attended object centres (or none) plus the regressed offset, so a chunk that
    /// anchors on the block moves with the sensed block by construction instead of continuing
    /// the path the tool is on (needs `scene_slots`).
    pub scene_anchor: bool,
    /// The scene slots also read how the task's words name each object (the share of its name
    /// in the task, whether that mention is its own, the mention's order): a task-made weight
    /// per slot and feature adds to each object's attention, so "the object named first" can be
    /// a slot's choice for any names (needs `scene_slots`).
    pub scene_mentions: bool,
    /// The task vector is made from the task without the words that name the sensed objects:
    /// `move the green block into the green bin` reads as the skill `move the into the`, and
    /// which objects comes only through the scene slots (needs `scene_slots`).
    pub task_without_names: bool,
    /// With `task_without_names`, each name is replaced by this one lower-case word instead of
    /// left out (`move the object into the object`), so the sentence encoder reads a sentence
    /// rather than a fragment (`null`: left out).
    pub task_name_placeholder: Option<String>,
    /// The head also reads how many times the gripper has let go so far in the episode (one
    /// of 0, 1, 2, 3 or more, [`RELEASE_CLASSES`]): above a container with the gripper open,
    /// a gather that has placed one object and one that has placed both look alike to the
    /// senses, and only the count says whether the second object is still to fetch.
    pub release_count: bool,
    /// The grounded slots exclude each other's objects by their roles: a release slot does not
    /// attend the object its grasp slot holds, a second grasp not the first's (needs
    /// `scene_slots` above 1).
    pub scene_exclusion: bool,
    /// Positions may also anchor on the four sides of a slot's attended box in the table plane,
    /// not only on its centre: a push starts a fixed gap behind the side it pushes, whatever
    /// the object's size (needs `scene_anchor`).
    pub scene_faces: bool,
    /// The head reads where things are relative to the tool, not on the table: each slot's
    /// attended centre and each history step's tool position enter in the table plane as
    /// offsets from the tool's present position, so a motion learned beside a bowl at one
    /// place is the same function beside a block at another (needs `scene_slots`).
    pub scene_relative: bool,
    /// With `scene_relative`, the head reads how far each slot's object and each past tool
    /// position is from the tool in the table plane, not in which direction.
    pub scene_distances: bool,
    /// The head reads each slot's object without its size, so what a skill does cannot depend
    /// on which kind of object it was trained on (needs `scene_slots`).
    pub scene_without_sizes: bool,
    /// Closed loop over the scene: the policy re-senses the scene graph before every chunk it
    /// predicts and its slots read the objects where they are now, not where they were at the
    /// episode's start; it trains on each step's latest sensing of the demonstration's scene
    /// track (`collect.scene_every` of its recipe; needs `scene_slots`).
    #[serde(default)]
    pub scene_refresh: bool,
}

/// How regressed action values are scaled before the network sees them as targets.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum ActionScaling {
    /// Zero mean, unit spread per dimension.
    #[default]
    Standard,
    /// Per dimension, the training range mapped to [−1, 1] (Diffusion Policy, ACT).
    Range,
}

/// The loss on the regressed action values (the gripper is always a logistic loss).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum RegressionLoss {
    /// Mean squared error.
    #[default]
    Mse,
    /// Mean absolute error (ACT).
    L1,
}

impl Default for PolicyConfig {
    fn default() -> Self {
        PolicyConfig {
            image_size: 64,
            crop: 56,
            cameras: vec!["front".into(), "top".into()],
            depth_max_m: 2.5,
            history: 2,
            chunk: 16,
            execute: 16,
            keypoints: 32,
            text_dim: 32,
            hidden: 256,
            control_hz: 10.0,
            action_scaling: ActionScaling::Range,
            regression_loss: RegressionLoss::L1,
            film: false,
            conv2_stride: 2,
            word_order: WordOrder::Bag,
            text_encoder: TextEncoderKind::Words,
            encoder_channels: [16, 32],
            scene_slots: 0,
            scene_anchor: false,
            scene_mentions: false,
            task_without_names: false,
            task_name_placeholder: None,
            release_count: false,
            scene_exclusion: false,
            scene_faces: false,
            scene_relative: false,
            scene_distances: false,
            scene_without_sizes: false,
            scene_refresh: false,
        }
    }
}

/// The cameras a policy may read.
pub const POLICY_CAMERAS: [&str; 3] = ["front", "top", "wrist"];

impl PolicyConfig {
    /// Refuses settings that cannot build or train, naming the field (`policy.FIELD`) and
    /// what it needs.
    pub fn validate(&self) -> Result<(), PolicyError> {
        let bad = |m: String| Err(PolicyError::Config(format!("policy.{m}")));
        let needs_slots = [
            ("scene_anchor", self.scene_anchor),
            ("scene_mentions", self.scene_mentions),
            ("task_without_names", self.task_without_names),
            ("scene_relative", self.scene_relative),
            ("scene_without_sizes", self.scene_without_sizes),
            ("scene_refresh", self.scene_refresh),
        ];
        if !(16..=512).contains(&self.image_size) {
            return bad(format!("image_size must be in 16..=512, not {}", self.image_size));
        }
        if !(16..=self.image_size).contains(&self.crop) {
            return bad(format!(
                "crop must be in 16..={} (the recorded image side), not {}",
                self.image_size, self.crop
            ));
        }
        if let Some(c) = self.cameras.iter().find(|c| !POLICY_CAMERAS.contains(&c.as_str())) {
            return bad(format!("cameras: '{c}' is none of {}", POLICY_CAMERAS.join(", ")));
        }
        if (1..self.cameras.len()).any(|i| self.cameras[..i].contains(&self.cameras[i])) {
            return bad("cameras: a camera is named twice".into());
        }
        if self.cameras.is_empty() && self.scene_slots == 0 {
            return bad("cameras: no camera needs scene_slots above 0 (the policy would be blind)".into());
        }
        if !(1..=8).contains(&self.history) {
            return bad(format!("history must be in 1..=8, not {}", self.history));
        }
        if !(1..=64).contains(&self.chunk) {
            return bad(format!("chunk must be in 1..=64, not {}", self.chunk));
        }
        if !(1..=self.chunk).contains(&self.execute) {
            return bad(format!("execute must be in 1..=chunk ({}), not {}", self.chunk, self.execute));
        }
        if !(1..=256).contains(&self.keypoints) {
            return bad(format!("keypoints must be in 1..=256, not {}", self.keypoints));
        }
        if !(8..=4096).contains(&self.hidden) {
            return bad(format!("hidden must be in 8..=4096, not {}", self.hidden));
        }
        if !(1..=1024).contains(&self.text_dim) {
            return bad(format!("text_dim must be in 1..=1024, not {}", self.text_dim));
        }
        if !(self.depth_max_m.is_finite() && self.depth_max_m > 0.0) {
            return bad(format!("depth_max_m must be positive, not {}", self.depth_max_m));
        }
        if !(self.control_hz.is_finite() && self.control_hz > 0.0) {
            return bad(format!("control_hz must be positive, not {}", self.control_hz));
        }
        if !(1..=2).contains(&self.conv2_stride) {
            return bad(format!("conv2_stride must be 1 or 2, not {}", self.conv2_stride));
        }
        if !self.encoder_channels.iter().all(|c| (1..=256).contains(c)) {
            return bad(format!("encoder_channels must be two widths in 1..=256, not {:?}", self.encoder_channels));
        }
        if !(0..=16).contains(&self.scene_slots) {
            return bad(format!("scene_slots must be in 0..=16, not {}", self.scene_slots));
        }
        if let Some((name, _)) = needs_slots.iter().find(|(_, on)| *on && self.scene_slots == 0) {
            return bad(format!("{name} needs scene_slots above 0"));
        }
        if self.scene_exclusion && self.scene_slots < 2 {
            return bad("scene_exclusion needs scene_slots above 1".into());
        }
        if self.scene_faces && !self.scene_anchor {
            return bad("scene_faces needs scene_anchor".into());
        }
        if self.scene_distances && !self.scene_relative {
            return bad("scene_distances needs scene_relative".into());
        }
        match &self.task_name_placeholder {
            Some(_) if !self.task_without_names => bad("task_name_placeholder needs task_without_names".into()),
            Some(w) if w.is_empty() || !w.chars().all(char::is_lowercase) => {
                bad(format!("task_name_placeholder must be one lower-case word, not '{w}'"))
            }
            _ => Ok(()),
        }
    }

    /// The side of each camera's last map (valid convolutions 5/2, 3/`conv2_stride`, 3/1 on
    /// the crop).
    pub fn map_side(&self) -> i64 {
        let c1 = (self.crop - 5) / 2 + 1;
        (c1 - 3) / self.conv2_stride.max(1) + 1 - 2
    }

    /// Image features per camera: the keypoints' x's and y's.
    pub fn camera_features(&self) -> i64 {
        2 * self.keypoints
    }

    /// Features of the scene attention: the geometry of each slot's attended object.
    pub fn scene_features(&self) -> i64 {
        self.scene_slots * OBJECT_GEOMETRY as i64
    }

    /// The head's own-state inputs per sample: the proprioception history, then the release
    /// classes with [`PolicyConfig::release_count`].
    pub fn proprio_features(&self) -> i64 {
        self.history * PROPRIO + if self.release_count { RELEASE_CLASSES } else { 0 }
    }

    /// Anchors each scene slot offers the anchored positions: its centre, and with
    /// [`PolicyConfig::scene_faces`] its box's four sides too.
    pub fn anchors_per_slot(&self) -> i64 {
        if self.scene_faces { FACE_ANCHORS } else { 1 }
    }
}

/// The one-hot [`RELEASE_CLASSES`] features of `releases` gripper releases so far.
pub fn release_features(releases: usize) -> [f32; RELEASE_CLASSES as usize] {
    let mut f = [0.0; RELEASE_CLASSES as usize];
    f[releases.min(RELEASE_CLASSES as usize - 1)] = 1.0;
    f
}

/// How many times the gripper commands `actions` go from closed to open before step `t` (the
/// releases executed before the observation of step `t`).
pub fn releases_before(actions: &[[f32; 10]], t: usize) -> usize {
    actions[..t.min(actions.len())].windows(2).filter(|w| w[0][9] > 0.5 && w[1][9] <= 0.5).count()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Each rule between settings refuses by the field's name, and the default passes.
    #[test]
    fn every_rule_between_settings_names_its_field() {
        let slots = PolicyConfig { scene_slots: 4, ..PolicyConfig::default() };
        let cases: Vec<(PolicyConfig, &str)> = vec![
            (PolicyConfig { image_size: 8, ..PolicyConfig::default() }, "policy.image_size"),
            (PolicyConfig { crop: 80, ..PolicyConfig::default() }, "policy.crop"),
            (PolicyConfig { cameras: vec!["side".into()], ..PolicyConfig::default() }, "policy.cameras: 'side'"),
            (PolicyConfig { cameras: vec!["top".into(), "top".into()], ..PolicyConfig::default() }, "named twice"),
            (PolicyConfig { cameras: vec![], ..PolicyConfig::default() }, "blind"),
            (PolicyConfig { history: 0, ..PolicyConfig::default() }, "policy.history"),
            (PolicyConfig { chunk: 65, ..PolicyConfig::default() }, "policy.chunk"),
            (PolicyConfig { execute: 17, ..PolicyConfig::default() }, "policy.execute"),
            (PolicyConfig { keypoints: 0, ..PolicyConfig::default() }, "policy.keypoints"),
            (PolicyConfig { hidden: 4, ..PolicyConfig::default() }, "policy.hidden"),
            (PolicyConfig { text_dim: 0, ..PolicyConfig::default() }, "policy.text_dim"),
            (PolicyConfig { depth_max_m: 0.0, ..PolicyConfig::default() }, "policy.depth_max_m"),
            (PolicyConfig { control_hz: f64::NAN, ..PolicyConfig::default() }, "policy.control_hz"),
            (PolicyConfig { conv2_stride: 3, ..PolicyConfig::default() }, "policy.conv2_stride"),
            (PolicyConfig { encoder_channels: [0, 32], ..PolicyConfig::default() }, "policy.encoder_channels"),
            (PolicyConfig { scene_slots: 17, ..PolicyConfig::default() }, "policy.scene_slots"),
            (PolicyConfig { scene_anchor: true, ..PolicyConfig::default() }, "policy.scene_anchor needs"),
            (PolicyConfig { scene_mentions: true, ..PolicyConfig::default() }, "policy.scene_mentions needs"),
            (PolicyConfig { task_without_names: true, ..PolicyConfig::default() }, "policy.task_without_names needs"),
            (PolicyConfig { scene_relative: true, ..PolicyConfig::default() }, "policy.scene_relative needs"),
            (PolicyConfig { scene_without_sizes: true, ..PolicyConfig::default() }, "policy.scene_without_sizes"),
            (PolicyConfig { scene_slots: 1, scene_exclusion: true, ..PolicyConfig::default() }, "scene_exclusion"),
            (PolicyConfig { scene_faces: true, ..slots.clone() }, "policy.scene_faces needs scene_anchor"),
            (PolicyConfig { scene_distances: true, ..slots.clone() }, "policy.scene_distances needs"),
            (PolicyConfig { task_name_placeholder: Some("x".into()), ..slots.clone() }, "needs task_without_names"),
            (
                PolicyConfig {
                    task_without_names: true,
                    task_name_placeholder: Some("Two words".into()),
                    ..slots.clone()
                },
                "one lower-case word",
            ),
        ];
        for (config, field) in cases {
            let e = config.validate().expect_err(field).to_string();
            assert!(e.contains(field), "{field}: {e}");
        }
        assert!(PolicyConfig::default().validate().is_ok());
        let all = PolicyConfig {
            cameras: vec![],
            scene_anchor: true,
            scene_mentions: true,
            task_without_names: true,
            task_name_placeholder: Some("object".into()),
            scene_exclusion: true,
            scene_faces: true,
            scene_relative: true,
            scene_distances: true,
            scene_without_sizes: true,
            ..slots
        };
        assert!(all.validate().is_ok(), "{:?}", all.validate());
    }
}
