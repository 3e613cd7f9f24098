//! Multi-object tasks (appendix D's lines, stacks, gathers, sorts, swaps, "opposite ends", "side
//! by side", "away from", "closer to X than Y"): read from words into an [`Arrangement`], then
//! planned as a sequence of moves — each a Pick and a PlaceAt a spot chosen from the sensed free
//! space (reachable, on the table, clear of every other object's box as the plan has left it)
//! or a PlaceOn a support. A task whose spots cannot be found is declined with the reason.

use super::intent::Dir;
use super::scene::{Kind, TextGraph, TextNode};

/// A table axis.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Axis {
    /// Front–rear.
    X,
    /// Left–right.
    Y,
}

impl Axis {
    /// The predicate's word for it.
    pub fn word(self) -> &'static str {
        match self {
            Axis::X => "x",
            Axis::Y => "y",
        }
    }
}

/// A multi-object task. Groups are base names (`red block`: every instance); single objects
/// are node names.
#[derive(Clone, Debug, PartialEq)]
pub enum Arrangement {
    /// Move the object farther from the reference.
    AwayFrom(String, String),
    /// Put the objects together beside the reference.
    GatherNear(Vec<String>, String),
    /// Move the second object out of the way, then the first to where the second was.
    ToStartOf(String, String),
    /// Give the first object the second's coordinate on the axis.
    SameCoordinate(String, String, Axis),
    /// Every instance of the groups in one line (along the direction, if given).
    Line(Vec<String>, Option<[f64; 2]>),
    /// Every instance of the groups close together.
    Gather(Vec<String>),
    /// Every instance of the groups in a triangle.
    Triangle(Vec<String>),
    /// Every instance of the groups in one corner of the table.
    Corner(Vec<String>),
    /// Every instance of each first group onto an instance of its second group.
    OntoEach(Vec<(String, String)>),
    /// Move the object somewhere else.
    Displace(String),
    /// One stack per group.
    StackGroups(Vec<String>),
    /// A stack of this many blocks of different colours.
    ColourStack(usize),
    /// Every instance of the group moved towards that side of the table.
    AllTableSide(String, Dir),
    /// Every instance of the first groups beyond every instance of the second ones on that side.
    AllSide(Vec<String>, Dir, Vec<String>),
    /// The objects at the two ends of the line.
    LineEnds(String, String, String),
    /// The objects side by side on the line.
    SideBySideOn(String, String, String),
    /// The objects on opposite sides of the line.
    BothSides(String, String, String),
    /// Each object to the middle of its line.
    Middles(Vec<(String, String)>),
    /// The two objects trade places.
    Swap(String, String),
    /// Each object into its container.
    Sort(Vec<(String, String)>),
    /// The two objects side by side (the same distance from the robot).
    SideBySide(String, String),
    /// The object closer to the target than the other one is.
    CloserThan(String, String, String),
    /// The first groups to the front of the table, the second ones to the back.
    FrontBack(Vec<String>, Vec<String>),
}

/// Where a move puts its object.
#[derive(Clone, Debug, PartialEq)]
pub enum Place {
    /// On the table, centred here.
    At([f64; 2]),
    /// On (or into) this object.
    On(String),
}

/// One pick-and-place of a plan.
#[derive(Clone, Debug, PartialEq)]
pub struct Move {
    /// The object moved.
    pub object: String,
    /// Where it goes.
    pub place: Place,
}

/// The part of the table the arm places on, metres (x front, y right).
const REACH_X: [f64; 2] = [0.30, 0.70];
/// Placements keep |y| at most this, metres.
const REACH_Y: f64 = 0.42;
/// Free space kept between a placed object's box and every other box, metres.
const CLEARANCE_M: f64 = 0.02;
/// Neighbours in a line or a gathering, centre to centre, metres.
const SPACING_M: f64 = 0.075;
/// Centre to centre of two objects side by side on a line, metres.
const SIDE_BY_SIDE_M: f64 = 0.058;
/// The table top's corners (its extent in the default scene), metres.
const TABLE_CORNERS: [[f64; 2]; 4] = [[0.95, -0.6], [0.95, 0.6], [-0.3, -0.6], [-0.3, 0.6]];
/// How near a corner "in the corner" means (the suite's figure), metres.
const CORNER_M: f64 = 0.25;

/// The boxes on the table as the plan leaves them.
#[derive(Clone, Debug)]
struct Layout {
    items: Vec<(String, [f64; 2], [f64; 2])>,
}

fn footprint(n: &TextNode) -> Option<([f64; 2], [f64; 2])> {
    let r = n.range?;
    let c = n.pos.map(|p| [p[0], p[1]]).unwrap_or([0.5 * (r[0][0] + r[0][1]), 0.5 * (r[1][0] + r[1][1])]);
    Some((c, [0.5 * (r[0][1] - r[0][0]), 0.5 * (r[1][1] - r[1][0])]))
}

impl Layout {
    fn new(g: &TextGraph) -> Layout {
        // Handles and buttons stick out over the table: nothing is set down under them either.
        let solid = |n: &&TextNode| n.kind != Kind::Flat;
        let items =
            g.nodes.iter().filter(solid).filter_map(|n| footprint(n).map(|(c, h)| (n.name.clone(), c, h))).collect();
        Layout { items }
    }

