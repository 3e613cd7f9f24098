//! Seeded inputs for the parser fuzzer: corpus answers mutated (inserts of structural
//! characters, deletions, duplications, truncations, splices) and token soup. Used by
//! `tests/fuzz.rs` (a quick run in the suite) and `examples/fuzz_parsers.rs` (a million).

use bbsea::graph::{Node, SceneGraph};
use bbsea::math::Aabb;
use bbsea::sim::{ObjectId, ObjectKind};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const CHARS: &[char] = &[
    '\'', '"', '[', ']', '(', ')', ',', ';', '|', ':', '-', '*', '`', '\n', ' ', '0', '1', '9', '.', 'e', '+', 'é',
    '’', '‘', '—', '\t', '#', '=', 'a', 'Z', '\u{0}', '\u{feff}',
];
const TOKENS: &[&str] = &[
    "answer:",
    "Answer:",
    "**Answer:**",
    "reasoning:",
    "tasks:",
    "success metric:",
    " - ",
    "1.",
    "2)",
    "(3)",
    "|",
    "[",
    "]",
    "(",
    ")",
    "Pick(",
    "PlaceOn(",
    "PlaceAt(",
    "Push(",
    "Press(",
    "PrismaticJointOpen(",
    "RevoluteJointClose(",
    "'red block'",
    "\"bowl\"",
    "'drawer handle'",
    "'catapult button'",
    "'",
    "\"",
    ",",
    ";",
    "\n",
    "```",
    "**",
    "yes",
    "no",
    "not sure",
    "-0.5",
    "1e308",
    "NaN",
    "inf",
    "-",
    "obj_name=",
    "[0, 1]",
    "[0.1, 0.2, 0.3]",
    "0.1",
    "cannot be done",
    "red block 1",
    "  ",
    "é",
    "\u{1F600}",
];

/// A graph with every kind of node the validator distinguishes.
pub fn graph() -> SceneGraph {
    let n = |name: &str, kind, is_part, id| Node {
        name: name.into(),
        object: ObjectId(id),
        kind,
        is_part,
        state: None,
        position: [0.5, 0.0, 0.02],
        bbox: Aabb { min: [0.48, -0.02, 0.0], max: [0.52, 0.02, 0.04] },
        points: vec![],
        parts: Vec::new(),
    };
    SceneGraph {
        nodes: vec![
            n("red block", ObjectKind::Block, false, 0),
            n("green block", ObjectKind::Block, false, 1),
            n("bowl", ObjectKind::Bowl, false, 2),
            n("drawer", ObjectKind::Drawer, false, 3),
            n("drawer handle", ObjectKind::Drawer, true, 3),
            n("catapult", ObjectKind::Catapult, false, 4),
            n("catapult button", ObjectKind::Catapult, true, 4),
        ],
        edges: vec![],
    }
}

/// The corpus answers, as seeds for mutation.
pub fn seeds() -> Vec<String> {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/answers");
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .map(|d| d.filter_map(|e| e.ok()).filter_map(|e| std::fs::read_to_string(e.path()).ok()).collect())
        .unwrap_or_default();
    v.sort();
    v
}

/// The `i`-th input of a run seeded with `seed`.
pub struct Inputs {
    rng: ChaCha8Rng,
    seeds: Vec<Vec<char>>,
}

impl Inputs {
    /// A generator.
    pub fn new(seed: u64) -> Inputs {
        Inputs {
            rng: ChaCha8Rng::seed_from_u64(seed),
            seeds: seeds().into_iter().map(|s| s.chars().collect()).collect(),
        }
    }

    /// The next input.
    pub fn next_input(&mut self) -> String {
        let r = &mut self.rng;
        if self.seeds.is_empty() || r.random_bool(0.25) {
            let n = r.random_range(0..40);
            return (0..n).map(|_| TOKENS[r.random_range(0..TOKENS.len())]).collect();
        }
        let mut s = self.seeds[r.random_range(0..self.seeds.len())].clone();
        for _ in 0..r.random_range(1..8) {
            let len = s.len();
            match r.random_range(0..6) {
                0 => s.insert(r.random_range(0..=len), CHARS[r.random_range(0..CHARS.len())]),
                1 if len > 0 => {
                    let a = r.random_range(0..len);
                    let b = (a + r.random_range(0..20)).min(len);
                    s.drain(a..b);
                }
                2 if len > 0 => {
                    let a = r.random_range(0..len);
                    let b = (a + r.random_range(0..40)).min(len);
                    let piece: Vec<char> = s[a..b].to_vec();
                    let at = r.random_range(0..=len);
                    s.splice(at..at, piece);
                }
                3 if len > 0 => s.truncate(r.random_range(0..len)),
                4 => {
                    let t: Vec<char> = TOKENS[r.random_range(0..TOKENS.len())].chars().collect();
                    let at = r.random_range(0..=len);
                    s.splice(at..at, t);
                }
                _ => {
                    let other = &self.seeds[r.random_range(0..self.seeds.len())];
                    let cut = r.random_range(0..=other.len());
                    let at = r.random_range(0..=len);
                    s.splice(at..at, other[cut..].iter().copied());
                }
            }
        }
        s.into_iter().collect()
    }
}

/// Runs every parser on one input; `Err` carries the panic message.
pub fn run_parsers(text: &str, g: &SceneGraph) -> Result<(), String> {
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        let _ = bbsea::brain::parse::parse_tasks(text);
        let _ = bbsea::brain::parse::parse_plan(text, g);
        let _ = bbsea::brain::parse::parse_verdict(text);
        let _ = bbsea::brain::parse::parse_calls(text);
    }))
    .map_err(|p| {
        p.downcast_ref::<String>()
            .cloned()
            .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
            .unwrap_or_default()
    })
}
