//! Instruction augmentation: rewordings of a task by a language model, and the mechanical check
//! that drops a rewording whose meaning visibly changed ([`meaning_check`]).
//!
//! The check reads only closed word classes and the scene's own object names, so it never
//! needs to know a synonym: a rewording is kept when it names the same colours, the same
//! directions, no object of the scene the task does not name, and no negation.

pub use crate::data::{Dropped, Rewordings, RewordingsFile};

use super::{Brain, BrainError};

/// Rewordings asked for per task by default.
pub const REWORDINGS_PER_TASK: usize = 8;

/// The object names of a scene graph's text: its `[Nodes]` lines, each up to ` -- `.
pub fn graph_object_names(text: &str) -> Vec<String> {
    let mut in_nodes = false;
    let mut out = Vec::new();
    for line in text.lines().map(str::trim) {
        match line {
            "[Nodes]:" => in_nodes = true,
            "[Edges]:" => in_nodes = false,
            _ if in_nodes => {
                if let Some(node) = line.strip_prefix("- ") {
                    out.push(node.split(" -- ").next().unwrap_or(node).trim().to_string());
                }
            }
            _ => {}
        }
    }
    out
}

/// Asks `brain` for `k` rewordings of each task, given with its scene's object names, in
/// order; `on(done, of)` after each. With `embed`, the file-wide rule of the meaning check
/// follows ([`drop_nearer_other_tasks`]). The file names the brain that answered.
pub async fn reword_all(
    brain: &Brain,
    tasks: &[(String, Vec<String>)],
    k: usize,
    embed: Option<&Embed<'_>>,
    on: &(dyn Fn(usize, usize) + Sync),
) -> Result<RewordingsFile, BrainError> {
    let label = match brain.backend_name() {
        "scripted" => "scripted, answering with the real model's answers recorded in rewordings/".to_string(),
        _ => brain.label(),
    };
    let mut file = RewordingsFile { brain: label, k, command: None, tasks: Vec::new() };
    for (i, (task, objects)) in tasks.iter().enumerate() {
        let mut r = brain.paraphrase(task, objects, k).await?;
        r.seconds = brain.timings().last().and_then(|t| t.seconds);
        file.tasks.push(r);
        on(i + 1, tasks.len());
    }
    if let Some(embed) = embed {
        drop_nearer_other_tasks(&mut file, embed).map_err(BrainError::Paraphrase)?;
    }
    Ok(file)
}

/// Colour words: a rewording must name exactly the colours its task names.
pub const COLOURS: [&str; 14] = [
    "red", "green", "blue", "yellow", "orange", "purple", "pink", "black", "white", "brown", "gray", "grey", "cyan",
    "magenta",
];

/// Direction words, by the direction they name in the table plane: a rewording must name
/// exactly the directions its task names.
const DIRECTIONS: [(&str, &[&str]); 4] = [
    ("left", &["left", "leftward", "leftwards"]),
    ("right", &["right", "rightward", "rightwards"]),
    ("front", &["front", "forward", "forwards", "ahead"]),
    ("rear", &["rear", "back", "backward", "backwards", "behind"]),
];

/// Words that turn a request around.
const NEGATIONS: [&str; 6] = ["not", "don", "dont", "never", "without", "nothing"];

/// The longest rewording kept, in words.
pub const MAX_WORDS: usize = 24;

fn lower_words(text: &str) -> Vec<String> {
    text.to_lowercase().split(|c: char| !c.is_alphanumeric()).filter(|w| !w.is_empty()).map(str::to_string).collect()
}

fn stem(word: &str) -> &str {
    match word.strip_suffix("es").filter(|b| b.ends_with(['x', 's'])) {
        Some(b) => b,
        None => word.strip_suffix('s').filter(|b| b.len() >= 3).unwrap_or(word),
    }
}

/// The colours a text names, in the order it first names them (`grey` is `gray`).
fn colours(words: &[String]) -> Vec<&'static str> {
    let mut c: Vec<&'static str> = Vec::new();
    for w in words {
        if let Some(k) = COLOURS.iter().position(|c| c == w) {
            let colour = if COLOURS[k] == "grey" { "gray" } else { COLOURS[k] };
            if !c.contains(&colour) {
                c.push(colour);
            }
        }
    }
    c
}

fn directions(words: &[String]) -> Vec<&'static str> {
    DIRECTIONS.iter().filter(|(_, ws)| words.iter().any(|w| ws.contains(&w.as_str()))).map(|(d, _)| *d).collect()
}

