//! The senses and the scene graph against ground truth.

use bbsea::graph::{Detail, Edge, Node, Relation, SceneGraph, build_graph};
use bbsea::math::Aabb;
use bbsea::sense::{Camera, Observation, observe};
use bbsea::sim::{ObjectId, ObjectKind, World};

use crate::util::{repo, world};

fn sensed(w: &World) -> Observation {
    observe(&w.snapshot(), &Camera::pair(320, 240), w.segments()).1
}

/// Calls `f` with every shipped scene, loaded at seeds 0 and 1 and settled for half a second.
fn each_settled_shipped_scene(mut f: impl FnMut(&std::path::Path, u64, &World)) {
    for entry in std::fs::read_dir(repo().join("scenes")).expect("scenes/") {
        let path = entry.expect("entry").path();
        let spec = bbsea::sim::SceneSpec::from_file(&path).expect("parses");
        for seed in 0..2 {
            let mut w = World::load(&spec, seed).expect("loads");
            w.run_for(0.5);
            f(&path, seed, &w);
        }
    }
}

fn settled(json: &str) -> World {
    let mut w = world(json);
    w.run_for(0.5);
    w
}

#[test]
fn sensed_boxes_match_ground_truth_on_every_shipped_scene() {
    let mut checked = 0;
    let (mut worst_c, mut worst_e) = (0.0f64, 0.0f64);
    each_settled_shipped_scene(|path, seed, w| {
        let graph = build_graph(&sensed(w));
        let truth = w.ground_truth();
        for t in &truth.nodes {
            // Nodes are numbered when names repeat; match by object and base name.
            let Some(n) = graph.nodes.iter().find(|n| n.object == t.object && n.name.starts_with(&t.node)) else {
                panic!("{} seed {seed}: {} was not seen", path.display(), t.node);
            };
            let (c, e) = (t.aabb.center(), t.aabb.extents());
            let (sc, se) = (n.bbox.center(), n.bbox.extents());
            for k in 0..3 {
                worst_c = worst_c.max((c[k] - sc[k]).abs());
                worst_e = worst_e.max((e[k] - se[k]).abs());
                assert!(
                    (c[k] - sc[k]).abs() < 0.01,
                    "{} seed {seed}: {} centre axis {k}: truth {:.4} sensed {:.4}",
                    path.display(),
                    n.name,
                    c[k],
                    sc[k]
                );
                assert!(
                    (e[k] - se[k]).abs() < 0.015,
                    "{} seed {seed}: {} extent axis {k}: truth {:.4} sensed {:.4}",
                    path.display(),
                    n.name,
                    e[k],
                    se[k]
                );
            }
            checked += 1;
        }
    });
    println!("{checked} nodes: worst centre error {:.1} mm, worst extent error {:.1} mm", worst_c * 1e3, worst_e * 1e3);
    assert!(checked > 100, "checked {checked} nodes");
}

fn state_of(w: &World, name: &str) -> Option<String> {
    build_graph(&sensed(w)).node(name).and_then(|n| n.state.clone())
}

#[test]
fn drawer_open_and_closed_are_sensed() {
    let closed =
        settled(r#"{ "name": "d", "objects": [ { "kind": "drawer", "color": "brown", "position": [0.65, 0.1] } ] }"#);
    assert_eq!(state_of(&closed, "drawer").as_deref(), Some("closed"));
    let open = settled(
        r#"{ "name": "d", "objects": [ { "kind": "drawer", "color": "brown", "position": [0.65, 0.1], "state": { "opening": 0.7 } } ] }"#,
    );
    assert_eq!(state_of(&open, "drawer").as_deref(), Some("open"));
    let turned = settled(
        r#"{ "name": "d", "objects": [ { "kind": "drawer", "color": "brown", "position": [0.65, -0.1], "yaw_deg": 30, "state": { "opening": 0.7 } } ] }"#,
    );
    assert_eq!(state_of(&turned, "drawer").as_deref(), Some("open"), "the pull axis is estimated, not assumed");
}

#[test]
fn catapult_triggered_and_not_are_sensed() {
    let latched =
        settled(r#"{ "name": "c", "objects": [ { "kind": "catapult", "color": "blue", "position": [0.55, 0.0] } ] }"#);
    assert_eq!(state_of(&latched, "catapult").as_deref(), Some("not triggered"));
    let fired = settled(
        r#"{ "name": "c", "objects": [ { "kind": "catapult", "color": "blue", "position": [0.55, 0.0], "state": { "triggered": true } } ] }"#,
    );
    assert_eq!(state_of(&fired, "catapult").as_deref(), Some("triggered"));
}

fn graph_of(json: &str) -> SceneGraph {
    build_graph(&sensed(&settled(json)))
}

#[test]
fn block_in_the_bowl_is_inside() {
    let g = graph_of(
        r#"{ "name": "r", "objects": [
        { "kind": "bowl", "color": "white", "position": [0.5, 0.0] },
        { "kind": "block", "color": "red", "position": [0.5, 0.01], "on": "bowl" } ] }"#,
    );
    assert!(g.has_edge("red block", Relation::Inside, "bowl"), "{}", g.to_text(Detail::Full));
    assert_eq!(g.edges.len(), 1, "{}", g.to_text(Detail::Full));
}

