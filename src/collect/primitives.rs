//! The data-collection policy as a controller: the brain decomposes the task from the first
//! graph, and the primitives execute the plan call by call, sensing after each. With retries,
//! an attempt that a primitive failed or the judge turned down is planned again from the scene
//! as the cameras see it then, and executed again when the new plan can be executed as sensed
//! ([`preflight`]: an object thrown out of reach is not come for). Watching ([`Watch`]), a primitive whose
//! object is seen to move while the tool comes for it stops there, and the controller plans
//! again from what it sees and goes on from where the tool is.

use super::episode::{Acted, Body, Controller, EpisodeError, Failure, FailureKind, sense_graph};
use super::watch::{Watch, Watching};
use crate::act::ActError;
use crate::act::preflight;
use crate::act::primitives::{execute, execute_continuing};
use crate::brain::{Answer, Brain, Plan, PlanError};
use crate::graph::SceneGraph;

/// The brain's plan executed by the primitives.
pub struct Primitives<'a> {
    brain: &'a Brain,
    rt: &'a tokio::runtime::Handle,
    plan: Option<Plan>,
    retries: usize,
    watch: Option<Watch>,
}

/// Plans made again after a watched object moved, at most, in one attempt (besides retries).
const MAX_REPLANS: usize = 2;

impl<'a> Primitives<'a> {
    /// A controller asking `brain` for its plans, on `rt`, without retries.
    pub fn new(brain: &'a Brain, rt: &'a tokio::runtime::Handle) -> Primitives<'a> {
        Primitives { brain, rt, plan: None, retries: 0, watch: None }
    }

    /// The same controller trying again up to `retries` times: after a primitive fails, or
    /// when the judge does not say yes to the scene so far, it senses, asks the brain for a new
    /// plan from what it sees and executes that, unless the plan fails the kinematic preflight
    /// on that scene (the attempt then ends as it is).
    pub fn with_retries(mut self, retries: usize) -> Primitives<'a> {
        self.retries = retries;
        self
    }

    /// The same controller watching what each Pick and Push comes for (`None`: not watching).
    pub fn with_watch(mut self, watch: Option<Watch>) -> Primitives<'a> {
        self.watch = watch;
        self
    }
}

impl Controller for Primitives<'_> {
    fn plan(&mut self, task: &str, first: &SceneGraph) -> Result<Result<Vec<String>, Failure>, EpisodeError> {
        let decomposition = self.rt.block_on(self.brain.decompose(task, first))?;
        let plan = match decomposition.plan {
            Ok(p) => p,
            Err(e) => {
                let kind = match e {
                    PlanError::Invalid(_) => FailureKind::InvalidPlan,
                    PlanError::Infeasible(_) => FailureKind::Declined,
                    _ => FailureKind::UnparseablePlan,
                };
                return Ok(Err(Failure::new(kind, e.to_string())));
            }
        };
        let lines = plan_lines(&plan);
        self.plan = Some(plan);
        Ok(Ok(lines))
    }

    fn act(&mut self, task: &str, body: &mut Body<'_>) -> Result<Acted, EpisodeError> {
        let first = body.first.clone();
        let (mut acted, mut interrupted) = self.act_with(body, first.clone(), false);
        let (mut retried, mut replanned) = (0, 0);
        loop {
            if (interrupted && replanned == MAX_REPLANS) || (!interrupted && retried == self.retries) {
                break;
            }
            let now = body.sense();
            let why = if interrupted {
                replanned += 1;
                acted.failure.as_ref().map(|f| f.detail.clone()).unwrap_or_default()
            } else {
                retried += 1;
                match &acted.failure {
                    Some(f) => f.detail.clone(),
                    None => {
                        let verdict = self.rt.block_on(self.brain.judge(task, &[first.clone(), now.clone()]))?;
                        if verdict.answer == Answer::Yes {
                            break;
                        }
                        format!("the judge said {}", verdict.answer.word())
                    }
                }
            };
            let what = if interrupted { format!("plan again {replanned}") } else { format!("retry {retried}") };
            let decomposition = self.rt.block_on(self.brain.decompose(task, &now))?;
            let plan = match decomposition.plan {
                Ok(p) => p,
                Err(e) => {
                    acted.notes.push(format!("{what}: no new plan ({e})"));
                    break;
                }
            };
            let lines = plan_lines(&plan).join(" / ");
            let calls: Vec<_> = plan.calls().cloned().collect();
            if !interrupted && let Err(e) = preflight(body.arm, body.world.spec().robot.home, &now, &calls) {
                acted.notes.push(format!("{what} ({why}): not tried, it cannot be executed as sensed ({e}): {lines}"));
                break;
            }
            acted.notes.push(format!("{what} ({why}): {lines}"));
            acted.retry_steps.push(body.world.steps());
            self.plan = Some(plan);
            let (again, stopped) = self.act_with(body, now, interrupted);
            interrupted = stopped;
            acted.graphs.extend(again.graphs);
            acted.failure = again.failure;
        }
        Ok(acted)
    }
}

/// A plan as the metadata keeps it: one line per subtask, `description | [calls]`.
fn plan_lines(plan: &Plan) -> Vec<String> {
    plan.steps
        .iter()
        .map(|s| {
            format!("{} | [{}]", s.description, s.calls.iter().map(|c| c.to_string()).collect::<Vec<_>>().join("; "))
        })
        .collect()
}

impl Primitives<'_> {
    /// Executes the plan made by [`Controller::plan`] call by call, the first from `before` (the
    /// graph the plan was made from), sensing after each.
    pub fn act_from(&mut self, body: &mut Body<'_>, before: SceneGraph) -> Acted {
        self.act_with(body, before, false).0
    }

    /// [`Primitives::act_from`] continuing from the tool's pose: the first call's transit goes
    /// straight to its next waypoint when it can ([`execute_continuing`]), as DAgger's
    /// continuing expert does after another controller.
    pub fn continue_from(&mut self, body: &mut Body<'_>, before: SceneGraph) -> Acted {
        self.act_with(body, before, true).0
    }

    /// Executes the plan; with it, whether a watched object's move stopped it.
    fn act_with(&mut self, body: &mut Body<'_>, before: SceneGraph, continuing: bool) -> (Acted, bool) {
        let mut acted = Acted::default();
        let Some(plan) = self.plan.take() else { return (acted, false) };
        let (world, observer, arm, cameras) = body.parts();
        let mut watching = Watching::new(observer, self.watch.as_ref(), before.clone());
        let mut before = before;
        let mut held = None;
        let mut interrupted = false;
        for (k, call) in plan.calls().enumerate() {
            let step = if continuing && k == 0 { execute_continuing } else { execute };
            if let Err(e) = step(world, &mut watching, arm, &before, call, &mut held) {
                interrupted = matches!(e, ActError::Interrupted(_));
                acted.failure =
                    Some(Failure::new(FailureKind::of_act(&e), format!("{call}: {}", crate::error_chain(&e))));
                break;
            }
            before = sense_graph(world, cameras);
            acted.graphs.push(before.clone());
            watching.plan_from(before.clone());
        }
        (acted, interrupted)
    }
}
