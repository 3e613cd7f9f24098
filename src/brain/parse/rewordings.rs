//! Paraphrase answers: the rewordings of a task, from a `{"rewordings": [...]}` object or, in
//! text, from the list items after `rewordings:` (either form is read whatever was asked, so a
//! recording made in one format replays in the other).

use serde::Deserialize;

use super::text::{after_marker, is_fence, strip_item};

#[derive(Deserialize)]
struct RewordingsAnswer {
    rewordings: Vec<String>,
}

/// The rewordings an answer lists, in its order, trimmed of quotes, bullets and final
/// punctuation; empty when it lists none.
pub fn parse_rewordings(text: &str) -> Vec<String> {
    let from_json = text
        .find('{')
        .zip(text.rfind('}'))
        .filter(|(a, b)| a < b)
        .and_then(|(a, b)| serde_json::from_str::<RewordingsAnswer>(&text[a..=b]).ok());
    let items: Vec<String> = match from_json {
        Some(a) => a.rewordings,
        None => {
            let body = match after_marker(text, "rewordings") {
                Some((first, rest)) => format!("{first}\n{rest}"),
                None => text.to_string(),
            };
            body.lines()
                .filter(|l| !is_fence(l))
                .map(strip_item)
                .filter(|(bullet, _)| *bullet)
                .map(|(_, i)| i)
                .collect()
        }
    };
    items
        .iter()
        .map(|t| {
            t.trim_matches(|c: char| c == '"' || c == '\'' || c.is_whitespace())
                .trim_end_matches(['.', ';', ',', '!', '?'])
                .trim()
                .to_string()
        })
        .filter(|t| !t.is_empty())
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rewordings_read_from_json_and_from_a_list() {
        let json = r#"Sure! {"rewordings": ["put the red cube on the plate.", " \"set it down\" "]}"#;
        assert_eq!(parse_rewordings(json), ["put the red cube on the plate", "set it down"]);
        let text = "Here you go:\nrewordings:\n - put the red cube on the plate\n2. place the red block on the dish!\nThat is all.";
        assert_eq!(parse_rewordings(text), ["put the red cube on the plate", "place the red block on the dish"]);
        assert!(parse_rewordings("I cannot help with that").is_empty());
    }
}
