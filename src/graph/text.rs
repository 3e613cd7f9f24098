//! The scene graph as the LLM reads it, byte for byte the paper's format (docs/architecture.md §3).

use serde::{Deserialize, Serialize};

use super::SceneGraph;

/// How much of each node the text carries: the paper's Table 1 ablations.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum Detail {
    /// Name, state, position and box ranges.
    #[default]
    Full,
    /// Name, state and position (paper: "w/o bbox").
    NoBbox,
    /// Name and state only (paper: "w/o bbox & positions").
    NoBboxPosition,
}

/// Two decimals, and never "-0.00".
fn num(v: f64) -> String {
    let s = format!("{v:.2}");
    if s == "-0.00" { "0.00".to_string() } else { s }
}

impl SceneGraph {
    /// The text of the graph, ending with a newline.
    pub fn to_text(&self, detail: Detail) -> String {
        let mut s = String::from("  [Nodes]:\n");
        for n in &self.nodes {
            s.push_str("    - ");
            s.push_str(&n.name);
            if let Some(state) = &n.state {
                s.push_str(&format!(" ({state})"));
            }
            if detail != Detail::NoBboxPosition {
                let p = n.position;
                s.push_str(&format!(" -- position: [{}, {}, {}]", num(p[0]), num(p[1]), num(p[2])));
            }
            if detail == Detail::Full {
                let b = &n.bbox;
                s.push_str(&format!(
                    ", x_range: [{}, {}], y_range: [{}, {}], z_range: [{}, {}]",
                    num(b.min[0]),
                    num(b.max[0]),
                    num(b.min[1]),
                    num(b.max[1]),
                    num(b.min[2]),
                    num(b.max[2])
                ));
            }
            s.push('\n');
        }
        s.push_str("  [Edges]:\n");
        for e in &self.edges {
            s.push_str(&format!(
                "    - {} -> {} -> {}\n",
                self.nodes[e.from].name,
                e.relation.words(),
                self.nodes[e.to].name
            ));
        }
        s
    }
}
