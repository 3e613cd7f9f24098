//! The distilled body: the language-conditioned behaviour-cloning policy (tch). Demonstrations
//! (MCAP episodes) become task-balanced batches; a conv + spatial-softmax network conditioned
//! on the task's words predicts chunks of 10-D actions; checkpoints are directories; rollouts
//! run the policy closed-loop in the simulator. Must not depend on the brain.
//!
//! The files depend on each other in one direction only (checked by `tests/layout.rs`):
//! `error` and `text` under `config`, `norm` on `config`, `scene` on both, `net` on `scene`,
//! `dataset` on `scene`, `checkpoint` on `net` and `dataset`, and `train`, `rollout` and
//! `openloop` on `checkpoint`.

mod checkpoint;
mod config;
mod dataset;
mod error;
mod grounding;
mod net;
mod norm;
mod openloop;
mod rollout;
mod scene;
mod sentence;
pub mod text;
mod train;
mod train_config;

pub use checkpoint::{CHECKPOINT_FORMAT, Observation, Policy, TrainConfigFile, TrainState};
pub use config::{
    ACTION, ActionScaling, FACE_ANCHORS, OBJECT_GEOMETRY, POLICY_CAMERAS, PROPRIO, PolicyConfig, RELEASE_CLASSES,
    RegressionLoss, release_features, releases_before,
};
pub use dataset::{Batch, DataSelection, Dataset, Demo, sample_batch};
pub use error::PolicyError;
pub use net::PolicyNet;
pub use norm::Norm;
pub use openloop::{GraspForesight, OpenLoopReport, Segment, SegmentErrors, open_loop, segments};
pub use rollout::{Instruction, Rescan, RolloutOptions, RolloutResult, check_ensemble, observe_u8, rollout};
pub use scene::{
    HANDLED, MENTION_FEATURES, MOVED_M, SceneBatch, SceneObject, handled_objects, mentions, scene_objects,
    without_names,
};
pub use sentence::SentenceEncoder;
pub use train::{BEST_DIR, EpochScorer, TrainProgress, loss, train};
pub use train_config::TrainConfig;

use tch::nn::{self, Module, OptimizerConfig};
use tch::{Device, Kind, Tensor};

/// Where the network trains and runs.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum DeviceChoice {
    /// The CPU (the only one the shipped libtorch has).
    #[default]
    Cpu,
    /// The first CUDA GPU; an error when libtorch has no CUDA or sees no GPU.
    Cuda,
    /// CUDA when available, else the CPU.
    Auto,
}

impl DeviceChoice {
    /// The tch device, or why it cannot be had.
    pub fn device(self) -> Result<Device, PolicyError> {
        match self {
            DeviceChoice::Cpu => Ok(Device::Cpu),
            DeviceChoice::Auto => Ok(Device::cuda_if_available()),
            DeviceChoice::Cuda if tch::Cuda::is_available() => Ok(Device::Cuda(0)),
            DeviceChoice::Cuda => Err(PolicyError::Config(
                "--device cuda: this libtorch sees no CUDA GPU (the CPU wheel that scripts/libtorch.sh installs has none; rebuild with LIBTORCH pointing at a CUDA libtorch)".into(),
            )),
        }
    }
}

/// What [`backend_check`] measured.
#[derive(Clone, Debug, serde::Serialize)]
pub struct BackendReport {
    /// Threads libtorch uses for intra-op parallelism.
    pub threads: i32,
    /// Loss before the optimiser steps.
    pub loss_before: f64,
    /// Loss after them.
    pub loss_after: f64,
}

/// Proves libtorch is linked and works: fits a linear layer to y = 2x + 1 with a few AdamW
/// steps on the CPU and reports the loss before and after.
pub fn backend_check(steps: usize) -> Result<BackendReport, PolicyError> {
    tch::manual_seed(0);
    let vs = nn::VarStore::new(Device::Cpu);
    let layer = nn::linear(vs.root(), 1, 1, Default::default());
    let mut opt = nn::AdamW::default().build(&vs, 0.1)?;
    let x = Tensor::linspace(-1.0, 1.0, 64, (Kind::Float, Device::Cpu)).view([64, 1]);
    let y = &x * 2.0 + 1.0;
    let loss = |l: &nn::Linear| l.forward(&x).mse_loss(&y, tch::Reduction::Mean);
    let loss_before = loss(&layer).double_value(&[]);
    for _ in 0..steps {
        let l = loss(&layer);
        opt.backward_step(&l);
    }
    let loss_after = loss(&layer).double_value(&[]);
    Ok(BackendReport { threads: tch::get_num_threads(), loss_before, loss_after })
}
