//! Ground truth for a task in free words: the scripted brain's task reader turns the words into
//! an [`Intent`] and the intent into a [`Predicate`] on the simulator's truth. This is how
//! proposals of any brain (an LLM's included) are checked without a hand-written suite: a task
//! it cannot read, or one whose success before/after truth cannot tell from doing nothing
//! ("open the drawer, then close it"), has no predicate and is counted as unjudged.
//!
//! Every predicate that a scene could already satisfy at reset is wrapped in
//! [`Predicate::Changed`], so an episode that does nothing never passes.

use super::arrange::{Arrangement, Axis, half_footprint, near_m};
use super::intent::{Dir, Intent, parse_intent};
use super::scene::{Kind, TextGraph, parse_graph};
use crate::tasks::Predicate;

/// How far a push or a move one way must carry the object, metres (the suites' figure).
const MOVED_M: f64 = 0.05;
/// How much closer "towards" must bring it, metres (push: the suites' 5 cm; move closer: 3 cm).
const PUSHED_TOWARDS_M: f64 = 0.05;
const MOVED_CLOSER_M: f64 = 0.03;
/// How high "pick up" must hold it, metres.
const LIFTED_M: f64 = 0.05;
/// Alignment tolerance off the reference's long axis, metres.
const ALIGNED_M: f64 = 0.03;
/// "Next to": the object's centre at most this far from the reference's box, metres.
const NEXT_TO_M: f64 = 0.08;

/// Why a task has no predicate.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum Unjudged {
    /// The reader does not understand the words on this scene.
    #[error("the task reader does not understand it on this scene")]
    Unread,
    /// The reader understands it, but the end state equals the start (the before/after truth
    /// cannot tell it from doing nothing).
    #[error("its end state is its start state: before/after truth cannot tell it from doing nothing")]
    NoEndState,
    /// The scene has no object of a kind the task needs.
    #[error("the scene has no {0}")]
    Missing(&'static str),
    /// It names one of several objects of the same name (`red block 2`): the truth does not
    /// number instances, so it cannot tell which one moved.
    #[error("it names '{0}', one of several same-named objects the truth does not tell apart")]
    Instance(String),
}

/// The ground-truth predicate of `task` read against the scene graph text `graph` (any of the
/// graph views; the names are the scene's object names).
pub fn predicate_for(task: &str, graph: &str) -> Result<Predicate, Unjudged> {
    let g = parse_graph(graph);
    let intent = parse_intent(task, &g).ok_or(Unjudged::Unread)?;
    predicate_of(&intent, &g)
}

fn side_word(d: Dir) -> &'static str {
    match d {
        Dir::Left => "left",
        Dir::Right => "right",
        Dir::Front => "front",
        Dir::Rear => "behind",
    }
}

/// "The left side of the table" and the others as a line the centre must pass: the scripted
/// judge's bounds (|y| > 0.15 m; x > 0.55 m in front, x < 0.38 m at the rear).
fn table_side(d: Dir) -> ([f64; 2], f64) {
    match d {
        Dir::Left => ([0.0, -1.0], 0.15),
        Dir::Right => ([0.0, 1.0], 0.15),
        Dir::Front => ([1.0, 0.0], 0.55),
        Dir::Rear => ([-1.0, 0.0], -0.38),
    }
}

fn changed(p: Predicate) -> Predicate {
    Predicate::Changed(Box::new(p))
}

/// The objects an intent names one by one (a stack of all instances names none).
fn named_objects(intent: &Intent) -> Vec<&String> {
    match intent {
        Intent::PickUp(x)
        | Intent::TableSide(x, _)
        | Intent::Push(x, _)
        | Intent::OpenAndPlace(x)
        | Intent::Launch(x) => vec![x],
        Intent::Into(x, y)
        | Intent::Onto(x, y)
        | Intent::SideOf(x, _, y)
        | Intent::PushToward(x, y)
        | Intent::MoveToward(x, y)
        | Intent::Align(x, y)
        | Intent::NextTo(x, y) => vec![x, y],
        Intent::GatherInto(a, b, c) => vec![a, b, c],
        _ => Vec::new(),
    }
}

