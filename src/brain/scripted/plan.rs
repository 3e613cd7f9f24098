//! Intents into primitive calls (the decomposition answer), with the geometry the graph text
//! gives.

use super::arrange::{Arrangement, Move, Place, moves};
use super::intent::{Dir, Intent};
use super::scene::{Kind, TextGraph, TextNode};
use crate::brain::primitive::PrimitiveCall;

/// Clearance between an object placed beside another and that other, metres.
const BESIDE_M: f64 = 0.04;
/// Clearance between an aligned object and the end of its reference: as small as is safe, since
/// the graph's boxes do not tell which way a reference is turned and the off-axis error grows
/// with the distance from its centre, metres.
const ALIGN_GAP_M: f64 = 0.008;

/// Sensed height under which a target is a flat marking on the table, metres.
const FLAT_MARKING_M: f64 = 0.01;

fn half_extent(n: &TextNode) -> [f64; 3] {
    n.range.map(|r| [0, 1, 2].map(|k| 0.5 * (r[k][1] - r[k][0]))).unwrap_or([0.02, 0.02, 0.02])
}

fn pos(n: &TextNode) -> [f64; 3] {
    n.pos.unwrap_or([0.45, 0.0, 0.02])
}

fn rng(n: &TextNode) -> [[f64; 2]; 3] {
    n.range.unwrap_or_else(|| {
        let p = pos(n);
        [[p[0] - 0.02, p[0] + 0.02], [p[1] - 0.02, p[1] + 0.02], [p[2] - 0.02, p[2] + 0.02]]
    })
}

/// Where an object goes when placed on the `d` side of `r`.
pub fn beside(obj: &TextNode, d: Dir, r: &TextNode) -> [f64; 3] {
    let (h, rr, rp) = (half_extent(obj), rng(r), pos(r));
    let z = h[2] + 0.005;
    match d {
        Dir::Left => [rp[0], rr[1][0] - h[1] - BESIDE_M, z],
        Dir::Right => [rp[0], rr[1][1] + h[1] + BESIDE_M, z],
        Dir::Front => [rr[0][1] + h[0] + BESIDE_M, rp[1], z],
        Dir::Rear => [rr[0][0] - h[0] - BESIDE_M, rp[1], z],
    }
}

/// Where an object goes to line up with a reference along its long axis.
pub fn aligned_spot(obj: &TextNode, r: &TextNode) -> [f64; 3] {
    let (h, rr, rp, op) = (half_extent(obj), rng(r), pos(r), pos(obj));
    let z = h[2] + 0.005;
    let along_x = rr[0][1] - rr[0][0] >= rr[1][1] - rr[1][0];
    let cands = if along_x {
        [[rr[0][1] + h[0] + ALIGN_GAP_M, rp[1], z], [rr[0][0] - h[0] - ALIGN_GAP_M, rp[1], z]]
    } else {
        [[rp[0], rr[1][1] + h[1] + ALIGN_GAP_M, z], [rp[0], rr[1][0] - h[1] - ALIGN_GAP_M, z]]
    };
    let reachable = |p: &[f64; 3]| (0.28..=0.72).contains(&p[0]) && p[1].abs() <= 0.45;
    let d = |p: &[f64; 3]| (p[0] - op[0]).hypot(p[1] - op[1]);
    let mut best = cands[0];
    for c in cands {
        if (reachable(&c), -d(&c)) > (reachable(&best), -d(&best)) {
            best = c;
        }
    }
    best
}

fn handle(g: &TextGraph) -> String {
    g.nodes
        .iter()
        .find(|n| n.kind == Kind::Handle)
        .or_else(|| g.nodes.iter().find(|n| n.kind == Kind::Drawer))
        .map(|n| n.name.clone())
        .unwrap_or_else(|| "drawer handle".into())
}

fn button(g: &TextGraph) -> String {
    g.nodes.iter().find(|n| n.kind == Kind::Button).map(|n| n.name.clone()).unwrap_or_else(|| "catapult button".into())
}

