//! The network: per camera a small conv encoder ending in spatial-softmax keypoints (its
//! channels optionally modulated by the task vector, FiLM), the task vector and the
//! proprioception history concatenated, an MLP head predicting a chunk of future 10-D actions
//! (position and rotation rows regressed, the gripper as a logit).

use serde::{Deserialize, Serialize};
use tch::nn::{self, Module};
use tch::{Kind, Tensor};

use super::scene::{HANDLED, MENTION_FEATURES, OBJECT_GEOMETRY, SceneBatch, TaskMentions};
#[cfg(doc)]
use super::scene::{mentions, without_names};
use super::text::{SentenceText, TaskText, TextEncoder, TextEncoderKind, WordBag, WordOrder};

/// The architecture and the data layout it expects; saved with every checkpoint.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PolicyConfig {
    /// Recorded image side, pixels.
    pub image_size: i64,
    /// Side of the (random at training, central at run time) crop fed to the encoders.
    pub crop: i64,
    /// Camera names, in input order.
    pub cameras: Vec<String>,
    /// Depth is scaled by this before use, metres.
    pub depth_max_m: f64,
    /// Proprioception steps (now and earlier).
    pub history: i64,
    /// Actions predicted per step.
    pub chunk: i64,
    /// Of them, executed before predicting again.
    pub execute: i64,
    /// Keypoints per camera.
    pub keypoints: i64,
    /// Task vector size.
    pub text_dim: i64,
    /// Hidden width of the head.
    pub hidden: i64,
    /// The control rate of the data, Hz.
    pub control_hz: f64,
    /// How the regressed action values are scaled for the network (checkpoints older than the
    /// field were trained with `standard`).
    #[serde(default)]
    pub action_scaling: ActionScaling,
    /// The loss on the regressed action values (`mse` in checkpoints older than the field).
    #[serde(default)]
    pub regression_loss: RegressionLoss,
    /// FiLM: the task vector scales and shifts the channels of every camera encoder's first two
    /// layers, so what the keypoints track can depend on the task (`false` in older checkpoints).
    #[serde(default)]
    pub film: bool,
    /// Stride of the encoder's second convolution: 2 gives a 10×10 keypoint map on a 56 crop,
    /// 1 a 22×22 one (finer localisation, about 3× the encoder's work; 2 in older checkpoints).
    #[serde(default = "default_conv2_stride")]
    pub conv2_stride: i64,
    /// How the task's word embeddings are combined (`bag` in older checkpoints).
    #[serde(default)]
    pub word_order: WordOrder,
    /// The task encoder (`words` in older checkpoints).
    #[serde(default)]
    pub text_encoder: TextEncoderKind,
    /// Where predicted positions are measured from (`absolute` in older checkpoints).
    #[serde(default)]
    pub action_frame: ActionFrame,
    /// Weight of the auxiliary keyframe loss: with it above 0 the head also predicts the action
    /// at the demonstration's next gripper change (where the grasp closes or the release opens),
    /// one row after the chunk that is never executed, so the features must locate it (0 in
    /// older checkpoints: no such row).
    #[serde(default)]
    pub keyframe_weight: f64,
    /// Keypoints in the coordinates of the whole frame rather than of the crop: the random
    /// crop's offset from the centre is added back to each expected keypoint, so a shift
    /// augmentation no longer moves where a fixed camera sees an object (`false` in older
    /// checkpoints: crop coordinates).
    #[serde(default)]
    pub frame_keypoints: bool,
    /// Channels of each camera encoder's first two convolutions (16, 32 in older checkpoints);
    /// the third has one per keypoint.
    #[serde(default = "default_encoder_channels")]
    pub encoder_channels: [i64; 2],
    /// Weight of the locator's loss: with it above 0 a small second head that sees only the
    /// image keypoints and the task vector — not the tool's pose — predicts the action at the
    /// demonstration's next gripper change, one row after the head's, never executed. The
    /// demonstrations' tool is always on its way to the true object, so the head can continue
    /// that path; the locator cannot, and its gradient makes the encoders locate the object in
    /// the images (0 in older checkpoints: no locator).
    #[serde(default)]
    pub locate_weight: f64,
    /// The head also reads the locator's prediction (`false` in older checkpoints).
    #[serde(default)]
    pub locate_feed: bool,
    /// Initial gain of a learned per-keypoint scale on the spatial softmax's logits (0: no
    /// such scale, as in older checkpoints). At the default initialisation the logits are small
    /// and each softmax spreads over nearly the whole map, so a keypoint is a weak average of
    /// the frame rather than where one thing is; a gain sharpens it from the start.
    #[serde(default)]
    pub keypoint_gain: f64,
    /// Two coordinate channels (x and y across the crop, in [-1, 1]) appended to every camera's
    /// input, CoordConv: a convolution can then compute where a feature is, not only whether
    /// (`false` in older checkpoints).
    #[serde(default)]
    pub coord_channels: bool,
    /// Every camera also gives the spatial mean of each of its keypoint maps (its last
    /// convolution's output): with coordinate channels a feature's mean can carry a position
    /// (`false` in older checkpoints).
    #[serde(default)]
    pub pooled_features: bool,
    /// Features of a learned linear readout of every camera's whole last map, flattened, so
    /// which cell responds says where (0: none, as in older checkpoints).
    #[serde(default)]
    pub flat_readout: i64,
    /// Object slots of the scene attention (0: none, as in older checkpoints): each slot's
    /// query, from the task vector, attends over the objects of the scene graph the senses
    /// built at the episode's start (keys from their names through the task encoder), and
    /// gives the head the attended box centre and size, so where the task's objects are comes
    /// from sensing rather than from keypoints that must find a 4 cm block in a 64-pixel frame.
    #[serde(default)]
    pub scene_slots: i64,
    /// Anchored positions: every predicted position is a learned mixture, per row, of the scene
    /// slots' attended object centres (or none) plus the regressed offset, so a chunk that
    /// anchors on the block moves with the sensed block by construction instead of continuing
    /// the path the tool is on (needs `scene_slots` and absolute actions; `false` in older
    /// checkpoints).
    #[serde(default)]
    pub scene_anchor: bool,
    /// The scene slots also read how the task's words name each object ([`mentions`]: the
    /// share of its name in the task, whether that mention is its own, the mention's order):
    /// a task-made weight per slot and feature adds to each object's attention, so "the object
    /// named first" or "the one named last" can be a slot's choice for any names, including
    /// combinations never trained on (needs `scene_slots`; `false` in older checkpoints).
    #[serde(default)]
    pub scene_mentions: bool,
    /// With [`PolicyConfig::scene_mentions`], an object's own mention counts as its whole
    /// name: `the block` for a scene's one block and `the line` for its one line read as `the
    /// red block` and `the blue line` would, instead of as half a name, which no training task
    /// may have shown (`false` in older checkpoints).
    #[serde(default)]
    pub partial_names: bool,
    /// The task vector is made from the task without the words that name the sensed objects
    /// ([`without_names`]): `move the green block into the green bin` reads as the skill `move
    /// the into the`, whichever objects it names, and which objects comes only through the
    /// scene slots, so a new combination of trained skills and objects looks to the head like
    /// its training (needs `scene_slots`; `false` in older checkpoints).
    #[serde(default)]
    pub task_without_names: bool,
    /// With [`PolicyConfig::task_without_names`], each name is replaced by this one word
    /// instead of left out (`move the object into the object`), so the sentence encoder reads
    /// a sentence rather than a fragment (`None` in older checkpoints).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub task_name_placeholder: Option<String>,
    /// The task vector is made without the articles (`the`, `a`, `an`): a mean of word
    /// embeddings otherwise weighs the skill's words by how many articles a wording has, so
    /// `push the towards rear` and the trained `push the towards the rear` differ (`false` in
    /// older checkpoints).
    #[serde(default)]
    pub task_without_articles: bool,
    /// The head also reads how many times the gripper has let go so far in the episode (one
    /// of 0, 1, 2, 3 or more, [`RELEASE_CLASSES`]): above a container with the gripper open,
    /// a gather that has placed one object and one that has placed both look alike to the
    /// senses, and only the count says whether the second object is still to fetch (`false`
    /// in older checkpoints).
    #[serde(default)]
    pub release_count: bool,
    /// The grounded slots exclude each other's objects by their roles ([`excluded_by`]): a
    /// release slot does not attend the object its grasp slot holds, a second grasp not the
    /// first's, so a gather's second grasp is "the other named object" for any names, which one
    /// trained gather cannot teach by the names alone (`false` in older checkpoints).
    #[serde(default)]
    pub scene_exclusion: bool,
    /// Positions may also anchor on the four sides of a slot's attended box in the table plane
    /// (the centre plus or minus half its size along x or along y), not only on its centre: a
    /// push starts a fixed gap behind the side it pushes, whatever the object's size, so a push
    /// learned on a bowl carries to a block (needs `scene_anchor`; `false` in older checkpoints).
    #[serde(default)]
    pub scene_faces: bool,
    /// The head reads where things are relative to the tool, not on the table: each slot's
    /// attended centre and each history step's tool position enter in the table plane as
    /// offsets from the tool's present position, so nothing the head reads tells one scene's
    /// layout from another's and a motion learned beside a bowl at one place is the same
    /// function beside a block at another (positions still anchor on the sensed objects;
    /// needs `scene_slots`; `false` in older checkpoints: absolute).
    #[serde(default)]
    pub scene_relative: bool,
    /// With [`PolicyConfig::scene_relative`], the head reads how far each slot's object and
    /// each past tool position is from the tool in the table plane, not in which direction
    /// (the offset's length, then a zero), so a second grasp learned toward one side of a bin
    /// is the same input toward another side (`false` in older checkpoints: offsets).
    #[serde(default)]
    pub scene_distances: bool,
    /// The head reads each slot's object without its size (the three size features read as
    /// zero), so what a skill does cannot depend on which kind of object it was trained on — a
    /// push learned on a bowl reads the same beside a block — and only the task's words and
    /// where the object is tell the motions apart (needs `scene_slots`; `false` in older
    /// checkpoints: with sizes).
    #[serde(default)]
    pub scene_without_sizes: bool,
    /// With [`PolicyConfig::scene_faces`] and [`PolicyConfig::scene_distances`], the head also
    /// reads how far the tool is from each of the four sides of each slot's box in the table
    /// plane: a push ends a fixed way past the side it started behind, whatever the object's
    /// size, which the distance to the centre alone cannot tell once the sizes are not read
    /// (`false` in older checkpoints).
    #[serde(default)]
    pub scene_face_distances: bool,
}

