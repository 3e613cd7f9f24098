//! Ground truth you can trust: every predicate on both sides of its thresholds (constructed
//! states), a real catapult launch, and null baselines that no shipped task gives away.

use bbsea::brain::{Backend, Brain, BrainConfig, PrimitiveCall as P};
use bbsea::collect::{Acted, Body, Controller, EpisodeConfig, EpisodeError, Failure, Judge, Primitives, run_episode};
use bbsea::eval::{EvalConfig, EvalController, run_suite};
use bbsea::graph::SceneGraph;
use bbsea::sim::{CatapultFiring, GroundTruth};
use bbsea::tasks::{Predicate, SceneRef, Suite, SuiteTask};

use crate::util::{repo, scene, world};

/// The settled ground truth of a scene.
fn truth(json: &str) -> GroundTruth {
    let mut w = world(json);
    w.run_for(0.5);
    w.ground_truth()
}

fn pred(json: &str) -> Predicate {
    serde_json::from_str(json).expect("predicate")
}

fn holds(p: &Predicate, before: &GroundTruth, after: &GroundTruth) -> bool {
    p.holds(before, after).expect("evaluates")
}

const STICK_AND_BLOCK: &str = r#"{ "name": "s", "objects": [
    { "kind": "stick", "color": "yellow", "position": [0.50, 0.0] },
    { "kind": "block", "color": "red", "position": [0.40, -0.25] } ] }"#;

#[test]
fn aligned_needs_the_block_on_the_table_beside_the_stick_on_its_axis() {
    let t0 = truth(STICK_AND_BLOCK);
    let p = pred(r#"{ "aligned": { "object": "red block", "with": "stick", "within_m": 0.03 } }"#);
    let at = |c: [f64; 3]| holds(&p, &t0, &placed(&t0, &[("red block", c)]));
    assert!(at([0.66, 0.0, 0.02]), "on the axis past the stick's end");
    assert!(at([0.66, 0.025, 0.02]), "2.5 cm off the axis");
    assert!(!at([0.66, 0.04, 0.02]), "4 cm off the axis");
    assert!(!at([0.50, 0.0, 0.045]), "lying on the stick");
    assert!(!at([0.90, 0.0, 0.02]), "on the axis but 30 cm past the end");
    assert!(!at([0.66, 0.0, 0.10]), "over the axis, in the air");
    assert!(!holds(&p, &t0, &t0), "where it starts");
}

#[test]
fn on_top_of_a_round_plate_means_within_its_rim() {
    let t0 = truth(
        r#"{ "name": "p", "objects": [
        { "kind": "plate", "color": "yellow", "position": [0.50, 0.0] },
        { "kind": "block", "color": "red", "position": [0.40, -0.25] } ] }"#,
    );
    let p = pred(r#"{ "on_top": { "object": "red block", "support": "plate" } }"#);
    let top = t0.object("plate").expect("plate").aabb.max[2];
    let at = |c: [f64; 3]| holds(&p, &t0, &placed(&t0, &[("red block", c)]));
    assert!(at([0.50, 0.0, top + 0.02]), "on the plate's middle");
    assert!(at([0.56, 0.0, top + 0.02]), "6 cm out, inside the 9 cm rim");
    assert!(!at([0.575, 0.075, 0.02]), "beside the plate on the table, inside its square box's corner");
    assert!(!at([0.575, 0.075, top + 0.02]), "at plate height in the box's corner, outside the rim");
    assert!(!at([0.50, 0.0, top + 0.035]), "1.5 cm above the plate");
    assert!(!holds(&p, &t0, &t0), "where it starts");
}

#[test]
fn inside_a_drawer_means_in_its_tray_not_on_or_in_front_of_the_cabinet() {
    let t0 = truth(
        r#"{ "name": "d", "objects": [
        { "kind": "drawer", "color": "brown", "position": [0.70, 0.20], "state": { "opening": 1.0 } },
        { "kind": "block", "color": "red", "position": [0.40, -0.25] } ] }"#,
    );
    let p = pred(r#"{ "inside": { "object": "red block", "container": "drawer" } }"#);
    let d = t0.object("drawer").expect("drawer");
    let tray = *d.part(bbsea::sim::PartKind::Tray).expect("a tray");
    let housing = *d.part(bbsea::sim::PartKind::Housing).expect("a housing");
    let at = |c: [f64; 3]| holds(&p, &t0, &placed(&t0, &[("red block", c)]));
    let tc = tray.center();
    assert!(at([tc[0], tc[1], tray.min[2] + 0.03]), "in the open tray");
    let hc = housing.center();
    assert!(!at([hc[0], hc[1], housing.max[2] + 0.02]), "on the cabinet's top");
    assert!(!at([tray.min[0] - 0.03, tc[1], 0.02]), "on the table in front of the open tray");
    assert!(!at([tc[0], tc[1], tray.max[2] + 0.02]), "above the tray's rim (held over it)");
    assert!(!holds(&p, &t0, &t0), "where it starts");
}

