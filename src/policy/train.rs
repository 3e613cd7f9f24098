//! Training: AdamW on a cosine schedule over task-balanced, augmented batches; MSE on the
//! position and rotation chunk, BCE on the gripper; a validation loss per epoch; a checkpoint
//! per epoch, from which a killed run resumes.

use std::path::{Path, PathBuf};
use std::time::Instant;

use rand::{Rng, SeedableRng};
use tch::nn::OptimizerConfig;
use tch::{Tensor, nn};

use super::PolicyError;
use super::checkpoint::Policy;
use super::dataset::{Batch, Dataset, Norm, sample_batch};
use super::net::{ACTION, ActionFrame, PROPRIO, PolicyConfig, RegressionLoss};
use super::scene::OBJECT_GEOMETRY;

/// The settings of a training run.
#[derive(Clone, Debug)]
pub struct TrainConfig {
    /// Passes over the training samples.
    pub epochs: usize,
    /// Samples per step.
    pub batch: usize,
    /// Peak learning rate.
    pub lr: f64,
    /// AdamW weight decay.
    pub weight_decay: f64,
    /// Seed of the sampling and of the initial weights.
    pub seed: u64,
    /// Start from these weights (fine-tuning).
    pub init: Option<PathBuf>,
    /// Steps per epoch (default: training samples / batch).
    pub steps_per_epoch: Option<usize>,
    /// Fraction of each task's episodes held out for the validation loss.
    pub val_fraction: f64,
    /// Where the network trains.
    pub device: tch::Device,
    /// Keep an exponential moving average of the weights with this decay per step and save it
    /// as the checkpoint's weights (the raw ones go to `train_weights.safetensors` to resume).
    pub ema: Option<f64>,
    /// With a scorer, the last this many epochs' checkpoints are scored and the best is kept
    /// in `OUT/best/`.
    pub select_last: usize,
    /// Fraction of training samples drawn from the steps before a gripper close (0: uniform).
    pub grasp_focus: f64,
    /// Probability that a training sample's proprioception is replaced by the mean pose (its
    /// normalised zero), so the network cannot lean on where the tool is alone (0: never).
    pub proprio_dropout: f64,
    /// Standard deviation of a Gaussian offset added to each training sample's tool position
    /// (the same for every step of its history, so its velocity is intact), metres: the
    /// demonstrations' tool is always on its way to the true object, so without it the network
    /// can continue the path it sees instead of finding the object (0: none).
    pub proprio_noise_m: f64,
    /// Half-width of a uniform shift in the table plane, metres, applied per training sample
    /// to everything the network reads or predicts as a position — the tool's history, the
    /// sensed objects' centres and the target positions — but not to the images: the same
    /// demonstration then happens at other places, and only predictions made from the sensed
    /// objects (the scene anchors) stay right (0: none; needs a scene attention and absolute
    /// actions).
    pub scene_shift_m: f64,
    /// Weight of the grounding loss: the scene attention's first slot is taught to attend to the
    /// object the demonstration grasps, its second to the one it lets go over (both found
    /// from the recorded gripper changes and the sensed boxes), so each slot means the same in
    /// every task (0: none; needs a scene attention with slots).
    pub scene_ground_weight: f64,
    /// How many slots the grounding loss teaches: 2 (the first grasp and where it lets go) or
    /// up to 4 (also the second grasp and its release, for tasks that move two objects).
    pub scene_ground_slots: usize,
    /// The grounding loss also teaches every taught slot that a demonstration gives no object
    /// (a push's release, a one-object task's second grasp and its release) to attend
    /// "nothing", so that slot reads zero instead of whatever object an untaught attention
    /// happens to pick, which the head would otherwise learn to tell scenes and tasks apart by
    /// (`false`: such slots are left untaught).
    pub scene_ground_nothing: bool,
    /// Probability that a training sample's scene attention reads the mention features alone
    /// (its query·key term, learned from the objects' names, left out): the names a skill
    /// was trained with then cannot stand in for the words that name the task's objects, so
    /// the mentions must ground every slot they can (0: never; needs the mentions).
    pub scene_key_dropout: f64,
    /// The sentence encoder's directory, for a policy whose `text_encoder` is one.
    pub text_model: Option<PathBuf>,
}

