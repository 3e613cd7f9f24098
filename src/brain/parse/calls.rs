//! Primitive calls as models write them.

use super::PlanError;
use crate::brain::primitive::{PRIMITIVE_NAMES, PrimitiveCall};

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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn calls_in_the_styles_models_write() {
        let c = parse_calls(r#"[Pick("red block"); PlaceAt([0.1, -0.2, 0.05]), push(obj_name='bowl', [-1, 0], 0.1)]"#)
            .unwrap();
        assert_eq!(
            c,
            [
                PrimitiveCall::Pick("red block".into()),
                PrimitiveCall::PlaceAt([0.1, -0.2, 0.05]),
                PrimitiveCall::Push { object: "bowl".into(), direction: [-1.0, 0.0], distance: 0.1 }
            ]
        );
        // The paper's own example drops a closing quote.
        assert_eq!(parse_calls("[PlaceOn('plate)]").unwrap(), [PrimitiveCall::PlaceOn("plate".into())]);
    }

    #[test]
    fn wrong_arity_and_unknown_primitives_are_errors_naming_the_problem() {
        for (text, says) in [
            ("Pick('a', 'b')", "one object name"),
            ("PlaceAt([0.1, 0.2])", "three numbers"),
            ("Push('bowl', [1, 0])", "distance"),
            ("Teleport('bowl')", "not a primitive"),
        ] {
            let e = parse_calls(text).unwrap_err().to_string();
            assert!(e.contains(says), "{text}: {e}");
        }
    }
}
