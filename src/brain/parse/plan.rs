//! Decomposition answers: steps of `description | [calls]`, checked against the graph.

use super::calls::parse_calls;
use super::text::{after_answer, after_marker, is_fence, strip_item};
use super::{Plan, PlanError, Step, validate_steps};
use crate::brain::primitive::PRIMITIVE_NAMES;
use crate::graph::SceneGraph;

/// Words that mean the model judged the task impossible.
const INFEASIBLE: [&str; 8] = [
    "cannot be done",
    "can not be done",
    "cannot be completed",
    "not feasible",
    "infeasible",
    "impossible",
    "not possible",
    "cannot be accomplished",
];

/// Reads a decomposition answer and checks its calls against the graph.
pub fn parse_plan(text: &str, graph: &SceneGraph) -> Result<Plan, PlanError> {
    let reasoning = after_marker(text, "reasoning")
        .map(|(first, rest)| {
            let rest_until_answer = rest
                .lines()
                .take_while(|l| !strip_item(l).1.to_ascii_lowercase().starts_with("answer"))
                .collect::<Vec<_>>()
                .join("\n");
            format!("{first}\n{rest_until_answer}").trim().to_string()
        })
        .unwrap_or_default();
    let lower = text.to_ascii_lowercase();
    let Some((first, rest)) = after_answer(text) else {
        if let Some(w) = INFEASIBLE.iter().find(|w| lower.contains(*w)) {
            return Err(PlanError::Infeasible(sentence_with(text, w)));
        }
        return Err(PlanError::NoAnswer);
    };
    let section = format!("{first}\n{rest}");
    let mut steps = Vec::new();
    // Once the list uses `description | [calls]`, a line without `|` is prose after it.
    let mut piped = false;
    for raw in section.lines() {
        if is_fence(raw) {
            continue;
        }
        let (_, line) = strip_item(raw);
        if line.is_empty() {
            continue;
        }
        let (description, calls_text) = match line.split_once('|') {
            Some((d, c)) => {
                piped = true;
                (d.trim().to_string(), c.trim().to_string())
            }
            None if !piped
                && PRIMITIVE_NAMES
                    .iter()
                    .any(|p| line.to_ascii_lowercase().contains(&format!("{}(", p.to_ascii_lowercase()))) =>
            {
                (String::new(), line.clone())
            }
            None => {
                if steps.is_empty() {
                    let l = line.to_ascii_lowercase();
                    if let Some(w) = INFEASIBLE.iter().find(|w| l.contains(*w)) {
                        return Err(PlanError::Infeasible(sentence_with(&line, w)));
                    }
                    continue;
                }
                break;
            }
        };
        let calls = parse_calls(&calls_text)?;
        if calls.is_empty() {
            return Err(PlanError::Unparseable { line: line.clone(), reason: "no primitive call after `|`".into() });
        }
        steps.push(Step { description, calls });
    }
    if steps.is_empty() {
        if let Some(w) = INFEASIBLE.iter().find(|w| section.to_ascii_lowercase().contains(*w)) {
            return Err(PlanError::Infeasible(sentence_with(&section, w)));
        }
        return Err(PlanError::Empty);
    }
    validate_steps(&mut steps, graph)?;
    Ok(Plan { reasoning, steps })
}

fn sentence_with(text: &str, word: &str) -> String {
    let lower = text.to_ascii_lowercase();
    let Some(i) = lower.find(word) else { return text.trim().chars().take(300).collect() };
    // A sentence ends at a line break or at a full stop followed by a space (not "0.27 m").
    let bytes = lower.as_bytes();
    let ends_at =
        |j: usize| bytes[j] == b'\n' || (bytes[j] == b'.' && bytes.get(j + 1).is_none_or(|c| c.is_ascii_whitespace()));
    let start = (0..i).rev().find(|&j| ends_at(j)).map(|j| j + 1).unwrap_or(0);
    let end = (i..bytes.len()).find(|&j| ends_at(j)).unwrap_or(text.len());
    text.get(start..end).unwrap_or("").trim().chars().take(300).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::brain::primitive::PrimitiveCall;
    use crate::graph::Node;
    use crate::math::Aabb;
    use crate::sim::{ObjectId, ObjectKind};

    fn graph(nodes: &[(&str, ObjectKind)]) -> SceneGraph {
        let nodes = nodes
            .iter()
            .enumerate()
            .map(|(i, (name, kind))| Node {
                name: name.to_string(),
                object: ObjectId(i as u32),
                kind: *kind,
                is_part: false,
                state: None,
                position: [0.0; 3],
                bbox: Aabb::EMPTY,
                points: Vec::new(),
                parts: Vec::new(),
            })
            .collect();
        SceneGraph { nodes, edges: Vec::new() }
    }

    #[test]
    fn steps_are_read_and_names_take_the_graphs_spelling() {
        let g = graph(&[("red block", ObjectKind::Block), ("plate", ObjectKind::Plate)]);
        let p = parse_plan(
            "Reasoning: easy.\nAnswer:\n- pick it | [Pick('Red Block')]\n- put it | [PlaceOn('plate')]\nDone.",
            &g,
        )
        .unwrap();
        assert_eq!(p.reasoning, "easy.");
        assert_eq!(p.steps.len(), 2);
        assert_eq!(p.calls().next(), Some(&PrimitiveCall::Pick("red block".into())));
    }

    #[test]
    fn no_answer_infeasible_and_invalid_plans_say_which() {
        let g = graph(&[("red block", ObjectKind::Block), ("plate", ObjectKind::Plate)]);
        assert_eq!(parse_plan("I would Pick('red block').", &g), Err(PlanError::NoAnswer));
        assert!(matches!(parse_plan("Answer: this cannot be done here.", &g), Err(PlanError::Infeasible(_))));
        assert!(
            matches!(parse_plan("Answer:\n- x | [Pick('plate')]", &g), Err(PlanError::Invalid(_))),
            "a plate is not pickable"
        );
        assert!(
            matches!(parse_plan("Answer:\n- x | [PlaceOn('plate')]", &g), Err(PlanError::Invalid(_))),
            "nothing held"
        );
    }
}