/// Where `train` keeps the checkpoint chosen by the scorer, under its output directory.
pub const BEST_DIR: &str = "best";

/// Scores an epoch's checkpoint (higher is better: the success of rollouts on validation
/// seeds, never evaluation seeds); `train` keeps the best in `OUT/best/`.
pub type EpochScorer<'a> = dyn FnMut(&Policy) -> Result<f64, Box<dyn std::error::Error + Send + Sync>> + 'a;

/// The raw training weights of a run with EMA, beside the checkpoint's averaged ones.
const TRAIN_WEIGHTS: &str = "train_weights.safetensors";

/// An exponential moving average of a variable store's weights.
struct Ema {
    decay: f64,
    /// (the variable, its average), by name.
    pairs: Vec<(String, Tensor, Tensor)>,
    updates: u64,
}

impl Ema {
    /// Starts the average at the current weights.
    fn new(vs: &nn::VarStore, decay: f64) -> Ema {
        let mut pairs: Vec<(String, Tensor, Tensor)> =
            vs.variables().into_iter().map(|(n, v)| (n, v.shallow_clone(), v.detach().copy())).collect();
        pairs.sort_by(|a, b| a.0.cmp(&b.0));
        Ema { decay, pairs, updates: 0 }
    }

    /// One update after an optimiser step (the decay warms up as (1 + n) / (10 + n)).
    fn update(&mut self) {
        self.updates += 1;
        let n = self.updates as f64;
        let d = self.decay.min((1.0 + n) / (10.0 + n));
        tch::no_grad(|| {
            for (_, v, a) in &mut self.pairs {
                let next = &*a * d + &*v * (1.0 - d);
                a.copy_(&next);
            }
        });
    }

    /// Swaps the averaged and the raw weights in the variables (twice restores them).
    fn swap(&mut self) {
        tch::no_grad(|| {
            for (_, v, a) in &mut self.pairs {
                let raw = v.detach().copy();
                v.copy_(a);
                a.copy_(&raw);
            }
        });
    }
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
            grasp_focus: 0.0,
            proprio_dropout: 0.0,
            proprio_noise_m: 0.0,
            scene_shift_m: 0.0,
            scene_ground_weight: 0.0,
            scene_ground_slots: 2,
            scene_ground_nothing: false,
            scene_key_dropout: 0.0,
            text_model: None,
        }
    }
}

impl TrainConfig {
    /// Refuses settings that cannot train, naming the flag.
    pub fn validate(&self) -> Result<(), PolicyError> {
        if self.epochs == 0 || self.batch == 0 {
            Err(PolicyError::Config("--epochs and --batch must be at least 1".into()))
        } else if !(0.0..0.5).contains(&self.val_fraction) {
            Err(PolicyError::Config("--val-fraction must be in [0, 0.5)".into()))
        } else if !(self.lr.is_finite() && self.lr > 0.0) {
            Err(PolicyError::Config("--lr must be positive".into()))
        } else if !(0.0..1.0).contains(&self.proprio_dropout) {
            Err(PolicyError::Config("--proprio-dropout must be in [0, 1)".into()))
        } else if !(0.0..=0.5).contains(&self.proprio_noise_m) {
            Err(PolicyError::Config("--proprio-noise must be in [0, 0.5] metres".into()))
        } else if !(self.scene_ground_weight.is_finite() && self.scene_ground_weight >= 0.0) {
            Err(PolicyError::Config("--scene-ground must be 0 or more".into()))
        } else if !(1..=super::HANDLED).contains(&self.scene_ground_slots) {
            Err(PolicyError::Config(format!("--scene-ground-slots must be in [1, {}]", super::HANDLED)))
        } else if self.scene_ground_nothing && self.scene_ground_weight == 0.0 {
            Err(PolicyError::Config("--scene-ground-nothing needs --scene-ground above 0".into()))
        } else if !(0.0..1.0).contains(&self.scene_key_dropout) {
            Err(PolicyError::Config("--scene-key-dropout must be in [0, 1)".into()))
        } else if !(0.0..=0.5).contains(&self.scene_shift_m) {
            Err(PolicyError::Config("--scene-shift must be in [0, 0.5] metres".into()))
        } else if !(0.0..=1.0).contains(&self.grasp_focus) {
            Err(PolicyError::Config("--grasp-focus must be in [0, 1]".into()))
        } else if self.ema.is_some_and(|d| !(0.0..1.0).contains(&d)) {
            Err(PolicyError::Config("--ema must be in [0, 1)".into()))
        } else {
            Ok(())
        }
    }
}