    fn half(&self, name: &str) -> [f64; 2] {
        self.items.iter().find(|i| i.0 == name).map(|i| i.2).unwrap_or([0.025, 0.025])
    }

    fn at(&self, name: &str) -> Option<[f64; 2]> {
        self.items.iter().find(|i| i.0 == name).map(|i| i.1)
    }

    /// Whether `name`'s box fits centred at `c`: reachable and clear of every other box.
    fn free(&self, name: &str, c: [f64; 2]) -> bool {
        self.free_beside(name, c, None)
    }

    /// Like [`Layout::free`], but `partner` may touch it (two objects set side by side).
    fn free_beside(&self, name: &str, c: [f64; 2], partner: Option<&str>) -> bool {
        let h = self.half(name);
        let reach = (REACH_X[0]..=REACH_X[1]).contains(&c[0]) && c[1].abs() <= REACH_Y;
        reach
            && self.items.iter().filter(|i| i.0 != name && Some(i.0.as_str()) != partner).all(|(_, p, q)| {
                (c[0] - p[0]).abs() >= h[0] + q[0] + CLEARANCE_M || (c[1] - p[1]).abs() >= h[1] + q[1] + CLEARANCE_M
            })
    }

    /// The free spot nearest `want` (within 0.25 m, on rings 1 cm apart with points about
    /// 8 mm apart along each) that `accept` takes.
    fn spot_near(&self, name: &str, want: [f64; 2], accept: &dyn Fn([f64; 2]) -> bool) -> Option<[f64; 2]> {
        let mut cands = vec![want];
        for ring in 1..=25 {
            let r = 0.01 * ring as f64;
            for k in 0..(8 * ring) {
                let a = std::f64::consts::TAU * k as f64 / (8 * ring) as f64;
                cands.push([want[0] + r * a.cos(), want[1] + r * a.sin()]);
            }
        }
        cands.into_iter().find(|&c| accept(c) && self.free(name, c))
    }

    fn set(&mut self, name: &str, c: [f64; 2]) {
        if let Some(i) = self.items.iter_mut().find(|i| i.0 == name) {
            i.1 = c;
        }
    }
}

/// The moves so far and the layout they leave.
struct Planner {
    layout: Layout,
    moves: Vec<Move>,
}

impl Planner {
    fn put(&mut self, name: &str, c: [f64; 2]) {
        self.layout.set(name, c);
        self.moves.push(Move { object: name.into(), place: Place::At(c) });
    }

    /// Moves `name` to the free spot nearest `want` that `accept` takes (or says why not).
    fn put_near(&mut self, name: &str, want: [f64; 2], accept: &dyn Fn([f64; 2]) -> bool) -> Result<[f64; 2], String> {
        let c = self
            .layout
            .spot_near(name, want, accept)
            .ok_or_else(|| format!("no free reachable spot for the {name} near ({:.2}, {:.2})", want[0], want[1]))?;
        self.put(name, c);
        Ok(c)
    }

    fn on(&mut self, name: &str, support: &str) {
        if let Some(c) = self.layout.at(support) {
            self.layout.set(name, c);
        }
        self.moves.push(Move { object: name.into(), place: Place::On(support.into()) });
    }

    /// Several objects on free spots in a row from `start` along `dir` (unit), `SPACING_M`
    /// apart: the first row position (tried around `start`) where every spot is free.
    fn put_row(&mut self, names: &[String], start: [f64; 2], dir: [f64; 2]) -> Result<(), String> {
        let mut layout = self.layout.clone();
        // Lift the row's own objects out while the row is laid out, then place one by one.
        layout.items.retain(|i| !names.contains(&i.0));
        let gap =
            names.iter().map(|n| self.layout.half(n)).fold(0.0f64, |m, h| m.max(h[0].max(h[1]))) * 2.0 + CLEARANCE_M;
        let step = SPACING_M.max(gap);
        let spots = |o: [f64; 2]| -> Vec<[f64; 2]> {
            (0..names.len()).map(|k| [o[0] + dir[0] * step * k as f64, o[1] + dir[1] * step * k as f64]).collect()
        };
        let origin = (0..=40)
            .flat_map(|ring| {
                let r = 0.02 * ring as f64;
                let n = if ring == 0 { 1 } else { 6 * ring };
                (0..n).map(move |k| {
                    let a = std::f64::consts::TAU * k as f64 / n as f64;
                    [start[0] + r * a.cos(), start[1] + r * a.sin()]
                })
            })
            .find(|&o| {
                spots(o).iter().zip(names).all(|(s, n)| {
                    let mut probe = layout.clone();
                    probe.items.push((n.clone(), *s, self.layout.half(n)));
                    probe.free(n, *s)
                })
            })
            .ok_or_else(|| format!("no free row of {} spots on the table", names.len()))?;
        // Objects whose spot overlaps another row member's current box go after it has moved
        // (the row's own spots are apart by design, so members already placed do not block).
        let mut todo: Vec<(String, [f64; 2])> = names.iter().cloned().zip(spots(origin)).collect();
        let mut placed: Vec<String> = Vec::new();
        while !todo.is_empty() {
            let clear = |n: &str, s: [f64; 2]| {
                let mut probe = self.layout.clone();
                probe.items.retain(|i| !placed.contains(&i.0));
                probe.free(n, s)
            };
            // Two members on each other's spots would need a parking move: not planned.
            let k = todo
                .iter()
                .position(|(n, s)| clear(n, *s))
                .ok_or_else(|| "the row's objects stand on each other's spots".to_string())?;
            let (n, s) = todo.remove(k);
            self.put(&n, s);
            placed.push(n);
        }
        Ok(())
    }
}