/// Anchors per scene slot with [`PolicyConfig::scene_faces`]: the box's centre, then its sides
/// at +x, −x, +y and −y.
pub const FACE_ANCHORS: i64 = 5;

/// The classes of [`PolicyConfig::release_count`]: none, one, two, three or more releases.
pub const RELEASE_CLASSES: i64 = 4;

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

/// The words [`PolicyConfig::task_without_articles`] leaves out.
pub const ARTICLES: [&str; 3] = ["the", "a", "an"];

/// `text`'s words without the articles ([`ARTICLES`]), lower case, joined by spaces.
pub fn without_articles(text: &str) -> String {
    super::text::words(text).into_iter().filter(|w| !ARTICLES.contains(&w.as_str())).collect::<Vec<_>>().join(" ")
}

impl PolicyConfig {
    /// What a task's vector is made from in a scene whose objects have these names: the task
    /// as written, or without the names ([`PolicyConfig::task_without_names`], with a scene
    /// attention) and/or without the articles ([`PolicyConfig::task_without_articles`]).
    pub fn task_text(&self, task: &str, names: &[&str]) -> String {
        let bare = if self.task_without_names && self.scene_slots > 0 {
            TaskMentions::new(task, names).names_as(self.task_name_placeholder.as_deref())
        } else {
            task.to_string()
        };
        if self.task_without_articles { without_articles(&bare) } else { bare }
    }

    /// Whether [`PolicyConfig::task_text`] can differ from the task as written.
    pub fn rewrites_tasks(&self) -> bool {
        (self.task_without_names && self.scene_slots > 0) || self.task_without_articles
    }

    /// The side of each camera's last map (valid convolutions 5/2, 3/`conv2_stride`, 3/1 on
    /// the crop).
    pub fn map_side(&self) -> i64 {
        let c1 = (self.crop - 5) / 2 + 1;
        (c1 - 3) / self.conv2_stride.max(1) + 1 - 2
    }

    /// Image features per camera: the keypoints' x's and y's, the pooled maps, the flat readout.
    pub fn camera_features(&self) -> i64 {
        2 * self.keypoints + if self.pooled_features { self.keypoints } else { 0 } + self.flat_readout
    }

    /// Features of the scene attention: the geometry of each slot's attended object.
    pub fn scene_features(&self) -> i64 {
        let sides = if self.scene_face_distances { FACE_ANCHORS - 1 } else { 0 };
        self.scene_slots * (OBJECT_GEOMETRY as i64 + sides)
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

    /// Rows the head itself predicts: the chunk, and the keyframe when its loss is on.
    pub fn head_rows(&self) -> i64 {
        self.chunk + i64::from(self.keyframe_weight > 0.0)
    }

    /// Rows the network outputs: the head's, then the locator's when it has one.
    pub fn output_rows(&self) -> i64 {
        self.head_rows() + i64::from(self.locate_weight > 0.0)
    }

    /// The weights of the auxiliary rows after the chunk, in output order (the head's keyframe,
    /// the locator's); each is trained on the demonstration's keyframe.
    pub fn auxiliary_weights(&self) -> Vec<f64> {
        [self.keyframe_weight, self.locate_weight].into_iter().filter(|w| *w > 0.0).collect()
    }
}

/// Hidden width of the locator.
const LOCATOR_HIDDEN: i64 = 128;

fn default_conv2_stride() -> i64 {
    2
}

fn default_encoder_channels() -> [i64; 2] {
    [16, 32]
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

/// Where the positions of a predicted chunk are measured from; rotations are always absolute.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum ActionFrame {
    /// The world frame: each action is the tool position to reach.
    #[default]
    Absolute,
    /// Offsets from the tool position measured when the chunk is predicted (UMI's relative
    /// trajectories): the network says how far to go from where it is, which the wrist camera
    /// sees directly, instead of where the object is on the table.
    Relative,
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
            action_frame: ActionFrame::Absolute,
            keyframe_weight: 0.0,
            frame_keypoints: false,
            encoder_channels: default_encoder_channels(),
            locate_weight: 0.0,
            locate_feed: false,
            keypoint_gain: 0.0,
            coord_channels: false,
            pooled_features: false,
            flat_readout: 0,
            scene_slots: 0,
            scene_anchor: false,
            scene_mentions: false,
            partial_names: false,
            task_without_names: false,
            task_name_placeholder: None,
            task_without_articles: false,
            release_count: false,
            scene_exclusion: false,
            scene_faces: false,
            scene_relative: false,
            scene_distances: false,
            scene_without_sizes: false,
            scene_face_distances: false,
        }
    }
}

/// Proprioception per history step: the measured tool pose as 10-D (gap last).
pub const PROPRIO: i64 = 10;
/// Action size.
pub const ACTION: i64 = 10;

/// A task-conditioned scale and shift per channel (FiLM), starting as the identity.
#[derive(Debug)]
struct Film {
    gamma: nn::Linear,
    beta: nn::Linear,
}

