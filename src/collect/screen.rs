//! Proposed tasks screened before any attempt: the ones that cannot succeed in the scene as
//! sensed are declined, each with its reason, so that collection spends no attempts on them.
//!
//! A task is declined when
//! - the sensed scene already shows it done: the scripted task reader's judgement of the scene
//!   against itself is yes ("move the block into the bowl" with the block already inside it);
//! - its plan pushes an object that rests inside another (the sensed `inside` edge): it cannot
//!   move alone, its container moves with it;
//! - its plan cannot be executed as sensed ([`crate::act::preflight`]): a waypoint out of the
//!   arm's reach, an object no camera sees, a place with nothing in the gripper.
//!
//! A task the reader does not understand is not declined for being done; a task without a valid
//! plan is not declined here (its attempts decompose again, and a live model may plan it then).

use crate::act::{ArmModel, preflight};
use crate::brain::PrimitiveCall;
use crate::brain::parse::Plan;
use crate::brain::scripted::intent::Intent;
use crate::brain::scripted::{intent, judge, scene};
use crate::graph::{Detail, Relation, SceneGraph};

/// Why `task`, planned as `plan` (if it has a valid plan), cannot succeed in the scene sensed as
/// `graph` by `arm` starting at `home`; `None` when nothing stops it.
pub fn decline_reason(
    task: &str,
    plan: Option<&Plan>,
    graph: &SceneGraph,
    arm: &ArmModel,
    home: [f64; 6],
) -> Option<String> {
    let text = scene::parse_graph(&graph.to_text(Detail::Full));
    if let Some(i) = intent::parse_intent(task, &text).filter(is_goal_state) {
        let j = judge::judge(&i, std::slice::from_ref(&text));
        if j.answer == "yes" {
            return Some(format!("already done in the sensed scene: {}", j.reasoning));
        }
    }
    let plan = plan?;
    let calls: Vec<PrimitiveCall> = plan.calls().cloned().collect();
    for call in &calls {
        if let PrimitiveCall::Push { object, .. } = call
            && let Some(container) = container_of(graph, object)
        {
            return Some(format!("the {object} is inside the {container}: a push cannot move it alone"));
        }
    }
    preflight(arm, home, graph, &calls).err().map(|e| format!("its plan cannot be executed as sensed: {e}"))
}

/// Whether the task asks for a state of the scene (a place, a side, an open drawer), which
/// the scene can already be in, rather than for an act (a pick, a push, a press, a sequence).
fn is_goal_state(i: &Intent) -> bool {
    matches!(
        i,
        Intent::Into(..)
            | Intent::Onto(..)
            | Intent::SideOf(..)
            | Intent::TableSide(..)
            | Intent::GatherInto(..)
            | Intent::OpenDrawer
            | Intent::CloseDrawer
            | Intent::OpenDoor
            | Intent::CloseDoor
            | Intent::Align(..)
            | Intent::NextTo(..)
            | Intent::StackAll(..)
            | Intent::Arrange(..)
    )
}

/// The node the sensed graph puts `object` inside, if any.
fn container_of<'a>(graph: &'a SceneGraph, object: &str) -> Option<&'a str> {
    let from = graph.nodes.iter().position(|n| n.name == object)?;
    graph
        .edges
        .iter()
        .find(|e| e.from == from && e.relation == Relation::Inside)
        .map(|e| graph.nodes[e.to].name.as_str())
}
