//! The answer corpus (tests/fixtures/answers): realistic answers of the three stages, each with
//! the outcome it must parse to. Broken answers must be reported with a reason.

use bbsea::brain::PlanError;
use bbsea::brain::parse::{parse_plan, parse_tasks, parse_verdict};
use bbsea::graph::{SceneGraph, build_graph};
use bbsea::sense::{Camera, observe};
use bbsea::sim::{SceneSpec, World};

use crate::util::repo;

/// One corpus entry: its header fields and the answer text.
pub struct Entry {
    /// File name.
    pub name: String,
    /// `propose`, `decompose` or `judge`.
    pub stage: String,
    /// The expected outcome.
    pub expect: String,
    /// The answer.
    pub text: String,
}

/// Reads every entry of the corpus.
pub fn corpus() -> Vec<Entry> {
    let mut out = Vec::new();
    let mut paths: Vec<_> =
        std::fs::read_dir(repo().join("tests/fixtures/answers")).unwrap().map(|e| e.unwrap().path()).collect();
    paths.sort();
    for p in paths {
        let raw = std::fs::read_to_string(&p).unwrap();
        let (head, text) = raw.split_once("---\n").unwrap_or_else(|| panic!("{}: no --- line", p.display()));
        let field = |k: &str| head.lines().find_map(|l| l.strip_prefix(&format!("# {k}: "))).map(str::to_string);
        out.push(Entry {
            name: p.file_name().unwrap().to_string_lossy().into(),
            stage: field("stage").unwrap_or_else(|| panic!("{}: no stage", p.display())),
            expect: field("expect").unwrap_or_else(|| panic!("{}: no expect", p.display())),
            text: text.to_string(),
        });
    }
    out
}

/// The graph decomposition answers are checked against: table3 at seed 0.
pub fn table3_graph() -> SceneGraph {
    let mut w = World::load(&SceneSpec::from_file(&repo().join("scenes/table3.json")).unwrap(), 0).unwrap();
    w.run_for(0.5);
    build_graph(&observe(&w.snapshot(), &Camera::pair(160, 120), w.segments()).1)
}

#[test]
fn every_corpus_answer_parses_to_its_expected_outcome() {
    let g = table3_graph();
    let entries = corpus();
    assert!(entries.len() >= 30, "at least 30 answers, found {}", entries.len());
    for stage in ["propose", "decompose", "judge"] {
        assert!(entries.iter().filter(|e| e.stage == stage).count() >= 5, "{stage} is covered");
    }
    for e in &entries {
        match e.stage.as_str() {
            "propose" => {
                let t = parse_tasks(&e.text);
                let words: Vec<&str> = e.expect.split_whitespace().collect();
                let n: usize = words[1].parse().unwrap();
                assert_eq!(t.tasks.len(), n, "{}: {:?}", e.name, t);
                if let Some(r) = words.iter().position(|w| *w == "rejected") {
                    assert_eq!(
                        t.rejected.len(),
                        words[r + 1].parse::<usize>().unwrap(),
                        "{}: {:?}",
                        e.name,
                        t.rejected
                    );
                    assert!(t.rejected.iter().all(|(_, why)| !why.is_empty()), "{}: reasons", e.name);
                }
            }
            "decompose" => {
                let got = parse_plan(&e.text, &g);
                if let Some(calls) = e.expect.strip_prefix("ok ") {
                    let plan = got.unwrap_or_else(|err| panic!("{}: {err}", e.name));
                    let shown: Vec<String> = plan.calls().map(|c| c.to_string()).collect();
                    assert_eq!(shown.join("; "), calls, "{}", e.name);
                } else {
                    let kind = e.expect.strip_prefix("error ").unwrap();
                    let err = got.expect_err(&e.name);
                    let matches = match kind {
                        "no_answer" => matches!(err, PlanError::NoAnswer),
                        "infeasible" => matches!(err, PlanError::Infeasible(_)),
                        "empty" => matches!(err, PlanError::Empty),
                        "unparseable" => matches!(err, PlanError::Unparseable { .. }),
                        "invalid" => matches!(err, PlanError::Invalid(_)),
                        k => panic!("{}: unknown expectation {k}", e.name),
                    };
                    assert!(matches, "{}: expected {kind}, got {err:?}", e.name);
                    assert!(err.to_string().len() > 10, "{}: a reason: {err}", e.name);
                }
            }
            "judge" => {
                let v = parse_verdict(&e.text);
                let want = match e.expect.as_str() {
                    "yes" => bbsea::brain::Answer::Yes,
                    "no" => bbsea::brain::Answer::No,
                    _ => bbsea::brain::Answer::NotSure,
                };
                assert_eq!(v.answer, want, "{}: {v:?}", e.name);
            }
            s => panic!("{}: unknown stage {s}", e.name),
        }
    }
}