/// The predicate of an intent read against `g` (which names the drawer, catapult or cupboard).
pub fn predicate_of(intent: &Intent, g: &TextGraph) -> Result<Predicate, Unjudged> {
    let named = |kind: Kind, what: &'static str| {
        g.nodes.iter().find(|n| n.kind == kind).map(|n| n.name.clone()).ok_or(Unjudged::Missing(what))
    };
    let state = |kind: Kind, what: &'static str, is: &str| {
        Ok(changed(Predicate::State { object: named(kind, what)?, is: is.into() }))
    };
    let s = |x: &String| x.clone();
    let numbered = |x: &String| g.node(x).is_some_and(|n| n.name != n.base);
    if let Intent::Push(x, d) = intent
        && numbered(x)
    {
        let base = g.node(x).map(|n| n.base.clone()).unwrap_or_else(|| x.clone());
        return Ok(Predicate::InstancesMoved { objects: base, direction: d.vector(), at_least_m: MOVED_M, all: false });
    }
    if let Some(x) = named_objects(intent).into_iter().find(|x| numbered(x)) {
        return Err(Unjudged::Instance(x.clone()));
    }
    Ok(match intent {
        Intent::PickUp(x) => Predicate::Lifted { object: s(x), at_least_m: LIFTED_M },
        Intent::Into(x, c) => changed(Predicate::Inside { object: s(x), container: s(c) }),
        Intent::Onto(x, c) => changed(Predicate::OnTop { object: s(x), support: s(c) }),
        Intent::SideOf(x, d, r) => changed(Predicate::Side { object: s(x), side: side_word(*d).into(), of: s(r) }),
        Intent::TableSide(x, d) => {
            let (direction, beyond_m) = table_side(*d);
            changed(Predicate::Past { object: s(x), direction, beyond_m })
        }
        Intent::Push(x, d) => Predicate::Moved { object: s(x), direction: d.vector(), at_least_m: MOVED_M },
        Intent::PushToward(x, y) => {
            Predicate::MovedTowards { object: s(x), target: s(y), at_least_m: PUSHED_TOWARDS_M }
        }
        Intent::MoveToward(x, y) => Predicate::MovedTowards { object: s(x), target: s(y), at_least_m: MOVED_CLOSER_M },
        Intent::OpenDrawer => state(Kind::Drawer, "drawer", "open")?,
        Intent::CloseDrawer => state(Kind::Drawer, "drawer", "closed")?,
        Intent::OpenAndPlace(x) => {
            let drawer = named(Kind::Drawer, "drawer")?;
            changed(Predicate::All(vec![
                Predicate::State { object: drawer.clone(), is: "open".into() },
                Predicate::Inside { object: s(x), container: drawer },
            ]))
        }
        Intent::PressButton => state(Kind::Catapult, "catapult", "triggered")?,
        Intent::Launch(x) => Predicate::Launched { object: s(x), catapult: named(Kind::Catapult, "catapult")? },
        Intent::OpenDoor => state(Kind::Cupboard, "cupboard", "open")?,
        Intent::CloseDoor => state(Kind::Cupboard, "cupboard", "closed")?,
        Intent::OpenThenClose | Intent::CloseThenOpen | Intent::OpenThenCloseDoor | Intent::CloseThenOpenDoor => {
            return Err(Unjudged::NoEndState);
        }
        Intent::Align(x, r) => changed(Predicate::Aligned { object: s(x), with: s(r), within_m: ALIGNED_M }),
        Intent::NextTo(x, r) => changed(Predicate::NextTo { object: s(x), to: s(r), within_m: NEXT_TO_M }),
        Intent::GatherInto(a, b, c) => changed(Predicate::All(vec![
            Predicate::Inside { object: s(a), container: s(c) },
            Predicate::Inside { object: s(b), container: s(c) },
        ])),
        Intent::StackAll(base) => changed(Predicate::Stacked { objects: vec![s(base)] }),
        Intent::Arrange(a) => {
            if let Some(x) = arranged_objects(a).into_iter().find(|x| numbered(x)) {
                return Err(Unjudged::Instance(x.clone()));
            }
            arrangement_predicate(a, g)
        }
    })
}

/// The objects an arrangement names one by one (groups name none).
fn arranged_objects(a: &Arrangement) -> Vec<&String> {
    use Arrangement as A;
    match a {
        A::AwayFrom(x, y) | A::ToStartOf(x, y) | A::SameCoordinate(x, y, _) | A::Swap(x, y) | A::SideBySide(x, y) => {
            vec![x, y]
        }
        A::LineEnds(x, y, l) | A::SideBySideOn(x, y, l) | A::BothSides(x, y, l) | A::CloserThan(x, y, l) => {
            vec![x, y, l]
        }
        A::GatherNear(xs, r) => xs.iter().chain(std::iter::once(r)).collect(),
        A::Middles(ps) | A::Sort(ps) => ps.iter().flat_map(|(a, b)| [a, b]).collect(),
        A::Displace(x) => vec![x],
        _ => Vec::new(),
    }
}

/// "Gathered": every pair of centres within this, metres (appendix D's suites).
const GATHERED_M: f64 = 0.15;
/// "Near" a reference when gathered by it and its box is not in the graph, metres.
const GATHERED_NEAR_M: f64 = 0.25;
/// A line: centres within this of its axis, metres; neighbours at most `LINE_GAP_M` apart.
const LINE_M: f64 = 0.03;
const LINE_GAP_M: f64 = 0.1;

