//! The task phrases the scripted brain understands: read from words into an [`Intent`], and
//! proposed from a scene graph. It understands what it proposes and the task lists of the
//! paper's tables; anything else it declines.

use super::arrange::{Arrangement, Axis, parse as parse_arrangement};
use super::scene::{Kind, TextGraph, TextNode, base_name};

/// A direction on the table, in the shared frame (+x front, +y right).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Dir {
    /// −y.
    Left,
    /// +y.
    Right,
    /// +x.
    Front,
    /// −x.
    Rear,
}

impl Dir {
    /// The unit vector `[x, y]`.
    pub fn vector(self) -> [f64; 2] {
        match self {
            Dir::Left => [0.0, -1.0],
            Dir::Right => [0.0, 1.0],
            Dir::Front => [1.0, 0.0],
            Dir::Rear => [-1.0, 0.0],
        }
    }

    fn word(self) -> &'static str {
        match self {
            Dir::Left => "left",
            Dir::Right => "right",
            Dir::Front => "front",
            Dir::Rear => "rear",
        }
    }

    fn parse(w: &str) -> Option<Dir> {
        match w {
            "left" => Some(Dir::Left),
            "right" => Some(Dir::Right),
            "front" => Some(Dir::Front),
            "rear" | "back" | "behind" => Some(Dir::Rear),
            _ => None,
        }
    }
}

/// What a task asks for. Object fields are node names of the graph it was read against.
#[derive(Clone, Debug, PartialEq)]
pub enum Intent {
    /// Pick the object up and hold it.
    PickUp(String),
    /// Put the object into a container.
    Into(String, String),
    /// Put the object onto another.
    Onto(String, String),
    /// Put the object beside a reference, on the given side of it.
    SideOf(String, Dir, String),
    /// Put the object on one side of the table.
    TableSide(String, Dir),
    /// Push the object one way.
    Push(String, Dir),
    /// Push the object towards another.
    PushToward(String, String),
    /// Move the object closer to another.
    MoveToward(String, String),
    /// Open the drawer.
    OpenDrawer,
    /// Close the drawer.
    CloseDrawer,
    /// Open the drawer, then close it.
    OpenThenClose,
    /// Close the drawer, then open it.
    CloseThenOpen,
    /// Open the drawer and put the object in it.
    OpenAndPlace(String),
    /// Press the catapult's button.
    PressButton,
    /// Put the object on the catapult and fire it.
    Launch(String),
    /// Swing the cupboard's door open.
    OpenDoor,
    /// Swing the cupboard's door shut.
    CloseDoor,
    /// Open the cupboard, then close it.
    OpenThenCloseDoor,
    /// Close the cupboard, then open it.
    CloseThenOpenDoor,
    /// Line the object up with a reference along the reference's long axis.
    Align(String, String),
    /// Put the object right next to another.
    NextTo(String, String),
    /// Put two objects into a container.
    GatherInto(String, String, String),
    /// Stack every instance of a kind.
    StackAll(String),
    /// A multi-object arrangement, planned as a sequence of moves.
    Arrange(Arrangement),
}

fn clean(task: &str) -> String {
    let t: String = task
        .to_ascii_lowercase()
        .chars()
        .map(|c| if c.is_alphanumeric() || c == ' ' || c == '-' { c } else { ' ' })
        .collect();
    t.split_whitespace().collect::<Vec<_>>().join(" ")
}

/// The node an object phrase means: "the red block", "a red block", "red blocks", "the block",
/// "the open drawer".
pub(super) fn resolve<'a>(g: &'a TextGraph, phrase: &str) -> Option<&'a TextNode> {
    let mut p = phrase.trim();
    for art in ["the ", "a ", "an ", "one of the ", "open ", "closed "] {
        if let Some(r) = p.strip_prefix(art) {
            p = r.trim();
        }
    }
    let singular = p.strip_suffix("es").filter(|s| s.ends_with("box")).or_else(|| p.strip_suffix('s')).unwrap_or(p);
    for cand in [p, singular] {
        if let Some(n) = g.nodes.iter().find(|n| n.name == cand) {
            return Some(n);
        }
        if let Some(n) = g.nodes.iter().find(|n| n.base == cand) {
            return Some(n);
        }
    }
    g.nodes.iter().find(|n| n.base.ends_with(singular) && !matches!(n.kind, Kind::Handle | Kind::Button))
}

fn split2<'a>(s: &'a str, seps: &[&str]) -> Option<(&'a str, &'a str)> {
    seps.iter().filter_map(|sep| s.find(sep).map(|i| (&s[..i], &s[i + sep.len()..]))).min_by_key(|(a, _)| a.len())
}

