//! The scripted brain: a deterministic, rule-based stand-in for the LLM. It reads the same
//! prompt text (it parses the scene graph out of it), answers each stage in the output format
//! the prompts ask for, and needs no network or key. It is a baseline, not a language model,
//! and says so in its answers.
//!
//! Limitations: it understands the phrases it proposes and the task lists of the paper's
//! tables (see [`intent`]); any other task it declares infeasible, and judges "not sure". It
//! writes no rewordings of its own: asked for some, it answers what a real model answered for
//! the same task, recorded in `rewordings/` ([`recorded_rewordings`]), or none.

pub mod arrange;
pub mod intent;
pub mod judge;
pub mod plan;
pub mod scene;
pub mod truth;

use super::llm::{ChatRequest, Stage};

/// The text between the last `start` and the last `end` after it.
fn between<'a>(text: &'a str, start: &str, end: &str) -> Option<&'a str> {
    let i = text.rfind(start)? + start.len();
    let rest = &text[i..];
    let j = rest.rfind(end).unwrap_or(rest.len());
    Some(&rest[..j])
}

fn task_of(prompt: &str) -> String {
    let Some(i) = prompt.rfind("task description: ") else { return String::new() };
    let rest = &prompt[i + "task description: ".len()..];
    rest.lines().next().unwrap_or("").trim().to_string()
}

/// The recorded rewordings shipped in `rewordings/` (built into the binary): what a real model
/// answered for the main job's proposed tasks and the shipped suites' tasks (the first file that has a
/// task answers for it).
const RECORDED: [&str; 3] = [
    include_str!("../../../rewordings/default.json"),
    include_str!("../../../rewordings/table3.json"),
    include_str!("../../../rewordings/train60.json"),
];

/// A real model's recorded answer to the paraphrase request for `task`, if one is shipped.
pub fn recorded_rewordings(task: &str) -> Option<String> {
    static FILES: std::sync::OnceLock<Vec<crate::data::RewordingsFile>> = std::sync::OnceLock::new();
    let files = FILES.get_or_init(|| {
        RECORDED
            .iter()
            .filter_map(|text| {
                crate::data::RewordingsFile::parse(text)
                    .map_err(|e| tracing::error!("a shipped rewordings file does not read: {e}"))
                    .ok()
            })
            .collect()
    });
    files.iter().flat_map(|f| &f.tasks).find(|t| t.task == task).map(|t| t.raw.clone())
}

/// Answers a request as the scripted baseline.
pub fn answer(req: &ChatRequest) -> String {
    let prompt = req.prompt();
    match req.stage {
        Stage::Propose => {
            let graph = scene::parse_graph(between(prompt, "scene graph:\n", "tasks:").unwrap_or(""));
            let tasks = intent::propose(&graph);
            let mut s = String::new();
            for t in tasks {
                s.push_str(&format!("\n - {t}"));
            }
            s.push('\n');
            s
        }
        Stage::Decompose => {
            let task = task_of(prompt);
            let graph = scene::parse_graph(between(prompt, "scene graph:\n", "reasoning: ").unwrap_or(""));
            let planned = intent::parse_intent(&task, &graph)
                .ok_or_else(|| format!("it does not understand the task \"{task}\" in this scene"))
                .and_then(|i| plan::plan(&i, &graph).map_err(|why| format!("it understands the task but {why}")));
            match planned {
                Ok((reasoning, steps)) => {
                    let mut s = format!("{reasoning} (scripted baseline, not a language model)\nanswer:\n");
                    for (k, (desc, calls)) in steps.iter().enumerate() {
                        let calls: Vec<String> = calls.iter().map(|c| c.to_string()).collect();
                        s.push_str(&format!(" - {}. {} | [{}]\n", k + 1, desc, calls.join("; ")));
                    }
                    s
                }
                Err(why) => format!(
                    "The scripted baseline cannot plan \"{task}\".\nanswer:\n The task cannot be done by the scripted baseline: {why}.\n"
                ),
            }
        }
        Stage::Paraphrase => recorded_rewordings(&task_of(prompt)).unwrap_or_default(),
        Stage::Judge => {
            let task = task_of(prompt);
            let list = between(prompt, "scene graph list:\n", "success metric: ").unwrap_or("");
            let graphs: Vec<scene::TextGraph> =
                list.split("  ----------\n").filter(|g| g.contains("[Nodes]")).map(scene::parse_graph).collect();
            let Some(first) = graphs.first() else {
                return "no scene graphs\nreasoning: the list is empty (scripted baseline)\nanswer:\n  not sure\n"
                    .into();
            };
            let j = match intent::parse_intent(&task, first) {
                Some(i) => judge::judge(&i, &graphs),
                None => judge::Judgement {
                    metric: "unknown".into(),
                    reasoning: format!("the scripted baseline does not understand \"{task}\""),
                    answer: "not sure",
                },
            };
            format!(
                "{}\nreasoning: {} (scripted baseline, not a language model)\nanswer:\n  {}\n",
                j.metric, j.reasoning, j.answer
            )
        }
    }
}