fn arrangement_predicate(a: &Arrangement, g: &TextGraph) -> Predicate {
    use Arrangement as A;
    let s = |x: &String| x.clone();
    match a {
        A::AwayFrom(x, r) => Predicate::FurtherFrom { object: s(x), from: s(r), at_least_m: MOVED_M },
        A::GatherNear(xs, r) => {
            let mut all = vec![Predicate::Gathered { objects: xs.clone(), within_m: GATHERED_M }];
            let near =
                g.node(r).map(|n| (100.0 * near_m(half_footprint(n))).round() / 100.0).unwrap_or(GATHERED_NEAR_M);
            all.extend(xs.iter().map(|x| Predicate::Near { object: s(x), to: s(r), within_m: near }));
            changed(Predicate::All(all))
        }
        A::ToStartOf(x, r) => Predicate::ToStartOf { object: s(x), of: s(r), within_m: MOVED_M },
        A::SameCoordinate(x, r, axis) => {
            changed(Predicate::SameCoordinate { object: s(x), and: s(r), axis: axis.word().into(), within_m: LINE_M })
        }
        A::Line(groups, direction) => changed(Predicate::Collinear {
            objects: groups.clone(),
            within_m: LINE_M,
            max_gap_m: if direction.is_some() { 0.12 } else { LINE_GAP_M },
            direction: *direction,
        }),
        A::Gather(groups) => changed(Predicate::Gathered { objects: groups.clone(), within_m: GATHERED_M }),
        A::Triangle(groups) => changed(Predicate::Triangle { objects: groups.clone(), max_side_m: 0.2 }),
        A::Corner(groups) => changed(Predicate::InCorner { objects: groups.clone(), within_m: 0.25 }),
        A::OntoEach(pairs) => changed(Predicate::All(
            pairs.iter().map(|(x, sup)| Predicate::AllOn { objects: vec![s(x)], support: vec![s(sup)] }).collect(),
        )),
        A::Displace(x) => Predicate::Displaced { object: s(x), at_least_m: MOVED_M },
        A::StackGroups(groups) => {
            changed(Predicate::All(groups.iter().map(|b| Predicate::Stacked { objects: vec![s(b)] }).collect()))
        }
        A::ColourStack(count) => changed(Predicate::ColourStack { count: *count }),
        A::AllTableSide(grp, d) => {
            Predicate::InstancesMoved { objects: s(grp), direction: d.vector(), at_least_m: MOVED_M, all: true }
        }
        A::AllSide(movers, d, refs) => {
            changed(Predicate::AllSide { objects: movers.clone(), side: side_word(*d).into(), of: refs.clone() })
        }
        A::FrontBack(front, back) => {
            let mut all = Vec::new();
            for (groups, direction) in [(front, [1.0, 0.0]), (back, [-1.0, 0.0])] {
                for b in groups {
                    all.push(Predicate::InstancesMoved { objects: s(b), direction, at_least_m: MOVED_M, all: true });
                }
            }
            all.push(Predicate::AllSide { objects: front.clone(), side: "front".into(), of: back.clone() });
            Predicate::All(all)
        }
        A::LineEnds(x, y, l) => changed(Predicate::LineEnds { object: s(x), and: s(y), line: s(l), within_m: MOVED_M }),
        A::SideBySideOn(x, y, l) => {
            changed(Predicate::SideBySideOn { object: s(x), and: s(y), line: s(l), within_m: 0.08 })
        }
        A::BothSides(x, y, l) => changed(Predicate::BothSides { object: s(x), and: s(y), line: s(l), within_m: 0.15 }),
        A::Middles(pairs) => changed(Predicate::All(
            pairs.iter().map(|(x, l)| Predicate::Near { object: s(x), to: s(l), within_m: 0.04 }).collect(),
        )),
        A::Swap(x, y) => Predicate::Swapped { object: s(x), and: s(y), within_m: 0.06 },
        A::Sort(pairs) => changed(Predicate::All(
            pairs.iter().map(|(x, c)| Predicate::Inside { object: s(x), container: s(c) }).collect(),
        )),
        A::SideBySide(x, y) => changed(Predicate::All(vec![
            Predicate::Gathered { objects: vec![s(x), s(y)], within_m: GATHERED_M },
            Predicate::SameCoordinate { object: s(x), and: s(y), axis: Axis::X.word().into(), within_m: 0.04 },
        ])),
        A::CloserThan(x, than, to) => changed(Predicate::Closer { object: s(x), than: s(than), to: s(to) }),
    }
}