#[test]
fn block_on_a_block_is_on_top_of() {
    let g = graph_of(
        r#"{ "name": "r", "objects": [
        { "kind": "block", "color": "blue", "position": [0.5, 0.0] },
        { "kind": "block", "color": "red", "position": [0.5, 0.0], "on": "blue block" } ] }"#,
    );
    assert!(g.has_edge("red block", Relation::OnTopOf, "blue block"), "{}", g.to_text(Detail::Full));
    assert_eq!(g.edges.len(), 1, "{}", g.to_text(Detail::Full));
}

#[test]
fn block_in_the_open_drawer_is_inside() {
    let g = graph_of(
        r#"{ "name": "r", "objects": [
        { "kind": "drawer", "color": "brown", "position": [0.68, 0.0], "state": { "opening": 1.0 } },
        { "kind": "block", "color": "green", "position": [0.52, 0.0], "on": "drawer" } ] }"#,
    );
    assert!(g.has_edge("green block", Relation::Inside, "drawer"), "{}", g.to_text(Detail::Full));
    assert_eq!(g.edges.len(), 1, "{}", g.to_text(Detail::Full));
}

#[test]
fn objects_apart_have_no_edge() {
    let g = graph_of(
        r#"{ "name": "r", "objects": [
        { "kind": "bowl", "color": "white", "position": [0.5, -0.2] },
        { "kind": "block", "color": "red", "position": [0.5, 0.0] },
        { "kind": "block", "color": "red", "position": [0.45, 0.2] },
        { "kind": "plate", "color": "yellow", "position": [0.65, 0.2] } ] }"#,
    );
    assert!(g.edges.is_empty(), "{}", g.to_text(Detail::Full));
    assert!(g.node("red block 1").is_some() && g.node("red block 2").is_some(), "instances are numbered");
}

fn node(name: &str, state: Option<&str>, min: [f64; 3], max: [f64; 3]) -> Node {
    let bbox = Aabb { min, max };
    Node {
        name: name.into(),
        object: ObjectId(0),
        kind: ObjectKind::Block,
        is_part: false,
        state: state.map(String::from),
        position: bbox.center(),
        bbox,
        points: vec![],
        parts: Vec::new(),
    }
}

#[test]
fn text_is_the_papers_format_byte_for_byte() {
    let g = SceneGraph {
        nodes: vec![
            node("red block", None, [0.37, -0.23, 0.05], [0.43, -0.17, 0.11]),
            node("blue block", None, [0.37, -0.23, 0.0], [0.43, -0.17, 0.05]),
            node("drawer", Some("closed"), [0.05, -0.55, 0.05], [0.35, -0.25, 0.31]),
            node("drawer handle", None, [0.22, -0.38, 0.17], [0.28, -0.32, 0.19]),
        ],
        edges: vec![Edge { from: 0, relation: Relation::OnTopOf, to: 1 }],
    };
    let full = "  [Nodes]:\n\
\x20   - red block -- position: [0.40, -0.20, 0.08], x_range: [0.37, 0.43], y_range: [-0.23, -0.17], z_range: [0.05, 0.11]\n\
\x20   - blue block -- position: [0.40, -0.20, 0.03], x_range: [0.37, 0.43], y_range: [-0.23, -0.17], z_range: [0.00, 0.05]\n\
\x20   - drawer (closed) -- position: [0.20, -0.40, 0.18], x_range: [0.05, 0.35], y_range: [-0.55, -0.25], z_range: [0.05, 0.31]\n\
\x20   - drawer handle -- position: [0.25, -0.35, 0.18], x_range: [0.22, 0.28], y_range: [-0.38, -0.32], z_range: [0.17, 0.19]\n\
\x20 [Edges]:\n\
\x20   - red block -> on top of -> blue block\n";
    assert_eq!(g.to_text(Detail::Full), full);
    let no_bbox = "  [Nodes]:\n    - red block -- position: [0.40, -0.20, 0.08]\n    - blue block -- position: [0.40, -0.20, 0.03]\n    - drawer (closed) -- position: [0.20, -0.40, 0.18]\n    - drawer handle -- position: [0.25, -0.35, 0.18]\n  [Edges]:\n    - red block -> on top of -> blue block\n";
    assert_eq!(g.to_text(Detail::NoBbox), no_bbox);
    let bare = "  [Nodes]:\n    - red block\n    - blue block\n    - drawer (closed)\n    - drawer handle\n  [Edges]:\n    - red block -> on top of -> blue block\n";
    assert_eq!(g.to_text(Detail::NoBboxPosition), bare);
}

