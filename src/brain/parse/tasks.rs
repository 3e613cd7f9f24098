//! Proposal answers: the task list.

use super::TaskList;
use super::text::{after_marker, is_fence, strip_item};
use crate::brain::primitive::PRIMITIVE_NAMES;

/// Reads the task list of a proposal answer.
pub fn parse_tasks(text: &str) -> TaskList {
    let body = match after_marker(text, "tasks") {
        Some((first, rest)) if first.is_empty() => rest.to_string(),
        Some((first, rest)) => format!("{first}\n{rest}"),
        None => text.to_string(),
    };
    // Tasks are list items (` - task`, `1. task`, `* task`); other lines are prose.
    let lines: Vec<(bool, String)> = body.lines().filter(|l| !is_fence(l)).map(strip_item).collect();
    let mut out = TaskList::default();
    let mut started = false;
    for (bullet, item) in lines {
        if item.is_empty() {
            continue;
        }
        if !bullet {
            // Prose before the list is skipped; prose after it ends the list.
            if started {
                break;
            }
            continue;
        }
        started = true;
        let item = strip_task_label(&item);
        let task = item
            .trim_matches(|c: char| c == '"' || c == '\'' || c.is_whitespace())
            .trim_end_matches(['.', ';', ','])
            .trim()
            .to_string();
        if task.is_empty() || task.ends_with(':') {
            continue;
        }
        if let Some(reason) = task_rejection(&task) {
            out.rejected.push((task, reason));
        } else if !out.tasks.iter().any(|t| t.eq_ignore_ascii_case(&task)) {
            out.tasks.push(task);
        }
    }
    out
}

/// `Task 3: move it` -> `move it`.
fn strip_task_label(item: &str) -> String {
    let lower = item.to_ascii_lowercase();
    if let Some(rest) = lower.strip_prefix("task") {
        let digits = rest.trim_start().chars().take_while(|c| c.is_ascii_digit()).count();
        let after = rest.trim_start()[digits..].trim_start();
        if digits > 0 && after.starts_with([':', '.', ')']) {
            let cut = item.len() - after.len() + 1;
            return item.get(cut..).unwrap_or("").trim().to_string();
        }
    }
    item.to_string()
}

/// Why a proposed task breaks the proposal prompt's rules, if it does.
pub fn task_rejection(task: &str) -> Option<String> {
    let lower = task.to_ascii_lowercase();
    if lower.contains("x_range")
        || lower.contains("position:")
        || lower.contains("positioned at [")
        || lower.contains("state:")
    {
        return Some("repeats the scene graph instead of proposing a task".into());
    }
    if let Some((label, _)) = task.split_once(':')
        && label.split_whitespace().count() <= 3
    {
        return Some(format!("a `{}:` label, not a task", label.trim()));
    }
    let words: Vec<&str> = task.split(|c: char| c.is_whitespace() || c == ',').filter(|w| !w.is_empty()).collect();
    for w in words.windows(2) {
        let (a, b) = (w[0], w[1].trim_end_matches(['.', ';', ':', ')', '\'']));
        let units = ["cm", "m", "mm", "meter", "meters", "centimeters", "degrees", "times", "%"];
        let next_is_unit = words
            .iter()
            .position(|x| std::ptr::eq(*x, w[1]))
            .and_then(|i| words.get(i + 1))
            .is_some_and(|u| units.contains(&u.trim_end_matches(['.', ','])));
        if a.chars().all(|c| c.is_alphabetic())
            && !b.is_empty()
            && b.chars().all(|c| c.is_ascii_digit())
            && !next_is_unit
        {
            return Some(format!("names the instance label `{a} {b}`; the prompt forbids numeric labels"));
        }
    }
    for name in PRIMITIVE_NAMES {
        if task.contains(&format!("{name}(")) {
            return Some(format!("uses the primitive `{name}` explicitly; tasks must be in words"));
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn list_items_in_any_style_are_tasks_and_prose_around_them_is_not() {
        let t = parse_tasks(
            "Here are tasks:\n1. Move the red block.\n* **push the bowl** \n- Task 3: close the drawer\n\nThat is all.\n- not a task",
        );
        assert_eq!(t.tasks, ["Move the red block", "push the bowl", "close the drawer"]);
    }

    #[test]
    fn duplicates_labels_and_graph_echoes_are_dropped_with_reasons() {
        let t = parse_tasks(
            "tasks:\n- push the bowl\n- Push the bowl\n- Note: be careful\n- red block -- position: [0.1, 0.2, 0.3]\n- Pick('red block')",
        );
        assert_eq!(t.tasks, ["push the bowl"]);
        assert_eq!(t.rejected.len(), 3, "{:?}", t.rejected);
        assert!(task_rejection("move the red block 1 to the left").is_some(), "a numeric instance label");
        assert!(task_rejection("move the red block 10 cm to the left").is_none(), "a distance is not a label");
    }
}
