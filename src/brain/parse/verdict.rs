//! Success-inference answers: the word after the last `answer:`.

use super::text::{after_answer, after_marker, is_fence, strip_item};
use super::{Answer, Verdict};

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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_word_after_the_last_answer_marker_decides() {
        let v = parse_verdict(
            "Success metric: the block is right.\nReasoning: it moved.\nAnswer: no\n...\n**Answer:** Yes.",
        );
        assert_eq!(v.answer, Answer::Yes);
        assert_eq!(
            (v.success_metric.as_str(), v.reasoning.as_str(), v.raw),
            ("the block is right.", "it moved.", None)
        );
        assert_eq!(parse_verdict("Therefore, the final answer is:\n\n`not sure`").answer, Answer::NotSure);
    }

    #[test]
    fn an_unreadable_answer_is_not_sure_and_keeps_the_text() {
        let v = parse_verdict("I think it probably worked");
        assert_eq!(v.answer, Answer::NotSure);
        assert_eq!(v.raw.as_deref(), Some("I think it probably worked"));
    }
}
