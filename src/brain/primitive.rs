//! The nine primitive calls as the LLM writes them (docs/architecture.md §3), typed, printable in the same
//! syntax, and checked against the scene graph before the body sees them.

use std::fmt;

use serde::{Deserialize, Serialize};

use crate::graph::SceneGraph;
use crate::sim::ObjectKind;

/// One primitive call with typed arguments; object arguments are scene-graph node names.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum PrimitiveCall {
    /// Grasp the object and lift it.
    Pick(String),
    /// Put the held object on (or into) this object.
    PlaceOn(String),
    /// Put the held object at this position (world frame, metres).
    PlaceAt([f64; 3]),
    /// Push the object along a direction `[x, y]` by a distance in metres.
    Push {
        /// The object pushed.
        object: String,
        /// Direction on the table plane (need not be unit length).
        direction: [f64; 2],
        /// How far, metres.
        distance: f64,
    },
    /// Pull a drawer open by its handle.
    PrismaticJointOpen(String),
    /// Push a drawer closed by its handle.
    PrismaticJointClose(String),
    /// Swing a cupboard's door open by its handle (the latched catapult arm is refused).
    RevoluteJointOpen(String),
    /// Swing a cupboard's door shut by its handle.
    RevoluteJointClose(String),
    /// Press a button.
    Press(String),
}

/// The primitive names, as the prompts list them.
pub const PRIMITIVE_NAMES: [&str; 9] = [
    "Pick",
    "PlaceOn",
    "PlaceAt",
    "Push",
    "PrismaticJointOpen",
    "PrismaticJointClose",
    "RevoluteJointOpen",
    "RevoluteJointClose",
    "Press",
];

fn num(v: f64) -> String {
    let s = format!("{v:.2}");
    if s == "-0.00" { "0.00".into() } else { s }
}

impl fmt::Display for PrimitiveCall {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            PrimitiveCall::Pick(o) => write!(f, "Pick('{o}')"),
            PrimitiveCall::PlaceOn(o) => write!(f, "PlaceOn('{o}')"),
            PrimitiveCall::PlaceAt(p) => write!(f, "PlaceAt([{}, {}, {}])", num(p[0]), num(p[1]), num(p[2])),
            PrimitiveCall::Push { object, direction, distance } => {
                write!(f, "Push('{object}', [{}, {}], {})", num(direction[0]), num(direction[1]), num(*distance))
            }
            PrimitiveCall::PrismaticJointOpen(o) => write!(f, "PrismaticJointOpen('{o}')"),
            PrimitiveCall::PrismaticJointClose(o) => write!(f, "PrismaticJointClose('{o}')"),
            PrimitiveCall::RevoluteJointOpen(o) => write!(f, "RevoluteJointOpen('{o}')"),
            PrimitiveCall::RevoluteJointClose(o) => write!(f, "RevoluteJointClose('{o}')"),
            PrimitiveCall::Press(o) => write!(f, "Press('{o}')"),
        }
    }
}

/// The object argument of a call, by reference or mutable reference as the call is given.
macro_rules! object_arg {
    ($call:expr) => {
        match $call {
            PrimitiveCall::PlaceAt(_) => None,
            PrimitiveCall::Push { object, .. } => Some(object),
            PrimitiveCall::Pick(o)
            | PrimitiveCall::PlaceOn(o)
            | PrimitiveCall::PrismaticJointOpen(o)
            | PrimitiveCall::PrismaticJointClose(o)
            | PrimitiveCall::RevoluteJointOpen(o)
            | PrimitiveCall::RevoluteJointClose(o)
            | PrimitiveCall::Press(o) => Some(o),
        }
    };
}