#[test]
fn realsense_depth_noise_keeps_object_centres_within_1_5_cm_on_every_shipped_scene() {
    let noisy = Camera::with_depth_noise(&Camera::pair(320, 240), Some(&bbsea::sense::DepthNoise::realsense_d435()));
    let (mut checked, mut worst_c, mut worst_e, mut worst) = (0, 0.0f64, 0.0f64, String::new());
    each_settled_shipped_scene(|path, seed, w| {
        let exact = build_graph(&sensed(w));
        let (frames, obs) = observe(&w.snapshot(), &noisy, w.segments());
        let missing = frames.iter().map(|f| f.depth.iter().filter(|d| **d == 0.0).count()).sum::<usize>();
        assert!(missing > 0, "{}: the noise drops pixels", path.display());
        let graph = build_graph(&obs);
        for n in &exact.nodes {
            let Some(m) = graph.nodes.iter().find(|m| m.name == n.name) else {
                panic!("{} seed {seed}: {} is not seen under depth noise", path.display(), n.name);
            };
            let (c, e) = (n.bbox.center(), n.bbox.extents());
            let (mc, me) = (m.bbox.center(), m.bbox.extents());
            for k in 0..3 {
                if (c[k] - mc[k]).abs() > worst_c {
                    worst_c = (c[k] - mc[k]).abs();
                    worst = format!("{} seed {seed} {} axis {k}", path.display(), n.name);
                }
                worst_e = worst_e.max((e[k] - me[k]).abs());
                assert!(
                    (c[k] - mc[k]).abs() < 0.015,
                    "{} seed {seed}: {} centre axis {k}: exact depth {:.4}, noisy {:.4}",
                    path.display(),
                    n.name,
                    c[k],
                    mc[k]
                );
            }
            checked += 1;
        }
    });
    println!(
        "{checked} nodes: worst centre shift {:.1} mm ({worst}), worst extent change {:.1} mm",
        worst_c * 1e3,
        worst_e * 1e3
    );
    assert!(checked > 100, "checked {checked} nodes");
}