#[test]
fn a_side_needs_the_object_on_the_table_and_near_the_reference() {
    let t0 = truth(STICK_AND_BLOCK);
    let p = pred(r#"{ "side": { "object": "red block", "side": "left", "of": "stick" } }"#);
    let at = |c: [f64; 3]| holds(&p, &t0, &placed(&t0, &[("red block", c)]));
    assert!(at([0.50, -0.10, 0.02]), "10 cm to the left");
    assert!(at([0.50, -0.25, 0.02]), "23.75 cm from the stick's box");
    assert!(!at([0.50, -0.28, 0.02]), "26.75 cm from it: not near");
    assert!(!at([0.50, -0.10, 0.15]), "to the left but held in the air");
    assert!(!at([0.50, 0.10, 0.02]), "to the right");
}

#[test]
fn moved_and_moved_towards_need_the_object_back_on_the_table() {
    let t0 = truth(STICK_AND_BLOCK);
    let moved = pred(r#"{ "moved": { "object": "red block", "direction": [0, 1], "at_least_m": 0.05 } }"#);
    let towards = pred(r#"{ "moved_towards": { "object": "red block", "target": "stick", "at_least_m": 0.05 } }"#);
    let b = t0.object("red block").expect("block").aabb.center();
    let after = |c: [f64; 3]| placed(&t0, &[("red block", c)]);
    let pushed = after([b[0], b[1] + 0.08, 0.02]);
    assert!(holds(&moved, &t0, &pushed) && holds(&towards, &t0, &pushed), "pushed 8 cm right, towards the stick");
    let nudged = after([b[0], b[1] + 0.04, 0.02]);
    assert!(!holds(&moved, &t0, &nudged) && !holds(&towards, &t0, &nudged), "4 cm is under 5 cm");
    let lifted = after([b[0], b[1] + 0.08, 0.12]);
    assert!(!holds(&moved, &t0, &lifted) && !holds(&towards, &t0, &lifted), "held 10 cm up");
}

#[test]
fn launched_needs_a_release_during_the_episode_with_the_object_on_the_arm_and_a_throw() {
    let t0 = truth(
        r#"{ "name": "c", "objects": [
        { "kind": "catapult", "color": "blue", "position": [0.55, 0.15] },
        { "kind": "block", "color": "green", "position": [0.40, -0.20] } ] }"#,
    );
    let p = pred(r#"{ "launched": { "object": "green block", "catapult": "catapult" } }"#);
    let block = t0.object("green block").expect("block").id;
    let in_cup = [0.49, 0.15, 0.05];
    let fired = |on_arm: bool, landed: [f64; 3]| {
        let mut t = placed(&t0, &[("green block", landed)]);
        let cat = t.objects.iter_mut().find(|o| o.name == "catapult").expect("catapult");
        cat.arm_angle_rad = Some(1.9);
        cat.firing = Some(CatapultFiring { step: 500, on_arm: if on_arm { vec![(block, in_cup)] } else { vec![] } });
        t
    };
    assert!(holds(&p, &t0, &fired(true, [0.80, 0.15, 0.02])), "thrown 31 cm");
    assert!(holds(&p, &t0, &fired(true, [0.64, 0.15, 0.02])), "thrown 15 cm");
    assert!(!holds(&p, &t0, &fired(true, [0.60, 0.15, 0.02])), "fell 11 cm");
    assert!(!holds(&p, &t0, &fired(false, [0.80, 0.15, 0.02])), "not on the arm when it fired");
    assert!(!holds(&p, &t0, &fired(true, [0.99, 0.15, -0.30])), "fell off the table's edge");
    let already = fired(true, [0.80, 0.15, 0.02]);
    assert!(!holds(&p, &already, &already), "released before the episode");
    assert!(!holds(&p, &t0, &t0), "never released");
}

fn scripted() -> Brain {
    Brain::new(Backend::Scripted, BrainConfig::default())
}

fn table3_task(name: &str) -> SuiteTask {
    let suite = Suite::from_file(&repo().join("suites/table3.json")).expect("suite");
    suite.tasks.into_iter().find(|t| t.task == name).expect("task")
}

#[test]
fn every_kept_launch_threw_the_block_out_of_the_cup() {
    let task = table3_task("launch the green block using the catapult");
    let brain = scripted();
    let rt = tokio::runtime::Runtime::new().unwrap();
    let judge = Judge { brain: &brain, rt: rt.handle() };
    let cfg = EpisodeConfig { record: false, ..EpisodeConfig::default() };
    let mut kept = 0;
    for seed in 0..8 {
        let r = run_episode(&task, seed, seed, &mut Primitives::new(&brain, rt.handle()), judge, &cfg).unwrap();
        if r.failure.is_some() {
            continue;
        }
        kept += 1;
        let cat0 = r.truth_before.object("catapult").unwrap();
        let cat = r.truth_after.object("catapult").unwrap();
        let block = r.truth_after.object("green block").unwrap();
        assert!(cat0.firing.is_none(), "seed {seed}: latched at the start");
        let f = cat.firing.as_ref().unwrap_or_else(|| panic!("seed {seed}: kept, but the catapult never fired"));
        let (_, at) =
            f.on_arm.iter().find(|(id, _)| *id == block.id).unwrap_or_else(|| panic!("seed {seed}: not on the arm"));
        // In the cup: the arm's free end, at the catapult's -x end (the hinge is at +x).
        let local = cat0.pose.inverse_transform_point(&nalgebra::Point3::new(at[0], at[1], at[2]));
        assert!(
            local.x < -0.03 && local.y.abs() < 0.03,
            "seed {seed}: in the cup, at {local:?} in the catapult's frame"
        );
        let p = block.pose.translation.vector;
        let d = (p.x - at[0]).hypot(p.y - at[1]);
        assert!(d >= 0.15 && block.aabb.min[2] > -0.01, "seed {seed}: landed {d:.2} m away at {p:?}");
        assert_eq!(r.meta.truth_success, Some(true), "seed {seed}: the predicate agrees");
    }
    assert!(kept >= 5, "{kept} of 8 kept");
}

/// A fixed list of calls through the primitives (a plan no brain gave).
struct Calls(Vec<P>);

impl Controller for Calls {
    fn plan(&mut self, _task: &str, _first: &SceneGraph) -> Result<Result<Vec<String>, Failure>, EpisodeError> {
        Ok(Ok(self.0.iter().map(|c| c.to_string()).collect()))
    }

    fn act(&mut self, _task: &str, body: &mut Body<'_>) -> Result<Acted, EpisodeError> {
        let mut acted = Acted::default();
        let (mut graph, mut held) = (body.first.clone(), None);
        for c in &self.0 {
            bbsea::act::primitives::execute(body.world, body.observer, body.arm, &graph, c, &mut held)
                .unwrap_or_else(|e| panic!("{c}: {e}"));
            graph = body.sense();
            acted.graphs.push(graph.clone());
        }
        Ok(acted)
    }
}

#[test]
fn a_block_dropped_beside_the_catapult_and_the_button_pressed_is_not_launched() {
    let spec = scene(
        r#"{ "name": "c", "objects": [
        { "kind": "catapult", "color": "blue", "position": [0.55, 0.15] },
        { "kind": "block", "color": "green", "position": [0.45, -0.15] } ] }"#,
    );
    let task = SuiteTask {
        task: "launch the green block using the catapult".into(),
        scene: SceneRef::Inline(Box::new(spec)),
        success: Some(pred(r#"{ "launched": { "object": "green block", "catapult": "catapult" } }"#)),
        paper: Default::default(),
        paraphrase_of: None,
    };
    let brain = scripted();
    let rt = tokio::runtime::Runtime::new().unwrap();
    let judge = Judge { brain: &brain, rt: rt.handle() };
    let mut calls =
        Calls(vec![P::Pick("green block".into()), P::PlaceAt([0.55, 0.05, 0.02]), P::Press("catapult button".into())]);
    let cfg = EpisodeConfig { record: false, ..EpisodeConfig::default() };
    let r = run_episode(&task, 0, 0, &mut calls, judge, &cfg).unwrap();
    let cat = r.truth_after.object("catapult").unwrap();
    assert!(cat.arm_angle_rad.unwrap() > 1.0, "the catapult fired");
    assert_eq!(r.meta.truth_success, Some(false), "not launched by the predicate");
    assert_ne!(r.meta.verdict, "yes", "not launched by the scripted judge: {}", r.meta.reasoning);
}

#[test]
fn a_do_nothing_episode_succeeds_on_no_task_of_any_shipped_suite() {
    let brain = scripted();
    let rt = tokio::runtime::Runtime::new().unwrap();
    let judge = Judge { brain: &brain, rt: rt.handle() };
    let cfg = EvalConfig { episodes: 3, seed_base: 0, record: None, depth_noise: None, ..EvalConfig::default() };
    let (mut checked, mut given_away) = (0, Vec::new());
    for entry in std::fs::read_dir(repo().join("suites")).unwrap() {
        let path = entry.unwrap().path();
        let mut suite = Suite::from_file(&path).unwrap_or_else(|e| panic!("{e}"));
        suite.tasks.retain(|t| t.success.is_some());
        checked += suite.tasks.len();
        let report = run_suite(&suite, &[EvalController::Idle { max_steps: 10 }], judge, &cfg, &|_| {}).unwrap();
        for t in &report.results[0].tasks {
            let wins: Vec<u64> = t.episodes.iter().filter(|e| e.success).map(|e| e.seed).collect();
            if !wins.is_empty() {
                given_away.push(format!("{}: '{}' (seeds {wins:?})", path.display(), t.task));
            }
        }
    }
    assert!(given_away.is_empty(), "hold without the arm moving:\n{}", given_away.join("\n"));
    assert!(checked >= 60, "{checked} tasks checked");
}

/// Each paraphrase suite says trained tasks in other words: its `paraphrase_of` is a task of
/// another shipped suite with the same scene and predicate, `--own-words` evaluates that
/// wording, and a suite whose task paraphrases nothing is refused naming the field.
#[test]
fn every_paraphrase_suite_says_a_trained_task_of_the_same_scene_and_predicate() {
    let suites: Vec<(std::path::PathBuf, Suite)> = std::fs::read_dir(repo().join("suites"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .map(|p| {
            let s = Suite::from_file(&p).unwrap_or_else(|e| panic!("{e}"));
            (p, s)
        })
        .collect();
    let scene = |t: &SuiteTask| serde_json::to_string(t.spec().expect("loaded")).unwrap();
    let mut paraphrases = 0;
    for (path, suite) in suites.iter().filter(|(_, s)| s.tasks.iter().any(|t| t.paraphrase_of.is_some())) {
        let own = suite.clone().in_own_words(path).unwrap_or_else(|e| panic!("{e}"));
        for (p, o) in suite.tasks.iter().zip(&own.tasks) {
            assert_ne!(p.task, o.task, "{}: '{}' is its own words", path.display(), p.task);
            let trained = suites
                .iter()
                .filter(|(q, _)| q != path)
                .flat_map(|(_, s)| &s.tasks)
                .filter(|t| t.task == o.task && t.paraphrase_of.is_none())
                .any(|t| t.success == p.success && scene(t) == scene(p));
            assert!(trained, "{}: '{}' paraphrases no shipped task of its scene and predicate", path.display(), o.task);
            paraphrases += 1;
        }
    }
    assert!(paraphrases >= 23, "{paraphrases} paraphrases");
    let table4 = repo().join("suites/table4.json");
    let err = Suite::from_file(&table4).unwrap().in_own_words(&table4).unwrap_err().to_string();
    assert!(err.contains("table4.json") && err.contains("tasks[0].paraphrase_of"), "{err}");
}

/// `t0` with the named objects' boxes centred at the given points, in order (instances that
/// share a name take the points in scene-file order).
fn placed(t0: &GroundTruth, moves: &[(&str, [f64; 3])]) -> GroundTruth {
    let mut t = t0.clone();
    let mut used = vec![false; t.objects.len()];
    for (name, c) in moves {
        let i = (0..t.objects.len()).find(|&i| !used[i] && t.objects[i].name == *name).expect("an instance left");
        used[i] = true;
        let o = &mut t.objects[i];
        let now = o.aabb.center();
        let d = [c[0] - now[0], c[1] - now[1], c[2] - now[2]];
        for (k, dk) in d.into_iter().enumerate() {
            o.aabb.min[k] += dk;
            o.aabb.max[k] += dk;
        }
        o.pose.translation.vector += nalgebra::Vector3::new(d[0], d[1], d[2]);
    }
    t
}

const MANY_BLOCKS: &str = r#"{ "name": "m", "objects": [
    { "kind": "block", "color": "red", "position": [0.40, -0.30] },
    { "kind": "block", "color": "red", "position": [0.50, -0.10] },
    { "kind": "block", "color": "red", "position": [0.40, 0.10] },
    { "kind": "block", "color": "green", "position": [0.60, 0.30] },
    { "kind": "block", "color": "blue", "position": [0.30, 0.30] },
    { "kind": "stick", "color": "yellow", "position": [0.65, -0.25] } ] }"#;

#[test]
fn stacks_need_each_block_on_the_one_below_and_colours_count_distinct() {
    let t0 = truth(MANY_BLOCKS);
    let red = "red block";
    let stacked = pred(r#"{ "stacked": { "objects": ["red block"] } }"#);
    let three = pred(r#"{ "colour_stack": { "count": 3 } }"#);
    let on_red = pred(r#"{ "all_on": { "objects": ["green block"], "support": ["red block"] } }"#);
    let tower = placed(&t0, &[(red, [0.5, 0.0, 0.02]), (red, [0.5, 0.0, 0.06]), (red, [0.505, 0.0, 0.10])]);
    assert!(holds(&stacked, &t0, &tower), "three red blocks in one tower");
    let two_and_one = placed(&t0, &[(red, [0.5, 0.0, 0.02]), (red, [0.5, 0.0, 0.06]), (red, [0.4, 0.2, 0.02])]);
    assert!(!holds(&stacked, &t0, &two_and_one), "one red block left beside the tower");
    let leaning = placed(&t0, &[(red, [0.5, 0.0, 0.02]), (red, [0.5, 0.0, 0.06]), (red, [0.53, 0.0, 0.10])]);
    assert!(!holds(&stacked, &t0, &leaning), "the top one's centre past the one below");
    assert!(!holds(&stacked, &t0, &t0) && !holds(&three, &t0, &t0) && !holds(&on_red, &t0, &t0));
    let mixed =
        placed(&t0, &[(red, [0.5, 0.0, 0.02]), ("green block", [0.5, 0.0, 0.06]), ("blue block", [0.5, 0.0, 0.10])]);
    assert!(holds(&three, &t0, &mixed) && holds(&on_red, &t0, &mixed), "red, green, blue in one tower");
    assert!(!holds(&three, &t0, &tower), "three of one colour");
    let two = placed(&t0, &[(red, [0.5, 0.0, 0.02]), ("green block", [0.5, 0.0, 0.06])]);
    assert!(!holds(&three, &t0, &two), "two colours only");
    let two_of_three = pred(r#"{ "colour_stack": { "count": 2 } }"#);
    let red_green_red =
        placed(&t0, &[(red, [0.5, 0.0, 0.02]), ("green block", [0.5, 0.0, 0.06]), (red, [0.5, 0.0, 0.10])]);
    assert!(
        holds(&two_of_three, &t0, &red_green_red) && !holds(&three, &t0, &red_green_red),
        "red, green, red: two distinct"
    );
}

#[test]
fn lines_gatherings_triangles_corners_and_sides_of_many_blocks() {
    let t0 = truth(MANY_BLOCKS);
    let red = "red block";
    let line = pred(r#"{ "collinear": { "objects": ["red block"], "within_m": 0.03, "max_gap_m": 0.10 } }"#);
    let diagonal = pred(
        r#"{ "collinear": { "objects": ["red block"], "within_m": 0.03, "max_gap_m": 0.12, "direction": [1, -1] } }"#,
    );
    let gathered = pred(r#"{ "gathered": { "objects": ["red block"], "within_m": 0.15 } }"#);
    let tri = pred(r#"{ "triangle": { "objects": ["red block"], "max_side_m": 0.20 } }"#);
    let corner = pred(r#"{ "in_corner": { "objects": ["red block"], "within_m": 0.25 } }"#);
    let left_of =
        pred(r#"{ "all_side": { "objects": ["red block"], "side": "left", "of": ["green block", "blue block"] } }"#);
    let row = placed(&t0, &[(red, [0.5, -0.09, 0.02]), (red, [0.5, -0.02, 0.02]), (red, [0.51, 0.05, 0.02])]);
    assert!(holds(&line, &t0, &row) && holds(&gathered, &t0, &row), "a row of three, 7 cm apart");
    assert!(!holds(&diagonal, &t0, &row), "a row along y is not the front-left to back-right diagonal");
    let diag = placed(&t0, &[(red, [0.58, -0.10, 0.02]), (red, [0.52, -0.04, 0.02]), (red, [0.46, 0.02, 0.02])]);
    assert!(holds(&diagonal, &t0, &diag), "along (1, -1)");
    let bent = placed(&t0, &[(red, [0.5, -0.1, 0.02]), (red, [0.55, -0.02, 0.02]), (red, [0.5, 0.06, 0.02])]);
    assert!(!holds(&line, &t0, &bent), "the middle one 5 cm off");
    let gappy = placed(&t0, &[(red, [0.5, -0.2, 0.02]), (red, [0.5, -0.02, 0.02]), (red, [0.5, 0.06, 0.02])]);
    assert!(!holds(&line, &t0, &gappy) && !holds(&gathered, &t0, &gappy), "an 18 cm gap");
    assert!(
        holds(&tri, &t0, &bent)
            || holds(
                &tri,
                &t0,
                &placed(&t0, &[(red, [0.5, -0.05, 0.02]), (red, [0.5, 0.05, 0.02]), (red, [0.59, 0.0, 0.02])])
            )
    );
    assert!(!holds(&tri, &t0, &row), "a row is no triangle");
    assert!(!holds(&tri, &t0, &t0), "the blocks as reset: 40 cm apart");
    let near_corner =
        placed(&t0, &[(red, [0.80, -0.50, 0.02]), (red, [0.85, -0.45, 0.02]), (red, [0.82, -0.42, 0.02])]);
    assert!(holds(&corner, &t0, &near_corner), "by the front-left corner (0.95, -0.6)");
    assert!(!holds(&corner, &t0, &t0));
    assert!(holds(&left_of, &t0, &t0), "as reset, every red block is left of the green and the blue");
    let one_right = placed(&t0, &[(red, [0.40, 0.35, 0.02])]);
    assert!(!holds(&left_of, &t0, &one_right), "one red block past the green one");
    let changed = Predicate::Changed(Box::new(left_of.clone()));
    assert!(!holds(&changed, &t0, &t0), "already so at the start: `changed` refuses it");
    assert!(holds(&changed, &one_right, &t0), "made so during the episode");
    let any_left = pred(
        r#"{ "instances_moved": { "objects": "red block", "direction": [0, -1], "at_least_m": 0.05, "all": false } }"#,
    );
    let all_left = pred(
        r#"{ "instances_moved": { "objects": "red block", "direction": [0, -1], "at_least_m": 0.05, "all": true } }"#,
    );
    let one_moved = placed(&t0, &[(red, [0.40, -0.37, 0.02])]);
    assert!(holds(&any_left, &t0, &one_moved) && !holds(&all_left, &t0, &one_moved), "one of three moved 7 cm left");
    let all_moved = placed(&t0, &[(red, [0.40, -0.37, 0.02]), (red, [0.50, -0.17, 0.02]), (red, [0.40, 0.03, 0.02])]);
    assert!(holds(&all_left, &t0, &all_moved));
    assert!(!holds(&any_left, &t0, &t0));
}

/// Objects moved to new centres.
type Moves<'a> = Vec<(&'a str, [f64; 3])>;

#[test]
fn pairs_distances_swaps_and_lifts() {
    let t0 = truth(MANY_BLOCKS);
    let g = "green block";
    let b = t0.object(g).unwrap().aabb.center();
    let s = t0.object("stick").unwrap().aabb.center();
    let r = t0.object("blue block").unwrap().aabb.center();
    let cases: Vec<(&str, Moves, bool)> = vec![
        (
            r#"{ "further_from": { "object": "green block", "from": "stick", "at_least_m": 0.05 } }"#,
            vec![(g, [b[0] + 0.1, b[1] + 0.1, 0.02])],
            true,
        ),
        (
            r#"{ "further_from": { "object": "green block", "from": "stick", "at_least_m": 0.05 } }"#,
            vec![(g, [b[0] - 0.03, b[1], 0.02])],
            false,
        ),
        (
            r#"{ "displaced": { "object": "green block", "at_least_m": 0.05 } }"#,
            vec![(g, [b[0] - 0.06, b[1], 0.02])],
            true,
        ),
        (
            r#"{ "displaced": { "object": "green block", "at_least_m": 0.05 } }"#,
            vec![(g, [b[0] - 0.06, b[1], 0.12])],
            false,
        ),
        (
            r#"{ "to_start_of": { "object": "green block", "of": "stick", "within_m": 0.05 } }"#,
            vec![("stick", [0.3, 0.0, 0.0125]), (g, [s[0] + 0.03, s[1], 0.02])],
            true,
        ),
        (
            r#"{ "to_start_of": { "object": "green block", "of": "stick", "within_m": 0.05 } }"#,
            vec![(g, [s[0] + 0.08, s[1], 0.02])],
            false,
        ),
        (
            r#"{ "swapped": { "object": "green block", "and": "blue block", "within_m": 0.06 } }"#,
            vec![(g, r), ("blue block", b)],
            true,
        ),
        (r#"{ "swapped": { "object": "green block", "and": "blue block", "within_m": 0.06 } }"#, vec![(g, r)], false),
        (
            r#"{ "closer": { "object": "blue block", "than": "green block", "to": "stick" } }"#,
            vec![("blue block", [s[0] - 0.1, s[1], 0.02])],
            true,
        ),
        (r#"{ "closer": { "object": "blue block", "than": "green block", "to": "stick" } }"#, vec![], false),
        (
            r#"{ "next_to": { "object": "green block", "to": "stick", "within_m": 0.08 } }"#,
            vec![(g, [s[0] - 0.15, s[1], 0.02])],
            true,
        ),
        (
            r#"{ "next_to": { "object": "green block", "to": "stick", "within_m": 0.08 } }"#,
            vec![(g, [s[0], s[1], 0.045])],
            false,
        ),
        (
            r#"{ "same_coordinate": { "object": "green block", "and": "stick", "axis": "y", "within_m": 0.03 } }"#,
            vec![(g, [0.3, s[1] + 0.02, 0.02])],
            true,
        ),
        (
            r#"{ "same_coordinate": { "object": "green block", "and": "stick", "axis": "y", "within_m": 0.03 } }"#,
            vec![(g, [0.3, s[1] + 0.05, 0.02])],
            false,
        ),
    ];
    for (json, moves, expect) in cases {
        assert_eq!(holds(&pred(json), &t0, &placed(&t0, &moves)), expect, "{json} after {moves:?}");
    }
    let lifted = pred(r#"{ "lifted": { "object": "green block", "at_least_m": 0.05 } }"#);
    let mut held = placed(&t0, &[(g, [b[0], b[1], 0.09])]);
    assert!(!holds(&lifted, &t0, &held), "7 cm up but not in the fingers (on a rim or a stack)");
    held.tcp.translation.vector = nalgebra::Vector3::new(b[0], b[1], 0.095);
    held.gripper_width_m = 0.04;
    assert!(holds(&lifted, &t0, &held), "7 cm up in the fingers");
    let low = placed(&held, &[(g, [b[0], b[1], 0.06])]);
    assert!(!holds(&lifted, &t0, &low), "4 cm up");
}

#[test]
fn blocks_and_lines_ends_on_and_both_sides() {
    let t0 = truth(
        r#"{ "name": "l", "objects": [
        { "kind": "line", "color": "blue", "position": [0.60, 0.0], "yaw_deg": 90 },
        { "kind": "block", "color": "blue", "position": [0.40, -0.20] },
        { "kind": "block", "color": "red", "position": [0.40, 0.20] } ] }"#,
    );
    let (b, r) = ("blue block", "red block");
    let ends = pred(
        r#"{ "line_ends": { "object": "blue block", "and": "red block", "line": "blue line", "within_m": 0.05 } }"#,
    );
    let on = pred(
        r#"{ "side_by_side_on": { "object": "blue block", "and": "red block", "line": "blue line", "within_m": 0.08 } }"#,
    );
    let sides = pred(
        r#"{ "both_sides": { "object": "blue block", "and": "red block", "line": "blue line", "within_m": 0.15 } }"#,
    );
    // The line runs along y from (0.6, -0.15) to (0.6, 0.15).
    let at_ends = placed(&t0, &[(b, [0.6, -0.17, 0.02]), (r, [0.6, 0.16, 0.02])]);
    assert!(
        holds(&ends, &t0, &at_ends)
            && !holds(&ends, &t0, &placed(&t0, &[(b, [0.6, -0.17, 0.02]), (r, [0.6, 0.05, 0.02])]))
    );
    let on_it = placed(&t0, &[(b, [0.6, -0.03, 0.022]), (r, [0.6, 0.03, 0.022])]);
    assert!(holds(&on, &t0, &on_it), "both on the line, 6 cm apart");
    assert!(!holds(&on, &t0, &placed(&t0, &[(b, [0.6, -0.03, 0.022]), (r, [0.64, 0.03, 0.02])])), "one beside it");
    let off_centre = placed(&t0, &[(b, [0.615, -0.03, 0.022]), (r, [0.585, 0.03, 0.022])]);
    assert!(holds(&on, &t0, &off_centre), "both across the line, 1.5 cm off its axis");
    let off_edge = placed(&t0, &[(b, [0.6, -0.03, 0.022]), (r, [0.63, 0.03, 0.022])]);
    assert!(!holds(&on, &t0, &off_edge), "one 3 cm off the axis: beside the line, the axis not under it");
    let past_end = placed(&t0, &[(b, [0.6, 0.12, 0.022]), (r, [0.6, 0.18, 0.022])]);
    assert!(!holds(&on, &t0, &past_end), "one beyond the line's end");
    let across = placed(&t0, &[(b, [0.55, 0.0, 0.02]), (r, [0.66, 0.02, 0.02])]);
    assert!(holds(&sides, &t0, &across), "one each side");
    assert!(!holds(&sides, &t0, &placed(&t0, &[(b, [0.55, 0.0, 0.02]), (r, [0.50, 0.02, 0.02])])), "both on one side");
    assert!(!holds(&ends, &t0, &t0) && !holds(&on, &t0, &t0) && !holds(&sides, &t0, &t0));
    // A line yawed 45°: its ends are along its own axis, not at its box's sides.
    let t1 = truth(
        r#"{ "name": "l", "objects": [
        { "kind": "line", "color": "blue", "position": [0.60, 0.0], "yaw_deg": 45 },
        { "kind": "block", "color": "blue", "position": [0.40, -0.30] },
        { "kind": "block", "color": "red", "position": [0.40, 0.30] } ] }"#,
    );
    let h = 0.15 * std::f64::consts::FRAC_1_SQRT_2;
    let diagonal_ends = placed(&t1, &[(b, [0.6 - h, -h, 0.02]), (r, [0.6 + h, h, 0.02])]);
    assert!(holds(&ends, &t1, &diagonal_ends), "at the ends of the yawed line");
    let box_sides = placed(&t1, &[(b, [0.6, -h, 0.02]), (r, [0.6, h, 0.02])]);
    assert!(!holds(&ends, &t1, &box_sides), "at its box's sides, beside the line");
}

#[test]
fn failed_episodes_say_why() {
    let brain = scripted();
    let rt = tokio::runtime::Runtime::new().unwrap();
    let judge = Judge { brain: &brain, rt: rt.handle() };
    let suite = Suite::from_file(&repo().join("suites/table3.json")).unwrap();
    let cfg = EvalConfig { episodes: 1, seed_base: 0, record: None, depth_noise: None, ..EvalConfig::default() };
    let report = run_suite(&suite, &[EvalController::Idle { max_steps: 10 }], judge, &cfg, &|_| {}).unwrap();
    let kind = |task: &str| {
        let t = report.results[0].tasks.iter().find(|t| t.task == task).unwrap();
        t.episodes[0].failure.clone().unwrap_or_default()
    };
    assert_eq!(kind("close the drawer"), "state not reached");
    assert_eq!(kind("push the red block towards the right"), "object not moved");
    assert_eq!(kind("move the green block into the open drawer"), "never grasped");
    assert_eq!(kind("launch the green block using the catapult"), "never grasped");
    assert!(report.to_markdown().contains("Why the idle baseline failed"), "the table lists the kinds");
}

/// The sensed graph text (full view) of a shipped scene at seed 0, and its settled truth.
fn sensed(scene_file: &str) -> (String, GroundTruth) {
    let spec = bbsea::sim::SceneSpec::from_file(&repo().join("scenes").join(scene_file)).expect("scene");
    let w = bbsea::collect::reset_settled(&spec, 0, bbsea::collect::SETTLE_S).expect("loads");
    let g = bbsea::collect::sense_graph(&w, &EpisodeConfig::default().sense_cameras);
    (g.to_text(bbsea::graph::Detail::Full), w.ground_truth())
}

#[test]
fn the_task_reader_gives_every_proposed_task_a_predicate_doing_nothing_fails_or_a_reason() {
    use bbsea::brain::scripted::truth::{Unjudged, predicate_for};
    let mut judged = 0;
    for file in
        ["default.json", "drawer.json", "catapult_loaded.json", "cupboard.json", "table3.json", "red_blocks.json"]
    {
        let (text, t0) = sensed(file);
        let g = bbsea::brain::scripted::scene::parse_graph(&text);
        let tasks = bbsea::brain::scripted::intent::propose(&g);
        assert!(!tasks.is_empty(), "{file}: the scripted brain proposes tasks");
        for task in tasks {
            match predicate_for(&task, &text) {
                Ok(p) => {
                    p.check_names(&t0).unwrap_or_else(|e| panic!("{file}: '{task}': {e}"));
                    assert!(!holds(&p, &t0, &t0), "{file}: '{task}' passes by doing nothing: {p:?}");
                    judged += 1;
                }
                Err(Unjudged::NoEndState) => assert!(task.contains(" then "), "{file}: '{task}'"),
                Err(Unjudged::Instance(name)) => {
                    assert!(name.chars().last().is_some_and(|c| c.is_ascii_digit()), "{file}: '{task}': {name}")
                }
                Err(e) => panic!("{file}: the reader declines its own proposal '{task}': {e}"),
            }
        }
    }
    assert!(judged >= 100, "{judged} proposals judged");
    let (text, _) = sensed("default.json");
    // The reader's predicates are the suites' where the suites say the same thing.
    let suite = Suite::from_file(&repo().join("suites/default.json")).expect("suite");
    for t in &suite.tasks {
        let got = predicate_for(&t.task, &text).expect("read");
        let got = match got {
            Predicate::Changed(p) => *p,
            p => p,
        };
        assert_eq!(Some(&got), t.success.as_ref(), "'{}'", t.task);
    }
    assert_eq!(predicate_for("juggle the bowl", &text), Err(Unjudged::Unread));
    let (drawer, _) = sensed("drawer.json");
    assert_eq!(predicate_for("open the drawer and then close it", &drawer), Err(Unjudged::NoEndState));
}

#[test]
fn past_a_line_needs_the_centre_beyond_it_on_the_table() {
    let t0 = truth(STICK_AND_BLOCK);
    let left = pred(r#"{ "past": { "object": "red block", "direction": [0, -1], "beyond_m": 0.15 } }"#);
    let rear = pred(r#"{ "past": { "object": "red block", "direction": [-1, 0], "beyond_m": -0.38 } }"#);
    let at = |p: &Predicate, c: [f64; 3]| holds(p, &t0, &placed(&t0, &[("red block", c)]));
    assert!(at(&left, [0.45, -0.16, 0.02]), "1 cm past y = -0.15");
    assert!(!at(&left, [0.45, -0.14, 0.02]), "1 cm short of it");
    assert!(!at(&left, [0.45, -0.30, 0.10]), "past it but held in the air");
    assert!(at(&rear, [0.37, 0.0, 0.02]), "x 0.37 < 0.38");
    assert!(!at(&rear, [0.39, 0.0, 0.02]), "x 0.39");
}

/// Appendix D's 60 training tasks: at least 55 planned by the scripted brain (the rest declined
/// with a reason), and for every multi-object arrangement the end state its plan asks for — each
/// object set down where its moves put it, on the sensed scene — meets the suite's ground-truth
/// predicate, while the start state does not.
#[test]
fn appendix_d_tasks_are_planned_and_each_arrangements_end_state_meets_its_truth() {
    use bbsea::brain::scripted::arrange::{Place, moves};
    use bbsea::brain::scripted::intent::{Intent, parse_intent};
    use bbsea::brain::scripted::{plan::plan, scene::parse_graph};
    let suite = Suite::from_file(&repo().join("suites/train60.json")).expect("suite");
    let (mut planned, mut arranged, mut declined) = (0, 0, Vec::new());
    for t in &suite.tasks {
        let SceneRef::Inline(spec) = &t.scene else { panic!("'{}': the scene is not loaded", t.task) };
        let w = bbsea::collect::reset_settled(spec, 0, bbsea::collect::SETTLE_S).expect("loads");
        let text = bbsea::collect::sense_graph(&w, &EpisodeConfig::default().sense_cameras)
            .to_text(bbsea::graph::Detail::Full);
        let t0 = w.ground_truth();
        let g = parse_graph(&text);
        let intent = parse_intent(&t.task, &g).unwrap_or_else(|| panic!("'{}' is not read", t.task));
        match plan(&intent, &g) {
            Ok(_) => planned += 1,
            Err(why) => {
                assert!(why.len() > 20, "'{}': a reason: {why}", t.task);
                declined.push(format!("{}: {why}", t.task));
                continue;
            }
        }
        let Intent::Arrange(a) = &intent else { continue };
        let (_, ms) = moves(a, &g).expect("planned above");
        // Graph nodes to truth objects: the nearest centre of the same base name.
        let index = |node: &str| {
            let n = g.node(node).expect("node");
            let p = n.pos.expect("position");
            (0..t0.objects.len())
                .filter(|&i| t0.objects[i].name == n.base)
                .min_by(|&i, &j| {
                    let d = |k: usize| {
                        let c = t0.objects[k].aabb.center();
                        (c[0] - p[0]).hypot(c[1] - p[1])
                    };
                    d(i).total_cmp(&d(j))
                })
                .expect("a truth object")
        };
        let mut after = t0.clone();
        for m in &ms {
            let i = index(&m.object);
            let half = 0.5 * (after.objects[i].aabb.max[2] - after.objects[i].aabb.min[2]);
            let c = match &m.place {
                Place::At(c) => [c[0], c[1], half],
                Place::On(s) => {
                    let b = &after.objects[index(s)].aabb;
                    let sc = b.center();
                    // Into a container: its floor; onto anything else: its top.
                    let inside =
                        t0.objects[index(s)].name.ends_with("drawer") || t0.objects[index(s)].name.ends_with("bin");
                    [sc[0], sc[1], if inside { b.min[2] + 0.012 + half } else { b.max[2] + half }]
                }
            };
            let o = &mut after.objects[i];
            let d = nalgebra::Vector3::new(c[0], c[1], c[2]) - nalgebra::Vector3::from(o.aabb.center());
            for k in 0..3 {
                o.aabb.min[k] += d[k];
                o.aabb.max[k] += d[k];
            }
            o.pose.translation.vector += d;
        }
        let p = t.success.as_ref().expect("predicate");
        assert!(!holds(p, &t0, &t0), "'{}': holds at the start", t.task);
        assert!(holds(p, &t0, &after), "'{}': the planned end state misses {p:?}: {ms:?}", t.task);
        arranged += 1;
    }
    assert!(planned >= 55, "{planned} of 60 planned; declined: {declined:#?}");
    assert!(arranged >= 25, "{arranged} arrangements checked");
}
