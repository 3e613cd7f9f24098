//! Answers in JSON (`--llm-format json`): read into the same results as the text answers and
//! put through the same checks (a task's rules, a call's arguments, the plan against the graph).
//! A model without a grammar may still wrap the object in a code fence or prose: the outermost
//! `{ … }` is read.

use serde::Deserialize;
use serde_json::Value;

use super::calls::parse_calls;
use super::tasks::task_rejection;
use super::{Answer, Plan, PlanError, Step, TaskList, Verdict, validate_steps};
use crate::graph::SceneGraph;

/// The outermost JSON object of an answer.
fn object_of(text: &str) -> Result<&str, String> {
    let start = text.find('{').ok_or("the answer holds no JSON object")?;
    let end = text.rfind('}').filter(|e| *e > start).ok_or("the JSON object is not closed")?;
    Ok(&text[start..=end])
}

fn short(text: &str) -> String {
    text.chars().take(200).collect()
}

#[derive(Deserialize)]
struct TasksAnswer {
    tasks: Vec<String>,
}

/// Reads `{"tasks": [...]}`; each task is checked by the proposal prompt's rules as in text.
/// An answer that is no such object gives an empty list (the answer itself is kept beside it).
pub fn parse_tasks_json(text: &str) -> TaskList {
    let mut out = TaskList::default();
    let parsed = object_of(text).and_then(|o| serde_json::from_str::<TasksAnswer>(o).map_err(|e| e.to_string()));
    let tasks = match parsed {
        Ok(a) => a.tasks,
        Err(reason) => {
            tracing::debug!("not a proposal object: {reason}");
            return out;
        }
    };
    for t in tasks {
        let task = t.trim().trim_end_matches(['.', ';', ',']).trim().to_string();
        if task.is_empty() {
            continue;
        }
        if let Some(reason) = task_rejection(&task) {
            out.rejected.push((task, reason));
        } else if !out.tasks.iter().any(|x| x.eq_ignore_ascii_case(&task)) {
            out.tasks.push(task);
        }
    }
    out
}

#[derive(Deserialize)]
struct PlanAnswer {
    #[serde(default)]
    reasoning: String,
    subtasks: Vec<SubtaskAnswer>,
}

#[derive(Deserialize)]
struct SubtaskAnswer {
    #[serde(default)]
    description: String,
    calls: Vec<CallAnswer>,
}

#[derive(Deserialize)]
struct CallAnswer {
    primitive: String,
    #[serde(default)]
    args: Vec<Value>,
}

/// A call in the paper's syntax (`Push('red block', [0.0, 1.0], 0.1)`), so that the text
/// parser's checks of names and arguments apply unchanged.
fn call_text(c: &CallAnswer) -> String {
    let args: Vec<String> = c
        .args
        .iter()
        .map(|a| match a {
            Value::String(s) => format!("'{}'", s.replace('\'', "")),
            other => other.to_string(),
        })
        .collect();
    format!("{}({})", c.primitive.trim(), args.join(", "))
}

/// Reads `{"reasoning", "subtasks": [{"description", "calls": [{"primitive", "args"}]}]}` and
/// checks the calls against the graph. No subtasks means the model found the task infeasible.
pub fn parse_plan_json(text: &str, graph: &SceneGraph) -> Result<Plan, PlanError> {
    let bad = |reason: String| PlanError::Unparseable { line: short(text), reason };
    let object = object_of(text).map_err(bad)?;
    let answer: PlanAnswer =
        serde_json::from_str(object).map_err(|e| bad(format!("not a decomposition object: {e}")))?;
    if answer.subtasks.is_empty() {
        return Err(PlanError::Infeasible(short(answer.reasoning.trim())));
    }
    let mut steps = Vec::new();
    for s in &answer.subtasks {
        let texts: Vec<String> = s.calls.iter().map(call_text).collect();
        let joined = texts.join("; ");
        let calls = parse_calls(&joined)?;
        if calls.is_empty() {
            return Err(PlanError::Unparseable {
                line: short(&s.description),
                reason: "a subtask without a primitive call".into(),
            });
        }
        steps.push(Step { description: s.description.trim().to_string(), calls });
    }
    validate_steps(&mut steps, graph)?;
    Ok(Plan { reasoning: answer.reasoning.trim().to_string(), steps })
}

