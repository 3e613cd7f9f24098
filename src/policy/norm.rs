//! The normalisation of a policy's inputs and targets, measured on its training episodes and
//! saved with its checkpoint (`norm.json`).

use serde::{Deserialize, Serialize};

use super::config::{ActionScaling, PROPRIO};

/// Mean and spread of the regressed values, for normalisation.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Norm {
    /// Mean of the tool pose (proprioception) per dimension.
    pub proprio_mean: Vec<f32>,
    /// Its spread.
    pub proprio_std: Vec<f32>,
    /// Mean of the first 9 action values.
    pub action_mean: Vec<f32>,
    /// Their spread.
    pub action_std: Vec<f32>,
    /// The smallest of each of the first 9 action values over the training episodes.
    pub action_min: Vec<f32>,
    /// The largest.
    pub action_max: Vec<f32>,
}

impl Norm {
    /// The normalisation that leaves every value as it is (zero mean, unit spread, the range
    /// [−1, 1]), for synthetic data in tests and benchmarks.
    pub fn identity() -> Norm {
        Norm {
            proprio_mean: vec![0.0; PROPRIO as usize],
            proprio_std: vec![1.0; PROPRIO as usize],
            action_mean: vec![0.0; 9],
            action_std: vec![1.0; 9],
            action_min: vec![-1.0; 9],
            action_max: vec![1.0; 9],
        }
    }

    /// The offset and scale of action value `j` under `scaling`: the network sees
    /// `(v − offset) / scale`.
    pub fn action_affine(&self, j: usize, scaling: ActionScaling) -> (f32, f32) {
        match (scaling, self.action_min.get(j), self.action_max.get(j)) {
            (ActionScaling::Range, Some(lo), Some(hi)) => (0.5 * (lo + hi), (0.5 * (hi - lo)).max(0.01)),
            _ => (self.action_mean[j], self.action_std[j]),
        }
    }
}