/// The words of an object's name that say what it is: no state in parentheses, no numbers, no
/// colour (`red block 2` → `block`, `drawer (open)` → `drawer`).
fn noun_words(name: &str) -> Vec<String> {
    let bare = name.split('(').next().unwrap_or(name);
    lower_words(bare)
        .into_iter()
        .filter(|w| !w.chars().all(|c| c.is_ascii_digit()) && !COLOURS.contains(&w.as_str()))
        .map(|w| stem(&w).to_string())
        .collect()
}

/// Why `rewording` does not mean what `task` means in a scene with these object names, or
/// `None` when the check keeps it. The rules, in order: it has words and at most
/// [`MAX_WORDS`]; it is not the task itself; it names the same colours ([`COLOURS`]) in the
/// same order (so "the red block right of the green block" cannot become its swap) and the
/// same directions (left, right, front, rear, in their closed word lists) as the task; it names
/// no object of the scene whose name's nouns the task does not use (a rewording may call the
/// bowl a dish, not the plate); it has no negation.
pub fn meaning_check(task: &str, rewording: &str, objects: &[String]) -> Option<String> {
    let (t, r) = (lower_words(task), lower_words(rewording));
    if r.is_empty() {
        return Some("empty".into());
    }
    if r.len() > MAX_WORDS {
        return Some(format!("{} words, more than {MAX_WORDS}", r.len()));
    }
    if r == t {
        return Some("the task itself".into());
    }
    let (tc, rc) = (colours(&t), colours(&r));
    if tc != rc {
        return Some(format!("colours {rc:?}, the task names {tc:?} in this order"));
    }
    let (td, rd) = (directions(&t), directions(&r));
    if td != rd {
        return Some(format!("directions {rd:?}, the task names {td:?}"));
    }
    let task_stems: Vec<&str> = t.iter().map(|w| stem(w)).collect();
    let rewording_stems: Vec<&str> = r.iter().map(|w| stem(w)).collect();
    for name in objects {
        let nouns = noun_words(name);
        let named_by_task = nouns.iter().all(|n| task_stems.contains(&n.as_str()));
        let named_here = !nouns.is_empty() && nouns.iter().all(|n| rewording_stems.contains(&n.as_str()));
        if named_here && !named_by_task {
            return Some(format!("names the {name}, which the task does not"));
        }
    }
    if let Some(n) = r.iter().find(|w| NEGATIONS.contains(&w.as_str())) {
        return Some(format!("a negation ('{n}')"));
    }
    None
}

/// Checks every rewording of an answer: kept ones in order, without repeats (case and
/// punctuation aside) and without the task itself.
pub fn check_all(task: &str, candidates: Vec<String>, objects: &[String], raw: String) -> Rewordings {
    let mut out = Rewordings { task: task.to_string(), objects: objects.to_vec(), raw, ..Default::default() };
    for text in candidates {
        let why = meaning_check(task, &text, objects)
            .or_else(|| out.kept.iter().any(|k| lower_words(k) == lower_words(&text)).then(|| "a repeat".to_string()));
        match why {
            Some(why) => out.dropped.push(Dropped { text, why }),
            None => out.kept.push(text),
        }
    }
    out
}

/// Sentence vectors of texts (unit norm, one per text), for [`drop_nearer_other_tasks`].
pub type Embed<'a> = dyn Fn(&[&str]) -> Result<Vec<Vec<f32>>, String> + 'a;

