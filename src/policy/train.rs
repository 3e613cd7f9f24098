//! Training: AdamW on a cosine schedule over task-balanced, augmented batches; MSE on the
//! position and rotation chunk, BCE on the gripper; a validation loss per epoch; a checkpoint
//! per epoch, from which a killed run resumes.

use std::path::Path;
use std::time::Instant;

use rand::{Rng, SeedableRng};
use tch::nn::OptimizerConfig;
use tch::{Tensor, nn};

use super::checkpoint::Policy;
use super::config::{PROPRIO, PolicyConfig, RegressionLoss};
use super::dataset::{Dataset, sample_batch};
use super::error::PolicyError;
use super::norm::Norm;
use super::train_config::TrainConfig;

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

/// The loss of a predicted chunk [B, chunk, 10] against its target: the regression loss of the
/// 9 action values plus the gripper's logistic loss.
pub fn loss(pred: &Tensor, target: &Tensor, config: &PolicyConfig) -> Tensor {
    row_loss(pred, target, config.regression_loss)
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
    config.validate()?;
    cfg.validate(&config)?;
    tch::manual_seed(cfg.seed as i64);
    let vocab = super::text::vocabulary(&[data.tasks.clone(), data.scene_names()].concat());
    let dev = cfg.device;
    let mut policy = Policy::fresh_on(config.clone(), vocab, data.norm.clone(), data.tasks.clone(), dev);
    policy.train = cfg.clone();
    let mut start_epoch = 0;
    if out.join("train_state.json").exists() {
        let old = Policy::load_on(out, dev)?;
        if let Some((field, was, now)) = super::checkpoint::first_difference(&old, &policy) {
            return Err(PolicyError::Checkpoint(format!(
                "{}: holds a run with {field} = {was}, this one asks {now}; resume with the same settings or use another --out",
                out.display()
            )));
        }
        if old.tasks != data.tasks {
            return Err(PolicyError::Checkpoint(format!(
                "{}: holds a run on other tasks ({} against {} now); use another --out",
                out.display(),
                old.tasks.len(),
                data.tasks.len()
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
    let wordings = data.all_wordings();
    let tasks: Vec<&str> = wordings.iter().chain(&names).chain(&bare).map(String::as_str).collect();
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
            let Some(b) = sample_batch(data, &config, &mut rng, cfg.batch, false, true) else {
                break;
            };
            let tasks: Vec<&str> = b.tasks.iter().map(String::as_str).collect();
            let proprio = if cfg.proprio_noise_m > 0.0 {
                &b.proprio + position_noise(&mut rng, b.tasks.len(), &config, &data.norm, cfg.proprio_noise_m)
            } else {
                b.proprio.shallow_clone()
            };
            let l = loss(
                &policy.net.forward(
                    &b.images.to_device(dev),
                    &Tensor::cat(&[proprio, b.releases.shallow_clone()], 1).to_device(dev),
                    &tasks,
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
            .filter_map(|_| sample_batch(data, &config, &mut vrng, cfg.batch, true, false))
            .map(|b| {
                let tasks: Vec<&str> = b.tasks.iter().map(String::as_str).collect();
                tch::no_grad(|| {
                    loss(
                        &policy.net.forward(
                            &b.images.to_device(dev),
                            &Tensor::cat(&[&b.proprio, &b.releases], 1).to_device(dev),
                            &tasks,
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
}