/// Reads a task against a graph; `None` when the scripted brain does not understand it.
pub fn parse_intent(task: &str, g: &TextGraph) -> Option<Intent> {
    let t = clean(task);
    let name = |p: &str| resolve(g, p).map(|n| n.name.clone());
    let t = t.as_str();
    match t {
        "open the drawer" => return Some(Intent::OpenDrawer),
        "close the drawer" => return Some(Intent::CloseDrawer),
        "open the drawer and then close it" => return Some(Intent::OpenThenClose),
        "close the drawer and then open it again" => return Some(Intent::CloseThenOpen),
        "open the cupboard" | "open the cupboard door" => return Some(Intent::OpenDoor),
        "close the cupboard" | "close the cupboard door" => return Some(Intent::CloseDoor),
        "open the cupboard and then close it" => return Some(Intent::OpenThenCloseDoor),
        "close the cupboard and then open it again" => return Some(Intent::CloseThenOpenDoor),
        _ => {}
    }
    if t.starts_with("press the catapult button") {
        return Some(Intent::PressButton);
    }
    if let Some(r) = t.strip_prefix("open the drawer and place ").or_else(|| t.strip_prefix("open the drawer and put "))
    {
        let obj =
            r.strip_suffix(" inside it").or_else(|| r.strip_suffix(" in it")).or_else(|| r.strip_suffix(" into it"))?;
        return Some(Intent::OpenAndPlace(name(obj)?));
    }
    if let Some(r) = t.strip_prefix("pick up ") {
        return Some(Intent::PickUp(name(r)?));
    }
    if let Some(r) = t.strip_prefix("launch ") {
        let obj = r.strip_suffix(" using the catapult").or_else(|| r.strip_suffix(" with the catapult"))?;
        return Some(Intent::Launch(name(obj)?));
    }
    if let Some(a) = parse_arrangement(t, g) {
        return Some(Intent::Arrange(a));
    }
    if let Some(r) = t.strip_prefix("stack all the ").or_else(|| t.strip_prefix("stack all ")) {
        let kind = r.strip_suffix(" on top of each other").or_else(|| r.strip_suffix(" together")).unwrap_or(r);
        let base = base_name(&resolve(g, kind)?.name);
        return (g.instances(&base).len() > 1).then_some(Intent::StackAll(base));
    }
    if let Some(r) = t.strip_prefix("align ") {
        let (a, b) = split2(r, &[" with ", " and "])?;
        // Along a table axis: a line parallel to it, so the other coordinate is shared.
        for (suffix, shared) in [(" along the x-axis", Axis::Y), (" along the y-axis", Axis::X)] {
            if let Some(b) = b.strip_suffix(suffix) {
                return Some(Intent::Arrange(Arrangement::SameCoordinate(name(a)?, name(b)?, shared)));
            }
        }
        return Some(Intent::Align(name(a)?, name(b)?));
    }
    if let Some(r) = t.strip_prefix("gather ") {
        let (a, rest) = split2(r, &[" and "])?;
        let (b, c) = split2(rest, &[" into ", " in "])?;
        return Some(Intent::GatherInto(name(a)?, name(b)?, name(c)?));
    }
    if let Some(r) = t.strip_prefix("push ") {
        let (obj, to) = split2(r, &[" towards ", " toward ", " to "])?;
        let to = to.strip_prefix("the ").unwrap_or(to);
        if let Some(d) = Dir::parse(to.trim_end_matches(" side")) {
            return Some(Intent::Push(name(obj)?, d));
        }
        return Some(Intent::PushToward(name(obj)?, name(to)?));
    }
    for verb in ["move ", "place ", "put ", "stack "] {
        let Some(r) = t.strip_prefix(verb) else { continue };
        if let Some((obj, to)) = split2(
            r,
            &[
                " to the left side of ",
                " to the right side of ",
                " to the left of ",
                " to the right of ",
                " to the front of ",
                " to the rear of ",
                " to the back of ",
                " behind ",
            ],
        ) {
            let d = if r.contains("left") {
                Dir::Left
            } else if r.contains("right") {
                Dir::Right
            } else if r.contains("front") {
                Dir::Front
            } else {
                Dir::Rear
            };
            let reference = to.strip_prefix("the ").unwrap_or(to);
            if matches!(reference, "table" | "robot") {
                return Some(Intent::TableSide(name(obj)?, d));
            }
            return Some(Intent::SideOf(name(obj)?, d, name(to)?));
        }
        if let Some((obj, to)) = split2(r, &[" next to ", " beside "]) {
            return Some(Intent::NextTo(name(obj)?, name(to)?));
        }
        if let Some((obj, to)) = split2(r, &[" towards ", " toward ", " closer to "]) {
            return Some(Intent::MoveToward(name(obj)?, name(to)?));
        }
        if let Some((obj, to)) = split2(r, &[" into ", " inside ", " in "]) {
            let target = resolve(g, to)?;
            return target.kind.container().then(|| Some(Intent::Into(name(obj)?, target.name.clone()))).flatten();
        }
        if let Some((obj, to)) = split2(r, &[" onto ", " on top of ", " on "]) {
            return Some(Intent::Onto(name(obj)?, name(to)?));
        }
    }
    None
}

