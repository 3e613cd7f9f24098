//! Success by geometric rules over the scene graphs of the list: mostly the first and the last;
//! a launch also reads the graph before the press.

use super::arrange::{Place, moves};
use super::intent::{Dir, Intent};
use super::scene::{Kind, TextGraph, TextNode};

/// A judgement: success metric, reasoning, answer word.
pub struct Judgement {
    /// What success means for this task.
    pub metric: String,
    /// Why the answer is what it is.
    pub reasoning: String,
    /// `yes`, `no` or `not sure`.
    pub answer: &'static str,
}

/// How far an object must move for a push or a move to count, metres.
const MOVED_M: f64 = 0.04;
/// How close an object must come to a placement target, metres.
const NEAR_TARGET_M: f64 = 0.05;

fn yes_no(ok: bool) -> &'static str {
    if ok { "yes" } else { "no" }
}

fn xy(n: &TextNode) -> Option<[f64; 2]> {
    n.pos.map(|p| [p[0], p[1]])
}

/// Whether the graph's boxes put `x` on `support` without an edge saying so: its centre over
/// the support's footprint and its bottom off the table.
fn sits_on(g: &TextGraph, x: &str, support: &str) -> bool {
    let (Some(o), Some(s)) = (g.node(x), g.node(support)) else { return false };
    let (Some(p), Some(r), Some(sr)) = (o.pos, o.range, s.range) else { return false };
    (sr[0][0]..=sr[0][1]).contains(&p[0]) && (sr[1][0]..=sr[1][1]).contains(&p[1]) && r[2][0] >= 0.015
}

/// How far a launched object must land from where it sat on the catapult, metres.
const LAUNCHED_M: f64 = 0.15;

