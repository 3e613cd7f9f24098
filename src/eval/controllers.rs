//! The controllers evaluation runs besides the data-collection policy: the distilled policy.

use crate::collect::{Acted, Body, Controller, EpisodeError, Failure};
use crate::graph::SceneGraph;
use crate::policy::{Policy, rollout};

/// The distilled policy, closed-loop for at most `max_steps` control steps.
pub struct PolicyController<'a> {
    /// The policy.
    pub policy: &'a Policy,
    /// The horizon, control steps.
    pub max_steps: usize,
}

impl Controller for PolicyController<'_> {
    fn plan(&mut self, _task: &str, _first: &SceneGraph) -> Result<Result<Vec<String>, Failure>, EpisodeError> {
        Ok(Ok(Vec::new()))
    }

    fn act(&mut self, task: &str, body: &mut Body<'_>) -> Result<Acted, EpisodeError> {
        let r = rollout(body.world, body.observer, body.arm, self.policy, task, self.max_steps)
            .map_err(|e| EpisodeError::Controller { what: "distilled policy".into(), source: Box::new(e) })?;
        Ok(Acted {
            notes: vec![format!("distilled policy, {} control steps", r.steps)],
            control_steps: r.steps,
            ..Acted::default()
        })
    }
}