#[test]
fn graph_takes_a_depth_noise_model_by_name_or_file_and_names_a_bad_one() {
    let dir = tempfile::tempdir().unwrap();
    let scene = repo().join("scenes/table3.json");
    let scene = scene.to_str().unwrap();
    let exact = crate::util::bbsea(dir.path(), &["graph", "--scene", scene]);
    let noisy = crate::util::bbsea(dir.path(), &["graph", "--scene", scene, "--depth-noise", "realsense"]);
    assert!(noisy.status.success(), "{}", String::from_utf8_lossy(&noisy.stderr));
    assert_ne!(exact.stdout, noisy.stdout, "the noise changes the sensed boxes");
    let again = crate::util::bbsea(dir.path(), &["graph", "--scene", scene, "--depth-noise", "realsense"]);
    assert_eq!(noisy.stdout, again.stdout, "the same noise twice");
    let file = dir.path().join("camera-noise.json");
    std::fs::write(&file, r#"{"subpixel": 0.08, "focal_px": 447.0}"#).unwrap();
    let bad = crate::util::bbsea(dir.path(), &["graph", "--scene", scene, "--depth-noise", file.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&bad.stderr);
    assert!(!bad.status.success() && err.contains("camera-noise.json") && err.contains("baseline_m"), "{err}");
}

#[test]
fn rendering_is_deterministic_to_the_byte() {
    let render = || {
        let mut w =
            World::load(&bbsea::sim::SceneSpec::from_file(&repo().join("scenes/table3.json")).unwrap(), 3).unwrap();
        w.run_for(0.5);
        let (frames, _) = observe(&w.snapshot(), &Camera::pair(160, 120), w.segments());
        frames
            .into_iter()
            .map(|f| (f.rgb, f.depth.iter().flat_map(|d| d.to_le_bytes()).collect::<Vec<u8>>(), f.segmentation))
            .collect::<Vec<_>>()
    };
    assert!(render() == render(), "same scene and seed, same bytes");
}

#[test]
fn graph_and_render_run_on_every_shipped_scene() {
    let dir = tempfile::tempdir().unwrap();
    for entry in std::fs::read_dir(repo().join("scenes")).unwrap() {
        let path = entry.unwrap().path();
        let scene = path.to_str().unwrap();
        let out = crate::util::bbsea(dir.path(), &["graph", "--scene", scene]);
        assert!(out.status.success(), "{scene}: {}", String::from_utf8_lossy(&out.stderr));
        let text = String::from_utf8_lossy(&out.stdout);
        assert!(text.starts_with("  [Nodes]:\n") && text.contains("  [Edges]:\n"), "{scene}: {text}");
        let spec = bbsea::sim::SceneSpec::from_file(&path).unwrap();
        assert!(
            text.lines().filter(|l| l.starts_with("    - ") && l.contains(" -- position")).count()
                >= spec.objects.len(),
            "{scene}: every object has a node\n{text}"
        );
        let out_dir = dir.path().join(path.file_stem().unwrap());
        let out = crate::util::bbsea(
            dir.path(),
            &["render", "--scene", scene, "--width", "96", "--height", "72", "--out", out_dir.to_str().unwrap()],
        );
        assert!(out.status.success(), "{scene}: {}", String::from_utf8_lossy(&out.stderr));
        for cam in ["front", "top"] {
            for ch in ["rgb", "depth", "seg"] {
                let png = out_dir.join(format!("{cam}_{ch}.png"));
                let img = image::open(&png).unwrap_or_else(|e| panic!("{}: {e}", png.display()));
                assert_eq!((img.width(), img.height()), (96, 72));
            }
        }
    }
}

#[test]
fn a_noisy_sensing_of_an_empty_table_yields_no_object_and_adds_none_to_a_lone_block() {
    // A scene file needs an object; the empty table is that scene with its object taken out.
    let lone = crate::util::scene(
        r#"{ "name": "lone", "objects": [ { "kind": "block", "color": "red", "position": [0.45, 0.1] } ] }"#,
    );
    let mut empty = World::load(&bbsea::sim::SceneSpec { objects: Vec::new(), ..lone.clone() }, 0).unwrap();
    empty.run_for(0.5);
    for seed in 0..4 {
        let noise = bbsea::sense::DepthNoise { seed, ..bbsea::sense::DepthNoise::realsense_d435() };
        let cameras = Camera::with_depth_noise(&Camera::pair(320, 240), Some(&noise));
        let (frames, obs) = observe(&empty.snapshot(), &cameras, empty.segments());
        assert!(frames.iter().any(|f| f.depth.contains(&0.0)), "seed {seed}: the noise drops pixels");
        let g = build_graph(&obs);
        assert!(g.nodes.is_empty(), "seed {seed}: the empty table, {}", g.to_text(Detail::Full));
    }
    // And on a table with one block, the noise (dropped pixels, edge jitter, grazing angles on
    // the table) adds nothing to it.
    let mut w = World::load(&lone, 0).unwrap();
    w.run_for(0.5);
    for seed in 0..4 {
        let noise = bbsea::sense::DepthNoise { seed, ..bbsea::sense::DepthNoise::realsense_d435() };
        let cameras = Camera::with_depth_noise(&Camera::pair(320, 240), Some(&noise));
        let (frames, obs) = observe(&w.snapshot(), &cameras, w.segments());
        let missing = frames.iter().map(|f| f.depth.iter().filter(|d| **d == 0.0).count()).sum::<usize>();
        assert!(missing > 0, "seed {seed}: the noise drops pixels");
        let g = build_graph(&obs);
        let names: Vec<&str> = g.nodes.iter().map(|n| n.name.as_str()).collect();
        assert_eq!(names, ["red block"], "seed {seed}: {}", g.to_text(Detail::Full));
    }
}

/// A world keeps each camera's render of its leading fixed colliders (the table) and starts every
/// later frame from the same camera there: after the arm and an object have moved, those frames
/// are the ones a world that never rendered before gives, to the byte.
#[test]
fn frames_started_from_the_kept_fixed_render_are_the_fresh_frames() {
    let spec = bbsea::sim::SceneSpec::from_file(&repo().join("scenes/table3.json")).unwrap();
    let cameras = [Camera::pair(160, 120), Camera::pair(96, 64)].concat();
    let act = |w: &mut World| {
        let id = w.ground_truth().object("red block").unwrap().id;
        w.nudge(id, [0.3, 0.1, 0.0]);
        let mut q = w.arm_q();
        q[0] += 0.4;
        q[1] += 0.2;
        w.set_arm_target(q, [0.0; 6]);
        w.run_for(0.6);
    };
    let mut seen = World::load(&spec, 4).unwrap();
    let before = observe(&seen.snapshot(), &cameras, seen.segments()).0;
    act(&mut seen);
    let again = observe(&seen.snapshot(), &cameras, seen.segments()).0;
    let mut fresh = World::load(&spec, 4).unwrap();
    act(&mut fresh);
    let first = observe(&fresh.snapshot(), &cameras, fresh.segments()).0;
    assert!(again != before, "the arm and the block moved in the frames");
    assert!(again == first, "the same frames whether the fixed colliders were cast now or kept");
}