fn of_kind(g: &TextGraph, k: Kind, fallback: &str) -> String {
    g.nodes.iter().find(|n| n.kind == k).map(|n| n.name.clone()).unwrap_or_else(|| fallback.into())
}

/// The step that swings the cupboard's door open by its handle.
fn open_door(g: &TextGraph) -> PlanStep {
    (
        "open the cupboard".into(),
        vec![PrimitiveCall::RevoluteJointOpen(of_kind(g, Kind::DoorHandle, "cupboard handle"))],
    )
}

/// The step that swings the cupboard's door shut by its handle.
fn close_door(g: &TextGraph) -> PlanStep {
    (
        "close the cupboard".into(),
        vec![PrimitiveCall::RevoluteJointClose(of_kind(g, Kind::DoorHandle, "cupboard handle"))],
    )
}

/// One step of a scripted plan: its description and its calls.
pub type PlanStep = (String, Vec<PrimitiveCall>);

/// The steps of a multi-object arrangement: one pick-and-place per move (a closed drawer that
/// is to receive an object is opened first); or why it cannot be planned.
fn arrangement_steps(a: &Arrangement, g: &TextGraph) -> Result<(String, Vec<PlanStep>), String> {
    use PrimitiveCall as P;
    let (why, ms) = moves(a, g)?;
    let mut steps = Vec::new();
    let closed_drawer =
        |s: &str| g.node(s).is_some_and(|n| n.kind == Kind::Drawer && n.state.as_deref() == Some("closed"));
    if ms.iter().any(|m| matches!(&m.place, Place::On(s) if closed_drawer(s))) {
        steps.push(("open the drawer".to_string(), vec![P::PrismaticJointOpen(handle(g))]));
    }
    for Move { object, place } in &ms {
        let node = g.node(object).ok_or_else(|| format!("no {object} in the graph"))?;
        steps.push(match place {
            Place::At(c) => {
                let z = half_extent(node)[2] + 0.005;
                (
                    format!("move the {object} to ({:.2}, {:.2})", c[0], c[1]),
                    vec![P::Pick(object.clone()), P::PlaceAt([c[0], c[1], z])],
                )
            }
            Place::On(s) => {
                (format!("put the {object} on the {s}"), vec![P::Pick(object.clone()), P::PlaceOn(s.clone())])
            }
        });
    }
    Ok((why, steps))
}

/// The steps (description and calls) and a line of reasoning for an intent; or why the
/// scripted brain cannot plan it.
pub fn plan(intent: &Intent, g: &TextGraph) -> Result<(String, Vec<PlanStep>), String> {
    if let Intent::Arrange(a) = intent {
        return arrangement_steps(a, g);
    }
    basic_plan(intent, g).ok_or_else(|| "an object the task names has no position in the graph".to_string())
}