impl Film {
    fn new(p: nn::Path, text_dim: i64, channels: i64) -> Film {
        let zero = nn::LinearConfig { ws_init: nn::Init::Const(0.0), bs_init: Some(nn::Init::Const(0.0)), bias: true };
        Film {
            gamma: nn::linear(&p / "gamma", text_dim, channels, zero),
            beta: nn::linear(&p / "beta", text_dim, channels, zero),
        }
    }

    /// `x` [B, C, H, W] modulated by the task vectors `t` [B, text_dim].
    fn apply(&self, x: &Tensor, t: &Tensor) -> Tensor {
        let g = t.apply(&self.gamma).unsqueeze(-1).unsqueeze(-1);
        let b = t.apply(&self.beta).unsqueeze(-1).unsqueeze(-1);
        x * (g + 1.0) + b
    }
}

#[derive(Debug)]
struct Encoder {
    c1: nn::Conv2D,
    c2: nn::Conv2D,
    c3: nn::Conv2D,
    conv2_stride: i64,
    film: Option<[Film; 2]>,
    /// The log of each keypoint's softmax gain [1, K, 1], with [`PolicyConfig::keypoint_gain`].
    log_gain: Option<Tensor>,
    /// Append coordinate channels to the input.
    coord_channels: bool,
    /// Give the maps' spatial means.
    pooled: bool,
    /// The flat readout of the last map.
    flat: Option<nn::Linear>,
}

impl Encoder {
    fn new(p: nn::Path, config: &PolicyConfig, film_text_dim: Option<i64>) -> Encoder {
        let s2 = nn::ConvConfig { stride: 2, ..Default::default() };
        let [a, b] = config.encoder_channels;
        let (keypoints, conv2_stride) = (config.keypoints, config.conv2_stride);
        Encoder {
            c1: nn::conv2d(&p / "c1", if config.coord_channels { 6 } else { 4 }, a, 5, s2),
            c2: nn::conv2d(&p / "c2", a, b, 3, nn::ConvConfig { stride: conv2_stride, ..Default::default() }),
            c3: nn::conv2d(&p / "c3", b, keypoints, 3, Default::default()),
            conv2_stride,
            film: film_text_dim.map(|d| [Film::new(&p / "film1", d, a), Film::new(&p / "film2", d, b)]),
            log_gain: (config.keypoint_gain > 0.0)
                .then(|| p.var("log_gain", &[1, keypoints, 1], nn::Init::Const(config.keypoint_gain.ln()))),
            coord_channels: config.coord_channels,
            pooled: config.pooled_features,
            flat: (config.flat_readout > 0).then(|| {
                let cells = config.map_side().pow(2);
                nn::linear(&p / "flat", keypoints * cells, config.flat_readout, Default::default())
            }),
        }
    }

    /// The last convolution's maps [B, K, H, W] of [B, 4, S, S] images and the task vectors
    /// [B, text_dim].
    fn maps(&self, x: &Tensor, task: &Tensor) -> Tensor {
        let modulate = |k: usize, y: Tensor| match &self.film {
            Some(f) => f[k].apply(&y, task),
            None => y,
        };
        let x = if self.coord_channels {
            let (b, _, h, w) = x.size4().unwrap_or((1, 1, 1, 1));
            let opts = (Kind::Float, x.device());
            let xs = Tensor::linspace(-1.0, 1.0, w, opts).view([1, 1, 1, w]).expand([b, 1, h, w], false);
            let ys = Tensor::linspace(-1.0, 1.0, h, opts).view([1, 1, h, 1]).expand([b, 1, h, w], false);
            Tensor::cat(&[x.shallow_clone(), xs, ys], 1)
        } else {
            x.shallow_clone()
        };
        let f = modulate(0, x.apply(&self.c1)).relu();
        modulate(1, f.apply(&self.c2)).relu().apply(&self.c3)
    }

    /// Each keypoint's softmax over the map: [B, K, H·W] and the map's (H, W).
    fn attention(&self, x: &Tensor, task: &Tensor) -> (Tensor, (i64, i64)) {
        self.attention_of(&self.maps(x, task))
    }

    /// The softmax of maps `f` [B, K, H, W].
    fn attention_of(&self, f: &Tensor) -> (Tensor, (i64, i64)) {
        let (b, k, h, w) = f.size4().unwrap_or((1, 1, 1, 1));
        let logits = f.view([b, k, h * w]);
        let logits = match &self.log_gain {
            Some(g) => logits * g.exp(),
            None => logits,
        };
        (logits.softmax(-1, Kind::Float), (h, w))
    }

    /// [B, 4, S, S] and the task vectors → [B, features]: the keypoints ([`Encoder::keypoints`]),
    /// then the pooled maps and the flat readout when configured.
    fn forward(&self, x: &Tensor, task: &Tensor, shifts: Option<&Tensor>) -> Tensor {
        let f = self.maps(x, task);
        let mut parts = vec![self.keypoints(&f, shifts)];
        if self.pooled {
            parts.push(f.mean_dim([2i64, 3].as_slice(), false, Kind::Float));
        }
        if let Some(l) = &self.flat {
            parts.push(f.flatten(1, -1).apply(l));
        }
        if parts.len() == 1 { parts.remove(0) } else { Tensor::cat(&parts, 1) }
    }

    /// Maps [B, K, H, W] → [B, 2K] expected keypoint coordinates in [-1, 1] of the crop, or,
    /// given each sample's crop offset from the centre `shifts` [B, 2] (x, y pixels), of the
    /// frame (the same scale, moved by the offset).
    fn keypoints(&self, f: &Tensor, shifts: Option<&Tensor>) -> Tensor {
        let (p, (h, w)) = self.attention_of(f);
        let xs = Tensor::linspace(-1.0, 1.0, w, (Kind::Float, p.device())).repeat([h]);
        let ys = Tensor::linspace(-1.0, 1.0, h, (Kind::Float, p.device())).repeat_interleave_self_int(
            w,
            None::<i64>,
            None::<i64>,
        );
        let ex = (&p * xs.view([1, 1, h * w])).sum_dim_intlist([2i64].as_slice(), false, Kind::Float);
        let ey = (&p * ys.view([1, 1, h * w])).sum_dim_intlist([2i64].as_slice(), false, Kind::Float);
        match shifts {
            Some(s) => {
                // The map's first and last cells are centred `stride · (cells − 1)` input pixels
                // apart (valid convolutions of strides 2, conv2_stride and 1): that span is 2.
                let stride = (2 * self.conv2_stride) as f64;
                let (sx, sy) = (s.narrow(1, 0, 1), s.narrow(1, 1, 1));
                Tensor::cat(
                    &[
                        ex + sx * (2.0 / (stride * (w - 1).max(1) as f64)),
                        ey + sy * (2.0 / (stride * (h - 1).max(1) as f64)),
                    ],
                    1,
                )
            }
            None => Tensor::cat(&[ex, ey], 1),
        }
    }
}

/// Width of the scene attention's queries and keys.
const SCENE_KEY: i64 = 32;

/// Attention of task-made queries over the sensed objects' names; a learned "nothing" key
/// with zero geometry is always there, so a scene without the object a slot wants (or no
/// scene) gives zeros rather than an arbitrary object.
#[derive(Debug)]
struct SceneAttention {
    query: nn::Linear,
    key: nn::Linear,
    nothing: Tensor,
    slots: i64,
    /// Per slot, the task-made weights of the mention features ([`PolicyConfig::scene_mentions`]).
    mention: Option<nn::Linear>,
    /// [`PolicyConfig::partial_names`].
    whole_own: bool,
    /// [`PolicyConfig::scene_exclusion`].
    exclusion: bool,
    /// [`PolicyConfig::scene_faces`].
    faces: bool,
}