/// How a task names an object: by kind and count, never by numeric label.
fn phrase(g: &TextGraph, node: &TextNode) -> String {
    if g.instances(&node.base).len() > 1 { format!("a {}", node.base) } else { format!("the {}", node.base) }
}

/// Tasks that fit the scene, covering every primitive its objects allow, each with its words.
pub fn propose(g: &TextGraph) -> Vec<String> {
    let mut out: Vec<String> = Vec::new();
    let mut add = |s: String| {
        if !out.contains(&s) {
            out.push(s);
        }
    };
    let first_of_each = |pred: &dyn Fn(&TextNode) -> bool| -> Vec<&TextNode> {
        let mut seen = Vec::new();
        let mut v = Vec::new();
        for n in g.nodes.iter().filter(|n| pred(n)) {
            if !seen.contains(&n.base) {
                seen.push(n.base.clone());
                v.push(n);
            }
        }
        v
    };
    let pickables = first_of_each(&|n| n.kind.pickable());
    let pushables = first_of_each(&|n| n.kind.pushable());
    let drawer = g.nodes.iter().find(|n| n.kind == Kind::Drawer);
    let open = drawer.is_some_and(|d| d.state.as_deref() == Some("open"));
    let cupboard = g.nodes.iter().find(|n| n.kind == Kind::Cupboard);
    let catapult = g.nodes.iter().find(|n| n.kind == Kind::Catapult);
    let triggered = catapult.is_some_and(|c| c.state.as_deref() == Some("triggered"));
    for p in &pickables {
        let pp = phrase(g, p);
        add(format!("pick up {pp}"));
        for c in g.nodes.iter().filter(|c| c.kind.container() && c.kind != Kind::Drawer) {
            add(format!("move {pp} into the {}", c.base));
        }
        if drawer.is_some() && open {
            add(format!("move {pp} into the open drawer"));
        } else if drawer.is_some() {
            add(format!("open the drawer and place {pp} inside it"));
        }
        for s in g.nodes.iter().filter(|s| matches!(s.kind, Kind::Plate | Kind::Flat | Kind::Block) && s.base != p.base)
        {
            add(format!("move {pp} onto the {}", s.base));
        }
        // A side the object is not on already (both when the graph has no positions).
        if let Some(r) = pickables.iter().chain(&pushables).find(|r| r.base != p.base) {
            match (p.pos, r.pos) {
                (Some(a), Some(b)) if a[1] < b[1] => add(format!("move {pp} to the right of the {}", r.base)),
                (Some(_), Some(_)) => add(format!("move {pp} to the left of the {}", r.base)),
                _ => {
                    add(format!("move {pp} to the left of the {}", r.base));
                    add(format!("move {pp} to the right of the {}", r.base));
                }
            }
        }
        add(format!("move {pp} to the left side of the table"));
        if let Some(s) = g.nodes.iter().find(|s| s.kind == Kind::Stick && s.base != p.base) {
            add(format!("align {pp} with the {}", s.base));
        }
        if catapult.is_some() && !triggered && p.kind == Kind::Block {
            add(format!("launch {pp} using the catapult"));
        }
    }
    for p in &pushables {
        let pp = phrase(g, p);
        for d in [Dir::Right, Dir::Left, Dir::Front, Dir::Rear] {
            add(format!("push {pp} towards the {}", d.word()));
        }
        if let Some(d) = drawer.filter(|_| p.kind.pickable()) {
            add(format!("push {pp} towards the {}", d.base));
        }
    }
    for n in first_of_each(&|n| n.kind.pickable()) {
        if g.instances(&n.base).len() > 1 {
            add(format!("stack all the {}s on top of each other", n.base));
        }
    }
    if drawer.is_some() {
        if open {
            add("close the drawer".into());
            add("close the drawer and then open it again".into());
        } else {
            add("open the drawer".into());
            add("open the drawer and then close it".into());
        }
    }
    if catapult.is_some() && !triggered {
        add("press the catapult button to trigger the catapult".into());
    }
    if let Some(c) = cupboard {
        if c.state.as_deref() == Some("open") {
            add("close the cupboard".into());
            add("close the cupboard and then open it again".into());
        } else {
            add("open the cupboard".into());
            add("open the cupboard and then close it".into());
        }
    }
    out
}