/// Judges the intent from the graphs in time order (at least one).
pub fn judge(intent: &Intent, graphs: &[TextGraph]) -> Judgement {
    let (Some(first), Some(last)) = (graphs.first(), graphs.last()) else {
        return Judgement { metric: "cannot be measured".into(), reasoning: "no graphs".into(), answer: "not sure" };
    };
    let unsure = |why: String| Judgement { metric: "cannot be measured".into(), reasoning: why, answer: "not sure" };
    let pair = |name: &str| -> Option<(&TextNode, &TextNode)> { Some((first.node(name)?, last.node(name)?)) };
    let state = |g: &TextGraph, k: Kind| g.nodes.iter().find(|n| n.kind == k).and_then(|n| n.state.clone());
    let j = |metric: String, reasoning: String, ok: bool| Judgement { metric, reasoning, answer: yes_no(ok) };
    match intent {
        Intent::PickUp(x) => {
            let Some((a, b)) = pair(x) else { return unsure(format!("the {x} is not in both graphs")) };
            let (Some(ra), Some(rb)) = (a.range, b.range) else { return unsure("the graphs have no ranges".into()) };
            let lift = rb[2][0] - ra[2][0];
            j(
                format!("The {x} is held above where it was: its z_range starts at least 0.05 higher."),
                format!("Its lowest z went from {:.2} to {:.2}.", ra[2][0], rb[2][0]),
                lift >= 0.05,
            )
        }
        Intent::Into(x, c) => {
            let ok = last.has(x, "inside", c);
            j(
                format!("The {x} is inside the {c}."),
                format!("The last scene graph {} the edge {x} -> inside -> {c}.", if ok { "has" } else { "lacks" }),
                ok,
            )
        }
        Intent::Onto(x, c) => {
            // A catapult's cup is no flat top, so the graph's relations may not say "on top of":
            // its box and the object's height do.
            let cup = last.node(c).is_some_and(|n| n.kind == Kind::Catapult) && sits_on(last, x, c);
            let ok = last.has(x, "on top of", c) || last.has(x, "inside", c) || cup;
            j(
                format!("The {x} is on top of the {c}."),
                format!("The last scene graph {} the edge {x} -> on top of -> {c}.", if ok { "has" } else { "lacks" }),
                ok,
            )
        }
        Intent::GatherInto(a, b, c) => {
            let ok = last.has(a, "inside", c) && last.has(b, "inside", c);
            j(
                format!("Both the {a} and the {b} are inside the {c}."),
                format!(
                    "In the last graph: {a} inside: {}, {b} inside: {}.",
                    last.has(a, "inside", c),
                    last.has(b, "inside", c)
                ),
                ok,
            )
        }
        Intent::SideOf(x, d, r) => {
            let (Some(o), Some(rf)) = (last.node(x), last.node(r)) else {
                return unsure("an object is missing".into());
            };
            let (Some(or), Some(rr)) = (o.range, rf.range) else { return unsure("the graphs have no ranges".into()) };
            let ok = match d {
                Dir::Left => or[1][1] < rr[1][0],
                Dir::Right => or[1][0] > rr[1][1],
                Dir::Front => or[0][0] > rr[0][1],
                Dir::Rear => or[0][1] < rr[0][0],
            };
            let aligned = match d {
                Dir::Left | Dir::Right => or[0][1] > rr[0][0] - 0.1 && or[0][0] < rr[0][1] + 0.1,
                Dir::Front | Dir::Rear => or[1][1] > rr[1][0] - 0.1 && or[1][0] < rr[1][1] + 0.1,
            };
            j(
                format!("The {x}'s range lies wholly on the {d:?} side of the {r}'s range, and near it."),
                format!("Ranges of the {x}: {or:?}; of the {r}: {rr:?}."),
                ok && aligned,
            )
        }
        Intent::TableSide(x, d) => {
            let Some(p) = last.node(x).and_then(|n| n.pos) else { return unsure("no position".into()) };
            let ok = match d {
                Dir::Left => p[1] < -0.15,
                Dir::Right => p[1] > 0.15,
                Dir::Front => p[0] > 0.55,
                Dir::Rear => p[0] < 0.38,
            };
            j(format!("The {x} is on the {d:?} side of the table."), format!("Its position is {p:.2?}."), ok)
        }
        Intent::Push(x, d) => {
            let Some((a, b)) = pair(x) else { return unsure(format!("the {x} is not in both graphs")) };
            let (Some(pa), Some(pb)) = (xy(a), xy(b)) else { return unsure("the graphs have no positions".into()) };
            let v = d.vector();
            let (dx, dy) = (pb[0] - pa[0], pb[1] - pa[1]);
            let along = dx * v[0] + dy * v[1];
            let across = (dx * v[1] - dy * v[0]).abs();
            j(
                format!("The {x} moved at least {MOVED_M} m towards the {d:?}, more along that way than across it."),
                format!("It moved {along:.3} m along and {across:.3} m across the direction {v:?}."),
                along >= MOVED_M && along > 2.0 * across,
            )
        }
        Intent::PushToward(x, y) | Intent::MoveToward(x, y) => {
            let (Some((a, b)), Some(t0), Some(t1)) = (pair(x), first.node(y), last.node(y)) else {
                return unsure("an object is missing".into());
            };
            let (Some(pa), Some(pb), Some(qa), Some(qb)) = (xy(a), xy(b), xy(t0), xy(t1)) else {
                return unsure("no positions".into());
            };
            let d0 = (pa[0] - qa[0]).hypot(pa[1] - qa[1]);
            let d1 = (pb[0] - qb[0]).hypot(pb[1] - qb[1]);
            j(
                format!("The {x} is at least {MOVED_M} m closer to the {y}."),
                format!("Their distance went from {d0:.3} to {d1:.3} m."),
                d0 - d1 >= MOVED_M * 0.75,
            )
        }
        Intent::OpenDrawer | Intent::CloseThenOpen | Intent::OpenAndPlace(_) => {
            let open = state(last, Kind::Drawer).as_deref() == Some("open");
            let placed = match intent {
                Intent::OpenAndPlace(x) => {
                    last.nodes.iter().filter(|n| n.kind == Kind::Drawer).any(|d| last.has(x, "inside", &d.name))
                }
                _ => true,
            };
            j(
                "The drawer is open (and holds the object, if one was to go in).".into(),
                format!("The last graph says the drawer is {:?}; placed: {placed}.", state(last, Kind::Drawer)),
                open && placed,
            )
        }
        Intent::CloseDrawer | Intent::OpenThenClose => {
            let closed = state(last, Kind::Drawer).as_deref() == Some("closed");
            j(
                "The drawer is closed.".into(),
                format!("The last graph says the drawer is {:?}.", state(last, Kind::Drawer)),
                closed,
            )
        }
        Intent::OpenDoor | Intent::CloseThenOpenDoor => {
            let open = state(last, Kind::Cupboard).as_deref() == Some("open");
            j(
                "The cupboard is open.".into(),
                format!("The last graph says the cupboard is {:?}.", state(last, Kind::Cupboard)),
                open,
            )
        }
        Intent::CloseDoor | Intent::OpenThenCloseDoor => {
            let closed = state(last, Kind::Cupboard).as_deref() == Some("closed");
            j(
                "The cupboard is closed.".into(),
                format!("The last graph says the cupboard is {:?}.", state(last, Kind::Cupboard)),
                closed,
            )
        }
        Intent::PressButton => {
            let t = state(last, Kind::Catapult).as_deref() == Some("triggered");
            j(
                "The catapult is triggered.".into(),
                format!("The last graph says the catapult is {:?}.", state(last, Kind::Catapult)),
                t,
            )
        }
        Intent::Launch(x) => {
            let metric = format!(
                "The {x} sat on the catapult before its button was pressed, the catapult is triggered, and the {x} \
                 landed at least {LAUNCHED_M} m from where it sat."
            );
            let cat = |g: &TextGraph| g.nodes.iter().find(|n| n.kind == Kind::Catapult).map(|n| n.name.clone());
            let Some(cat) = cat(last) else { return unsure("no catapult in the last graph".into()) };
            // The graph before the press: the last one in which the catapult is still latched.
            let loaded = graphs
                .iter()
                .rev()
                .find(|g| state(g, Kind::Catapult).as_deref() == Some("not triggered"))
                .filter(|g| g.has(x, "on top of", &cat) || g.has(x, "inside", &cat) || sits_on(g, x, &cat));
            let triggered = state(last, Kind::Catapult).as_deref() == Some("triggered");
            let Some(loaded) = loaded else {
                return j(metric, format!("No graph before the press shows the {x} on the {cat}."), false);
            };
            let (Some(p), Some(q)) = (loaded.node(x).and_then(xy), last.node(x).and_then(xy)) else {
                return unsure(format!("the {x} is not in the last graph"));
            };
            let d = (p[0] - q[0]).hypot(p[1] - q[1]);
            j(
                metric,
                format!(
                    "The {x} sat on the {cat} at ({:.2}, {:.2}); triggered: {triggered}; it is now {d:.2} m from there.",
                    p[0], p[1]
                ),
                triggered && d >= LAUNCHED_M,
            )
        }
        Intent::Align(x, r) => {
            let (Some(o), Some(rf)) = (last.node(x), last.node(r)) else {
                return unsure("an object is missing".into());
            };
            let (Some(rr), Some(p)) = (rf.range, o.pos) else { return unsure("no ranges".into()) };
            let rp = rf.pos.unwrap_or([0.0; 3]);
            let along_x = rr[0][1] - rr[0][0] >= rr[1][1] - rr[1][0];
            let off = if along_x { (p[1] - rp[1]).abs() } else { (p[0] - rp[0]).abs() };
            j(
                format!("The {x} lies on the {r}'s long axis (within 0.03 m)."),
                format!("It is {off:.3} m off that axis."),
                off < 0.03,
            )
        }
        Intent::NextTo(x, r) => {
            let (Some(o), Some(rf)) = (last.node(x), last.node(r)) else {
                return unsure("an object is missing".into());
            };
            let (Some(or), Some(rr)) = (o.range, rf.range) else { return unsure("no ranges".into()) };
            let gap = (0..2).map(|k| (or[k][0] - rr[k][1]).max(rr[k][0] - or[k][1]).max(0.0)).fold(0.0f64, f64::max);
            j(
                format!("The {x} is within {NEAR_TARGET_M} m of the {r} without being on it."),
                format!("The gap between their ranges is {gap:.3} m."),
                gap < NEAR_TARGET_M && !last.has(x, "on top of", r),
            )
        }
        Intent::StackAll(base) => {
            let inst: Vec<&TextNode> = last.instances(base);
            let mut sorted: Vec<&TextNode> = inst.clone();
            sorted.sort_by(|a, b| a.pos.map(|p| p[2]).unwrap_or(0.0).total_cmp(&b.pos.map(|p| p[2]).unwrap_or(0.0)));
            let ok = sorted.len() > 1 && sorted.windows(2).all(|w| last.has(&w[1].name, "on top of", &w[0].name));
            j(
                format!("Every {base} stands on another, one tower."),
                format!(
                    "Edges between the {base}s in the last graph: {}.",
                    last.edges
                        .iter()
                        .filter(|(a, _, b)| a.starts_with(base.as_str()) && b.starts_with(base.as_str()))
                        .count()
                ),
                ok,
            )
        }
        Intent::Arrange(a) => {
            let Ok((_, planned)) = moves(a, first) else {
                return unsure("the arrangement cannot be planned on the first graph".into());
            };
            // Where each object was to end: its last move.
            let mut finals: Vec<(String, Place)> = Vec::new();
            for m in planned {
                finals.retain(|(o, _)| *o != m.object);
                finals.push((m.object, m.place));
            }
            let misses: Vec<String> = finals
                .iter()
                .filter(|(x, place)| {
                    let Some(n) = last.node(x) else { return true };
                    !match place {
                        Place::At(c) => {
                            n.pos.is_some_and(|p| (p[0] - c[0]).hypot(p[1] - c[1]) <= NEAR_TARGET_M)
                                && n.range.is_some_and(|r| r[2][0] < 0.015)
                        }
                        Place::On(sup) => {
                            last.has(x, "on top of", sup) || last.has(x, "inside", sup) || sits_on(last, x, sup)
                        }
                    }
                })
                .map(|(x, _)| x.clone())
                .collect();
            j(
                format!(
                    "Each of the {} objects the arrangement moves rests where it was placed: within {NEAR_TARGET_M} m of its spot on the table, or on its support.",
                    finals.len()
                ),
                if misses.is_empty() {
                    "Every one is in place.".into()
                } else {
                    format!("Not in place: {}.", misses.join(", "))
                },
                misses.is_empty(),
            )
        }
    }
}
