//! The distilled body: the language-conditioned behaviour-cloning policy (tch).
//!
//! Today it holds the libtorch check that every later piece stands on; the network, dataset,
//! training and rollout arrive with the policy issue. Must not depend on the brain.

use tch::nn::{self, Module, OptimizerConfig};
use tch::{Device, Kind, Tensor};

/// The one error type of `policy/`.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PolicyError {
    /// libtorch reported an error.
    #[error("libtorch: {0}")]
    Torch(#[from] tch::TchError),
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