fn unit(v: [f64; 2]) -> [f64; 2] {
    let n = v[0].hypot(v[1]).max(1e-9);
    [v[0] / n, v[1] / n]
}

fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

/// Every instance of the groups, in graph order.
fn members(g: &TextGraph, groups: &[String]) -> Vec<String> {
    g.nodes.iter().filter(|n| groups.contains(&n.base)).map(|n| n.name.clone()).collect()
}

/// The centre of the reachable table.
const MIDDLE: [f64; 2] = [0.5, 0.0];

/// A line object's ends (its long axis) from its box.
fn line_ends(g: &TextGraph, line: &str) -> Option<([f64; 2], [f64; 2])> {
    let r = g.node(line)?.range?;
    let c = [0.5 * (r[0][0] + r[0][1]), 0.5 * (r[1][0] + r[1][1])];
    Some(if r[0][1] - r[0][0] >= r[1][1] - r[1][0] {
        ([r[0][0], c[1]], [r[0][1], c[1]])
    } else {
        ([c[0], r[1][0]], [c[0], r[1][1]])
    })
}

/// How near the centre of a reference of this half footprint "near it" means: its half
/// diagonal and 12 cm, metres.
pub fn near_m(half: [f64; 2]) -> f64 {
    half[0].hypot(half[1]) + 0.12
}

/// The half footprint of a node from its box (2 cm each way without one).
pub fn half_footprint(n: &TextNode) -> [f64; 2] {
    footprint(n).map(|(_, h)| h).unwrap_or([0.02, 0.02])
}