#[derive(Deserialize)]
struct VerdictAnswer {
    #[serde(default)]
    success_metric: String,
    #[serde(default)]
    reasoning: String,
    answer: String,
}

/// Reads `{"success_metric", "reasoning", "answer"}`; anything else is `not sure`, text kept.
pub fn parse_verdict_json(text: &str) -> Verdict {
    let unread = || Verdict {
        answer: Answer::NotSure,
        success_metric: String::new(),
        reasoning: String::new(),
        raw: Some(text.chars().take(2000).collect()),
    };
    let Ok(v) = object_of(text).and_then(|o| serde_json::from_str::<VerdictAnswer>(o).map_err(|e| e.to_string()))
    else {
        return unread();
    };
    let answer = match v.answer.trim().to_ascii_lowercase().as_str() {
        "yes" => Answer::Yes,
        "no" => Answer::No,
        "not sure" | "unsure" => Answer::NotSure,
        _ => return Verdict { success_metric: v.success_metric, reasoning: v.reasoning, ..unread() },
    };
    Verdict { answer, success_metric: v.success_metric.trim().into(), reasoning: v.reasoning.trim().into(), raw: None }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::brain::PrimitiveCall;
    use crate::graph::Node;
    use crate::math::Aabb;
    use crate::sim::{ObjectId, ObjectKind};

    fn graph() -> SceneGraph {
        let node = |i: u32, name: &str, kind| Node {
            name: name.into(),
            object: ObjectId(i),
            kind,
            is_part: false,
            state: None,
            position: [0.0; 3],
            bbox: Aabb::EMPTY,
            points: Vec::new(),
            parts: Vec::new(),
        };
        SceneGraph {
            nodes: vec![node(0, "red block", ObjectKind::Block), node(1, "plate", ObjectKind::Plate)],
            edges: Vec::new(),
        }
    }

    #[test]
    fn a_fenced_json_plan_is_read_and_checked_like_text() {
        let p = parse_plan_json(
            "```json\n{\"reasoning\": \"easy\", \"subtasks\": [{\"description\": \"move it\", \"calls\": [\
             {\"primitive\": \"Pick\", \"args\": [\"Red Block\"]}, {\"primitive\": \"PlaceAt\", \"args\": [[0.5, 0.1, 0.08]]}]}]}\n```",
            &graph(),
        )
        .unwrap();
        assert_eq!(p.steps[0].calls[0], PrimitiveCall::Pick("red block".into()));
        assert_eq!(p.steps[0].calls[1], PrimitiveCall::PlaceAt([0.5, 0.1, 0.08]));
        let push = r#"{"reasoning": "", "subtasks": [{"description": "d", "calls": [{"primitive": "Push", "args": ["red block", [0, 1], 0.1]}]}]}"#;
        assert!(parse_plan_json(push, &graph()).is_ok());
        let unknown = r#"{"reasoning": "", "subtasks": [{"description": "d", "calls": [{"primitive": "Pick", "args": ["blue bin"]}]}]}"#;
        assert!(matches!(parse_plan_json(unknown, &graph()), Err(PlanError::Invalid(_))));
        let none = r#"{"reasoning": "there is no drawer", "subtasks": []}"#;
        assert!(matches!(parse_plan_json(none, &graph()), Err(PlanError::Infeasible(_))));
        assert!(matches!(parse_plan_json("no JSON here", &graph()), Err(PlanError::Unparseable { .. })));
    }

    #[test]
    fn json_tasks_and_verdicts_follow_the_text_rules() {
        let t = parse_tasks_json(r#"{"tasks": ["push the bowl.", "Push the bowl", "Pick(green bin)", ""]}"#);
        assert_eq!(t.tasks, ["push the bowl"]);
        assert_eq!(t.rejected.len(), 1);
        assert_eq!(parse_tasks_json("tasks: push the bowl"), TaskList::default(), "no object, no tasks");
        let v = parse_verdict_json(r#"{"success_metric": "on", "reasoning": "it is", "answer": "not sure"}"#);
        assert_eq!((v.answer, v.raw), (Answer::NotSure, None));
        assert_eq!(parse_verdict_json(r#"{"answer": "yes"}"#).answer, Answer::Yes);
        assert!(parse_verdict_json(r#"{"answer": "maybe"}"#).raw.is_some());
    }
}