impl SceneAttention {
    fn new(p: nn::Path, config: &PolicyConfig) -> SceneAttention {
        let (text_dim, slots) = (config.text_dim, config.scene_slots);
        let features = MENTION_FEATURES as i64;
        SceneAttention {
            mention: config
                .scene_mentions
                .then(|| nn::linear(&p / "mention", text_dim, slots * features, Default::default())),
            whole_own: config.partial_names,
            query: nn::linear(&p / "query", text_dim, slots * SCENE_KEY, Default::default()),
            key: nn::linear(&p / "key", text_dim, SCENE_KEY, Default::default()),
            nothing: p.var("nothing", &[1, 1, SCENE_KEY], nn::Init::Randn { mean: 0.0, stdev: 0.1 }),
            slots,
            exclusion: config.scene_exclusion,
            faces: config.scene_faces,
        }
    }

    /// For the tasks `tasks` and their vectors `task` [B, text_dim], the encoded names
    /// [U, text_dim] of `scene` and its slots: the attended geometry [B, slots·6], the weights
    /// [B, slots, 1 + objects] and the attended anchors [B, slots·anchors per slot, 3].
    fn forward(
        &self,
        read: Option<&[TaskMentions]>,
        task: &Tensor,
        names: Option<&Tensor>,
        scene: &SceneBatch,
    ) -> Attended {
        let b = task.size()[0];
        let dev = task.device();
        let q = task.apply(&self.query).view([b, self.slots, SCENE_KEY]);
        let mut keys = vec![self.nothing.expand([b, 1, SCENE_KEY], false)];
        let mut geometry = vec![Tensor::zeros([b, 1, OBJECT_GEOMETRY as i64], (Kind::Float, dev))];
        let mut present = vec![Tensor::ones([b, 1], (Kind::Float, dev))];
        let mut anchors = vec![Tensor::zeros([b, 1, 3], (Kind::Float, dev))];
        let mut halves = vec![Tensor::zeros([b, 1, 2], (Kind::Float, dev))];
        let mut tool_halves = vec![Tensor::zeros([b, 1, 2], (Kind::Float, dev))];
        let mut named = vec![Tensor::zeros([b, self.slots, 1], (Kind::Float, dev))];
        let n = scene.objects as i64;
        if let Some(names) = names.filter(|_| n > 0 && scene.len() as i64 == b) {
            if let (Some(mention), Some(read)) = (&self.mention, read.filter(|r| r.len() as i64 == b)) {
                let features = MENTION_FEATURES as i64;
                let weights = task.apply(mention).view([b, self.slots, features]);
                let of_objects = Tensor::from_slice(&mention_features(read, scene, self.whole_own))
                    .to_device(dev)
                    .view([b, n, features]);
                named.push(weights.matmul(&of_objects.transpose(1, 2)));
            }
            let index = Tensor::from_slice(&scene.index).to_device(dev);
            keys.push(names.apply(&self.key).index_select(0, &index).view([b, n, SCENE_KEY]));
            geometry.push(Tensor::from_slice(&scene.geometry).to_device(dev).view([b, n, OBJECT_GEOMETRY as i64]));
            present.push(Tensor::from_slice(&scene.present).to_device(dev).view([b, n]));
            anchors.push(Tensor::from_slice(&scene.anchor).to_device(dev).view([b, n, 3]));
            if self.faces {
                halves.push(Tensor::from_slice(&scene.half_size).to_device(dev).view([b, n, 2]));
                tool_halves.push(Tensor::from_slice(&scene.half_size_tool).to_device(dev).view([b, n, 2]));
            }
        }
        let keys = Tensor::cat(&keys, 1);
        let present = Tensor::cat(&present, 1).unsqueeze(1);
        let logits = q.matmul(&keys.transpose(1, 2)) / (SCENE_KEY as f64).sqrt();
        let logits = if scene.keys_off.len() as i64 == b && named.len() > 1 {
            let keep = Tensor::from_slice(&scene.keys_off).to_device(dev).view([b, 1, 1]).neg() + 1.0;
            logits * keep
        } else {
            logits
        };
        let logits = if named.len() > 1 { logits + Tensor::cat(&named, 2) } else { logits };
        let logits = logits.masked_fill(&present.eq(0.0), -1e9);
        let weights = if self.exclusion { excluding(&logits) } else { logits.softmax(-1, Kind::Float) };
        let centres = weights.matmul(&Tensor::cat(&anchors, 1));
        let anchors = if self.faces && halves.len() > 1 {
            let half = weights.matmul(&Tensor::cat(&halves, 1));
            let zero = Tensor::zeros([b, self.slots, 1], (Kind::Float, dev));
            let (hx, hy) = (half.narrow(2, 0, 1), half.narrow(2, 1, 1));
            let along_x = Tensor::cat(&[&hx, &zero, &zero], 2);
            let along_y = Tensor::cat(&[&zero, &hy, &zero], 2);
            let sides = [&centres + &along_x, &centres - &along_x, &centres + &along_y, &centres - &along_y];
            let mut all = vec![centres.unsqueeze(2)];
            all.extend(sides.iter().map(|s| s.unsqueeze(2)));
            Tensor::cat(&all, 2).view([b, self.slots * FACE_ANCHORS, 3])
        } else if self.faces {
            centres.repeat([1, 1, FACE_ANCHORS]).view([b, self.slots * FACE_ANCHORS, 3])
        } else {
            centres
        };
        let sides = if tool_halves.len() > 1 {
            weights.matmul(&Tensor::cat(&tool_halves, 1))
        } else {
            Tensor::zeros([b, self.slots, 2], (Kind::Float, dev))
        };
        Attended { features: weights.matmul(&Tensor::cat(&geometry, 1)).view([b, -1]), anchors, weights, sides }
    }
}

/// The earlier slots whose objects slot `k` may not attend with [`PolicyConfig::scene_exclusion`],
/// by the grounded roles of the first [`HANDLED`] slots (a grasp, where it lets go, a second
/// grasp, where that lets go): a release is over something else than the object it holds, a
/// second grasp takes another object than the first. Slots past those have no role.
pub fn excluded_by(k: usize) -> Vec<usize> {
    match k {
        _ if k >= HANDLED => Vec::new(),
        _ if k % 2 == 1 => vec![k - 1],
        _ => (0..k).step_by(2).collect(),
    }
}

/// The slots' weights [B, slots, 1 + objects] from their logits, each slot's softmax taken
/// without the object (never the "nothing" column) that a slot it excludes ([`excluded_by`])
/// attends with a weight of one half or more.
fn excluding(logits: &Tensor) -> Tensor {
    let (slots, columns) = (logits.size()[1], logits.size()[2]);
    let objects: Vec<f32> = (0..columns).map(|c| f32::from(c > 0)).collect();
    let objects = Tensor::from_slice(&objects).to_device(logits.device());
    let mut weights: Vec<Tensor> = Vec::new();
    for k in 0..slots as usize {
        let mut l = logits.select(1, k as i64);
        for j in excluded_by(k) {
            let held = (weights[j].detach() * &objects).ge(0.5);
            l = l.masked_fill(&held, -1e9);
        }
        weights.push(l.softmax(-1, Kind::Float));
    }
    Tensor::stack(&weights, 1)
}

/// The mention features ([`mentions`], own runs whole with `whole_own`) of every sample's
/// objects for its task, [B·objects·F] (padding zeros).
fn mention_features(read: &[TaskMentions], scene: &SceneBatch, whole_own: bool) -> Vec<f32> {
    let n = scene.objects;
    let mut out = Vec::with_capacity(read.len() * n * MENTION_FEATURES);
    for (b, task) in read.iter().enumerate() {
        let mut present = task.features(whole_own).into_iter();
        for k in b * n..(b + 1) * n {
            let f = if scene.present[k] > 0.0 { present.next().unwrap_or_default() } else { Default::default() };
            out.extend(f);
        }
    }
    out
}

/// The tool's present position in the table plane, [B, 2], as the proprioception standardises
/// it: the last history step's x and y.
fn tool_xy(proprio: &Tensor, history: i64) -> Tensor {
    proprio.narrow(1, (history - 1) * PROPRIO, 2)
}

