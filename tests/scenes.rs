//! Shipped scenes load; bad scene files fail with one line naming the file and the field.

use crate::util::{bbsea, repo};

#[test]
fn every_shipped_scene_loads_and_settles() {
    let dir = repo().join("scenes");
    let mut n = 0;
    for entry in std::fs::read_dir(&dir).expect("scenes/") {
        let path = entry.expect("entry").path();
        let spec = bbsea::sim::SceneSpec::from_file(&path).unwrap_or_else(|e| panic!("{e}"));
        for seed in 0..3 {
            let mut w = bbsea::sim::World::load(&spec, seed).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            w.run_for(0.5);
            for o in w.ground_truth().objects {
                let z = o.aabb.min[2];
                assert!(z > -0.005, "{}: {} sank or fell: bottom at {z}", path.display(), o.name);
            }
        }
        n += 1;
    }
    assert!(n >= 9, "at least nine scenes ship, found {n}");
}

#[test]
fn print_default_emits_a_scene_that_parses() {
    let dir = tempfile::tempdir().unwrap();
    let out = bbsea(dir.path(), &["scene", "print-default"]);
    assert!(out.status.success());
    let path = dir.path().join("default.json");
    std::fs::write(&path, &out.stdout).unwrap();
    bbsea::sim::SceneSpec::from_file(&path).expect("the printed default parses");
}

/// Writes `json` to a file, runs `bbsea scene check` on it, and returns stderr's one line.
fn check_fails(json: &str) -> String {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad.json");
    std::fs::write(&path, json).unwrap();
    let out = bbsea(dir.path(), &["scene", "check", "bad.json"]);
    assert!(!out.status.success(), "a bad scene exits non-zero");
    let err = String::from_utf8_lossy(&out.stderr).trim().to_string();
    assert_eq!(err.lines().count(), 1, "one line: {err}");
    assert!(err.contains("bad.json"), "names the file: {err}");
    err
}

const OK_BLOCK: &str = r#"{ "kind": "block", "color": "red", "position": [0.5, 0.0] }"#;

#[test]
fn missing_field_is_named() {
    let err = check_fails(r#"{ "name": "x", "objects": [ { "kind": "block", "position": [0.5, 0.0] } ] }"#);
    assert!(err.contains("objects[0]") && err.contains("missing field `color`"), "{err}");
}

#[test]
fn wrong_type_is_named() {
    let err = check_fails(r#"{ "name": "x", "objects": [ { "kind": "block", "color": "red", "position": "here" } ] }"#);
    assert!(err.contains("objects[0].position") && err.contains("invalid type"), "{err}");
}

#[test]
fn unknown_kind_is_named() {
    let err =
        check_fails(r#"{ "name": "x", "objects": [ { "kind": "banana", "color": "red", "position": [0.5, 0.0] } ] }"#);
    assert!(err.contains("objects[0].kind") && err.contains("banana"), "{err}");
}

#[test]
fn overlapping_objects_are_named() {
    let err = check_fails(&format!(
        r#"{{ "name": "x", "objects": [ {OK_BLOCK}, {{ "kind": "block", "color": "blue", "position": [0.51, 0.01] }} ] }}"#
    ));
    assert!(err.contains("objects[1] (blue block)") && err.contains("overlaps objects[0] (red block)"), "{err}");
}

#[test]
fn object_off_the_table_is_named() {
    let err =
        check_fails(r#"{ "name": "x", "objects": [ { "kind": "bowl", "color": "red", "position": [0.5, 0.58] } ] }"#);
    assert!(err.contains("objects[0] (bowl)") && err.contains("off the table"), "{err}");
}

#[test]
fn unknown_field_and_bad_json_are_named() {
    let err = check_fails(&format!(r#"{{ "name": "x", "colour": 1, "objects": [ {OK_BLOCK} ] }}"#));
    assert!(err.contains("unknown field `colour`"), "{err}");
    let err = check_fails(r#"{ "name": "x", "objects": [ "#);
    assert!(err.contains("bad.json"), "{err}");
}

#[test]
fn a_closed_pipe_ends_the_output_quietly() {
    use std::io::{BufRead, BufReader};
    let mut child = std::process::Command::new(crate::util::bbsea_bin())
        .args(["propose", "--out", "/dev/null"])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut first = String::new();
    BufReader::new(child.stdout.take().unwrap()).read_line(&mut first).unwrap();
    let out = child.wait_with_output().unwrap();
    assert!(first.contains("tasks"), "{first}");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!err.contains("panicked"), "no panic on a broken pipe: {err}");
}