/// Where a training run is, for progress bars.
#[derive(Clone, Debug)]
pub struct TrainProgress {
    /// The epoch (1-based).
    pub epoch: usize,
    /// Of how many.
    pub epochs: usize,
    /// Step within the whole run.
    pub step: usize,
    /// Steps of the whole run.
    pub steps: usize,
    /// Mean training loss of the epoch so far.
    pub loss: f64,
    /// The last validation loss.
    pub val_loss: Option<f64>,
}

/// The loss of a prediction [B, rows, 10] against its target: the chunk's, plus each
/// auxiliary row's ([`PolicyConfig::auxiliary_weights`]) times its weight.
pub fn loss(pred: &Tensor, target: &Tensor, config: &PolicyConfig) -> Tensor {
    let chunk = config.chunk;
    let actions = row_loss(&pred.narrow(1, 0, chunk), &target.narrow(1, 0, chunk), config.regression_loss);
    config.auxiliary_weights().into_iter().zip(chunk..).fold(actions, |sum, (w, row)| {
        sum + w * row_loss(&pred.narrow(1, row, 1), &target.narrow(1, row, 1), config.regression_loss)
    })
}

/// The regression loss of rows of 10-D actions plus the gripper's logistic loss.
fn row_loss(pred: &Tensor, target: &Tensor, kind: RegressionLoss) -> Tensor {
    let (p, t) = (pred.narrow(2, 0, 9), target.narrow(2, 0, 9));
    let reg = match kind {
        RegressionLoss::Mse => p.mse_loss(&t, tch::Reduction::Mean),
        RegressionLoss::L1 => p.l1_loss(&t, tch::Reduction::Mean),
    };
    let grip = pred.narrow(2, 9, 1).binary_cross_entropy_with_logits::<Tensor>(
        &target.narrow(2, 9, 1),
        None,
        None,
        tch::Reduction::Mean,
    );
    reg + grip
}

/// Copies every variable of `from` whose name and shape match into `to`, and the word
/// embeddings of the words both vocabularies share. Returns how many tensors were copied.
fn copy_matching(to: &mut Policy, from: &Policy) -> usize {
    let src = from.vs.variables();
    let mut dst = to.vs.variables();
    let mut n = 0;
    tch::no_grad(|| {
        for (name, t) in dst.iter_mut() {
            if let Some(s) = src.get(name).filter(|s| s.size() == t.size()) {
                t.copy_(s);
                n += 1;
            } else if name.ends_with("words.weight")
                && let Some(s) = src.get(name)
            {
                for (i, w) in to.net.text.vocab().iter().enumerate() {
                    if let Ok(j) = from.net.text.vocab().binary_search(w) {
                        t.get(i as i64).copy_(&s.get(j as i64));
                    }
                }
                n += 1;
            }
        }
    });
    n
}

