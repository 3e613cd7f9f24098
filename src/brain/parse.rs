//! Parsers for the three stages' answers. They tolerate what real models write (markdown
//! bullets, bold, numbering styles, code fences, `Answer:`, double quotes, extra spaces, prose
//! after the list) and never panic; what they cannot read they report with a reason.

use serde::{Deserialize, Serialize};

use super::primitive::{PRIMITIVE_NAMES, PrimitiveCall, validate};
use crate::graph::SceneGraph;

/// Tasks read from a proposal answer.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TaskList {
    /// Accepted tasks, trimmed and deduplicated, in answer order.
    pub tasks: Vec<String>,
    /// Tasks dropped, with the reason.
    pub rejected: Vec<(String, String)>,
}

/// One step of a decomposition: its description and its calls.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Step {
    /// The subtask in words.
    pub description: String,
    /// The primitive calls, in order.
    pub calls: Vec<PrimitiveCall>,
}

/// A decomposition that parsed and passed the checks.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Plan {
    /// The model's reasoning, as written.
    pub reasoning: String,
    /// The steps.
    pub steps: Vec<Step>,
}

impl Plan {
    /// Every call of every step, in order.
    pub fn calls(&self) -> impl Iterator<Item = &PrimitiveCall> {
        self.steps.iter().flat_map(|s| s.calls.iter())
    }
}

/// Why a decomposition answer gave no plan.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize, thiserror::Error)]
pub enum PlanError {
    /// There is no `answer:` section (calls scattered through the reasoning are not guessed at).
    #[error("the answer has no `answer:` section")]
    NoAnswer,
    /// The model said the task cannot be done.
    #[error("the model says the task is infeasible: {0}")]
    Infeasible(String),
    /// The answer section holds no primitive call.
    #[error("the answer section has no primitive call")]
    Empty,
    /// A line or call could not be read.
    #[error("cannot parse `{line}`: {reason}")]
    Unparseable {
        /// The offending text.
        line: String,
        /// What is wrong with it.
        reason: String,
    },
    /// The calls parsed but do not fit the scene (unknown object, wrong target, nothing held).
    #[error("{0}")]
    Invalid(String),
}

/// A success judgement.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Answer {
    /// The task was done: the only answer that keeps a trajectory.
    Yes,
    /// It was not.
    No,
    /// The judge cannot tell (or its answer could not be read).
    NotSure,
}

impl Answer {
    /// The answer as the prompts spell it: `yes`, `no`, `not sure`.
    pub fn word(self) -> &'static str {
        match self {
            Answer::Yes => "yes",
            Answer::No => "no",
            Answer::NotSure => "not sure",
        }
    }
}

/// The judge's answer with its reasons.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Verdict {
    /// yes / no / not sure.
    pub answer: Answer,
    /// The success metric the model wrote.
    pub success_metric: String,
    /// Its reasoning.
    pub reasoning: String,
    /// The raw answer text, kept when the answer word could not be read.
    pub raw: Option<String>,
}

/// Removes markdown decoration from a line: bullets, numbering, bold/italics, backticks.
fn strip_item(line: &str) -> (bool, String) {
    let mut s = line.trim();
    let mut bullet = false;
    loop {
        let before = s;
        for p in ["- ", "* ", "• ", "+ ", "– ", "-\t"] {
            if let Some(rest) = s.strip_prefix(p) {
                s = rest.trim_start();
                bullet = true;
            }
        }
        // "1." "1)" "(1)" "1:" "Task 1:" numbering.
        let t = s.trim_start_matches('(');
        let digits = t.chars().take_while(|c| c.is_ascii_digit()).count();
        if digits > 0 && digits < 4 {
            let rest = &t[digits..];
            if let Some(r) = rest.strip_prefix(['.', ')', ':']) {
                s = r.trim_start();
                bullet = true;
            }
        }
        if let Some(r) = s.strip_prefix("**").or_else(|| s.strip_prefix("__")) {
            s = r;
        }
        if s == before {
            break;
        }
    }
    let cleaned = s.replace("**", "").replace('`', "");
    (bullet, cleaned.trim().to_string())
}

