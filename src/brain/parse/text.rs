//! The text helpers the parsers share: markdown decoration, fences, marked sections.

/// Removes markdown decoration from a line: bullets, numbering, bold/italics, backticks.
pub(super) fn strip_item(line: &str) -> (bool, String) {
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

pub(super) fn is_fence(line: &str) -> bool {
    line.trim_start().starts_with("```")
}

/// The text after the last line that opens with `marker` (case-insensitive, decoration
/// allowed), and whatever followed the marker on that line.
pub(super) fn after_marker<'a>(text: &'a str, marker: &str) -> Option<(String, &'a str)> {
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
pub(super) fn after_answer(text: &str) -> Option<(String, &str)> {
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