impl PrimitiveCall {
    /// The primitive's name.
    pub fn name(&self) -> &'static str {
        match self {
            PrimitiveCall::Pick(_) => "Pick",
            PrimitiveCall::PlaceOn(_) => "PlaceOn",
            PrimitiveCall::PlaceAt(_) => "PlaceAt",
            PrimitiveCall::Push { .. } => "Push",
            PrimitiveCall::PrismaticJointOpen(_) => "PrismaticJointOpen",
            PrimitiveCall::PrismaticJointClose(_) => "PrismaticJointClose",
            PrimitiveCall::RevoluteJointOpen(_) => "RevoluteJointOpen",
            PrimitiveCall::RevoluteJointClose(_) => "RevoluteJointClose",
            PrimitiveCall::Press(_) => "Press",
        }
    }

    /// The object argument, if the primitive takes one.
    pub fn object(&self) -> Option<&str> {
        object_arg!(self).map(String::as_str)
    }

    /// The object argument, to rewrite it.
    pub fn object_mut(&mut self) -> Option<&mut String> {
        object_arg!(self)
    }
}

/// Whether the primitive `name` can act on a node of this kind (a part, or a whole object):
/// the affordance rule of [`validate`], also used to list each primitive's objects in the
/// JSON answer schema.
pub fn acts_on(name: &str, kind: ObjectKind, part: bool) -> bool {
    match name {
        "Pick" => !part && kind.pickable(),
        "PlaceOn" => !part,
        "Push" => !part && kind.pushable(),
        "PrismaticJointOpen" | "PrismaticJointClose" => kind == ObjectKind::Drawer,
        "RevoluteJointOpen" | "RevoluteJointClose" => kind == ObjectKind::Cupboard,
        "Press" => part && kind == ObjectKind::Catapult,
        _ => false,
    }
}

/// Checks a sequence of calls against the graph: names exist, each primitive acts on something
/// it can act on, and places follow picks. Names are matched case-insensitively and rewritten
/// to the graph's spelling. Returns the reason of the first bad call.
pub fn validate(calls: &mut [PrimitiveCall], graph: &SceneGraph) -> Result<(), String> {
    let mut holding: Option<String> = None;
    for (i, call) in calls.iter_mut().enumerate() {
        let shown = call.to_string();
        let at = |msg: String| format!("call {} `{shown}`: {msg}", i + 1);
        if let Some(name) = call.object().map(str::to_string) {
            let Some(node) = graph.nodes.iter().find(|n| n.name.eq_ignore_ascii_case(name.trim())) else {
                let known: Vec<&str> = graph.nodes.iter().map(|n| n.name.as_str()).collect();
                return Err(at(format!("no object named '{name}' in the scene graph (it has: {})", known.join(", "))));
            };
            let (kind, part) = (node.kind, node.is_part);
            let canonical = node.name.clone();
            let ok = acts_on(call.name(), kind, part);
            if !ok {
                let what = if part { format!("the {} part", canonical) } else { format!("a {}", kind.noun()) };
                return Err(at(format!("{} cannot act on {what}", call.name())));
            }
            if let Some(o) = call.object_mut() {
                *o = canonical;
            }
        }
        match call {
            PrimitiveCall::Pick(o) => {
                if let Some(h) = &holding {
                    return Err(at(format!("already holding '{h}'; place it first")));
                }
                holding = Some(o.clone());
            }
            PrimitiveCall::PlaceOn(o) => {
                match &holding {
                    None => return Err(at("nothing is held; Pick something first".into())),
                    Some(h) if h == o => return Err(at(format!("cannot place '{h}' on itself"))),
                    Some(_) => {}
                }
                holding = None;
            }
            PrimitiveCall::PlaceAt(p) => {
                if holding.is_none() {
                    return Err(at("nothing is held; Pick something first".into()));
                }
                if p.iter().any(|v| !v.is_finite()) {
                    return Err(at("the position must be finite".into()));
                }
                holding = None;
            }
            PrimitiveCall::Push { direction, distance, .. } => {
                if holding.is_some() {
                    return Err(at("the gripper is holding something; place it first".into()));
                }
                if !(direction[0].is_finite() && direction[1].is_finite()) || direction[0].hypot(direction[1]) < 1e-6 {
                    return Err(at("the direction must be a non-zero [x, y]".into()));
                }
                if !(distance.is_finite() && *distance > 0.0 && *distance <= 1.0) {
                    return Err(at(format!("the distance must be in (0, 1] m, got {distance}")));
                }
            }
            _ => {
                if holding.is_some() {
                    return Err(at("the gripper is holding something; place it first".into()));
                }
            }
        }
    }
    Ok(())
}
