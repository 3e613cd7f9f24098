//! `bbsea train`: distil demonstrations into a policy checkpoint.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::Args;

use anyhow::Context;

use crate::brain::{Backend, Brain, BrainConfig};
use crate::collect::Judge;
use crate::eval::{VALIDATION_SEED_BASE, policy_success};
use crate::policy::text::{TextEncoderKind, WordOrder};
use crate::policy::{
    ActionFrame, ActionScaling, BEST_DIR, DataSelection, Dataset, DeviceChoice, EpochScorer, Policy, PolicyConfig,
    RegressionLoss, TrainConfig, open_loop, train,
};
use crate::tasks::Suite;

/// Arguments of `bbsea train`.
#[derive(Debug, Args)]
pub struct TrainArgs {
    /// A directory of episodes (searched recursively for `*.mcap`); repeat it to train on
    /// several collections at once.
    #[arg(long, required = true)]
    pub data: Vec<PathBuf>,
    /// The checkpoint directory (a run restarted on it resumes).
    #[arg(long, default_value = "policy")]
    pub out: PathBuf,
    /// Passes over the training samples.
    #[arg(long, default_value_t = TrainConfig::default().epochs)]
    pub epochs: usize,
    /// Samples per step.
    #[arg(long, default_value_t = TrainConfig::default().batch)]
    pub batch: usize,
    /// Peak learning rate (cosine schedule).
    #[arg(long, default_value_t = TrainConfig::default().lr)]
    pub lr: f64,
    /// Fine-tune from this checkpoint.
    #[arg(long)]
    pub init: Option<PathBuf>,
    /// Train on the first N tasks only (in their suite's order).
    #[arg(long)]
    pub tasks_limit: Option<usize>,
    /// Use at most N episodes per task.
    #[arg(long)]
    pub demos_per_task: Option<usize>,
    /// Keep the compressed frames on the heap instead of in an unlinked temporary file in
    /// `--out` (read through the page cache, which the kernel can take back: the file is what
    /// keeps a large collection's training memory flat).
    #[arg(long)]
    pub frames_in_memory: bool,
    /// Fraction of each task's episodes held out for the validation loss.
    #[arg(long, default_value_t = TrainConfig::default().val_fraction)]
    pub val_fraction: f64,
    /// Steps per epoch (default: the training samples over the batch).
    #[arg(long)]
    pub steps_per_epoch: Option<usize>,
    /// Tool poses the policy sees, this step's and the ones before it (1: no velocity to copy).
    #[arg(long, default_value_t = PolicyConfig::default().history)]
    pub history: i64,
    /// How the regressed action values are scaled: `standard` (zero mean, unit spread) or
    /// `range` (the training range to [−1, 1]).
    #[arg(long, value_enum, default_value_t = PolicyConfig::default().action_scaling)]
    pub action_scaling: ActionScaling,
    /// Where predicted positions are measured from: `absolute` (the world frame) or `relative`
    /// (offsets from the tool's position when the chunk is predicted).
    #[arg(long, value_enum, default_value_t = PolicyConfig::default().action_frame)]
    pub action_frame: ActionFrame,
    /// Weight of an auxiliary loss on the action at the demonstration's next gripper change (the
    /// grasp's or the release's pose), predicted beside the chunk (0: none).
    #[arg(long, default_value_t = PolicyConfig::default().keyframe_weight)]
    pub keyframe_weight: f64,
    /// Weight of the locator's loss: a second head that sees only the images and the task (not
    /// the tool's pose) predicts the demonstration's next gripper-change action, so the encoders
    /// must locate the object (0: no locator).
    #[arg(long, default_value_t = PolicyConfig::default().locate_weight)]
    pub locate_weight: f64,
    /// The head also reads the locator's prediction (needs --locate-weight above 0).
    #[arg(long)]
    pub locate_feed: bool,
    /// Initial gain of a learned per-keypoint scale on the spatial softmax's logits, e.g. 10
    /// (0: none; the softmax then starts spread over nearly the whole map).
    #[arg(long, default_value_t = PolicyConfig::default().keypoint_gain)]
    pub keypoint_gain: f64,
    /// Append x and y coordinate channels to every camera's input (CoordConv).
    #[arg(long)]
    pub coord_channels: bool,
    /// Every camera also gives the spatial mean of each of its keypoint maps.
    #[arg(long)]
    pub pooled_features: bool,
    /// Features of a learned linear readout of every camera's flattened last map (0: none).
    #[arg(long, default_value_t = PolicyConfig::default().flat_readout)]
    pub flat_readout: i64,
    /// Object slots of the scene attention (0: none): each slot, queried by the task, attends
    /// over the objects of the scene graph sensed at the episode's start and gives the head the
    /// chosen object's box (centre and size), e.g. 4.
    #[arg(long, default_value_t = PolicyConfig::default().scene_slots)]
    pub scene_slots: i64,
    /// Anchor predicted positions on the scene slots' objects: each position is a learned
    /// mixture of the attended centres (or none) plus an offset (needs --scene-slots).
    #[arg(long)]
    pub scene_anchor: bool,
    /// The scene slots also read how the task's words name each object (the share of its name,
    /// the mention's order), so they can pick the objects of task wordings never trained on
    /// (needs --scene-slots).
    #[arg(long)]
    pub scene_mentions: bool,
    /// With --scene-mentions, a partial name that is an object's own mention counts as its
    /// whole name: `the block` for a scene's one block reads as `the red block` would.
    #[arg(long)]
    pub partial_names: bool,
    /// The head also reads how many times the gripper has let go so far in the episode (0, 1,
    /// 2, 3 or more), so a gather knows whether its second object is still to fetch.
    #[arg(long)]
    pub release_count: bool,
    /// The grounded scene slots exclude each other's objects by their roles: a release slot
    /// leaves out what its grasp slot holds, the second grasp the first's (a gather's second
    /// grasp: the other named object; needs --scene-slots above 1).
    #[arg(long)]
    pub scene_exclusion: bool,
    /// Positions may also anchor on the four sides of a slot's box in the table plane, not
    /// only its centre (a push starts a fixed gap behind the side it pushes; needs
    /// --scene-anchor).
    #[arg(long)]
    pub scene_faces: bool,
    /// The head reads the slots' objects and the tool's past positions relative to the tool's
    /// present one in the table plane, not where on the table they are, so a motion learned in
    /// one scene's layout is the same in another's (needs --scene-slots).
    #[arg(long)]
    pub scene_relative: bool,
    /// With --scene-relative, the head reads how far the slots' objects and the tool's past
    /// positions are from the tool in the table plane, not in which direction.
    #[arg(long)]
    pub scene_distances: bool,
    /// The head reads the slots' objects without their sizes, so a skill learned on one kind
    /// of object reads the same beside another (needs --scene-slots).
    #[arg(long)]
    pub scene_without_sizes: bool,
    /// The head also reads how far the tool is from each side of each slot's box (a push ends
    /// a fixed way past the side it started behind, whatever the size; needs --scene-faces and
    /// --scene-distances).
    #[arg(long)]
    pub scene_face_distances: bool,
    /// Make the task vector from the task without the words naming the sensed objects, so
    /// which objects comes only through the scene slots (needs --scene-slots).
    #[arg(long)]
    pub task_without_names: bool,
    /// With --task-without-names, put this one word where each name was (`move the object
    /// into the object`) instead of leaving the names out: a sentence for the sentence encoder.
    #[arg(long, value_name = "WORD")]
    pub task_name_placeholder: Option<String>,
    /// Make the task vector without the articles (the, a, an): a mean of word embeddings
    /// otherwise weighs a wording's words by how many articles it has.
    #[arg(long)]
    pub task_without_articles: bool,
    /// Keypoints in the whole frame's coordinates: the random crop's offset is added back, so
    /// the shift augmentation does not move where a fixed camera sees an object.
    #[arg(long)]
    pub frame_keypoints: bool,
    /// Channels of each camera encoder's first two convolutions, e.g. `32,64` (twice the
    /// default's width, about twice its work).
    #[arg(long, value_delimiter = ',', default_values_t = PolicyConfig::default().encoder_channels)]
    pub encoder_channels: Vec<i64>,
    /// Spatial-softmax keypoints per camera (the encoder's last convolution's channels).
    #[arg(long, default_value_t = PolicyConfig::default().keypoints)]
    pub keypoints: i64,
    /// Width of the head's two hidden layers.
    #[arg(long, default_value_t = PolicyConfig::default().hidden)]
    pub hidden: i64,
    /// The loss on the regressed action values: `mse` or `l1`.
    #[arg(long = "loss", value_enum, default_value_t = PolicyConfig::default().regression_loss)]
    pub regression_loss: RegressionLoss,
    /// Also feed the policy the wrist camera (the demonstrations must have been collected with
    /// `--wrist`).
    #[arg(long)]
    pub wrist: bool,
    /// The cameras the policy sees instead of the default front and top (and `--wrist`), e.g.
    /// `--cameras wrist`: only the wrist's view, which moves with the tool, so where the task's
    /// objects are comes from the scene slots and how the tool meets them from the wrist;
    /// `--cameras none`: no image at all (needs `--scene-slots`).
    #[arg(long, value_enum, value_delimiter = ',', conflicts_with = "wrist")]
    pub cameras: Option<Vec<PolicyCamera>>,
    /// Future actions predicted per step (the chunk).
    #[arg(long, default_value_t = PolicyConfig::default().chunk)]
    pub chunk: i64,
    /// Actions of each predicted chunk executed before predicting again at run time.
    #[arg(long, default_value_t = PolicyConfig::default().execute)]
    pub execute: i64,
    /// Side of the square crop the encoders see, pixels, of the recorded frames: random at
    /// training (the shift augmentation: `image-size − crop` pixels of play), central at run time.
    #[arg(long, default_value_t = PolicyConfig::default().crop)]
    pub crop: i64,
    /// Probability that a training sample's proprioception is replaced by the mean pose, so the
    /// network must find the objects in the images (0: never).
    #[arg(long, default_value_t = TrainConfig::default().proprio_dropout)]
    pub proprio_dropout: f64,
    /// Standard deviation of a Gaussian offset added to each training sample's tool position
    /// (the same over its history), metres, so the network must find the object in the images
    /// rather than continue the demonstration's path (0: none).
    #[arg(long = "proprio-noise", default_value_t = TrainConfig::default().proprio_noise_m)]
    pub proprio_noise_m: f64,
    /// Half-width of a uniform shift in the table plane (metres) applied per training sample to
    /// the tool's history, the sensed objects and the target positions, not the images, so only
    /// predictions anchored on the sensed objects stay right (0: none; needs --scene-slots).
    #[arg(long = "scene-shift", default_value_t = TrainConfig::default().scene_shift_m)]
    pub scene_shift_m: f64,
    /// Weight of the grounding loss: the scene attention's first slot learns to attend to the
    /// object each demonstration grasps, its second to the one it lets go over (0: none; needs
    /// --scene-slots).
    #[arg(long = "scene-ground", default_value_t = TrainConfig::default().scene_ground_weight)]
    pub scene_ground_weight: f64,
    /// Slots the grounding loss teaches: 2 (the first grasp and where it lets go) up to 4
    /// (also the second grasp and its release, for tasks that move two objects).
    #[arg(long, default_value_t = TrainConfig::default().scene_ground_slots)]
    pub scene_ground_slots: usize,
    /// The grounding loss also teaches each of those slots that a demonstration gives no object
    /// (a push's release, a one-object task's second grasp) to attend "nothing" (needs
    /// --scene-ground above 0).
    #[arg(long)]
    pub scene_ground_nothing: bool,
    /// Probability that a training sample's scene slots read only how the task's words name
    /// each object (the mentions), not the objects' names, so a skill cannot ground on the
    /// names it was trained with (needs --scene-mentions).
    #[arg(long, default_value_t = TrainConfig::default().scene_key_dropout)]
    pub scene_key_dropout: f64,
    /// Side of the recorded frames, pixels (`collect --image-size`).
    #[arg(long, default_value_t = PolicyConfig::default().image_size)]
    pub image_size: i64,
    /// Fraction of training samples drawn from the 16 steps before a gripper close (the
    /// observations whose chunk holds the grasp) instead of uniformly.
    #[arg(long, default_value_t = TrainConfig::default().grasp_focus)]
    pub grasp_focus: f64,
    /// Stride of each camera encoder's second convolution: 2 (a 10×10 keypoint map) or 1 (22×22,
    /// finer, about 3× the encoder's work).
    #[arg(long, default_value_t = PolicyConfig::default().conv2_stride, value_parser = clap::value_parser!(i64).range(1..=2))]
    pub conv2_stride: i64,
    /// How the task's word embeddings are combined: `bag` (their mean) or `gru` (read in order,
    /// so "the red block onto the blue block" differs from its swap).
    #[arg(long, value_enum, default_value_t = PolicyConfig::default().word_order)]
    pub words: WordOrder,
    /// The task encoder: `words` (learned word embeddings, see `--words`) or `minilm` (the
    /// frozen pretrained all-MiniLM-L6-v2 sentence encoder, installed by scripts/text-model.sh).
    #[arg(long, value_enum, default_value_t = PolicyConfig::default().text_encoder)]
    pub text_encoder: TextEncoderKind,
    /// The sentence encoder's directory (`config.json`, `tokenizer.json`, `model.safetensors`).
    #[arg(long, env = "BBSEA_TEXT_MODEL", value_name = "DIR")]
    pub text_model: Option<PathBuf>,
    /// Condition the camera encoders on the task vector (FiLM), not only the head.
    #[arg(long)]
    pub film: bool,
    /// Keep an exponential moving average of the weights (decay per step, e.g. 0.999) and
    /// save it as the checkpoint.
    #[arg(long)]
    pub ema: Option<f64>,
    /// Where the network trains: `cpu`, `cuda` or `auto`.
    #[arg(long, value_enum, default_value_t)]
    pub device: DeviceChoice,
    /// Choose the checkpoint by rollouts: after each of the last `--select-last` epochs, run the
    /// policy on this suite's tasks (each needs a `success` predicate) on validation seeds and
    /// keep the best epoch's checkpoint in `OUT/best/`.
    #[arg(long, value_name = "SUITE")]
    pub select: Option<PathBuf>,
    /// Epochs scored, the last ones.
    #[arg(long, default_value_t = TrainConfig::default().select_last)]
    pub select_last: usize,
    /// Rollouts per task and scored epoch.
    #[arg(long, default_value_t = 5)]
    pub select_episodes: usize,
    /// Rollout `k` resets with seed `select-seed-base + k` (keep it apart from collection's 0.. and
    /// evaluation's 1,000,000..).
    #[arg(long, default_value_t = VALIDATION_SEED_BASE)]
    pub select_seed_base: u64,
    /// Seed of the weights and of the sampling.
    #[arg(long, default_value_t = TrainConfig::default().seed)]
    pub seed: u64,
}

