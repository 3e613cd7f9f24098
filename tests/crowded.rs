//! Crowded tables: on a scene of nine objects with a block already in the bowl, the proposals
//! that cannot succeed are declined with their reasons (done already, cannot move alone, out of
//! reach), a block placed into the occupied bowl lands beside the occupant, not on it, and a
//! proposed task file carries each task's ground truth into collection.

use bbsea::act::ArmModel;
use bbsea::brain::{Backend, Brain, BrainConfig};
use bbsea::collect::screen::decline_reason;
use bbsea::collect::{EpisodeConfig, Judge, Primitives, SETTLE_S, reset_settled, run_episode, sense_graph};
use bbsea::sim::SceneSpec;
use bbsea::tasks::{Suite, SuiteTask};

use crate::util::{bbsea, repo};

fn crowded() -> SceneSpec {
    SceneSpec::from_file(&repo().join("scenes/crowded.json")).expect("the crowded scene")
}

/// A task on a scene with its ground truth.
fn task_on(task: &str, spec: SceneSpec, success: bbsea::tasks::Predicate) -> SuiteTask {
    SuiteTask {
        task: task.into(),
        scene: bbsea::tasks::SceneRef::Inline(Box::new(spec)),
        success: Some(success),
        paper: Default::default(),
        paraphrase_of: None,
    }
}

/// One episode of the data-collection policy (scripted brain), not recorded.
fn primitives_episode(task: &SuiteTask, seed: u64, cfg: EpisodeConfig) -> bbsea::collect::EpisodeResult {
    let brain = Brain::new(Backend::Scripted, BrainConfig::default());
    let rt = tokio::runtime::Runtime::new().unwrap();
    let judge = Judge { brain: &brain, rt: rt.handle() };
    let cfg = EpisodeConfig { record: false, ..cfg };
    run_episode(task, seed, 0, &mut Primitives::new(&brain, rt.handle()), judge, &cfg).unwrap()
}

#[test]
fn proposals_that_cannot_succeed_are_declined_with_reasons_and_the_rest_are_kept() {
    let spec = crowded();
    let world = reset_settled(&spec, 0, SETTLE_S).unwrap();
    let graph = sense_graph(&world, &EpisodeConfig::default().sense_cameras);
    let brain = Brain::new(Backend::Scripted, BrainConfig::default());
    let rt = tokio::runtime::Runtime::new().unwrap();
    let arm = ArmModel::from_urdf(world.urdf()).unwrap();
    let why = |task: &str| {
        let plan = rt.block_on(brain.decompose(task, &graph)).unwrap().plan;
        decline_reason(task, plan.as_ref().ok(), &graph, &arm, spec.robot.home)
    };
    let done = why("move the purple block into the bowl").expect("already inside");
    assert!(done.contains("already done"), "{done}");
    let alone = why("push the purple block towards the left").expect("it sits in the bowl");
    assert!(alone.contains("inside the bowl"), "{alone}");
    let far = why("push the green bin towards the rear").expect("its far side is out of reach");
    assert!(far.contains("out of the arm's reach"), "{far}");
    for fine in [
        "move the red block into the bowl",
        "move the red block onto the purple block",
        "pick up the purple block",
        "push the red block towards the left",
        "move the orange block onto the plate",
    ] {
        assert_eq!(why(fine), None, "'{fine}' can be done");
    }
}

#[test]
fn the_default_scene_declines_none_of_its_proposals() {
    let spec = SceneSpec::builtin_default().unwrap();
    let world = reset_settled(&spec, 0, SETTLE_S).unwrap();
    let graph = sense_graph(&world, &EpisodeConfig::default().sense_cameras);
    let brain = Brain::new(Backend::Scripted, BrainConfig::default());
    let rt = tokio::runtime::Runtime::new().unwrap();
    let arm = ArmModel::from_urdf(world.urdf()).unwrap();
    let proposal = rt.block_on(brain.propose(&graph)).unwrap();
    assert!(proposal.tasks.tasks.len() > 30);
    for task in &proposal.tasks.tasks {
        let plan = rt.block_on(brain.decompose(task, &graph)).unwrap().plan;
        let why = decline_reason(task, plan.as_ref().ok(), &graph, &arm, spec.robot.home);
        assert_eq!(why, None, "'{task}' on the main job's scene");
    }
}