/// Offsets in the table plane [.., 2] (x, y last) as they are, or with `distances` as their lengths
/// followed by a zero ([`PolicyConfig::scene_distances`]), smoothed at zero so the gradient stays
/// finite.
fn planar(offsets: Tensor, distances: bool) -> Tensor {
    if !distances {
        return offsets;
    }
    let length = (offsets.square().sum_dim_intlist(-1, true, Kind::Float) + 1e-8).sqrt();
    Tensor::cat(&[length.shallow_clone(), length.zeros_like()], -1)
}

/// The proprioception with every history step's x and y made offsets from the tool's present
/// ones ([`PolicyConfig::scene_relative`]), or their lengths with `distances`; heights,
/// rotations, gaps and release classes as they were. Centres and the tool share one
/// standardisation, so an offset is a scaled distance.
fn relative_history(proprio: &Tensor, history: i64, distances: bool) -> Tensor {
    let now = tool_xy(proprio, history);
    let mut parts = Vec::new();
    for h in 0..history {
        let step = proprio.narrow(1, h * PROPRIO, PROPRIO);
        parts.push(planar(step.narrow(1, 0, 2) - &now, distances));
        parts.push(step.narrow(1, 2, PROPRIO - 2));
    }
    let rest = proprio.size()[1] - history * PROPRIO;
    if rest > 0 {
        parts.push(proprio.narrow(1, history * PROPRIO, rest));
    }
    Tensor::cat(&parts, 1)
}

/// The attended geometry [B, slots·6] with each slot's centre in the table plane measured from
/// the tool `now` [B, 2]: the slot's weights on the objects times (centre − tool), so a slot
/// that attends "nothing" reads zero, not the tool's place; with `distances`, that offset's
/// length.
fn relative_features(a: &Attended, now: &Tensor, slots: i64, distances: bool) -> Tensor {
    let b = now.size()[0];
    let f = a.features.view([b, slots, OBJECT_GEOMETRY as i64]);
    let on_objects = a.weights.narrow(2, 0, 1).neg() + 1.0;
    let xy = planar(f.narrow(2, 0, 2) - on_objects * now.unsqueeze(1), distances);
    Tensor::cat(&[xy, f.narrow(2, 2, OBJECT_GEOMETRY as i64 - 2)], 2).view([b, -1])
}

/// How far the tool `now` [B, 2] is from the middle of each of the four sides (+x, −x, +y,
/// −y) of each slot's attended box in the table plane [B, slots·4]
/// ([`PolicyConfig::scene_face_distances`]); a slot on "nothing" reads zeros.
fn side_distances(a: &Attended, now: &Tensor, slots: i64) -> Tensor {
    let b = now.size()[0];
    let f = a.features.view([b, slots, OBJECT_GEOMETRY as i64]);
    let on_objects = a.weights.narrow(2, 0, 1).neg() + 1.0;
    let centre = f.narrow(2, 0, 2);
    let zero = a.sides.narrow(2, 0, 1).zeros_like();
    let along_x = Tensor::cat(&[a.sides.narrow(2, 0, 1), zero.shallow_clone()], 2);
    let along_y = Tensor::cat(&[zero, a.sides.narrow(2, 1, 1)], 2);
    let tool = on_objects.shallow_clone() * now.unsqueeze(1);
    let sides = [&centre + &along_x, &centre - &along_x, &centre + &along_y, &centre - &along_y];
    let lengths: Vec<Tensor> = sides.iter().map(|s| planar(s - &tool, true).narrow(2, 0, 1) * &on_objects).collect();
    Tensor::cat(&lengths, 2).view([b, -1])
}

/// `a` with every slot's attended size (the last three of its [`OBJECT_GEOMETRY`] features)
/// read as zero ([`PolicyConfig::scene_without_sizes`]).
fn without_sizes(a: Attended, slots: i64) -> Attended {
    let b = a.features.size()[0];
    let f = a.features.view([b, slots, OBJECT_GEOMETRY as i64]);
    let features = Tensor::cat(&[f.narrow(2, 0, 3), f.narrow(2, 3, 3).zeros_like()], 2).view([b, -1]);
    Attended { features, ..a }
}

/// What the scene attention gives for a batch.
struct Attended {
    /// The attended geometry [B, slots·6].
    features: Tensor,
    /// The weights [B, slots, 1 + objects], the first column the "nothing" key's.
    weights: Tensor,
    /// The attended centres [B, slots, 3] in the action positions' scale.
    anchors: Tensor,
    /// The attended boxes' half sizes along x and y [B, slots, 2], scaled as the tool's
    /// standardised position is (zero without [`PolicyConfig::scene_faces`]).
    sides: Tensor,
}

/// The policy network.
#[derive(Debug)]
pub struct PolicyNet {
    /// Its configuration.
    pub config: PolicyConfig,
    encoders: Vec<Encoder>,
    /// The task encoder.
    pub text: TaskText,
    l1: nn::Linear,
    l2: nn::Linear,
    l3: nn::Linear,
    /// The locator's two layers, when [`PolicyConfig::locate_weight`] is on.
    locator: Option<(nn::Linear, nn::Linear)>,
    /// The scene attention, when [`PolicyConfig::scene_slots`] is above 0.
    scene: Option<SceneAttention>,
    /// Per output row of the head, the logits of anchoring on each slot or on none, with
    /// [`PolicyConfig::scene_anchor`].
    anchor: Option<nn::Linear>,
}

impl PolicyNet {
    /// A fresh network under `root`.
    pub fn new(root: &nn::Path, config: PolicyConfig, vocab: Vec<String>) -> PolicyNet {
        let film = config.film.then_some(config.text_dim);
        let encoders =
            (0..config.cameras.len()).map(|i| Encoder::new(root / format!("camera{i}"), &config, film)).collect();
        let text = match config.text_encoder {
            TextEncoderKind::Words => {
                TaskText::Words(Box::new(WordBag::new(root / "text", vocab, config.text_dim, config.word_order)))
            }
            TextEncoderKind::Minilm => TaskText::Sentence(Box::new(SentenceText::new(root / "text", config.text_dim))),
        };
        let seen = config.cameras.len() as i64 * config.camera_features() + config.scene_features() + config.text_dim;
        let scene = (config.scene_slots > 0).then(|| SceneAttention::new(root / "scene", &config));
        let locator = (config.locate_weight > 0.0).then(|| {
            (
                nn::linear(root / "locate1", seen, LOCATOR_HIDDEN, Default::default()),
                nn::linear(root / "locate2", LOCATOR_HIDDEN, ACTION, Default::default()),
            )
        });
        let fed = if config.locate_feed && locator.is_some() { ACTION } else { 0 };
        let input = seen + config.proprio_features() + fed;
        let h = config.hidden;
        let l1 = nn::linear(root / "l1", input, h, Default::default());
        let l2 = nn::linear(root / "l2", h, h, Default::default());
        let l3 = nn::linear(root / "l3", h, config.head_rows() * ACTION, Default::default());
        let anchor = (config.scene_anchor && config.scene_slots > 0).then(|| {
            let choices = config.scene_slots * config.anchors_per_slot() + 1;
            nn::linear(root / "anchor", h, config.head_rows() * choices, Default::default())
        });
        PolicyNet { config, encoders, text, l1, l2, l3, locator, scene, anchor }
    }