/// Trains on `data` into the checkpoint directory `out`, resuming a run found there. With a
/// `scorer`, the checkpoints of the last `cfg.select_last` epochs are scored and the
/// best-scoring one is also written to `out/best/` (its epoch and every score in the state).
pub fn train(
    data: &Dataset,
    config: PolicyConfig,
    cfg: &TrainConfig,
    out: &Path,
    on_progress: &dyn Fn(&TrainProgress),
    mut scorer: Option<&mut EpochScorer<'_>>,
) -> Result<Policy, PolicyError> {
    if cfg.scene_shift_m > 0.0 && (config.scene_slots == 0 || config.action_frame != ActionFrame::Absolute) {
        return Err(PolicyError::Config(
            "--scene-shift needs --scene-slots above 0 and --action-frame absolute (it moves the sensed objects and the target positions together)".into(),
        ));
    }
    if cfg.scene_ground_weight > 0.0 && config.scene_slots == 0 {
        return Err(PolicyError::Config("--scene-ground needs --scene-slots above 0".into()));
    }
    tch::manual_seed(cfg.seed as i64);
    let vocab = super::text::vocabulary(&[data.tasks.clone(), data.scene_names()].concat());
    let dev = cfg.device;
    let mut policy = Policy::fresh_on(config.clone(), vocab, data.norm.clone(), data.tasks.clone(), dev);
    let mut start_epoch = 0;
    if out.join("train_state.json").exists() {
        let old = Policy::load_on(out, dev)?;
        if old.tasks != data.tasks || old.net.config != config {
            return Err(PolicyError::Checkpoint(format!(
                "{}: holds a run on other tasks or another configuration; use another --out",
                out.display()
            )));
        }
        if old.state.epochs != cfg.epochs {
            return Err(PolicyError::Checkpoint(format!(
                "{}: holds a run of {} epochs, this one asks {}",
                out.display(),
                old.state.epochs,
                cfg.epochs
            )));
        }
        tracing::info!("resuming {} after epoch {}", out.display(), old.state.epoch);
        start_epoch = old.state.epoch;
        policy = old;
        policy.state.train_loss.truncate(start_epoch);
        policy.state.val_loss.truncate(start_epoch);
        policy.state.selection.retain(|&(e, _)| e <= start_epoch);
        if start_epoch >= cfg.epochs {
            return Ok(policy);
        }
    } else if let Some(init) = &cfg.init {
        let from = Policy::load_on(init, dev)?;
        if from.net.config != config {
            return Err(PolicyError::Checkpoint(format!(
                "{}: --init has another configuration than this run",
                init.display()
            )));
        }
        let n = copy_matching(&mut policy, &from);
        tracing::info!("initialised {n} tensors from {}", init.display());
    }
    let names = data.scene_names();
    let bare = data.task_texts(&policy.net.config);
    let tasks: Vec<&str> = data.tasks.iter().chain(&names).chain(&bare).map(String::as_str).collect();
    policy.prepare_tasks(&tasks, cfg.text_model.as_deref())?;
    policy.state.epochs = cfg.epochs;
    policy.state.max_steps = policy.state.max_steps.max(data.max_steps);
    let samples = data.train_samples();
    if samples == 0 {
        return Err(PolicyError::Data("no training samples".into()));
    }
    let per_epoch = cfg.steps_per_epoch.unwrap_or(samples.div_ceil(cfg.batch)).max(1);
    let total = per_epoch * cfg.epochs;
    let mut opt = nn::AdamW { wd: cfg.weight_decay, ..Default::default() }.build(&policy.vs, cfg.lr)?;
    let mut ema = cfg.ema.map(|d| Ema::new(&policy.vs, d));
    if let Some(e) = &mut ema
        && start_epoch > 0
    {
        // The checkpoint holds the average; the raw weights were saved beside it.
        let raw = Tensor::read_safetensors(out.join(TRAIN_WEIGHTS))
            .map_err(|err| PolicyError::Checkpoint(format!("{}: {err}", out.join(TRAIN_WEIGHTS).display())))?;
        tch::no_grad(|| {
            for (name, t) in raw {
                if let Some((_, v, _)) = e.pairs.iter_mut().find(|p| p.0 == name) {
                    v.copy_(&t);
                }
            }
        });
        e.updates = (start_epoch * per_epoch) as u64;
    }
    for epoch in start_epoch..cfg.epochs {
        let mut rng =
            rand_chacha::ChaCha8Rng::seed_from_u64(cfg.seed ^ (epoch as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15));
        let t0 = Instant::now();
        let mut sum = 0.0;
        for k in 0..per_epoch {
            let step = epoch * per_epoch + k;
            opt.set_lr(cfg.lr * 0.5 * (1.0 + (std::f64::consts::PI * step as f64 / total as f64).cos()));
            let Some(mut b) = sample_batch(data, &config, &mut rng, cfg.batch, false, true, cfg.grasp_focus) else {
                break;
            };
            if cfg.scene_shift_m > 0.0 {
                shift_scene(&mut rng, &mut b, &config, &data.norm, cfg.scene_shift_m);
            }
            if cfg.scene_key_dropout > 0.0 {
                b.scene.keys_off =
                    (0..b.scene.len()).map(|_| f32::from(rng.random::<f64>() < cfg.scene_key_dropout)).collect();
            }
            let tasks: Vec<&str> = b.tasks.iter().map(String::as_str).collect();
            let proprio = if cfg.proprio_dropout > 0.0 {
                let keep: Vec<f32> =
                    (0..b.tasks.len()).map(|_| f32::from(rng.random::<f64>() >= cfg.proprio_dropout)).collect();
                &b.proprio * Tensor::from_slice(&keep).view([-1, 1])
            } else {
                b.proprio.shallow_clone()
            };
            let proprio = if cfg.proprio_noise_m > 0.0 {
                &proprio + position_noise(&mut rng, b.tasks.len(), &config, &data.norm, cfg.proprio_noise_m)
            } else {
                proprio
            };
            let l = loss(
                &policy.net.forward(
                    &b.images.to_device(dev),
                    &Tensor::cat(&[proprio, b.releases.shallow_clone()], 1).to_device(dev),
                    &tasks,
                    Some(&b.shifts.to_device(dev)),
                    Some(&b.scene),
                ),
                &b.target.to_device(dev),
                &config,
            );
            let l = match (cfg.scene_ground_weight > 0.0)
                .then(|| policy.net.grounding_loss(&tasks, &b.scene, cfg.scene_ground_slots, cfg.scene_ground_nothing))
                .flatten()
            {
                Some(g) => l + g * cfg.scene_ground_weight,
                None => l,
            };
            opt.backward_step_clip_norm(&l, 1.0);
            if let Some(e) = &mut ema {
                e.update();
            }
            sum += l.double_value(&[]);
            if k % 10 == 0 || k + 1 == per_epoch {
                on_progress(&TrainProgress {
                    epoch: epoch + 1,
                    epochs: cfg.epochs,
                    step: step + 1,
                    steps: total,
                    loss: sum / (k + 1) as f64,
                    val_loss: policy.state.val_loss.last().copied(),
                });
            }
        }
        policy.state.samples_per_s = (per_epoch * cfg.batch) as f64 / t0.elapsed().as_secs_f64().max(1e-9);
        policy.state.train_loss.push(sum / per_epoch as f64);
        if let Some(e) = &mut ema {
            // Validate and save the average; keep the raw weights to resume from.
            let raw: Vec<(String, Tensor)> = e.pairs.iter().map(|(n, v, _)| (n.clone(), v.detach().copy())).collect();
            let fail = |err: String| PolicyError::Checkpoint(format!("{}: {err}", out.join(TRAIN_WEIGHTS).display()));
            std::fs::create_dir_all(out).map_err(|err| fail(err.to_string()))?;
            let tmp = out.join(".train_weights.tmp.safetensors");
            Tensor::write_safetensors(&raw, &tmp).map_err(|err| fail(err.to_string()))?;
            std::fs::rename(&tmp, out.join(TRAIN_WEIGHTS)).map_err(|err| fail(err.to_string()))?;
            e.swap();
        }
        let mut vrng = rand_chacha::ChaCha8Rng::seed_from_u64(cfg.seed ^ 0xA5A5);
        let val = (0..4)
            .filter_map(|_| sample_batch(data, &config, &mut vrng, cfg.batch, true, false, 0.0))
            .map(|b| {
                let tasks: Vec<&str> = b.tasks.iter().map(String::as_str).collect();
                tch::no_grad(|| {
                    loss(
                        &policy.net.forward(
                            &b.images.to_device(dev),
                            &Tensor::cat(&[&b.proprio, &b.releases], 1).to_device(dev),
                            &tasks,
                            None,
                            Some(&b.scene),
                        ),
                        &b.target.to_device(dev),
                        &config,
                    )
                })
                .double_value(&[])
            })
            .collect::<Vec<f64>>();
        if !val.is_empty() {
            policy.state.val_loss.push(val.iter().sum::<f64>() / val.len() as f64);
        }
        policy.state.epoch = epoch + 1;
        if let Some(score) = scorer.as_deref_mut().filter(|_| epoch + cfg.select_last >= cfg.epochs) {
            let s = score(&policy).map_err(|source| PolicyError::Selection { epoch: epoch + 1, source })?;
            let best = policy.state.selection.iter().map(|&(_, v)| v).fold(f64::NEG_INFINITY, f64::max);
            policy.state.selection.push((epoch + 1, s));
            tracing::info!("epoch {}: rollout success {:.1} %", epoch + 1, 100.0 * s);
            if s >= best {
                policy.state.best_epoch = Some(epoch + 1);
                policy.save(&out.join(BEST_DIR))?;
            }
        }
        policy.save(out)?;
        if let Some(e) = &mut ema {
            e.swap();
        }
    }
    if let Some(e) = &mut ema {
        // Return what was saved: the average.
        e.swap();
    }
    Ok(policy)
}

