//! The network: per camera a small conv encoder ending in spatial-softmax keypoints (its
//! channels optionally modulated by the task vector, FiLM), the task vector and the
//! proprioception history concatenated, an MLP head predicting a chunk of future 10-D actions
//! (position and rotation rows regressed, the gripper as a logit).

use tch::nn::{self, Module};
use tch::{Kind, Tensor};

use super::config::{ACTION, FACE_ANCHORS, OBJECT_GEOMETRY, PROPRIO, PolicyConfig};
use super::grounding::TokenGrounding;
use super::scene::{HANDLED, MENTION_FEATURES, SceneBatch, TaskMentions};
use super::text::{MINILM_DIM, SentenceText, TaskText, TextEncoder, TextEncoderKind, WordBag};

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
    film: Option<[Film; 2]>,
}

impl Encoder {
    fn new(p: nn::Path, config: &PolicyConfig, film_text_dim: Option<i64>) -> Encoder {
        let s2 = nn::ConvConfig { stride: 2, ..Default::default() };
        let [a, b] = config.encoder_channels;
        Encoder {
            c1: nn::conv2d(&p / "c1", 4, a, 5, s2),
            c2: nn::conv2d(&p / "c2", a, b, 3, nn::ConvConfig { stride: config.conv2_stride, ..Default::default() }),
            c3: nn::conv2d(&p / "c3", b, config.keypoints, 3, Default::default()),
            film: film_text_dim.map(|d| [Film::new(&p / "film1", d, a), Film::new(&p / "film2", d, b)]),
        }
    }

    /// The last convolution's maps [B, K, H, W] of [B, 4, S, S] images and the task vectors
    /// [B, text_dim].
    fn maps(&self, x: &Tensor, task: &Tensor) -> Tensor {
        let modulate = |k: usize, y: Tensor| match &self.film {
            Some(f) => f[k].apply(&y, task),
            None => y,
        };
        let f = modulate(0, x.apply(&self.c1)).relu();
        modulate(1, f.apply(&self.c2)).relu().apply(&self.c3)
    }

    /// Each keypoint's softmax over the map of [B, 4, S, S] images: [B, K, H·W] and the map's
    /// (H, W).
    fn attention(&self, x: &Tensor, task: &Tensor) -> (Tensor, (i64, i64)) {
        let f = self.maps(x, task);
        let (b, k, h, w) = f.size4().unwrap_or((1, 1, 1, 1));
        (f.view([b, k, h * w]).softmax(-1, Kind::Float), (h, w))
    }

    /// [B, 4, S, S] and the task vectors → [B, 2K] expected keypoint coordinates in [-1, 1] of
    /// the crop (the x's, then the y's).
    fn forward(&self, x: &Tensor, task: &Tensor) -> Tensor {
        let (p, (h, w)) = self.attention(x, task);
        let xs = Tensor::linspace(-1.0, 1.0, w, (Kind::Float, p.device())).repeat([h]);
        let ys = Tensor::linspace(-1.0, 1.0, h, (Kind::Float, p.device())).repeat_interleave_self_int(
            w,
            None::<i64>,
            None::<i64>,
        );
        let ex = (&p * xs.view([1, 1, h * w])).sum_dim_intlist([2i64].as_slice(), false, Kind::Float);
        let ey = (&p * ys.view([1, 1, h * w])).sum_dim_intlist([2i64].as_slice(), false, Kind::Float);
        Tensor::cat(&[ex, ey], 1)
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
    /// [`PolicyConfig::scene_exclusion`].
    exclusion: bool,
    /// [`PolicyConfig::scene_faces`].
    faces: bool,
    /// With [`TextEncoderKind::MinilmTokens`]: the objects are scored from the task's word
    /// pieces and the names' ([`TokenGrounding`]) instead of by the task vector's query.
    grounding: Option<TokenGrounding>,
}

impl SceneAttention {
    fn new(p: nn::Path, config: &PolicyConfig) -> SceneAttention {
        let (text_dim, slots) = (config.text_dim, config.scene_slots);
        let features = MENTION_FEATURES as i64;
        SceneAttention {
            mention: config
                .scene_mentions
                .then(|| nn::linear(&p / "mention", text_dim, slots * features, Default::default())),
            query: nn::linear(&p / "query", text_dim, slots * SCENE_KEY, Default::default()),
            key: nn::linear(&p / "key", text_dim, SCENE_KEY, Default::default()),
            nothing: p.var("nothing", &[1, 1, SCENE_KEY], nn::Init::Randn { mean: 0.0, stdev: 0.1 }),
            slots,
            exclusion: config.scene_exclusion,
            faces: config.scene_faces,
            grounding: (config.text_encoder == TextEncoderKind::MinilmTokens)
                .then(|| TokenGrounding::new(&p / "ground", slots, text_dim)),
        }
    }