/// The moves of an arrangement on the graph, and a line of reasoning; or why it cannot be done.
pub fn moves(a: &Arrangement, g: &TextGraph) -> Result<(String, Vec<Move>), String> {
    let mut p = Planner { layout: Layout::new(g), moves: Vec::new() };
    let at = |p: &Planner, n: &str| p.layout.at(n).ok_or_else(|| format!("the graph gives no position for the {n}"));
    let why = match a {
        Arrangement::AwayFrom(x, r) => {
            let (o, c) = (at(&p, x)?, at(&p, r)?);
            let d0 = dist(o, c);
            let u = unit([o[0] - c[0], o[1] - c[1]]);
            let want = [o[0] + 0.15 * u[0], o[1] + 0.15 * u[1]];
            let s = p.put_near(x, want, &|s| dist(s, c) >= d0 + 0.08)?;
            format!("Away from the {r} is along the line from it through the {x}; the {x} goes to {s:.2?}.")
        }
        Arrangement::GatherNear(xs, r) => {
            let [first_name, rest @ ..] = xs.as_slice() else { return Err("nothing to gather".into()) };
            let c = at(&p, r)?;
            let hr = p.layout.half(r);
            let u = unit([MIDDLE[0] - c[0], MIDDLE[1] - c[1]]);
            let reach = hr[0].max(hr[1]) + 0.06;
            let near = near_m(hr) - 0.01;
            let first = p.put_near(first_name, [c[0] + reach * u[0], c[1] + reach * u[1]], &|s| dist(s, c) <= near)?;
            for x in rest {
                p.put_near(x, first, &|s| dist(s, c) <= near && dist(s, first) <= 0.13)?;
            }
            format!("The objects go next to each other just beside the {r}, starting at {first:.2?}.")
        }
        Arrangement::ToStartOf(x, r) => {
            let target = at(&p, r)?;
            let u = unit([target[0] - MIDDLE[0], target[1] - MIDDLE[1] + 1e-6]);
            p.put_near(r, [target[0] + 0.15 * u[1], target[1] - 0.15 * u[0]], &|s| dist(s, target) >= 0.12)?;
            p.put_near(x, target, &|s| dist(s, target) <= 0.03)
                .map_err(|_| format!("the {x} does not fit where the {r} was"))?;
            format!("The {r} moves out of the way first; then the {x} goes where the {r} was, {target:.2?}.")
        }
        Arrangement::SameCoordinate(x, r, axis) => {
            let k = match axis {
                Axis::X => 0,
                Axis::Y => 1,
            };
            // The first object takes the second's coordinate; if it has no room there, the other way;
            // else both go to the nearest shared coordinate with room for both.
            let mut done = None;
            for (mover, keeper) in [(x, r), (r, x)] {
                let (o, c) = (at(&p, mover)?, at(&p, keeper)?);
                let mut want = o;
                want[k] = c[k];
                if let Some(s) = p.layout.spot_near(mover, want, &|s| (s[k] - want[k]).abs() <= 0.01) {
                    p.put(mover, s);
                    done = Some(format!(
                        "The {mover} takes the {keeper}'s {} coordinate: it goes to {s:.2?}.",
                        axis.word()
                    ));
                    break;
                }
            }
            if done.is_none() {
                let (o, c) = (at(&p, x)?, at(&p, r)?);
                let mid = 0.5 * (o[k] + c[k]);
                // Every reachable value of that coordinate, 2 cm apart, nearest the middle first.
                let (lo, hi) = match axis {
                    Axis::X => (REACH_X[0], REACH_X[1]),
                    Axis::Y => (-REACH_Y, REACH_Y),
                };
                let steps = ((hi - lo) / 0.02).floor() as usize;
                let mut values: Vec<f64> = (0..=steps).map(|i| lo + 0.02 * i as f64).collect();
                values.sort_by(|a, b| (a - mid).abs().total_cmp(&(b - mid).abs()));
                for v in values {
                    let mut trial = Planner { layout: p.layout.clone(), moves: Vec::new() };
                    let both = [(x, o), (r, c)].iter().all(|(name, from)| {
                        let mut want = *from;
                        want[k] = v;
                        trial.put_near(name, want, &|s| (s[k] - v).abs() <= 0.01).is_ok()
                    });
                    if both {
                        p.layout = trial.layout;
                        p.moves.extend(trial.moves);
                        done = Some(format!("Both go to {} = {v:.2}, where each has room.", axis.word()));
                        break;
                    }
                }
            }
            done.ok_or_else(|| format!("no {} coordinate has room for both objects", axis.word()))?
        }
        Arrangement::Line(groups, direction) => {
            let names = members(g, groups);
            if names.len() < 2 {
                return Err("a line needs at least two objects".into());
            }
            let dir = unit(direction.unwrap_or([0.0, 1.0]));
            let n = names.len() as f64;
            let start =
                [MIDDLE[0] - dir[0] * SPACING_M * (n - 1.0) / 2.0, MIDDLE[1] - dir[1] * SPACING_M * (n - 1.0) / 2.0];
            p.put_row(&names, start, dir)?;
            format!("The {} objects go in a row at least {SPACING_M} m apart along {dir:.2?}.", names.len())
        }
        Arrangement::Gather(groups) => {
            let names = members(g, groups);
            if names.len() < 2 {
                return Err("a gathering needs at least two objects".into());
            }
            // Two rows side by side, SPACING_M apart each way.
            let (a, b) = names.split_at(names.len().div_ceil(2));
            let start = [MIDDLE[0] - 0.04, MIDDLE[1] - SPACING_M * (a.len() as f64 - 1.0) / 2.0];
            p.put_row(a, start, [0.0, 1.0])?;
            if !b.is_empty() {
                let first = p.layout.at(&a[0]).unwrap_or(start);
                p.put_row(b, [first[0] + SPACING_M, first[1]], [0.0, 1.0])?;
            }
            format!("The {} objects go close together, two rows {SPACING_M} m apart.", names.len())
        }
        Arrangement::Triangle(groups) => {
            let names = members(g, groups);
            if !(3..=4).contains(&names.len()) {
                return Err(format!("a triangle of {} objects is not planned (3 or 4)", names.len()));
            }
            let r = 0.095;
            let corners: Vec<[f64; 2]> = [0.0f64, 120.0, 240.0]
                .iter()
                .map(|d| d.to_radians())
                .map(|t| [MIDDLE[0] + r * t.cos(), MIDDLE[1] + r * t.sin()])
                .chain(std::iter::once(MIDDLE))
                .collect();
            let mut todo: Vec<(String, [f64; 2])> = names.iter().cloned().zip(corners).collect();
            // Place in an order that keeps each corner clear when its object arrives.
            while !todo.is_empty() {
                let k = todo
                    .iter()
                    .position(|(n, s)| p.layout.free(n, *s))
                    .ok_or_else(|| "the triangle's corners around the middle of the table are not free".to_string())?;
                let (n, s) = todo.remove(k);
                p.put(&n, s);
            }
            format!(
                "Three objects at the corners of a triangle of side {:.2} m, any fourth in its middle.",
                r * 3f64.sqrt()
            )
        }
        Arrangement::Corner(_) => {
            let nearest = TABLE_CORNERS
                .iter()
                .map(|c| {
                    let q = [c[0].clamp(REACH_X[0], REACH_X[1]), c[1].clamp(-REACH_Y, REACH_Y)];
                    dist(*c, q)
                })
                .fold(f64::INFINITY, f64::min);
            return Err(format!(
                "every corner of the table top is beyond the arm's placing reach: the nearest reachable point is \
                 {nearest:.2} m from a corner, more than the {CORNER_M} m that 'in the corner' allows"
            ));
        }
        Arrangement::OntoEach(pairs) => {
            for (xs, ss) in pairs {
                let (objs, supports) = (members(g, std::slice::from_ref(xs)), members(g, std::slice::from_ref(ss)));
                if supports.is_empty() || objs.is_empty() {
                    return Err(format!("no {xs} or no {ss} in the scene"));
                }
                let flat = g.node(&supports[0]).is_some_and(|n| n.kind == Kind::Flat);
                if flat {
                    // Several objects share a flat support: side by side across it (declined when
                    // their centres would not stay on it).
                    for (k, o) in objs.iter().enumerate() {
                        let s = &supports[k % supports.len()];
                        let r = g.node(s).and_then(|n| n.range).ok_or_else(|| format!("no box for the {s}"))?;
                        let share = objs.len().div_ceil(supports.len());
                        let centre = [0.5 * (r[0][0] + r[0][1]), 0.5 * (r[1][0] + r[1][1])];
                        // Shared: side by side across the support's width, just clear of each other.
                        let c = if share == 1 {
                            centre
                        } else {
                            let slot = (k / supports.len()) as f64 - 0.5 * (share as f64 - 1.0);
                            // The narrowest box of any same-kind object is the best guess of its side
                            // (the others are turned).
                            let kind = g.node(o).map(|n| n.kind);
                            let side = g
                                .nodes
                                .iter()
                                .filter(|n| Some(n.kind) == kind)
                                .filter_map(|n| n.range.map(|r| (r[0][1] - r[0][0]).min(r[1][1] - r[1][0])))
                                .fold(f64::INFINITY, f64::min);
                            let w = side.min(0.1) + 0.004;
                            // Side by side, each centre must stay over the support: what is left
                            // either way must beat the placing accuracy (about 1 cm at that reach).
                            let room = 0.5 * (r[0][1] - r[0][0]) - 0.5 * (share as f64 - 1.0) * w;
                            if room < 0.01 {
                                return Err(format!(
                                    "{share} objects side by side on the {s} ({:.2} m across) leave their centres \
                                     {room:.3} m either way to stay on it, finer than the placing accuracy",
                                    r[0][1] - r[0][0]
                                ));
                            }
                            [centre[0] + slot * w, centre[1]]
                        };
                        p.put(o, c);
                    }
                } else {
                    if objs.len() > supports.len() {
                        return Err(format!("more {xs}s than {ss}s to put them on"));
                    }
                    for (o, s) in objs.iter().zip(&supports) {
                        p.on(o, s);
                    }
                }
            }
            "Each object goes onto its matching support.".into()
        }
        Arrangement::Displace(x) => {
            let o = at(&p, x)?;
            let u = unit([MIDDLE[0] - o[0] + 1e-6, MIDDLE[1] - o[1]]);
            let s = p.put_near(x, [o[0] + 0.12 * u[0], o[1] + 0.12 * u[1]], &|s| dist(s, o) >= 0.1)?;
            format!("Another location is a free spot at least 0.1 m away: {s:.2?}.")
        }
        Arrangement::StackGroups(groups) => {
            for grp in groups {
                let inst = members(g, std::slice::from_ref(grp));
                if inst.len() < 2 {
                    return Err(format!("one {grp} alone is not a stack"));
                }
                for w in inst.windows(2) {
                    p.on(&w[1], &w[0]);
                }
            }
            "Each group is stacked from the bottom up, each one on the previous.".into()
        }
        Arrangement::ColourStack(count) => {
            let mut colours: Vec<&TextNode> = Vec::new();
            for n in g.nodes.iter().filter(|n| n.kind == Kind::Block) {
                if !colours.iter().any(|c| c.base == n.base) {
                    colours.push(n);
                }
            }
            if colours.len() < *count {
                return Err(format!("the scene has blocks of {} colours, not {count}", colours.len()));
            }
            let names: Vec<String> = colours[..*count].iter().map(|n| n.name.clone()).collect();
            for w in names.windows(2) {
                p.on(&w[1], &w[0]);
            }
            format!("A stack of {count} blocks of different colours: {}.", names.join(", "))
        }
        Arrangement::AllTableSide(grp, d) => {
            let v = d.vector();
            for x in members(g, std::slice::from_ref(grp)) {
                let o = at(&p, &x)?;
                let want = [o[0] + 0.1 * v[0], o[1] + 0.1 * v[1]];
                p.put_near(&x, want, &|s| (s[0] - o[0]) * v[0] + (s[1] - o[1]) * v[1] >= 0.07)?;
            }
            format!("Every {grp} moves 0.1 m towards the {d:?}.")
        }
        Arrangement::AllSide(movers, d, refs) => {
            let others = members(g, refs);
            let boxes: Vec<[[f64; 2]; 3]> = others.iter().filter_map(|o| g.node(o).and_then(|n| n.range)).collect();
            if boxes.is_empty() {
                return Err(format!("the graph gives no box for any {}", refs.join(" or ")));
            }
            let v = d.vector();
            // The line past which the movers' centres must be: beyond every reference box.
            let bound = boxes
                .iter()
                .map(|r| match d {
                    Dir::Left => -r[1][0],
                    Dir::Right => r[1][1],
                    Dir::Front => r[0][1],
                    Dir::Rear => -r[0][0],
                })
                .fold(f64::NEG_INFINITY, f64::max);
            let along = |s: [f64; 2]| s[0] * v[0] + s[1] * v[1];
            for x in members(g, movers) {
                let o = at(&p, &x)?;
                let h = p.layout.half(&x);
                let margin = 0.03 + h[0].max(h[1]);
                if along(o) >= bound + margin {
                    continue;
                }
                let want = match d {
                    Dir::Left | Dir::Right => [o[0], (bound + margin + 0.02) * v[1]],
                    Dir::Front | Dir::Rear => [(bound + margin + 0.02) * v[0], o[1]],
                };
                p.put_near(&x, want, &|s| along(s) >= bound + margin)?;
            }
            format!("Every {} goes beyond every {} on the {d:?} side.", movers.join(" and "), refs.join(" and "))
        }
        Arrangement::LineEnds(a, b, line) => {
            let (e0, e1) = line_ends(g, line).ok_or_else(|| format!("no box for the {line}"))?;
            let inset = |e: [f64; 2], f: [f64; 2]| {
                let u = unit([f[0] - e[0], f[1] - e[1]]);
                [e[0] + 0.02 * u[0], e[1] + 0.02 * u[1]]
            };
            // The nearer end for the first object, the other for the second.
            let (s0, s1) = (inset(e0, e1), inset(e1, e0));
            let oa = at(&p, a)?;
            let (s0, s1) = if dist(oa, s0) <= dist(oa, s1) { (s0, s1) } else { (s1, s0) };
            for (x, s) in [(a, s0), (b, s1)] {
                if !p.layout.free(x, s) {
                    return Err(format!("the end of the {line} at {s:.2?} is not free for the {x}"));
                }
                p.put(x, s);
            }
            format!("The {line} runs from {e0:.2?} to {e1:.2?}; one object at each end.")
        }
        Arrangement::SideBySideOn(a, b, line) => {
            let (e0, e1) = line_ends(g, line).ok_or_else(|| format!("no box for the {line}"))?;
            let m = [0.5 * (e0[0] + e1[0]), 0.5 * (e0[1] + e1[1])];
            let u = unit([e1[0] - e0[0], e1[1] - e0[1]]);
            // Close enough that both centres stay well within the task's 8 cm.
            let gap = 0.5 * SIDE_BY_SIDE_M;
            for (x, other, s) in
                [(a, b, [m[0] - gap * u[0], m[1] - gap * u[1]]), (b, a, [m[0] + gap * u[0], m[1] + gap * u[1]])]
            {
                if !p.layout.free_beside(x, s, Some(other)) {
                    return Err(format!("the middle of the {line} is not free for the {x}"));
                }
                p.put(x, s);
            }
            format!("Side by side on the {line}: {SIDE_BY_SIDE_M} m apart around its middle {m:.2?}.")
        }
        Arrangement::BothSides(a, b, line) => {
            let (e0, e1) = line_ends(g, line).ok_or_else(|| format!("no box for the {line}"))?;
            let m = [0.5 * (e0[0] + e1[0]), 0.5 * (e0[1] + e1[1])];
            let u = unit([e1[0] - e0[0], e1[1] - e0[1]]);
            let n = [-u[1], u[0]];
            for (x, side) in [(a, 1.0), (b, -1.0)] {
                let h = p.layout.half(x);
                let off = side * (h[0].max(h[1]) + 0.04);
                let want = [m[0] + off * n[0], m[1] + off * n[1]];
                let ok = move |s: [f64; 2]| {
                    let d = (s[0] - m[0]) * n[0] + (s[1] - m[1]) * n[1];
                    let t = (s[0] - m[0]) * u[0] + (s[1] - m[1]) * u[1];
                    d * side >= 0.04 && d.abs() <= 0.12 && t.abs() <= 0.1
                };
                p.put_near(x, want, &ok)?;
            }
            format!("One object on each side of the {line}'s long axis, beside its middle {m:.2?}.")
        }
        Arrangement::Middles(pairs) => {
            for (x, line) in pairs {
                let (e0, e1) = line_ends(g, line).ok_or_else(|| format!("no box for the {line}"))?;
                let m = [0.5 * (e0[0] + e1[0]), 0.5 * (e0[1] + e1[1])];
                p.put_near(x, m, &|s| dist(s, m) <= 0.02)?;
            }
            "Each object goes to the middle of its line.".into()
        }
        Arrangement::Swap(a, b) => {
            let (pa, pb) = (at(&p, a)?, at(&p, b)?);
            let side = unit([pb[1] - pa[1], pa[0] - pb[0]]);
            let mid = [0.5 * (pa[0] + pb[0]) + 0.14 * side[0], 0.5 * (pa[1] + pb[1]) + 0.14 * side[1]];
            p.put_near(a, mid, &|s| dist(s, pa) >= 0.1 && dist(s, pb) >= 0.1)?;
            p.put_near(b, pa, &|s| dist(s, pa) <= 0.03)
                .map_err(|_| format!("the {b} does not fit where the {a} was"))?;
            p.put_near(a, pb, &|s| dist(s, pb) <= 0.03)
                .map_err(|_| format!("the {a} does not fit where the {b} was"))?;
            format!("The {a} waits aside, the {b} takes its place {pa:.2?}, then the {a} goes to {pb:.2?}.")
        }
        Arrangement::Sort(pairs) => {
            for (x, c) in pairs {
                p.on(x, c);
            }
            "Each object goes into its container, one after the other.".into()
        }
        Arrangement::SideBySide(a, b) => {
            let (pa, pb) = (at(&p, a)?, at(&p, b)?);
            let (ha, hb) = (p.layout.half(a), p.layout.half(b));
            let off = ha[1] + hb[1] + 0.04;
            let side = if pa[1] <= pb[1] { -1.0 } else { 1.0 };
            let s =
                p.put_near(a, [pb[0], pb[1] + side * off], &|s| (s[0] - pb[0]).abs() <= 0.01 && dist(s, pb) <= 0.14)?;
            format!("Side by side is the same distance from the robot, next to each other: the {a} goes to {s:.2?}.")
        }
        Arrangement::CloserThan(x, than, to) => {
            let (o, t, c) = (at(&p, x)?, at(&p, than)?, at(&p, to)?);
            let limit = dist(t, c) - 0.06;
            let hc = p.layout.half(to);
            let u = unit([o[0] - c[0], o[1] - c[1]]);
            let reach = hc[0].max(hc[1]) + 0.08;
            let s = p.put_near(x, [c[0] + reach * u[0], c[1] + reach * u[1]], &|s| dist(s, c) <= limit)?;
            format!("The {than} is {:.2} m from the {to}; the {x} goes to {s:.2?}, nearer.", dist(t, c))
        }
        Arrangement::FrontBack(front, back) => {
            // Each moves its way by at least MOVE_M and past the band of its side; the reach's edge
            // stands in for the band when the object is near it, and an object that cannot move
            // MOVE_M its way within the reach makes the task unplannable.
            const MOVE_M: f64 = 0.055;
            for (group, sign) in [(back, -1.0), (front, 1.0)] {
                for x in members(g, group) {
                    let o = at(&p, &x)?;
                    let (band, edge) = if sign < 0.0 { (0.37, REACH_X[0]) } else { (0.6, REACH_X[1]) };
                    let moved = o[0] + sign * MOVE_M;
                    let bound = if sign < 0.0 { moved.min(band) } else { moved.max(band) };
                    if (bound - edge) * sign > 0.0 {
                        return Err(format!(
                            "the {x} cannot move {MOVE_M} m to the {} within the arm's reach",
                            if sign < 0.0 { "back" } else { "front" }
                        ));
                    }
                    let want = [bound + sign * 0.02, o[1]];
                    let want = [want[0].clamp(REACH_X[0], REACH_X[1]), want[1]];
                    p.put_near(&x, want, &|s| (s[0] - bound) * sign >= 0.0)?;
                }
            }
            format!(
                "The {} go to the front (x >= 0.6 m), the {} to the back (x <= 0.37 m).",
                front.join(" and "),
                back.join(" and ")
            )
        }
    };
    if p.moves.is_empty() {
        return Err("the scene already is that way: nothing to move".into());
    }
    Ok((why, p.moves))
}