/// The second, file-wide rule of the meaning check: a kept rewording that [`meaning_check`]
/// would as well keep for another task of the file, and that the sentence encoder puts nearer
/// that task than its own (cosine of `embed`'s vectors), is ambiguous and moves to the dropped,
/// naming the task it is nearer. Returns how many it dropped.
pub fn drop_nearer_other_tasks(file: &mut RewordingsFile, embed: &Embed<'_>) -> Result<usize, String> {
    let tasks: Vec<&str> = file.tasks.iter().map(|t| t.task.as_str()).collect();
    let task_vectors = embed(&tasks)?;
    let cos = |a: &[f32], b: &[f32]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f32>();
    let mut moved = Vec::new();
    for (i, t) in file.tasks.iter().enumerate() {
        let texts: Vec<&str> = t.kept.iter().map(String::as_str).collect();
        let vectors = if texts.is_empty() { Vec::new() } else { embed(&texts)? };
        for (k, (text, v)) in texts.iter().zip(&vectors).enumerate() {
            let own = cos(v, &task_vectors[i]);
            let rival = (0..tasks.len())
                .filter(|&j| j != i && meaning_check(tasks[j], text, &t.objects).is_none())
                .map(|j| (j, cos(v, &task_vectors[j])))
                .filter(|&(_, c)| c > own)
                .max_by(|a, b| a.1.total_cmp(&b.1));
            if let Some((j, c)) = rival {
                let why = format!("nearer the task '{}' ({c:.2}) than its own ({own:.2})", tasks[j]);
                moved.push((i, k, why));
            }
        }
    }
    for (i, k, why) in moved.iter().rev() {
        let text = file.tasks[*i].kept.remove(*k);
        file.tasks[*i].dropped.push(Dropped { text, why: why.clone() });
    }
    Ok(moved.len())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn objects() -> Vec<String> {
        ["red block", "green block", "blue block", "bowl", "plate"].map(String::from).to_vec()
    }

    #[test]
    fn the_check_keeps_synonyms_and_drops_changed_meanings() {
        let task = "move the red block onto the plate";
        let o = objects();
        assert_eq!(meaning_check(task, "put the red cube on the tray", &o), None);
        assert_eq!(meaning_check(task, "could you place the red block on top of the dish", &o), None);
        assert!(meaning_check(task, "put the green cube on the plate", &o).unwrap().contains("colours"));
        let two = "move the red block to the right of the green block";
        assert!(
            meaning_check(two, "move the green block to the right of the red block", &o).unwrap().contains("order")
        );
        assert_eq!(meaning_check(two, "put the red cube right of the green cube", &o), None);
        assert!(meaning_check(task, "put the red block in the bowl", &o).unwrap().contains("bowl"));
        assert!(meaning_check(task, "do not move the red block onto the plate", &o).unwrap().contains("negation"));
        assert!(meaning_check(task, "Move the red block onto the plate.", &o).unwrap().contains("itself"));
        let push = "push the bowl towards the rear";
        assert_eq!(meaning_check(push, "slide the bowl backwards", &o), None);
        assert!(meaning_check(push, "slide the bowl to the left", &o).unwrap().contains("directions"));
        let all = check_all(push, vec!["shove the bowl back".into(), "Shove the bowl back!".into()], &o, String::new());
        assert_eq!((all.kept.len(), all.dropped[0].why.as_str()), (1, "a repeat"));
    }

    /// A set-of-words vector, unit norm: enough to tell which task a rewording is nearer.
    fn word_set_vectors(texts: &[&str]) -> Result<Vec<Vec<f32>>, String> {
        let vocab: Vec<String> = VOCAB.split(' ').map(String::from).collect();
        Ok(texts
            .iter()
            .map(|t| {
                let w = lower_words(t);
                let x: Vec<f32> = vocab.iter().map(|v| if w.contains(v) { 1.0 } else { 0.0 }).collect();
                let n = x.iter().map(|a| a * a).sum::<f32>().sqrt().max(1e-6);
                x.into_iter().map(|a| a / n).collect()
            })
            .collect())
    }
    const VOCAB: &str =
        "another block bowl from in into move one pick place put red the to transfer up left push towards";

    #[test]
    fn a_rewording_nearer_another_task_that_it_could_also_mean_is_dropped() {
        let o = objects();
        let tasks =
            ["pick up the red block", "move the red block into the bowl", "push the red block towards the left"];
        let kept = |t: &str| match t {
            "move the red block into the bowl" => {
                vec!["transfer the red block from one place to another", "put the red block in the bowl"]
            }
            "push the red block towards the left" => vec!["move the red block to the left"],
            _ => vec![],
        };
        let mut file = RewordingsFile {
            brain: "test".into(),
            k: 2,
            command: None,
            tasks: tasks
                .iter()
                .map(|t| check_all(t, kept(t).into_iter().map(String::from).collect(), &o, String::new()))
                .collect(),
        };
        assert_eq!(drop_nearer_other_tasks(&mut file, &word_set_vectors), Ok(1));
        assert_eq!(file.tasks[1].kept, ["put the red block in the bowl"]);
        assert!(file.tasks[1].dropped[0].why.contains("nearer the task 'pick up the red block'"));
        assert_eq!(file.tasks[2].kept, ["move the red block to the left"], "no other task keeps a leftward move");
    }
}