    /// `images` [B, 4·cameras, crop, crop] in [0, 1], `proprio` [B, [`PolicyConfig::proprio_features`]]
    /// (the history normalised, then the release classes when configured):
    /// [B, rows, 10] (9 regressed values, then the gripper's logit; the chunk's rows, then the
    /// keyframe's and the locator's if [`PolicyConfig::output_rows`] has them). `shifts` [B, 2]:
    /// each sample's crop offset from the centre in pixels (x, y), used with
    /// [`PolicyConfig::frame_keypoints`] (`None`: central crops). `scene`: each sample's sensed
    /// objects, read by the scene attention when the configuration has one (`None`: no object).
    pub fn forward(
        &self,
        images: &Tensor,
        proprio: &Tensor,
        tasks: &[&str],
        shifts: Option<&Tensor>,
        scene: Option<&SceneBatch>,
    ) -> Tensor {
        let (task, attended) = self.read_tasks(tasks, scene);
        let attended = match attended {
            Some(a) if self.config.scene_without_sizes => Some(without_sizes(a, self.config.scene_slots)),
            a => a,
        };
        let relative = self.config.scene_relative && attended.is_some();
        let keypoints = self.keypoints_for(images, &task, shifts);
        let keypoints = match &attended {
            Some(a) if relative => {
                let now = tool_xy(proprio, self.config.history);
                let features = relative_features(a, &now, self.config.scene_slots, self.config.scene_distances);
                let features = if self.config.scene_face_distances {
                    Tensor::cat(&[features, side_distances(a, &now, self.config.scene_slots)], 1)
                } else {
                    features
                };
                Tensor::cat(&[&keypoints, &features], 1)
            }
            Some(a) => Tensor::cat(&[&keypoints, &a.features], 1),
            None => keypoints,
        };
        let proprio = if relative {
            relative_history(proprio, self.config.history, self.config.scene_distances)
        } else {
            proprio.shallow_clone()
        };
        let located = self.locator.as_ref().map(|(a, b)| Tensor::cat(&[&keypoints, &task], 1).apply(a).relu().apply(b));
        let mut parts = vec![keypoints, proprio, task];
        if let Some(l) = located.as_ref().filter(|_| self.config.locate_feed) {
            parts.push(l.shallow_clone());
        }
        let y = Tensor::cat(&parts, 1).apply(&self.l1).relu().apply(&self.l2).relu();
        let rows = self.l3.forward(&y).view([-1, self.config.head_rows(), ACTION]);
        let rows = match (&self.anchor, &attended) {
            (Some(anchor), Some(a)) => {
                let choices = self.config.scene_slots * self.config.anchors_per_slot();
                let b = rows.size()[0];
                let weights = y.apply(anchor).view([b, self.config.head_rows(), choices + 1]).softmax(-1, Kind::Float);
                let none = Tensor::zeros([b, 1, 3], (Kind::Float, rows.device()));
                let centres = weights.matmul(&Tensor::cat(&[&a.anchors, &none], 1));
                let zeros = Tensor::zeros([b, self.config.head_rows(), ACTION - 3], (Kind::Float, rows.device()));
                rows + Tensor::cat(&[centres, zeros], 2)
            }
            _ => rows,
        };
        match located {
            Some(l) => Tensor::cat(&[rows, l.view([-1, 1, ACTION])], 1),
            None => rows,
        }
    }

    /// The task vectors of a batch [B, text_dim] — of the tasks as written, or, with
    /// [`PolicyConfig::task_without_names`], of each without its sensed objects' names — and
    /// the scene attention's output when the configuration has one. Each task is read against
    /// its scene's names once ([`TaskMentions`]) for both.
    fn read_tasks(&self, tasks: &[&str], scene: Option<&SceneBatch>) -> (Tensor, Option<Attended>) {
        let wanted = self.config.task_without_names || (self.config.scene_mentions && self.scene.is_some());
        let read: Option<Vec<TaskMentions>> = scene
            .filter(|s| wanted && s.len() == tasks.len())
            .map(|s| tasks.iter().enumerate().map(|(b, task)| TaskMentions::new(task, &s.sample_names(b))).collect());
        let bare: Option<Vec<String>> = read
            .as_ref()
            .filter(|_| self.config.task_without_names)
            .map(|read| read.iter().map(|m| m.names_as(self.config.task_name_placeholder.as_deref())).collect());
        let texts = match (bare, self.config.task_without_articles) {
            (bare, true) => Some(match bare {
                Some(bare) => bare.iter().map(|t| without_articles(t)).collect(),
                None => tasks.iter().map(|t| without_articles(t)).collect(),
            }),
            (bare, false) => bare,
        };
        let task = match &texts {
            Some(texts) => self.text.encode(&texts.iter().map(String::as_str).collect::<Vec<_>>()),
            None => self.text.encode(tasks),
        };
        let attended = self.scene.as_ref().map(|attention| {
            let empty = SceneBatch::default();
            let scene = scene.unwrap_or(&empty);
            let names: Vec<&str> = scene.names.iter().map(String::as_str).collect();
            let encoded = (!names.is_empty()).then(|| self.text.encode(&names));
            attention.forward(read.as_deref(), &task, encoded.as_ref(), scene)
        });
        (task, attended)
    }

    /// The grounding loss of a batch: the mean negative log attention of slot 0 on the object
    /// each sample's demonstration grasps and of slot 1 on the one it lets go over, and, with
    /// `grounded` above 2, of slots 2 and 3 on its second grasp and release
    /// ([`SceneBatch::handled`]), over the samples that have them; with `nothing`, also of each
    /// of those slots on the "nothing" key where a sample whose demonstration handles an object
    /// has none for that slot; `None` without a scene attention or without any such sample.
    pub fn grounding_loss(&self, tasks: &[&str], scene: &SceneBatch, grounded: usize, nothing: bool) -> Option<Tensor> {
        let w = self.read_tasks(tasks, Some(scene)).1?.weights;
        let (b, slots, columns) = w.size3().ok()?;
        let pairs = slots.min(grounded.min(HANDLED) as i64);
        if scene.handled.len() as i64 != HANDLED as i64 * b || scene.objects == 0 || pairs == 0 {
            return None;
        }
        let dev = w.device();
        let handled = Tensor::from_slice(&scene.handled).to_device(dev).view([b, HANDLED as i64]).narrow(1, 0, pairs);
        let mut valid = handled.ge(0).logical_and(&handled.lt(columns)).to_kind(Kind::Float);
        if self.config.scene_exclusion {
            // A target the slot's roles exclude (a release labelled over the object it held,
            // placed near where that object started) cannot be attended and teaches nothing.
            let columns: Vec<Tensor> = (0..pairs as usize)
                .map(|k| {
                    let own = handled.select(1, k as i64);
                    excluded_by(k)
                        .into_iter()
                        .filter(|&j| j < pairs as usize)
                        .fold(valid.select(1, k as i64), |v, j| {
                            v * own.ne_tensor(&handled.select(1, j as i64)).to_kind(Kind::Float)
                        })
                })
                .collect();
            valid = Tensor::stack(&columns, 1);
        }
        if nothing {
            // −1 (no object for this slot) clamps to column 0 below, the "nothing" key.
            let handles = handled.select(1, 0).ge(0).to_kind(Kind::Float).unsqueeze(1);
            valid += handled.lt(0).to_kind(Kind::Float) * handles;
        }
        let count = valid.sum(Kind::Float).double_value(&[]);
        if count == 0.0 {
            return None;
        }
        let at = handled.clamp(0, columns - 1).unsqueeze(-1);
        let picked = w.narrow(1, 0, pairs).gather(2, &at, false).squeeze_dim(-1);
        Some(-((picked + 1e-8).log() * valid).sum(Kind::Float) / count)
    }

    /// Each scene slot's attention weights for one task and scene: [slots][1 + objects], the
    /// first the "nothing" key's (`None` without a scene attention).
    pub fn scene_attention(&self, task: &str, scene: &SceneBatch) -> Option<Vec<Vec<f64>>> {
        let w = self.read_tasks(&[task], Some(scene)).1?.weights.squeeze_dim(0).to_kind(Kind::Double);
        Some((0..w.size()[0]).map(|k| Vec::<f64>::try_from(w.get(k)).unwrap_or_default()).collect())
    }

