//! The scene graph read back from prompt text — the scripted brain sees exactly what an LLM
//! sees, nothing more.

use crate::sim::ObjectKind;

/// Object kinds the scripted brain recognises by name (longest nouns first).
const NOUNS: [(&str, Kind); 15] = [
    ("turbo airplane toy", Kind::Toy),
    ("airplane toy", Kind::Toy),
    ("bus toy", Kind::Toy),
    ("drawer handle", Kind::Handle),
    ("cupboard handle", Kind::DoorHandle),
    ("cupboard", Kind::Cupboard),
    ("catapult button", Kind::Button),
    ("catapult", Kind::Catapult),
    ("drawer", Kind::Drawer),
    ("block", Kind::Block),
    ("stick", Kind::Stick),
    ("bowl", Kind::Bowl),
    ("bin", Kind::Bin),
    ("plate", Kind::Plate),
    ("sticker", Kind::Flat),
];

/// What a node is, as far as its name tells.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// A block.
    Block,
    /// The stick.
    Stick,
    /// A toy.
    Toy,
    /// A bowl.
    Bowl,
    /// A bin.
    Bin,
    /// A plate.
    Plate,
    /// A sticker or a line.
    Flat,
    /// A drawer.
    Drawer,
    /// A drawer handle.
    Handle,
    /// A cupboard (its door swings on a hinge).
    Cupboard,
    /// A cupboard's handle.
    DoorHandle,
    /// A catapult.
    Catapult,
    /// A catapult button.
    Button,
    /// Something else.
    Other,
}

impl Kind {
    /// The simulator's kind of an object named so (parts and unknown names have none).
    fn object_kind(self) -> Option<ObjectKind> {
        match self {
            Kind::Block => Some(ObjectKind::Block),
            Kind::Stick => Some(ObjectKind::Stick),
            Kind::Toy => Some(ObjectKind::AirplaneToy),
            Kind::Bowl => Some(ObjectKind::Bowl),
            Kind::Bin => Some(ObjectKind::Bin),
            Kind::Plate => Some(ObjectKind::Plate),
            Kind::Flat => Some(ObjectKind::Sticker),
            Kind::Drawer => Some(ObjectKind::Drawer),
            Kind::Cupboard => Some(ObjectKind::Cupboard),
            Kind::Catapult => Some(ObjectKind::Catapult),
            Kind::Handle | Kind::DoorHandle | Kind::Button | Kind::Other => None,
        }
    }
    /// Can be picked up.
    pub fn pickable(self) -> bool {
        self.object_kind().is_some_and(ObjectKind::pickable)
    }
    /// Things go into it.
    pub fn container(self) -> bool {
        self.object_kind().is_some_and(ObjectKind::container)
    }
    /// Slides when pushed.
    pub fn pushable(self) -> bool {
        self.object_kind().is_some_and(ObjectKind::pushable)
    }
}

/// A node of the text.
#[derive(Clone, Debug, PartialEq)]
pub struct TextNode {
    /// Its full name (`red block 2`).
    pub name: String,
    /// The name without the instance number (`red block`).
    pub base: String,
    /// Its kind.
    pub kind: Kind,
    /// Its state words, if any.
    pub state: Option<String>,
    /// Its position, if the text has one.
    pub pos: Option<[f64; 3]>,
    /// Its ranges `[[xmin, xmax], [ymin, ymax], [zmin, zmax]]`, if the text has them.
    pub range: Option<[[f64; 2]; 3]>,
}

/// A graph read from text.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TextGraph {
    /// Nodes in text order.
    pub nodes: Vec<TextNode>,
    /// Edges `(a, relation, b)`.
    pub edges: Vec<(String, String, String)>,
}

fn numbers(s: &str) -> Vec<f64> {
    s.split(|c: char| !(c.is_ascii_digit() || c == '.' || c == '-')).filter_map(|t| t.parse().ok()).collect()
}

fn field<'a>(s: &'a str, name: &str) -> Option<&'a str> {
    let i = s.find(name)? + name.len();
    let rest = &s[i..];
    let open = rest.find('[')?;
    let close = rest[open..].find(']')? + open;
    Some(&rest[open + 1..close])
}

/// The kind a node name denotes.
pub fn kind_of(base: &str) -> Kind {
    NOUNS.iter().find(|(n, _)| base.ends_with(n)).map(|(_, k)| *k).unwrap_or(if base.ends_with("line") {
        Kind::Flat
    } else {
        Kind::Other
    })
}

/// The name without a trailing instance number.
pub fn base_name(name: &str) -> String {
    match name.rsplit_once(' ') {
        Some((b, n)) if !n.is_empty() && n.chars().all(|c| c.is_ascii_digit()) => b.to_string(),
        _ => name.to_string(),
    }
}

/// Parses the `[Nodes]:` / `[Edges]:` text of one graph.
pub fn parse_graph(text: &str) -> TextGraph {
    let mut g = TextGraph::default();
    let mut in_edges = false;
    for line in text.lines() {
        let t = line.trim();
        if t.starts_with("[Nodes]") {
            in_edges = false;
            continue;
        }
        if t.starts_with("[Edges]") {
            in_edges = true;
            continue;
        }
        let Some(item) = t.strip_prefix("- ") else { continue };
        if in_edges {
            let parts: Vec<&str> = item.split(" -> ").collect();
            if let [a, r, b] = parts.as_slice() {
                g.edges.push((a.trim().into(), r.trim().into(), b.trim().into()));
            }
            continue;
        }
        let (head, rest) = item.split_once(" -- ").unwrap_or((item, ""));
        let (name, state) = match head.split_once(" (") {
            Some((n, s)) => (n.trim().to_string(), Some(s.trim_end_matches(')').to_string())),
            None => (head.trim().to_string(), None),
        };
        let pos = field(rest, "position:").map(numbers).and_then(|v| (v.len() == 3).then(|| [v[0], v[1], v[2]]));
        let r = ["x_range:", "y_range:", "z_range:"].map(|f| field(rest, f).map(numbers));
        let range = match r {
            [Some(x), Some(y), Some(z)] if x.len() == 2 && y.len() == 2 && z.len() == 2 => {
                Some([[x[0], x[1]], [y[0], y[1]], [z[0], z[1]]])
            }
            _ => None,
        };
        let base = base_name(&name);
        g.nodes.push(TextNode { kind: kind_of(&base), base, name, state, pos, range });
    }
    g
}

impl TextGraph {
    /// The node with this full name.
    pub fn node(&self, name: &str) -> Option<&TextNode> {
        self.nodes.iter().find(|n| n.name == name)
    }

    /// The nodes with this base name, in order.
    pub fn instances(&self, base: &str) -> Vec<&TextNode> {
        self.nodes.iter().filter(|n| n.base == base).collect()
    }

    /// Whether the edge is there.
    pub fn has(&self, a: &str, relation: &str, b: &str) -> bool {
        self.edges.iter().any(|(x, r, y)| x == a && r == relation && y == b)
    }
}