/// A normalised proprioception offset [B, history·10]: per sample one Gaussian position offset
/// of `sigma_m` metres per axis, the same in every history step; rotations and gap untouched.
fn position_noise(rng: &mut impl Rng, batch: usize, config: &PolicyConfig, norm: &Norm, sigma_m: f64) -> Tensor {
    let h = config.history as usize;
    let width = h * PROPRIO as usize;
    let mut v = vec![0f32; batch * width];
    for b in 0..batch {
        for k in 0..3 {
            // Box–Muller: two uniforms give one standard normal.
            let (u1, u2): (f64, f64) = (rng.random::<f64>().max(1e-12), rng.random::<f64>());
            let z = (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos();
            let d = (sigma_m * z) as f32 / norm.proprio_std.get(k).copied().unwrap_or(1.0).max(1e-6);
            for step in 0..h {
                v[b * width + step * PROPRIO as usize + k] = d;
            }
        }
    }
    Tensor::from_slice(&v).view([batch as i64, width as i64])
}

/// Moves each sample of `b` by its own uniform shift in the table plane (half-width `m`
/// metres): the tool's history, the sensed objects' centres and anchors, and the target
/// positions of every row (absolute actions), each in its own normalised units.
fn shift_scene(rng: &mut impl Rng, b: &mut Batch, config: &PolicyConfig, norm: &Norm, m: f64) {
    let n = b.tasks.len();
    let shifts: Vec<[f32; 2]> = (0..n).map(|_| [0, 1].map(|_| rng.random_range(-m..=m) as f32)).collect();
    let (h, rows) = (config.history as usize, config.output_rows() as usize);
    let width = h * PROPRIO as usize;
    let mut p = vec![0f32; n * width];
    let mut t = vec![0f32; n * rows * ACTION as usize];
    let scale: Vec<f32> = (0..2).map(|j| norm.action_affine(j, config.action_scaling).1).collect();
    for (i, d) in shifts.iter().enumerate() {
        for j in 0..2 {
            let std = norm.proprio_std.get(j).copied().unwrap_or(1.0).max(1e-6);
            for step in 0..h {
                p[i * width + step * PROPRIO as usize + j] = d[j] / std;
            }
            for r in 0..rows {
                t[(i * rows + r) * ACTION as usize + j] = d[j] / scale[j];
            }
        }
    }
    b.proprio = &b.proprio + Tensor::from_slice(&p).view([n as i64, width as i64]);
    b.target = &b.target + Tensor::from_slice(&t).view([n as i64, rows as i64, ACTION]);
    let objects = b.scene.objects;
    for (i, d) in shifts.iter().enumerate() {
        for o in 0..objects {
            let k = i * objects + o;
            if b.scene.present.get(k).is_some_and(|v| *v > 0.0) {
                for j in 0..2 {
                    let std = norm.proprio_std.get(j).copied().unwrap_or(1.0).max(1e-6);
                    b.scene.geometry[k * OBJECT_GEOMETRY + j] += d[j] / std;
                    b.scene.anchor[k * 3 + j] += d[j] / scale[j];
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn position_noise_moves_every_history_step_alike_and_only_the_position() {
        let config = PolicyConfig { history: 2, ..PolicyConfig::default() };
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let n = position_noise(&mut rng, 4000, &config, &Norm::identity(), 0.02);
        let v: Vec<f32> = n.flatten(0, -1).try_into().unwrap_or_default();
        let row = |b: usize| &v[b * 20..(b + 1) * 20];
        for b in 0..4000 {
            let r = row(b);
            assert_eq!(r[0..3], r[10..13], "the same offset in both history steps");
            assert!(r[3..10].iter().chain(&r[13..20]).all(|x| *x == 0.0), "rotations and gap untouched");
        }
        let xs: Vec<f64> = (0..4000).map(|b| f64::from(row(b)[0])).collect();
        let mean = xs.iter().sum::<f64>() / 4000.0;
        let sd = (xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / 4000.0).sqrt();
        assert!(mean.abs() < 0.002 && (sd - 0.02).abs() < 0.002, "mean {mean}, sd {sd}");
    }

    #[test]
    fn a_scene_shift_moves_the_tool_the_objects_and_the_targets_alike() {
        use crate::policy::scene::{SceneBatch, SceneObject};
        let config = PolicyConfig { history: 2, scene_slots: 1, keyframe_weight: 1.0, ..PolicyConfig::default() };
        let norm = Norm::identity();
        let n = 64;
        let block = SceneObject { name: "red block".into(), centre: [0.4, -0.1, 0.02], size: [0.04; 3] };
        let scenes: Vec<&[SceneObject]> = (0..n).map(|_| std::slice::from_ref(&block)).collect();
        let rows = config.output_rows();
        let mut b = Batch {
            images: Tensor::zeros([n as i64, 8, 4, 4], (tch::Kind::Float, tch::Device::Cpu)),
            proprio: Tensor::zeros([n as i64, 20], (tch::Kind::Float, tch::Device::Cpu)),
            releases: Tensor::zeros([n as i64, 0], (tch::Kind::Float, tch::Device::Cpu)),
            target: Tensor::zeros([n as i64, rows, ACTION], (tch::Kind::Float, tch::Device::Cpu)),
            tasks: vec!["push".into(); n],
            shifts: Tensor::zeros([n as i64, 2], (tch::Kind::Float, tch::Device::Cpu)),
            scene: SceneBatch::new(&scenes, &norm, config.action_scaling),
        };
        let before = b.scene.clone();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        shift_scene(&mut rng, &mut b, &config, &norm, 0.03);
        let p: Vec<f32> = b.proprio.flatten(0, -1).try_into().unwrap_or_default();
        let t: Vec<f32> = b.target.flatten(0, -1).try_into().unwrap_or_default();
        let mut spread = 0f32;
        for i in 0..n {
            let d = [p[i * 20], p[i * 20 + 1]];
            assert!(d.iter().all(|v| v.abs() <= 0.03), "{d:?}");
            spread = spread.max(d[0].abs());
            assert_eq!(&p[i * 20 + 10..i * 20 + 12], &d, "both history steps move alike");
            assert!(p[i * 20 + 2..i * 20 + 10].iter().all(|v| *v == 0.0), "height, rotation and gap stay");
            for r in 0..rows as usize {
                let row = &t[(i * rows as usize + r) * 10..][..10];
                assert_eq!(&row[..2], &d, "row {r} moves with the tool");
                assert!(row[2..].iter().all(|v| *v == 0.0));
            }
            for (j, dj) in d.iter().enumerate() {
                assert!((b.scene.geometry[i * 6 + j] - before.geometry[i * 6 + j] - dj).abs() < 1e-6);
                assert!((b.scene.anchor[i * 3 + j] - before.anchor[i * 3 + j] - dj).abs() < 1e-6);
            }
            assert_eq!(b.scene.geometry[i * 6 + 2..i * 6 + 6], before.geometry[i * 6 + 2..i * 6 + 6]);
        }
        assert!(spread > 0.02, "the shifts span their range: {spread}");
    }
}