fn is_fence(line: &str) -> bool {
    line.trim_start().starts_with("```")
}

/// The text after the last line that opens with `marker` (case-insensitive, decoration
/// allowed), and whatever followed the marker on that line.
fn after_marker<'a>(text: &'a str, marker: &str) -> Option<(String, &'a str)> {
    let mut found = None;
    let mut offset = 0;
    for line in text.split_inclusive('\n') {
        let (_, clean) = strip_item(line);
        let lower = clean.to_ascii_lowercase();
        let lower = lower.trim_start_matches(['#', ' ', '>', '*']);
        if let Some(rest) = lower.strip_prefix(marker) {
            let rest = rest.trim_start();
            if let Some(r) = rest.strip_prefix(':') {
                let same_line_start = clean.len() - r.len();
                found = Some((clean[same_line_start..].trim().to_string(), &text[offset + line.len()..]));
            }
        }
        offset += line.len();
    }
    found
}

/// The answer section: after the last line that opens with `answer:`, or else after the last
/// short line that ends with `answer:` / `answer is:` ("Therefore, the final answer is:").
fn after_answer(text: &str) -> Option<(String, &str)> {
    if let Some(found) = after_marker(text, "answer") {
        return Some(found);
    }
    let mut found = None;
    let mut offset = 0;
    for line in text.split_inclusive('\n') {
        let (_, clean) = strip_item(line);
        let lower = clean.to_ascii_lowercase();
        let lower = lower.trim_end_matches(['*', ' ']);
        if clean.len() < 80 && (lower.ends_with("answer:") || lower.ends_with("answer is:")) {
            found = Some((String::new(), &text[offset + line.len()..]));
        }
        offset += line.len();
    }
    found
}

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
    let mut all: Vec<PrimitiveCall> = steps.iter().flat_map(|s| s.calls.clone()).collect();
    validate(&mut all, graph).map_err(PlanError::Invalid)?;
    let mut it = all.into_iter();
    for s in &mut steps {
        for c in &mut s.calls {
            if let Some(v) = it.next() {
                *c = v;
            }
        }
    }
    Ok(Plan { reasoning, steps })
}

fn sentence_with(text: &str, word: &str) -> String {
    let lower = text.to_ascii_lowercase();
    let Some(i) = lower.find(word) else { return text.trim().chars().take(200).collect() };
    let start = lower[..i].rfind(['.', '\n']).map(|j| j + 1).unwrap_or(0);
    let end = lower[i..].find(['.', '\n']).map(|j| i + j).unwrap_or(text.len());
    text.get(start..end).unwrap_or("").trim().chars().take(200).collect()
}

/// Parses `[Pick('a'); PlaceOn("b")]`, `Pick('a'), PlaceOn('b')` and the like.
pub fn parse_calls(text: &str) -> Result<Vec<PrimitiveCall>, PlanError> {
    let bad = |reason: String| PlanError::Unparseable { line: text.chars().take(200).collect(), reason };
    let chars: Vec<char> = text.chars().collect();
    let mut calls = Vec::new();
    let mut i = 0;
    while i < chars.len() {
        if !chars[i].is_ascii_alphabetic() {
            i += 1;
            continue;
        }
        let start = i;
        while i < chars.len() && (chars[i].is_ascii_alphanumeric() || chars[i] == '_') {
            i += 1;
        }
        let name: String = chars[start..i].iter().collect();
        let mut j = i;
        while j < chars.len() && chars[j] == ' ' {
            j += 1;
        }
        if j >= chars.len() || chars[j] != '(' {
            continue;
        }
        // The argument list up to the matching parenthesis (quotes respected).
        let mut depth = 0;
        let mut quote: Option<char> = None;
        let mut k = j;
        let mut close = None;
        while k < chars.len() {
            let c = chars[k];
            match quote {
                Some(q) if c == q => quote = None,
                Some(_) => {}
                None if c == '\'' || c == '"' => quote = Some(c),
                None if c == '(' => depth += 1,
                None if c == ')' => {
                    depth -= 1;
                    if depth == 0 {
                        close = Some(k);
                        break;
                    }
                }
                None => {}
            }
            k += 1;
        }
        let Some(close) = close else {
            // The model sometimes drops the closing quote or parenthesis: read to the end.
            // The paper's own example writes `PlaceOn('plate)]`: drop the dangling quote.
            let args: String = chars[j + 1..].iter().collect();
            let args = args.trim_end().trim_end_matches([']', ' ', ')', ';']).replace(['\'', '"'], "");
            calls.push(make_call(&name, &args, &bad)?);
            break;
        };
        let args: String = chars[j + 1..close].iter().collect();
        calls.push(make_call(&name, &args, &bad)?);
        i = close + 1;
    }
    Ok(calls)
}