    /// For the tasks `tasks` and their vectors `task` [B, text_dim], the encoded names
    /// [U, text_dim] of `scene` (with a grounding: their mean word pieces [U, 384], and the
    /// tasks' `pieces` and mask) and its slots: the attended geometry [B, slots·6], the weights
    /// [B, slots, 1 + objects] and the attended anchors [B, slots·anchors per slot, 3].
    fn forward(
        &self,
        read: Option<&[TaskMentions]>,
        task: &Tensor,
        names: Option<&Tensor>,
        pieces: Option<(&Tensor, &Tensor)>,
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
        let mut named = vec![Tensor::zeros([b, self.slots, 1], (Kind::Float, dev))];
        let n = scene.objects as i64;
        if let Some(names) = names.filter(|_| n > 0 && scene.len() as i64 == b) {
            if let (Some(mention), Some(read)) = (&self.mention, read.filter(|r| r.len() as i64 == b)) {
                let features = MENTION_FEATURES as i64;
                let weights = task.apply(mention).view([b, self.slots, features]);
                let of_objects =
                    Tensor::from_slice(&mention_features(read, scene)).to_device(dev).view([b, n, features]);
                named.push(weights.matmul(&of_objects.transpose(1, 2)));
            }
            let index = Tensor::from_slice(&scene.index).to_device(dev);
            if self.grounding.is_some() {
                keys.push(names.index_select(0, &index).view([b, n, MINILM_DIM]));
            } else {
                keys.push(names.apply(&self.key).index_select(0, &index).view([b, n, SCENE_KEY]));
            }
            geometry.push(Tensor::from_slice(&scene.geometry).to_device(dev).view([b, n, OBJECT_GEOMETRY as i64]));
            present.push(Tensor::from_slice(&scene.present).to_device(dev).view([b, n]));
            anchors.push(Tensor::from_slice(&scene.anchor).to_device(dev).view([b, n, 3]));
            if self.faces {
                halves.push(Tensor::from_slice(&scene.half_size).to_device(dev).view([b, n, 2]));
            }
        }
        let present = Tensor::cat(&present, 1).unsqueeze(1);
        let logits = match (&self.grounding, pieces) {
            (Some(g), Some((pieces, mask))) => {
                let objects = (keys.len() > 1).then(|| (&keys[1], &geometry[1]));
                g.scores(task, pieces, mask, objects)
            }
            _ => {
                let keys = Tensor::cat(&keys, 1);
                q.matmul(&keys.transpose(1, 2)) / (SCENE_KEY as f64).sqrt()
            }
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
        Attended { features: weights.matmul(&Tensor::cat(&geometry, 1)).view([b, -1]), anchors, weights }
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

/// The mention features ([`mentions`](super::scene::mentions)) of every sample's
/// objects for its task, [B·objects·F] (padding zeros).
fn mention_features(read: &[TaskMentions], scene: &SceneBatch) -> Vec<f32> {
    let n = scene.objects;
    let mut out = Vec::with_capacity(read.len() * n * MENTION_FEATURES);
    for (b, task) in read.iter().enumerate() {
        let mut present = task.features().into_iter();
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
            TextEncoderKind::MinilmTokens => {
                TaskText::Sentence(Box::new(SentenceText::tokens(root / "text", config.text_dim, config.word_order)))
            }
        };
        let seen = config.cameras.len() as i64 * config.camera_features() + config.scene_features() + config.text_dim;
        let scene = (config.scene_slots > 0).then(|| SceneAttention::new(root / "scene", &config));
        let input = seen + config.proprio_features();
        let h = config.hidden;
        let l1 = nn::linear(root / "l1", input, h, Default::default());
        let l2 = nn::linear(root / "l2", h, h, Default::default());
        let l3 = nn::linear(root / "l3", h, config.chunk * ACTION, Default::default());
        let anchor = (config.scene_anchor && config.scene_slots > 0).then(|| {
            let choices = config.scene_slots * config.anchors_per_slot() + 1;
            nn::linear(root / "anchor", h, config.chunk * choices, Default::default())
        });
        PolicyNet { config, encoders, text, l1, l2, l3, scene, anchor }
    }

    /// `images` [B, 4·cameras, crop, crop] in [0, 1], `proprio` [B, [`PolicyConfig::proprio_features`]]
    /// (the history normalised, then the release classes when configured):
    /// [B, chunk, 10] (9 regressed values, then the gripper's logit). `scene`: each sample's
    /// sensed objects, read by the scene attention when the configuration has one (`None`: no
    /// object).
    pub fn forward(&self, images: &Tensor, proprio: &Tensor, tasks: &[&str], scene: Option<&SceneBatch>) -> Tensor {
        let (task, attended) = self.read_tasks(tasks, scene);
        let attended = match attended {
            Some(a) if self.config.scene_without_sizes => Some(without_sizes(a, self.config.scene_slots)),
            a => a,
        };
        let relative = self.config.scene_relative && attended.is_some();
        let keypoints = self.keypoints_for(images, &task);
        let keypoints = match &attended {
            Some(a) if relative => {
                let now = tool_xy(proprio, self.config.history);
                let features = relative_features(a, &now, self.config.scene_slots, self.config.scene_distances);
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
        let y = Tensor::cat(&[keypoints, proprio, task], 1).apply(&self.l1).relu().apply(&self.l2).relu();
        let rows = self.l3.forward(&y).view([-1, self.config.chunk, ACTION]);
        match (&self.anchor, &attended) {
            (Some(anchor), Some(a)) => {
                let choices = self.config.scene_slots * self.config.anchors_per_slot();
                let b = rows.size()[0];
                let weights = y.apply(anchor).view([b, self.config.chunk, choices + 1]).softmax(-1, Kind::Float);
                let none = Tensor::zeros([b, 1, 3], (Kind::Float, rows.device()));
                let centres = weights.matmul(&Tensor::cat(&[&a.anchors, &none], 1));
                let zeros = Tensor::zeros([b, self.config.chunk, ACTION - 3], (Kind::Float, rows.device()));
                rows + Tensor::cat(&[centres, zeros], 2)
            }
            _ => rows,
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
        let task = match &bare {
            Some(texts) => self.text.encode(&texts.iter().map(String::as_str).collect::<Vec<_>>()),
            None => self.text.encode(tasks),
        };
        let attended = self.scene.as_ref().map(|attention| {
            let empty = SceneBatch::default();
            let scene = scene.unwrap_or(&empty);
            let names: Vec<&str> = scene.names.iter().map(String::as_str).collect();
            match &self.text {
                TaskText::Sentence(s) if s.is_tokens() => {
                    let encoded = (!names.is_empty()).then(|| s.mean_pieces(&names));
                    let texts: Vec<&str> = match &bare {
                        Some(b) => b.iter().map(String::as_str).collect(),
                        None => tasks.to_vec(),
                    };
                    let (pieces, mask) = s.pieces(&texts);
                    attention.forward(read.as_deref(), &task, encoded.as_ref(), Some((&pieces, &mask)), scene)
                }
                _ => {
                    let encoded = (!names.is_empty()).then(|| self.text.encode(&names));
                    attention.forward(read.as_deref(), &task, encoded.as_ref(), None, scene)
                }
            }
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
    pub fn keypoints(&self, images: &Tensor, tasks: &[&str]) -> Tensor {
        self.keypoints_for(images, &self.text.encode(tasks))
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

    fn keypoints_for(&self, images: &Tensor, task: &Tensor) -> Tensor {
        if self.encoders.is_empty() {
            return Tensor::zeros([task.size()[0], 0], (Kind::Float, task.device()));
        }
        let per_camera: Vec<Tensor> = self
            .encoders
            .iter()
            .enumerate()
            .map(|(i, e)| e.forward(&images.narrow(1, 4 * i as i64, 4), task))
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
            ..SceneBatch::default()
        };
        let task = Tensor::randn([1, config.text_dim], (Kind::Float, Device::Cpu));
        let names = Tensor::randn([1, config.text_dim], (Kind::Float, Device::Cpu));
        let a = attention.forward(None, &task, Some(&names), None, &scene);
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
