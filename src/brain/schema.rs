//! The JSON schemas of the three stages' answers (`--llm-format json`), written as JSON text in
//! the order the model should write (reasoning before the answer: a grammar built from the
//! schema makes the model write the properties in this order). Every object lists all its
//! properties as required and allows no others, as OpenAI's strict mode asks.

use super::primitive::{PRIMITIVE_NAMES, acts_on};
use crate::graph::SceneGraph;

/// A JSON string literal.
fn lit(s: &str) -> String {
    serde_json::to_string(s).unwrap_or_else(|_| "\"\"".into())
}

/// An object schema with these properties, in this order, all required.
fn object(props: &[(&str, String)]) -> String {
    let body: Vec<String> = props.iter().map(|(k, v)| format!("{}:{v}", lit(k))).collect();
    let required: Vec<String> = props.iter().map(|(k, _)| lit(k)).collect();
    format!(
        r#"{{"type":"object","properties":{{{}}},"required":[{}],"additionalProperties":false}}"#,
        body.join(","),
        required.join(",")
    )
}

fn array(items: &str) -> String {
    format!(r#"{{"type":"array","items":{items}}}"#)
}

fn string() -> String {
    r#"{"type":"string"}"#.into()
}

fn one_of_words<S: AsRef<str>>(words: &[S]) -> String {
    let w: Vec<String> = words.iter().map(|s| lit(s.as_ref())).collect();
    format!(r#"{{"type":"string","enum":[{}]}}"#, w.join(","))
}

/// The proposal: `{"tasks": [string]}`.
pub fn proposal() -> String {
    object(&[("tasks", array(&string()))])
}

/// A push direction: one of the eight compass directions of the table plane (+x front, +y right),
/// so that a model cannot write the zero vector or a position where a direction goes.
fn directions() -> String {
    let d = std::f64::consts::FRAC_1_SQRT_2;
    let dirs = [[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0], [d, d], [d, -d], [-d, d], [-d, -d]];
    let items: Vec<String> = dirs.iter().map(|[x, y]| format!("[{x:.2},{y:.2}]")).collect();
    format!(r#"{{"enum":[{}]}}"#, items.join(","))
}

/// The decomposition: `{"reasoning", "subtasks": [{"description", "calls": [{"primitive", "args"}]}]}`.
/// Each call is one of the primitives' shapes, its arguments a tuple: an object name taken from
/// this graph's nodes that the primitive can act on (an enum, so the model can neither invent an
/// object nor pick one the primitive refuses), `[x, y, z]` for `PlaceAt`, `object, direction,
/// distance` for `Push` (one of eight directions). A primitive with nothing to act on in this scene is left out.
pub fn decomposition(graph: &SceneGraph) -> String {
    let number = r#"{"type":"number"}"#;
    let numbers = |n: usize| format!(r#"{{"type":"array","items":{number},"minItems":{n},"maxItems":{n}}}"#);
    let tuple = |items: &[String]| {
        format!(
            r#"{{"type":"array","prefixItems":[{}],"minItems":{n},"maxItems":{n}}}"#,
            items.join(","),
            n = items.len()
        )
    };
    let mut shapes = Vec::new();
    for name in PRIMITIVE_NAMES {
        let args = if name == "PlaceAt" {
            tuple(&[numbers(3)])
        } else {
            let objects: Vec<&str> =
                graph.nodes.iter().filter(|n| acts_on(name, n.kind, n.is_part)).map(|n| n.name.as_str()).collect();
            if objects.is_empty() {
                continue;
            }
            let object = one_of_words(&objects);
            if name == "Push" { tuple(&[object, directions(), number.to_string()]) } else { tuple(&[object]) }
        };
        shapes.push(object(&[("primitive", one_of_words(&[name])), ("args", args)]));
    }
    let call = format!(r#"{{"anyOf":[{}]}}"#, shapes.join(","));
    let subtask = object(&[("description", string()), ("calls", array(&call))]);
    object(&[("reasoning", string()), ("subtasks", array(&subtask))])
}

/// The verdict: `{"success_metric", "reasoning", "answer": "yes" | "no" | "not sure"}`.
pub fn verdict() -> String {
    object(&[
        ("success_metric", string()),
        ("reasoning", string()),
        ("answer", one_of_words(&["yes", "no", "not sure"])),
    ])
}

/// The rewordings: `{"rewordings": [string]}`.
pub fn rewordings() -> String {
    object(&[("rewordings", array(&string()))])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn schemas_are_json_with_their_properties_in_writing_order() {
        for s in [proposal(), verdict(), decomposition(&SceneGraph { nodes: Vec::new(), edges: Vec::new() })] {
            let v: serde_json::Value = serde_json::from_str(&s).expect("valid JSON");
            assert_eq!(v["type"], "object");
        }
        let v = verdict();
        let (m, r, a) = (v.find("success_metric"), v.find("reasoning"), v.find("\"answer\""));
        assert!(m < r && r < a, "metric, then reasoning, then the answer: {v}");
    }
}