    /// The expected keypoints the head sees, [B, cameras·2·keypoints] in [-1, 1] (per camera
    /// the x's, then the y's), for the same inputs as [`PolicyNet::forward`]: where each
    /// keypoint of each encoder looks.
    pub fn keypoints(&self, images: &Tensor, tasks: &[&str], shifts: Option<&Tensor>) -> Tensor {
        self.keypoints_for(images, &self.text.encode(tasks), shifts)
    }

    /// How spread each camera's keypoints are for the same inputs as [`PolicyNet::forward`]
    /// (central crops): per camera, the median over samples and keypoints of the softmax's
    /// effective cells (the exponential of its entropy), and the map's cells. A spread near the
    /// whole map means the keypoints average the frame rather than mark where something is.
    pub fn keypoint_spread(&self, images: &Tensor, tasks: &[&str]) -> Vec<(f64, i64)> {
        let task = self.text.encode(tasks);
        self.encoders
            .iter()
            .enumerate()
            .map(|(i, e)| {
                let (p, (h, w)) = e.attention(&images.narrow(1, 4 * i as i64, 4), &task);
                let cells = (-(&p * (&p + 1e-12).log())).sum_dim_intlist([2i64].as_slice(), false, Kind::Float).exp();
                let median = cells.flatten(0, -1).median().double_value(&[]);
                (median, h * w)
            })
            .collect()
    }