#[test]
fn a_block_placed_into_the_occupied_bowl_lands_beside_the_occupant() {
    let inside = bbsea::tasks::Predicate::Inside { object: "red block".into(), container: "bowl".into() };
    let task = task_on("move the red block into the bowl", crowded(), inside);
    for seed in 0..2 {
        let r = primitives_episode(&task, seed, EpisodeConfig::default());
        assert_eq!(r.meta.truth_success, Some(true), "seed {seed}: {:?}", r.meta.plan);
        let truth = &r.truth_after;
        let red = truth.object("red block").unwrap().aabb;
        let purple = truth.object("purple block").unwrap().aabb;
        assert!(
            red.min[2] < purple.max[2] - 0.02,
            "seed {seed}: on the bowl's floor, not on the purple block: {red:?} {purple:?}"
        );
    }
}

#[test]
fn a_proposed_task_file_carries_its_ground_truth_into_collection() {
    let tmp = tempfile::tempdir().unwrap();
    let file = tmp.path().join("tasks.json");
    let out = bbsea(
        tmp.path(),
        &["propose", "--scene", repo().join("scenes/crowded.json").to_str().unwrap(), "--out", file.to_str().unwrap()],
    );
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let printed = String::from_utf8_lossy(&out.stdout);
    assert!(
        printed.contains(
            "rejected: push the purple block towards the rear (declined: the purple block is inside the bowl"
        ),
        "{printed}"
    );
    let suite = Suite::from_file(&file).unwrap();
    assert!(!suite.tasks.iter().any(|t| t.task == "move the purple block into the bowl"), "declined, not kept");
    let judged = suite.tasks.iter().filter(|t| t.success.is_some()).count();
    assert!(judged * 10 >= suite.tasks.len() * 9, "{judged} of {} tasks have a ground truth", suite.tasks.len());
    let mut broken: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&file).unwrap()).unwrap();
    broken["success"].as_array_mut().unwrap().pop();
    std::fs::write(&file, broken.to_string()).unwrap();
    let e = Suite::from_file(&file).unwrap_err().to_string();
    assert!(e.contains("tasks.json") && e.contains("field `success`"), "{e}");
}

#[test]
fn an_empty_support_gives_its_centre_at_the_tools_yaw_as_before() {
    let spec = SceneSpec::builtin_default().unwrap();
    for seed in 0..4 {
        let world = reset_settled(&spec, seed, SETTLE_S).unwrap();
        let graph = sense_graph(&world, &EpisodeConfig::default().sense_cameras);
        for support in ["bowl", "plate"] {
            let n = graph.node(support).unwrap();
            let top = n.bbox.max[2];
            let pts: Vec<&[f32; 3]> = n.points.iter().filter(|p| (p[2] as f64) > top - 0.01).collect();
            let k = pts.len() as f64;
            let centre = pts.iter().fold([0.0, 0.0], |c, p| [c[0] + p[0] as f64 / k, c[1] + p[1] as f64 / k]);
            let spot = bbsea::act::free_space::free_spot(&graph, n, "red block", [0.02, 0.02], 0.3).expect("room");
            assert_eq!((spot.centre, spot.yaw), (centre, 0.3), "seed {seed}, {support}");
        }
        let bowl = graph.node("bowl").unwrap();
        let stick = bbsea::act::free_space::free_spot(&graph, bowl, "red block", [0.10, 0.0125], 0.0);
        assert_eq!(stick, None, "seed {seed}: a 20 cm stick does not fit in the bowl");
    }
}

#[test]
fn a_block_against_the_bowls_wall_is_picked_out_with_the_fingers_ajar() {
    let spec = SceneSpec::from_file(&repo().join("scenes/crowded_reach.json")).unwrap();
    let lifted = bbsea::tasks::Predicate::Lifted { object: "red block".into(), at_least_m: 0.05 };
    let task = task_on("pick up the red block", spec, lifted);
    // At seed 1 the block leans on the wall: fully open, a finger lands on the rim at any yaw.
    let r = primitives_episode(&task, 1, EpisodeConfig::default());
    assert_eq!(r.meta.truth_success, Some(true), "{:?} {:?}", r.meta.plan, r.failure);
}

/// Under a RealSense-like depth camera the catapult button's sensed top carries the noise's
/// highest outliers; Press goes by its top face (the densest layer of its points) instead, and
/// the launch fires.
#[test]
fn the_catapult_launches_under_realsense_depth_noise() {
    let suite = Suite::from_file(&repo().join("suites/table3.json")).unwrap();
    let task = suite.tasks.into_iter().find(|t| t.task == "launch the green block using the catapult").unwrap();
    let noisy = bbsea::sense::Camera::with_depth_noise(
        &EpisodeConfig::default().sense_cameras,
        Some(&bbsea::sense::DepthNoise::realsense_d435()),
    );
    let r = primitives_episode(&task, 1_000_003, EpisodeConfig { sense_cameras: noisy, ..EpisodeConfig::default() });
    assert_eq!(r.meta.truth_success, Some(true), "{:?} {:?}", r.meta.plan, r.failure);
}