/// The group a phrase means ("all the red blocks", "the blue blocks"): a base name with at
/// least one instance.
fn group(g: &TextGraph, phrase: &str) -> Option<String> {
    let mut p = phrase.trim();
    for art in ["all of the ", "all the ", "all ", "the "] {
        if let Some(r) = p.strip_prefix(art) {
            p = r.trim();
        }
    }
    let singular = p.strip_suffix("es").filter(|s| s.ends_with("box")).or_else(|| p.strip_suffix('s')).unwrap_or(p);
    [p, singular].into_iter().find(|b| !g.instances(b).is_empty()).map(str::to_string)
}

/// "the A and the B" as two node names.
fn pair(g: &TextGraph, phrase: &str) -> Option<(String, String)> {
    let (a, b) = phrase.split_once(" and ")?;
    Some((object(g, a)?, object(g, b)?))
}

fn object(g: &TextGraph, phrase: &str) -> Option<String> {
    super::intent::resolve(g, phrase).map(|n| n.name.clone())
}

/// Reads a multi-object task (`t` cleaned: lower case, words); `None` when it is not one.
pub fn parse(t: &str, g: &TextGraph) -> Option<Arrangement> {
    use Arrangement as A;
    let blocks: Vec<String> = {
        let mut v: Vec<String> = Vec::new();
        for n in g.nodes.iter().filter(|n| n.kind == Kind::Block) {
            if !v.contains(&n.base) {
                v.push(n.base.clone());
            }
        }
        v
    };
    if let Some(r) = t.strip_prefix("swap the positions of ").or_else(|| t.strip_prefix("swap ")) {
        let (a, b) = pair(g, r)?;
        return Some(A::Swap(a, b));
    }
    if let Some(r) = t.strip_prefix("sort the objects by moving ").or_else(|| t.strip_prefix("sort ")) {
        let r = r.strip_suffix(" respectively")?;
        let (objs, conts) = r.split_once(" into ")?;
        let ((a, b), (c, d)) = (pair(g, objs)?, pair(g, conts)?);
        return Some(A::Sort(vec![(a, c), (b, d)]));
    }
    if let Some(r) = t.strip_prefix("stack ").and_then(|r| r.strip_suffix(" blocks of different colors")) {
        let n = match r {
            "two" => 2,
            "three" => 3,
            "four" => 4,
            _ => return None,
        };
        return Some(A::ColourStack(n));
    }
    if t == "stack all blocks of the same color together" || t == "stack the blocks of each color" {
        let groups: Vec<String> = blocks.iter().filter(|b| g.instances(b).len() > 1).cloned().collect();
        return (!groups.is_empty()).then_some(A::StackGroups(groups));
    }
    if let Some(r) = t.strip_prefix("arrange ") {
        if let Some(grp) = r.strip_suffix(" in a straight line").or_else(|| r.strip_suffix(" in a line")) {
            return Some(A::Line(vec![group(g, grp)?], None));
        }
        if let Some(grp) = r.strip_suffix(" in a triangle shape").or_else(|| r.strip_suffix(" in a triangle")) {
            return Some(A::Triangle(vec![group(g, grp)?]));
        }
        if let Some((grp, rest)) = r.split_once(" in a diagonal line") {
            let dir = match rest {
                " from the front left to the back right" | " from the back right to the front left" => [1.0, -1.0],
                " from the front right to the back left" | " from the back left to the front right" => [1.0, 1.0],
                _ => return None,
            };
            return Some(A::Line(vec![group(g, grp)?], Some(dir)));
        }
        if let Some(ab) = r.strip_suffix(" side by side") {
            let (a, b) = pair(g, ab)?;
            return Some(A::SideBySide(a, b));
        }
        return None;
    }
    if let Some(r) = t.strip_prefix("gather ") {
        if let Some(grp) = r.strip_suffix(" together").filter(|x| x.starts_with("all ")) {
            return Some(A::Gather(vec![group(g, grp)?]));
        }
        let (objs, near) = r.split_once(" near ")?;
        let objs = objs.strip_suffix(" together").unwrap_or(objs);
        let (a, b) = pair(g, objs)?;
        return Some(A::GatherNear(vec![a, b], object(g, near)?));
    }
    for verb in ["move ", "place ", "put "] {
        let Some(r) = t.strip_prefix(verb) else { continue };
        if r == "the blocks on the corresponding colored stickers" || r == "the blocks onto the stickers of their color"
        {
            let pairs: Vec<(String, String)> = blocks
                .iter()
                .filter_map(|b| {
                    let sticker = format!("{} sticker", b.strip_suffix(" block")?);
                    (!g.instances(&sticker).is_empty()).then(|| (b.clone(), sticker))
                })
                .collect();
            return (!pairs.is_empty()).then_some(A::OntoEach(pairs));
        }
        if let Some(line) = r.strip_prefix("the blocks on both sides of ") {
            let [a, b] = blocks.as_slice() else { return None };
            let (a, b) = (g.instances(a).first()?.name.clone(), g.instances(b).first()?.name.clone());
            return Some(A::BothSides(a, b, object(g, line)?));
        }
        if let Some((x, r)) = r.split_once(" away from ") {
            return Some(A::AwayFrom(object(g, x)?, object(g, r)?));
        }
        if let Some(x) = r.strip_suffix(" to a different location").or_else(|| r.strip_suffix(" somewhere else")) {
            return Some(A::Displace(object(g, x)?));
        }
        if let Some((x, y)) = r.split_once(" to the position of ") {
            return Some(A::ToStartOf(object(g, x)?, object(g, y)?));
        }
        if let Some((ab, axis)) = r.split_once(" to the same ") {
            let axis = match axis {
                "y-coordinate" | "y coordinate" => Axis::Y,
                "x-coordinate" | "x coordinate" => Axis::X,
                _ => return None,
            };
            let (a, b) = pair(g, ab)?;
            return Some(A::SameCoordinate(a, b, axis));
        }
        if let Some((x, rest)) = r.split_once(" to a position that is closer to ") {
            let (to, than) = rest.split_once(" than ")?;
            return Some(A::CloserThan(object(g, x)?, object(g, than)?, object(g, to)?));
        }
        if let Some((ab, line)) =
            r.split_once(" on opposite ends of ").or_else(|| r.split_once(" to opposite ends of "))
        {
            let (a, b) = pair(g, ab)?;
            return Some(A::LineEnds(a, b, object(g, line)?));
        }
        if let Some((ab, line)) = r.split_once(" side by side on ") {
            let (a, b) = pair(g, ab)?;
            return Some(A::SideBySideOn(a, b, object(g, line)?));
        }
        if let Some((ab, lines)) = r.split_once(" to the middle of ") {
            let lines = lines.strip_suffix(" respectively")?;
            let ((a, b), (la, lb)) = (pair(g, ab)?, pair(g, lines)?);
            return Some(A::Middles(vec![(a, la), (b, lb)]));
        }
        if let Some((front, back)) = r.split_once(" to the front and ") {
            let back = back.strip_suffix(" to the back")?;
            // A group, or one object by its base name (what the moves and the truth count).
            let grp = |p: &str| {
                if p.starts_with("all ") { group(g, p) } else { super::intent::resolve(g, p).map(|n| n.base.clone()) }
            };
            return Some(A::FrontBack(vec![grp(front)?], vec![grp(back)?]));
        }
        if !r.starts_with("all ") {
            continue;
        }
        if let Some(grp) = r.strip_suffix(" to the corner") {
            return Some(A::Corner(vec![group(g, grp)?]));
        }
        for (side, d) in [("left", Dir::Left), ("right", Dir::Right), ("front", Dir::Front), ("rear", Dir::Rear)] {
            for robot in [format!(" to the {side} side of the robot"), format!(" to the {side} side of the table")] {
                if let Some(grp) = r.strip_suffix(robot.as_str()) {
                    return Some(A::AllTableSide(group(g, grp)?, d));
                }
            }
            if let Some((grp, refs)) = r.split_once(format!(" to the {side} of ").as_str()) {
                return Some(A::AllSide(vec![group(g, grp)?], d, vec![group(g, refs)?]));
            }
        }
        if let Some((grp, sup)) = r.split_once(" on top of ").or_else(|| r.split_once(" onto ")) {
            return Some(A::OntoEach(vec![(group(g, grp)?, group(g, sup)?)]));
        }
    }
    None
}