/// One argument of a call.
#[derive(Debug)]
enum Arg {
    Text(String),
    Numbers(Vec<f64>),
    Number(f64),
}

fn split_args(args: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut cur = String::new();
    let (mut depth, mut quote) = (0, None::<char>);
    for c in args.chars() {
        match quote {
            Some(q) if c == q => {
                quote = None;
                cur.push(c);
            }
            Some(_) => cur.push(c),
            None => match c {
                '\'' | '"' => {
                    quote = Some(c);
                    cur.push(c);
                }
                '[' | '(' => {
                    depth += 1;
                    cur.push(c);
                }
                ']' | ')' => {
                    depth -= 1;
                    cur.push(c);
                }
                ',' if depth == 0 => out.push(std::mem::take(&mut cur)),
                _ => cur.push(c),
            },
        }
    }
    if !cur.trim().is_empty() {
        out.push(cur);
    }
    out.into_iter().map(|s| s.trim().to_string()).collect()
}

fn parse_arg(s: &str) -> Option<Arg> {
    let s = s.trim();
    // `obj_name='red block'` keyword style.
    let s = match s.split_once('=') {
        Some((k, v)) if k.trim().chars().all(|c| c.is_ascii_alphanumeric() || c == '_') && !k.trim().is_empty() => {
            v.trim()
        }
        _ => s,
    };
    if s.starts_with('[') || s.starts_with('(') {
        let inner = s.trim_start_matches(['[', '(']).trim_end_matches([']', ')']);
        let nums: Option<Vec<f64>> = inner.split(',').map(|v| v.trim().parse::<f64>().ok()).collect();
        return nums.map(Arg::Numbers);
    }
    if let Ok(v) = s.parse::<f64>() {
        return Some(Arg::Number(v));
    }
    let t = s.trim_matches(|c| c == '\'' || c == '"' || c == '‘' || c == '’').trim();
    (!t.is_empty()).then(|| Arg::Text(t.to_string()))
}