    fn keypoints_for(&self, images: &Tensor, task: &Tensor, shifts: Option<&Tensor>) -> Tensor {
        if self.encoders.is_empty() {
            return Tensor::zeros([task.size()[0], 0], (Kind::Float, task.device()));
        }
        let shifts = shifts.filter(|_| self.config.frame_keypoints);
        let per_camera: Vec<Tensor> = self
            .encoders
            .iter()
            .enumerate()
            .map(|(i, e)| e.forward(&images.narrow(1, 4 * i as i64, 4), task, shifts))
            .collect();
        Tensor::cat(&per_camera, 1)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use tch::Device;

    #[test]
    fn an_excluding_slot_turns_from_the_object_an_earlier_slot_attends() {
        assert_eq!((excluded_by(0), excluded_by(1), excluded_by(2)), (vec![], vec![0], vec![0]));
        assert_eq!((excluded_by(3), excluded_by(4)), (vec![2], vec![]));
        // Three slots, "nothing" then two objects; every slot's logits prefer the first object.
        let logits = Tensor::from_slice(&[0.0f32, 3.0, 1.0].repeat(3)).view([1, 3, 3]);
        let plain: Vec<f32> = Vec::try_from(logits.softmax(-1, Kind::Float).view([-1])).unwrap();
        let w: Vec<f32> = Vec::try_from(excluding(&logits).view([-1])).unwrap();
        assert!(w[..3].iter().zip(&plain[..3]).all(|(a, b)| (a - b).abs() < 1e-6), "the first slot as it was");
        assert!(w[4] == 0.0 && w[5] > plain[5], "the release slot turns from the held object: {w:?}");
        assert!(w[3] > plain[3], "the 'nothing' column is not lowered: {w:?}");
        assert!((w[6..].iter().sum::<f32>() - 1.0).abs() < 1e-6 && w[7] == 0.0, "{w:?}");
        let spread = Tensor::from_slice(&[0.0f32, 0.5, 0.5].repeat(3)).view([1, 3, 3]);
        let w: Vec<f32> = Vec::try_from(excluding(&spread).view([-1])).unwrap();
        assert!(w[4] > 0.2, "an object the held slot attends less than half stays: {w:?}");
    }

    /// The head's relative input (slot features, then history) with two history steps and one
    /// release class, the tool at `tool` and one slot on an object at `object` (the other all on
    /// "nothing"), both in the table plane; the tool's two steps 0.1 apart in x.
    fn relative_input(tool: [f32; 2], object: [f32; 2], distances: bool) -> Vec<f32> {
        let history = 2;
        let mut p: Vec<f32> = (0..2 * PROPRIO).map(|k| 0.1 * k as f32).collect();
        for h in 0..2usize {
            p[h * PROPRIO as usize] = tool[0] - 0.1 * (1 - h) as f32;
            p[h * PROPRIO as usize + 1] = tool[1];
        }
        p.push(1.0);
        let proprio = Tensor::from_slice(&p).view([1, -1]);
        let mut f = vec![object[0], object[1], 0.05, 0.4, 0.4, 0.5];
        f.extend([0.0; OBJECT_GEOMETRY]);
        let attended = Attended {
            features: Tensor::from_slice(&f).view([1, -1]),
            weights: Tensor::from_slice(&[0.0f32, 1.0, 1.0, 0.0]).view([1, 2, 2]),
            anchors: Tensor::zeros([1, 2, 3], (Kind::Float, Device::Cpu)),
            sides: Tensor::zeros([1, 2, 2], (Kind::Float, Device::Cpu)),
        };
        let now = tool_xy(&proprio, history);
        let features = relative_features(&attended, &now, 2, distances);
        let all = Tensor::cat(&[features, relative_history(&proprio, history, distances)], 1);
        Vec::<f32>::try_from(all.view([-1])).unwrap()
    }

    fn close(a: &[f32], b: &[f32]) -> bool {
        a.len() == b.len() && a.iter().zip(b).all(|(a, b)| (a - b).abs() < 1e-5)
    }

    #[test]
    fn the_relative_head_input_is_the_same_wherever_the_scene_is_on_the_table() {
        let here = relative_input([1.0, 1.1], [0.3, -0.2], false);
        let there = relative_input([1.7, -0.2], [1.0, -1.5], false);
        assert_eq!(here.len(), 2 * OBJECT_GEOMETRY + 2 * PROPRIO as usize + 1);
        assert!(close(&here, &there), "{here:?} / {there:?}");
        assert!((here[0] - (0.3 - 1.0)).abs() < 1e-6, "the object's x less the tool's: {here:?}");
        assert!(here[OBJECT_GEOMETRY..2 * OBJECT_GEOMETRY].iter().all(|v| *v == 0.0), "'nothing' reads zero");
        let tool = &here[2 * OBJECT_GEOMETRY..];
        assert!(tool[PROPRIO as usize] == 0.0 && tool[PROPRIO as usize + 1] == 0.0, "the present step at zero");
        assert!((tool[2] - 0.2).abs() < 1e-6 && tool[2 * PROPRIO as usize] == 1.0, "heights, releases kept");
        let moved = relative_input([1.1, 1.1], [0.3, -0.2], false);
        assert!(!close(&here, &moved), "the tool moved alone: the offsets change");
    }

    #[test]
    fn the_distance_input_is_the_same_whichever_side_of_the_tool_the_object_is() {
        // The object 0.5 from the tool towards -x, then towards +y: the same lengths.
        let behind = relative_input([1.0, 1.0], [0.5, 1.0], true);
        let beside = relative_input([1.0, 1.0], [1.0, 1.5], true);
        assert!(close(&behind, &beside), "{behind:?} / {beside:?}");
        assert!((behind[0] - 0.5).abs() < 1e-4 && behind[1] == 0.0, "the length, then a zero: {behind:?}");
        assert!(behind[OBJECT_GEOMETRY] < 1e-3, "'nothing' reads (almost) zero: {behind:?}");
        let tool = &behind[2 * OBJECT_GEOMETRY..];
        assert!((tool[0] - 0.1).abs() < 1e-4, "the past step 0.1 away: {tool:?}");
        let nearer = relative_input([1.0, 1.0], [0.8, 1.0], true);
        assert!(!close(&behind, &nearer), "a nearer object reads nearer");
        assert!(!close(&behind, &relative_input([1.0, 1.0], [0.5, 1.0], false)), "offsets are not lengths");
    }

    #[test]
    fn without_sizes_a_slot_reads_its_place_and_not_its_size() {
        let attended = |size: f32| Attended {
            features: Tensor::from_slice(&[0.3f32, -0.2, 0.05, size, 0.4, 0.5, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
                .view([1, -1]),
            weights: Tensor::from_slice(&[0.0f32, 1.0, 1.0, 0.0]).view([1, 2, 2]),
            anchors: Tensor::zeros([1, 2, 3], (Kind::Float, Device::Cpu)),
            sides: Tensor::zeros([1, 2, 2], (Kind::Float, Device::Cpu)),
        };
        let read = |a: Attended| Vec::<f32>::try_from(without_sizes(a, 2).features.view([-1])).unwrap();
        let (block, bowl) = (read(attended(0.4)), read(attended(1.5)));
        assert!(close(&block, &bowl), "a bowl-sized box reads as a block-sized one: {block:?} / {bowl:?}");
        assert_eq!(&block[..3], &[0.3, -0.2, 0.05], "the centre is kept");
        assert!(block[3..OBJECT_GEOMETRY].iter().all(|v| *v == 0.0), "the sizes read zero: {block:?}");
        let raw = |size: f32| Vec::<f32>::try_from(attended(size).features.view([-1])).unwrap();
        assert!(!close(&raw(0.4), &raw(1.5)), "without the setting the size is read");
    }

    #[test]
    fn a_slot_offers_its_box_sides_as_anchors_with_scene_faces() {
        let config = PolicyConfig { scene_slots: 2, scene_anchor: true, scene_faces: true, ..PolicyConfig::default() };
        let vs = nn::VarStore::new(Device::Cpu);
        let attention = SceneAttention::new(vs.root() / "scene", &config);
        let scene = SceneBatch {
            names: vec!["red block".into()],
            objects: 1,
            index: vec![0],
            geometry: vec![0.0; OBJECT_GEOMETRY],
            present: vec![1.0],
            anchor: vec![0.3, -0.2, 0.1],
            half_size: vec![0.05, 0.08],
            half_size_tool: vec![0.5, 0.8],
            ..SceneBatch::default()
        };
        let task = Tensor::randn([1, config.text_dim], (Kind::Float, Device::Cpu));
        let names = Tensor::randn([1, config.text_dim], (Kind::Float, Device::Cpu));
        let a = attention.forward(None, &task, Some(&names), &scene);
        assert_eq!(a.anchors.size(), [1, 2 * FACE_ANCHORS, 3]);
        let anchors: Vec<f32> = Vec::try_from(a.anchors.view([-1])).unwrap();
        for k in 0..2 {
            let w = f32::try_from(a.weights.get(0).get(k as i64).get(1)).unwrap();
            let at = |i: usize, j: usize| anchors[(k * FACE_ANCHORS as usize + i) * 3 + j];
            let centre: Vec<f32> = (0..3).map(|j| at(0, j)).collect();
            assert!((centre[0] - w * 0.3).abs() < 1e-6, "slot {k}: the attended centre {centre:?}, weight {w}");
            let sides = [[0.05, 0.0], [-0.05, 0.0], [0.0, 0.08], [0.0, -0.08]];
            for (i, [dx, dy]) in sides.iter().enumerate() {
                let got = [at(i + 1, 0) - centre[0], at(i + 1, 1) - centre[1], at(i + 1, 2) - centre[2]];
                assert!(
                    (got[0] - w * dx).abs() < 1e-6 && (got[1] - w * dy).abs() < 1e-6 && got[2].abs() < 1e-6,
                    "slot {k}, side {i}: {got:?}, weight {w}"
                );
            }
        }
    }

    #[test]
    fn the_distance_past_a_side_reads_the_same_for_any_box_size() {
        // Slot 0 on a box centred at (0.5, 0.2) of half sizes (`hx`, 0.1), slot 1 on nothing;
        // the tool at (`x`, 0.2).
        let read = |hx: f32, x: f32| {
            let mut f = vec![0.5f32, 0.2, 0.05, 0.0, 0.0, 0.0];
            f.extend([0.0; OBJECT_GEOMETRY]);
            let attended = Attended {
                features: Tensor::from_slice(&f).view([1, -1]),
                weights: Tensor::from_slice(&[0.0f32, 1.0, 1.0, 0.0]).view([1, 2, 2]),
                anchors: Tensor::zeros([1, 2, 3], (Kind::Float, Device::Cpu)),
                sides: Tensor::from_slice(&[hx, 0.1, 0.0, 0.0]).view([1, 2, 2]),
            };
            let now = Tensor::from_slice(&[x, 0.2]).view([1, 2]);
            Vec::<f32>::try_from(side_distances(&attended, &now, 2).view([-1])).unwrap()
        };
        let (small, large) = (read(0.1, 0.9), read(0.3, 0.9));
        assert!((small[0] - 0.3).abs() < 1e-3 && (large[0] - 0.1).abs() < 1e-3, "+x side: {small:?} / {large:?}");
        assert!((small[1] - 0.5).abs() < 1e-3 && (large[1] - 0.7).abs() < 1e-3, "-x side: {small:?} / {large:?}");
        let y_side = (0.4f32 * 0.4 + 0.1 * 0.1).sqrt();
        assert!((small[2] - y_side).abs() < 1e-3 && (small[3] - y_side).abs() < 1e-3, "±y sides: {small:?}");
        assert!(small[4..].iter().all(|v| *v == 0.0), "a slot on nothing reads zeros: {small:?}");
        let (past_small, past_large) = (read(0.1, 0.65), read(0.3, 0.85));
        assert!((past_small[0] - past_large[0]).abs() < 1e-4, "5 cm past the +x side of a small and a large box");
        assert!((past_small[1] - past_large[1]).abs() > 0.1, "but not past the far side");
    }

    #[test]
    fn slots_a_demonstration_gives_no_object_learn_to_attend_nothing() {
        let config = PolicyConfig { scene_slots: 4, ..PolicyConfig::default() };
        let vs = nn::VarStore::new(Device::Cpu);
        let net = PolicyNet::new(&vs.root(), config, vec!["push".into(), "block".into(), "bin".into()]);
        // Two objects; sample 0 grasps the first and lets go over the second and has no second
        // grasp, sample 1 handles nothing.
        let scene = SceneBatch {
            names: vec!["block".into(), "bin".into()],
            objects: 2,
            index: vec![0, 1, 0, 1],
            geometry: vec![0.1; 4 * OBJECT_GEOMETRY],
            present: vec![1.0; 4],
            anchor: vec![0.0; 12],
            half_size: vec![0.0; 8],
            handled: vec![1, 2, -1, -1, -1, -1, -1, -1],
            ..SceneBatch::default()
        };
        let tasks = ["push block", "push block"];
        let value = |nothing: bool| f64::try_from(net.grounding_loss(&tasks, &scene, 4, nothing).unwrap()).unwrap();
        let one = SceneBatch {
            index: vec![0, 1],
            geometry: vec![0.1; 2 * OBJECT_GEOMETRY],
            present: vec![1.0; 2],
            anchor: vec![0.0; 6],
            half_size: vec![0.0; 4],
            handled: vec![1, 2, -1, -1],
            ..scene.clone()
        };
        let w = net.scene_attention(tasks[0], &one).unwrap();
        let nll = |slot: usize, column: usize| -(w[slot][column] + 1e-8).ln();
        let taught = (nll(0, 1) + nll(1, 2)) / 2.0;
        assert!((value(false) - taught).abs() < 1e-4, "{} against {taught}", value(false));
        let with_nothing = (nll(0, 1) + nll(1, 2) + nll(2, 0) + nll(3, 0)) / 4.0;
        assert!((value(true) - with_nothing).abs() < 1e-4, "{} against {with_nothing}", value(true));
        let none = SceneBatch { handled: vec![-1; 8], ..scene.clone() };
        assert!(net.grounding_loss(&tasks, &none, 4, true).is_none(), "a sample that handles nothing teaches nothing");
    }
}