/// Runs `bbsea train`.
pub fn run(a: &TrainArgs) -> anyhow::Result<ExitCode> {
    let cfg = TrainConfig {
        epochs: a.epochs,
        batch: a.batch,
        lr: a.lr,
        seed: a.seed,
        init: a.init.clone(),
        steps_per_epoch: a.steps_per_epoch,
        val_fraction: a.val_fraction,
        device: a.device.device()?,
        ema: a.ema,
        select_last: a.select_last,
        grasp_focus: a.grasp_focus,
        proprio_dropout: a.proprio_dropout,
        proprio_noise_m: a.proprio_noise_m,
        scene_shift_m: a.scene_shift_m,
        scene_ground_weight: a.scene_ground_weight,
        scene_ground_slots: a.scene_ground_slots,
        scene_ground_nothing: a.scene_ground_nothing,
        scene_key_dropout: a.scene_key_dropout,
        text_model: a.text_model.clone(),
        ..TrainConfig::default()
    };
    cfg.validate()?;
    anyhow::ensure!((1..=8).contains(&a.history), "--history must be in 1..=8");
    let base = PolicyConfig { image_size: a.image_size, ..PolicyConfig::default() };
    anyhow::ensure!((16..=512).contains(&a.image_size), "--image-size must be in 16..=512");
    anyhow::ensure!((1..=64).contains(&a.chunk), "--chunk must be in 1..=64");
    anyhow::ensure!(
        a.encoder_channels.len() == 2 && a.encoder_channels.iter().all(|c| (1..=256).contains(c)),
        "--encoder-channels must be two widths in 1..=256, e.g. 32,64"
    );
    anyhow::ensure!((1..=256).contains(&a.keypoints), "--keypoints must be in 1..=256");
    anyhow::ensure!((8..=4096).contains(&a.hidden), "--hidden must be in 8..=4096");
    anyhow::ensure!((0..=1024).contains(&a.flat_readout), "--flat-readout must be in 0..=1024");
    anyhow::ensure!((0..=16).contains(&a.scene_slots), "--scene-slots must be in 0..=16");
    anyhow::ensure!(!a.scene_anchor || a.scene_slots > 0, "--scene-anchor needs --scene-slots above 0");
    anyhow::ensure!(!a.scene_mentions || a.scene_slots > 0, "--scene-mentions needs --scene-slots above 0");
    anyhow::ensure!(!a.partial_names || a.scene_mentions, "--partial-names needs --scene-mentions");
    anyhow::ensure!(!a.scene_exclusion || a.scene_slots > 1, "--scene-exclusion needs --scene-slots above 1");
    anyhow::ensure!(!a.scene_faces || a.scene_anchor, "--scene-faces needs --scene-anchor");
    anyhow::ensure!(!a.scene_relative || a.scene_slots > 0, "--scene-relative needs --scene-slots");
    anyhow::ensure!(!a.scene_distances || a.scene_relative, "--scene-distances needs --scene-relative");
    anyhow::ensure!(!a.scene_without_sizes || a.scene_slots > 0, "--scene-without-sizes needs --scene-slots");
    anyhow::ensure!(
        !a.scene_face_distances || (a.scene_faces && a.scene_distances),
        "--scene-face-distances needs --scene-faces and --scene-distances"
    );
    anyhow::ensure!(a.scene_key_dropout == 0.0 || a.scene_mentions, "--scene-key-dropout needs --scene-mentions");
    anyhow::ensure!(!a.task_without_names || a.scene_slots > 0, "--task-without-names needs --scene-slots above 0");
    anyhow::ensure!(
        a.task_name_placeholder.is_none() || a.task_without_names,
        "--task-name-placeholder needs --task-without-names"
    );
    if let Some(word) = &a.task_name_placeholder {
        anyhow::ensure!(
            !word.is_empty() && word.chars().all(|c| c.is_lowercase()),
            "--task-name-placeholder must be one lower-case word, not '{word}'"
        );
    }
    if let Some(cams) = a.cameras.as_deref().filter(|c| c.contains(&PolicyCamera::None)) {
        anyhow::ensure!(cams.len() == 1, "--cameras none takes no other camera");
        anyhow::ensure!(a.scene_slots > 0, "--cameras none needs --scene-slots above 0 (the policy would be blind)");
    }
    anyhow::ensure!(
        !a.scene_anchor || a.action_frame == ActionFrame::Absolute,
        "--scene-anchor needs --action-frame absolute (an anchor is a position on the table)"
    );
    anyhow::ensure!(a.keyframe_weight.is_finite() && a.keyframe_weight >= 0.0, "--keyframe-weight must be 0 or more");
    anyhow::ensure!(
        a.keyframe_weight == 0.0 || a.action_frame == ActionFrame::Absolute,
        "--keyframe-weight needs --action-frame absolute (the keyframe is a position on the table)"
    );
    anyhow::ensure!(a.locate_weight.is_finite() && a.locate_weight >= 0.0, "--locate-weight must be 0 or more");
    anyhow::ensure!(
        a.locate_weight == 0.0 || a.action_frame == ActionFrame::Absolute,
        "--locate-weight needs --action-frame absolute (the keyframe is a position on the table)"
    );
    anyhow::ensure!(
        a.keypoint_gain.is_finite() && (0.0..=1000.0).contains(&a.keypoint_gain),
        "--keypoint-gain must be in [0, 1000]"
    );
    anyhow::ensure!(!a.locate_feed || a.locate_weight > 0.0, "--locate-feed needs --locate-weight above 0");
    anyhow::ensure!((1..=a.chunk).contains(&a.execute), "--execute must be in 1..=--chunk ({})", a.chunk);
    anyhow::ensure!(
        (16..=base.image_size).contains(&a.crop),
        "--crop must be in 16..={} (the recorded image side)",
        base.image_size
    );
    let config = PolicyConfig {
        history: a.history,
        crop: a.crop,
        film: a.film,
        conv2_stride: a.conv2_stride,
        word_order: a.words,
        text_encoder: a.text_encoder,
        action_scaling: a.action_scaling,
        action_frame: a.action_frame,
        keyframe_weight: a.keyframe_weight,
        locate_weight: a.locate_weight,
        locate_feed: a.locate_feed,
        keypoint_gain: a.keypoint_gain,
        coord_channels: a.coord_channels,
        pooled_features: a.pooled_features,
        flat_readout: a.flat_readout,
        scene_slots: a.scene_slots,
        scene_anchor: a.scene_anchor,
        scene_mentions: a.scene_mentions,
        partial_names: a.partial_names,
        release_count: a.release_count,
        scene_exclusion: a.scene_exclusion,
        scene_faces: a.scene_faces,
        scene_relative: a.scene_relative,
        scene_distances: a.scene_distances,
        scene_without_sizes: a.scene_without_sizes,
        scene_face_distances: a.scene_face_distances,
        task_without_names: a.task_without_names,
        task_name_placeholder: a.task_name_placeholder.clone(),
        task_without_articles: a.task_without_articles,
        frame_keypoints: a.frame_keypoints,
        encoder_channels: [a.encoder_channels[0], a.encoder_channels[1]],
        keypoints: a.keypoints,
        hidden: a.hidden,
        regression_loss: a.regression_loss,
        chunk: a.chunk,
        execute: a.execute,
        cameras: match &a.cameras {
            Some(only) => only.iter().filter_map(|c| c.name()).map(str::to_string).fold(Vec::new(), |mut v, c| {
                if !v.contains(&c) {
                    v.push(c);
                }
                v
            }),
            None => base.cameras.iter().cloned().chain(a.wrist.then(|| "wrist".to_string())).collect(),
        },
        ..base
    };
    let sel = DataSelection {
        tasks_limit: a.tasks_limit,
        demos_per_task: a.demos_per_task,
        only_tasks: None,
        frames_dir: (!a.frames_in_memory).then(|| a.out.clone()),
    };
    let t0 = std::time::Instant::now();
    let dirs: Vec<&Path> = a.data.iter().map(PathBuf::as_path).collect();
    let data = Dataset::load_all(&dirs, &config, &sel, cfg.val_fraction)?;
    outln!(
        "{} episodes of {} tasks ({} training samples, {} validation episodes; frames {:.0} MB compressed, {}) read in {:.1} s",
        data.demos.len(),
        data.tasks.len(),
        data.train_samples(),
        data.val.len(),
        data.frame_bytes() as f64 / 1e6,
        if a.frames_in_memory { "in memory" } else { "in a temporary file in --out" },
        t0.elapsed().as_secs_f64()
    );
    let suite = a.select.as_ref().map(|p| Suite::from_file(p)).transpose()?;
    if let (Some(suite), Some(path)) = (&suite, &a.select) {
        // Refused before training, not after the first scored epoch.
        anyhow::ensure!(a.select_episodes >= 1, "--select-episodes must be at least 1");
        if let Some((i, t)) = suite.tasks.iter().enumerate().find(|(_, t)| t.success.is_none()) {
            anyhow::bail!(
                "--select {}: field `tasks[{i}].success`: task '{}' has no success predicate to score rollouts by",
                path.display(),
                t.task
            );
        }
    }
    // The scored rollouts count ground truth only; the rule-based judge answers beside it.
    let brain = Brain::new(Backend::Scripted, BrainConfig::default());
    let rt = super::llm_args::runtime()?;
    let judge = Judge { brain: &brain, rt: rt.handle() };
    let mut score = |p: &Policy| -> Result<f64, Box<dyn std::error::Error + Send + Sync>> {
        let suite = suite.as_ref().ok_or("no suite")?;
        Ok(policy_success(p, suite, a.select_episodes, a.select_seed_base, judge)?)
    };
    let scorer: Option<&mut EpochScorer<'_>> = if suite.is_some() { Some(&mut score) } else { None };
    let bars = super::progress::StageBars::default();
    let policy = train(&data, config, &cfg, &a.out, &|p| bars.train(p), scorer)?;
    bars.finish();
    let s = &policy.state;
    for (i, l) in s.train_loss.iter().enumerate() {
        let val = s.val_loss.get(i).map(|v| format!("  val {v:.4}")).unwrap_or_default();
        outln!("epoch {:>3}: loss {l:.4}{val}", i + 1);
    }
    outln!("checkpoint: {} ({:.0} samples/s in the last epoch)", a.out.display(), s.samples_per_s);
    if let Some(best) = s.best_epoch {
        let scores: Vec<String> = s.selection.iter().map(|(e, v)| format!("epoch {e} {:.1} %", 100.0 * v)).collect();
        outln!(
            "chosen by rollouts on seeds {}..: epoch {best}, in {} ({})",
            a.select_seed_base,
            a.out.join(BEST_DIR).display(),
            scores.join(", ")
        );
    }
    if !data.val.is_empty() {
        let report = open_loop(&policy, &data)?;
        let md = report.to_markdown();
        std::fs::write(a.out.join("open_loop.md"), &md)
            .and_then(|_| std::fs::write(a.out.join("open_loop.json"), serde_json::to_string_pretty(&report)?))
            .with_context(|| format!("{}: writing the open-loop report", a.out.display()))?;
        out!("\n{md}");
    }
    Ok(ExitCode::SUCCESS)
}

/// A camera the policy can see.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum PolicyCamera {
    /// The fixed front camera.
    Front,
    /// The fixed top camera.
    Top,
    /// The camera on the gripper (the demonstrations must have been collected with `--wrist`).
    Wrist,
    /// No camera: the policy sees the scene slots' sensed objects and its own pose only.
    None,
}

impl PolicyCamera {
    /// Its name in the recordings and the policy's configuration (`None` for no camera).
    pub fn name(self) -> Option<&'static str> {
        match self {
            PolicyCamera::Front => Some("front"),
            PolicyCamera::Top => Some("top"),
            PolicyCamera::Wrist => Some("wrist"),
            PolicyCamera::None => None,
        }
    }
}