fn basic_plan(intent: &Intent, g: &TextGraph) -> Option<(String, Vec<PlanStep>)> {
    use PrimitiveCall as P;
    let node = |n: &str| g.node(n);
    let pick_place = |x: &str, t: &str| vec![P::Pick(x.into()), P::PlaceOn(t.into())];
    Some(match intent {
        Intent::PickUp(x) => {
            (format!("Pick grasps the {x} and lifts it."), vec![(format!("pick up the {x}"), vec![P::Pick(x.clone())])])
        }
        Intent::Into(x, c) | Intent::Onto(x, c) => (
            format!("Moving the {x} onto or into the {c} is a Pick of the {x} followed by a PlaceOn the {c}."),
            vec![(format!("move the {x} to the {c}"), pick_place(x, c))],
        ),
        Intent::SideOf(x, d, r) => {
            let p = beside(node(x)?, *d, node(r)?);
            (
                format!(
                    "The {d:?} side of the {r} is found from its range; the {x} goes {BESIDE_M} m beyond it, at {p:.2?}."
                ),
                vec![(format!("move the {x} beside the {r}"), vec![P::Pick(x.clone()), P::PlaceAt(p)])],
            )
        }
        Intent::TableSide(x, d) => {
            let (o, h) = (pos(node(x)?), half_extent(node(x)?));
            let p = match d {
                Dir::Left => [o[0], -0.30, h[2] + 0.005],
                Dir::Right => [o[0], 0.30, h[2] + 0.005],
                Dir::Front => [0.65, o[1], h[2] + 0.005],
                Dir::Rear => [0.32, o[1], h[2] + 0.005],
            };
            (
                format!(
                    "The {d:?} side of the table is where y (or x) is far from the middle; the {x} goes to {p:.2?}."
                ),
                vec![(format!("move the {x}"), vec![P::Pick(x.clone()), P::PlaceAt(p)])],
            )
        }
        Intent::Push(x, d) => (
            format!("Pushing towards the {d:?} is the direction {:?}; 0.1 m is a clear push.", d.vector()),
            vec![(format!("push the {x}"), vec![P::Push { object: x.clone(), direction: d.vector(), distance: 0.1 }])],
        ),
        Intent::PushToward(x, y) | Intent::MoveToward(x, y) => {
            let (a, b) = (node(x)?, node(y)?);
            let (pa, pb) = (pos(a), pos(b));
            let (dx, dy) = (pb[0] - pa[0], pb[1] - pa[1]);
            let dist = dx.hypot(dy).max(1e-6);
            let (ha, hb) = (half_extent(a), half_extent(b));
            // A flat marking (a line, a sticker) is no obstacle: the object may end over it.
            let target_reach = if 2.0 * hb[2] < FLAT_MARKING_M { 0.0 } else { hb[0].max(hb[1]) };
            let room = dist - ha[0].max(ha[1]) - target_reach - 0.03;
            let step = room.clamp(0.03, 0.12);
            let dir = [dx / dist, dy / dist];
            if matches!(intent, Intent::PushToward(..)) {
                (
                    format!("The direction from the {x} to the {y} is {dir:.2?}."),
                    vec![(
                        format!("push the {x} towards the {y}"),
                        vec![P::Push { object: x.clone(), direction: dir, distance: step }],
                    )],
                )
            } else {
                let p = [pa[0] + dir[0] * step, pa[1] + dir[1] * step, ha[2] + 0.005];
                (
                    format!("Moving the {x} {step:.2} m towards the {y} puts it at {p:.2?}."),
                    vec![(format!("move the {x} towards the {y}"), vec![P::Pick(x.clone()), P::PlaceAt(p)])],
                )
            }
        }
        Intent::OpenDrawer => (
            "A drawer opens by pulling its handle.".into(),
            vec![("open the drawer".into(), vec![P::PrismaticJointOpen(handle(g))])],
        ),
        Intent::CloseDrawer => (
            "A drawer closes by pushing its handle.".into(),
            vec![("close the drawer".into(), vec![P::PrismaticJointClose(handle(g))])],
        ),
        Intent::OpenThenClose => (
            "Open the drawer by its handle, then close it.".into(),
            vec![
                ("open the drawer".into(), vec![P::PrismaticJointOpen(handle(g))]),
                ("close the drawer".into(), vec![P::PrismaticJointClose(handle(g))]),
            ],
        ),
        Intent::CloseThenOpen => (
            "Close the drawer by its handle, then open it.".into(),
            vec![
                ("close the drawer".into(), vec![P::PrismaticJointClose(handle(g))]),
                ("open the drawer".into(), vec![P::PrismaticJointOpen(handle(g))]),
            ],
        ),
        Intent::OpenAndPlace(x) => (
            format!("The drawer is closed; open it first, then move the {x} into it."),
            vec![
                ("open the drawer".into(), vec![P::PrismaticJointOpen(handle(g))]),
                (format!("move the {x} into the drawer"), pick_place(x, &of_kind(g, Kind::Drawer, "drawer"))),
            ],
        ),
        Intent::PressButton => (
            "The catapult is triggered by pressing its button.".into(),
            vec![("press the button".into(), vec![P::Press(button(g))])],
        ),
        Intent::Launch(x) => (
            format!("To launch the {x}, put it on the catapult, then press the catapult button."),
            vec![
                (format!("put the {x} on the catapult"), pick_place(x, &of_kind(g, Kind::Catapult, "catapult"))),
                ("press the catapult button".into(), vec![P::Press(button(g))]),
            ],
        ),
        Intent::OpenDoor => {
            ("A cupboard's door swings open about its hinge, pulled by its handle.".into(), vec![open_door(g)])
        }
        Intent::CloseDoor => {
            ("A cupboard's door swings shut about its hinge, pushed by its handle.".into(), vec![close_door(g)])
        }
        Intent::CloseThenOpenDoor => {
            ("Swing the cupboard's door shut by its handle, then open again.".into(), vec![close_door(g), open_door(g)])
        }
        Intent::OpenThenCloseDoor => {
            ("Swing the cupboard's door open by its handle, then shut.".into(), vec![open_door(g), close_door(g)])
        }
        Intent::Align(x, r) => {
            let p = aligned_spot(node(x)?, node(r)?);
            (
                format!("Aligned means in line with the {r}'s long axis; the {x} goes just past its end, at {p:.2?}."),
                vec![(format!("align the {x}"), vec![P::Pick(x.clone()), P::PlaceAt(p)])],
            )
        }
        Intent::NextTo(x, r) => {
            let (o, rn) = (node(x)?, node(r)?);
            let right = beside(o, Dir::Right, rn);
            let p = if right[1] < 0.45 { right } else { beside(o, Dir::Left, rn) };
            (
                format!("Next to the {r} is just beside it, at {p:.2?}."),
                vec![(format!("move the {x} next to the {r}"), vec![P::Pick(x.clone()), P::PlaceAt(p)])],
            )
        }
        Intent::GatherInto(a, b, c) => {
            // A long object goes in last, through the middle; the other first, to one side of it,
            // so it lies on the container's floor and not on the long one.
            let long = |x: &str| node(x).is_some_and(|n| n.kind == Kind::Stick);
            let (first, last) = if long(a) && !long(b) { (b, a) } else { (a, b) };
            let (cn, fnode) = (node(c)?, node(first)?);
            let first_steps = match cn.range.filter(|_| long(last)) {
                Some(r) => {
                    let (cx, cy) = (0.5 * (r[0][0] + r[0][1]), 0.5 * (r[1][0] + r[1][1]));
                    let h = half_extent(fnode);
                    let z = r[2][0] + 0.012 + h[2] + 0.005;
                    // Across the container's short side, its wall and the object's half kept clear.
                    let p = if r[0][1] - r[0][0] >= r[1][1] - r[1][0] {
                        [cx, cy + (0.5 * (r[1][1] - r[1][0]) - 0.012 - h[1] - 0.01).max(0.0), z]
                    } else {
                        [cx + (0.5 * (r[0][1] - r[0][0]) - 0.012 - h[0] - 0.01).max(0.0), cy, z]
                    };
                    vec![P::Pick(first.clone()), P::PlaceAt(p)]
                }
                None => pick_place(first, c),
            };
            (
                format!("Both the {first} and the {last} go into the {c}, the {first} first, to one side."),
                vec![
                    (format!("move the {first} into the {c}"), first_steps),
                    (format!("move the {last} into the {c}"), pick_place(last, c)),
                ],
            )
        }
        Intent::StackAll(base) => {
            let inst = g.instances(base);
            let steps = inst
                .windows(2)
                .map(|w| (format!("stack the {} on the {}", w[1].name, w[0].name), pick_place(&w[1].name, &w[0].name)))
                .collect();
            (format!("Stack from the bottom up: each {base} goes on the previous one."), steps)
        }
        Intent::Arrange(_) => return None,
    })
}