fn make_call(name: &str, args: &str, bad: &dyn Fn(String) -> PlanError) -> Result<PrimitiveCall, PlanError> {
    let parts = split_args(args);
    let parsed: Vec<Option<Arg>> = parts.iter().map(|p| parse_arg(p)).collect();
    let text = |k: usize| match parsed.get(k) {
        Some(Some(Arg::Text(t))) => Ok(t.clone()),
        _ => Err(bad(format!("{name} needs an object name as argument {}", k + 1))),
    };
    let one_text = || {
        if parts.len() != 1 {
            return Err(bad(format!("{name} takes one object name, got {} arguments", parts.len())));
        }
        text(0)
    };
    let canonical = PRIMITIVE_NAMES.iter().find(|p| p.eq_ignore_ascii_case(name)).copied();
    Ok(match canonical {
        Some("Pick") => PrimitiveCall::Pick(one_text()?),
        Some("PlaceOn") => PrimitiveCall::PlaceOn(one_text()?),
        Some("PrismaticJointOpen") => PrimitiveCall::PrismaticJointOpen(one_text()?),
        Some("PrismaticJointClose") => PrimitiveCall::PrismaticJointClose(one_text()?),
        Some("RevoluteJointOpen") => PrimitiveCall::RevoluteJointOpen(one_text()?),
        Some("RevoluteJointClose") => PrimitiveCall::RevoluteJointClose(one_text()?),
        Some("Press") => PrimitiveCall::Press(one_text()?),
        Some("PlaceAt") => {
            let nums: Vec<f64> = match parsed.as_slice() {
                [Some(Arg::Numbers(v))] => v.clone(),
                [Some(Arg::Number(a)), Some(Arg::Number(b)), Some(Arg::Number(c))] => vec![*a, *b, *c],
                _ => return Err(bad("PlaceAt takes a position [x, y, z]".into())),
            };
            match nums.as_slice() {
                [x, y, z] => PrimitiveCall::PlaceAt([*x, *y, *z]),
                _ => return Err(bad(format!("PlaceAt takes three numbers, got {}", nums.len()))),
            }
        }
        Some("Push") => {
            let object = text(0)?;
            let direction = match parsed.get(1) {
                Some(Some(Arg::Numbers(v))) if v.len() == 2 => [v[0], v[1]],
                _ => return Err(bad("Push takes a direction [x, y] as argument 2".into())),
            };
            let distance = match parsed.get(2) {
                Some(Some(Arg::Number(d))) => *d,
                _ => return Err(bad("Push takes a distance in metres as argument 3".into())),
            };
            if parts.len() != 3 {
                return Err(bad(format!("Push takes 3 arguments, got {}", parts.len())));
            }
            PrimitiveCall::Push { object, direction, distance }
        }
        _ => return Err(bad(format!("`{name}` is not a primitive (known: {})", PRIMITIVE_NAMES.join(", ")))),
    })
}

/// Reads a success-inference answer: the word after the last `answer:`.
pub fn parse_verdict(text: &str) -> Verdict {
    let metric =
        after_marker(text, "success metric").map(|(first, rest)| first_paragraph(&first, rest)).unwrap_or_default();
    let reasoning =
        after_marker(text, "reasoning").map(|(first, rest)| first_paragraph(&first, rest)).unwrap_or_default();
    let word = after_answer(text).map(|(first, rest)| {
        if first.is_empty() {
            rest.lines().map(|l| strip_item(l).1).find(|l| !l.is_empty() && !is_fence(l)).unwrap_or_default()
        } else {
            first
        }
    });
    let answer = word.as_deref().map(read_answer_word);
    match answer {
        Some(Some(a)) => Verdict { answer: a, success_metric: metric, reasoning, raw: None },
        _ => Verdict {
            answer: Answer::NotSure,
            success_metric: metric,
            reasoning,
            raw: Some(text.chars().take(2000).collect()),
        },
    }
}

fn first_paragraph(first: &str, rest: &str) -> String {
    let mut s = first.to_string();
    for l in rest.lines() {
        let (_, c) = strip_item(l);
        let lower = c.to_ascii_lowercase();
        if c.is_empty()
            || lower.starts_with("reasoning")
            || lower.starts_with("answer")
            || lower.starts_with("success metric")
        {
            break;
        }
        s.push(' ');
        s.push_str(&c);
    }
    s.trim().to_string()
}

fn read_answer_word(w: &str) -> Option<Answer> {
    let w: String =
        w.to_ascii_lowercase().chars().map(|c| if c.is_alphanumeric() || c == ' ' { c } else { ' ' }).collect();
    let words: Vec<&str> = w.split_whitespace().collect();
    match words.as_slice() {
        ["yes", ..] => Some(Answer::Yes),
        ["not", "sure", ..] | ["unsure", ..] | ["uncertain", ..] => Some(Answer::NotSure),
        ["no", ..] => Some(Answer::No),
        _ => None,
    }
}
