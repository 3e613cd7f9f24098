//! Perturbations as an evaluation axis: a displacement fires once, at the step it records, and
//! moves the object where it says; an episode perturbed twice alike is the same to the byte and
//! carries the event to its MCAP file; a knock takes the held block out of the fingers, and the
//! data-collection policy's retry recovers from it; watching what it comes for, the
//! data-collection policy stops when the object is seen to move and plans again at once, and
//! on a still table the watching changes nothing.

use bbsea::brain::{Backend, Brain, BrainConfig};
use bbsea::collect::{EpisodeConfig, FailureKind, Judge, Primitives, Watch, run_episode, write_episode};
use bbsea::sim::{DISPLACE_RANGE_M, PerturbKind, Perturbation, StepObserver, World};
use bbsea::tasks::{Suite, SuiteTask};

use crate::util::repo;

fn default_task(name: &str) -> SuiteTask {
    let suite = Suite::from_file(&repo().join("suites/default.json")).expect("suite");
    suite.tasks.into_iter().find(|t| t.task == name).expect("task")
}

/// The red block's centre after every physics step.
struct Track(Vec<[f64; 3]>);

impl StepObserver for Track {
    fn after_step(&mut self, world: &World) {
        self.0.push(world.ground_truth().object("red block").expect("red block").aabb.center());
    }
}

#[test]
fn a_displacement_fires_once_at_the_step_it_records_and_moves_the_object_where_it_says() {
    let task = default_task("move the red block into the bowl");
    let mut world = bbsea::collect::reset_settled(task.spec().expect("scene"), 3, 0.5).expect("loads");
    let id = world.ground_truth().object("red block").expect("red block").id;
    world.arm_perturbation(&Perturbation { kind: PerturbKind::Displace, object: "red block".into(), seed: 7 }).unwrap();
    let mut track = Track(Vec::new());
    // The arm stays home, far from the block: only a slide can fire it.
    world.run_for_observed(0.25, &mut track);
    assert!(world.perturbations().is_empty(), "nothing moved, nothing fired");
    world.nudge(id, [0.6, 0.0, 0.0]);
    world.run_for_observed(1.0, &mut track);
    world.nudge(id, [0.0, 0.6, 0.0]);
    world.run_for_observed(1.0, &mut track);
    let events = world.perturbations();
    assert_eq!(events.len(), 1, "fires once: {events:?}");
    let e = &events[0];
    let k = e.step as usize - 1;
    let moved = |a: [f64; 3], b: [f64; 3]| (a[0] - b[0]).hypot(a[1] - b[1]);
    assert!(
        moved(track.0[k], e.to) < 1e-3,
        "at its step the block is where the event says: {:?} {:?}",
        track.0[k],
        e.to
    );
    assert!(moved(track.0[k - 1], e.from) < 0.01, "one step before, where it was: {:?} {:?}", track.0[k - 1], e.from);
    let d = moved(e.from, e.to);
    assert!((DISPLACE_RANGE_M[0] - 1e-9..=DISPLACE_RANGE_M[1] + 1e-9).contains(&d), "moved {d:.3} m");
    assert!((e.to[2] - e.from[2]).abs() < 1e-9, "in the table plane");
}

#[test]
fn a_perturbed_episode_replays_byte_for_byte_and_records_its_event() {
    let task = default_task("move the red block into the bowl");
    let brain = Brain::new(Backend::Scripted, BrainConfig::default());
    let rt = tokio::runtime::Runtime::new().unwrap();
    let judge = Judge { brain: &brain, rt: rt.handle() };
    let cfg = EpisodeConfig { perturb: Some(PerturbKind::Displace), ..EpisodeConfig::default() };
    let dir = tempfile::tempdir().unwrap();
    let mut files = Vec::new();
    for k in 0..2 {
        let mut c = Primitives::new(&brain, rt.handle()).with_retries(1);
        let r = run_episode(&task, 11, 0, &mut c, judge, &cfg).unwrap();
        assert_eq!(r.meta.perturbations.len(), 1, "{:?}", r.meta.plan);
        assert!(r.meta.plan.iter().any(|l| l.starts_with("retry 1")), "the missed grasp is retried: {:?}", r.meta.plan);
        assert_eq!(r.meta.truth_success, Some(true), "{:?}", r.meta.plan);
        let path = dir.path().join(format!("{k}.mcap"));
        write_episode(&path, &cfg.record_cameras, &r.steps, &r.meta).unwrap();
        files.push(std::fs::read(&path).unwrap());
    }
    assert!(files[0] == files[1], "the same episode twice, byte for byte");
    let events: Vec<mcap::Message> = mcap::MessageStream::new(&files[0])
        .unwrap()
        .filter_map(Result::ok)
        .filter(|m| m.channel.topic == "/bbsea/events")
        .collect();
    assert_eq!(events.len(), 1, "one perturbation on the events channel");
    assert_eq!(events[0].channel.schema.as_ref().map(|s| s.name.as_str()), Some("foxglove.Log"));
    assert!(events[0].log_time > 0, "at its instant on the timeline");
    let meta = bbsea::data::read_episode(&dir.path().join("0.mcap")).unwrap().meta;
    assert_eq!(meta.perturbations.len(), 1, "the event in the metadata a reader gets back");
}

#[test]
fn a_knock_takes_the_held_block_out_and_a_retry_recovers() {
    let task = default_task("move the red block onto the plate");
    let brain = Brain::new(Backend::Scripted, BrainConfig::default());
    let rt = tokio::runtime::Runtime::new().unwrap();
    let judge = Judge { brain: &brain, rt: rt.handle() };
    let cfg = EpisodeConfig { record: false, perturb: Some(PerturbKind::Knock), ..EpisodeConfig::default() };
    let once = run_episode(&task, 2, 0, &mut Primitives::new(&brain, rt.handle()), judge, &cfg).unwrap();
    let e = once.meta.perturbations.first().expect("the knock fired");
    assert_eq!(e.kind, PerturbKind::Knock);
    assert!(e.from[2] > 0.039, "after the lift: {:?}", e.from);
    assert_eq!(once.failure.as_ref().map(|f| f.kind), Some(FailureKind::GraspSlipped), "{:?}", once.failure);
    assert_eq!(once.meta.truth_success, Some(false));
    let again =
        run_episode(&task, 2, 0, &mut Primitives::new(&brain, rt.handle()).with_retries(1), judge, &cfg).unwrap();
    assert_eq!(again.meta.perturbations, once.meta.perturbations, "the same knock");
    assert_eq!(again.meta.truth_success, Some(true), "recovered: {:?}", again.meta.plan);
    let still = EpisodeConfig { perturb: None, ..cfg };
    let calm = run_episode(&task, 2, 0, &mut Primitives::new(&brain, rt.handle()), judge, &still).unwrap();
    assert!(calm.meta.perturbations.is_empty() && calm.meta.truth_success == Some(true), "unperturbed it succeeds");
}

/// A collection that perturbs its attempts and retries keeps demonstrations of the recovery:
/// the event and the retry in the metadata, and no training chunk across the blind steps
/// between them.
#[test]
fn a_perturbed_collection_keeps_recoveries_and_trains_on_none_of_the_blind_steps() {
    let tmp = tempfile::tempdir().unwrap();
    let full = Suite::from_file(&repo().join("suites/default.json")).unwrap();
    let suite = Suite {
        tasks: full.tasks.into_iter().filter(|t| t.task == "move the red block into the bowl").collect(),
        ..full
    };
    let brain = Brain::new(Backend::Scripted, BrainConfig::default());
    let rt = tokio::runtime::Runtime::new().unwrap();
    let out = tmp.path().join("demos");
    let cfg = bbsea::collect::CollectConfig {
        out: out.clone(),
        demos_per_task: 3,
        max_attempts: 6,
        retries: 1,
        perturb_fraction: 1.0,
        ..bbsea::collect::CollectConfig::default()
    };
    bbsea::collect::run_collect(&suite, Judge { brain: &brain, rt: rt.handle() }, &cfg, &|_| {}).unwrap();
    let pc = bbsea::policy::PolicyConfig::default();
    let data = bbsea::policy::Dataset::load(&out, &pc, &bbsea::policy::DataSelection::default(), 0.0).unwrap();
    let recovered: Vec<&bbsea::policy::Demo> = data.demos.iter().filter(|d| !d.blind.is_empty()).collect();
    assert!(!recovered.is_empty(), "a kept demonstration recovers from a perturbation");
    for d in recovered {
        let b = d.blind[0].clone();
        assert!(b.start < b.end && b.end < d.len(), "{b:?} in {} steps", d.len());
        assert!(!d.trains_at(b.start, 16) && !d.trains_at(b.start.saturating_sub(15), 16), "no chunk across {b:?}");
        assert!(d.trains_at(b.end, 16), "the retry is trained on");
    }
}

/// Watching, a displacement before the grasp is answered within a few recorded steps by a new
/// plan from where the tool is, with no retry spent and no failed grasp first; without the
/// watch (and without retries) the same episode closes on nothing.
#[test]
fn watching_the_block_plans_again_as_soon_as_it_is_seen_moved() {
    let task = default_task("move the red block into the bowl");
    let brain = Brain::new(Backend::Scripted, BrainConfig::default());
    let rt = tokio::runtime::Runtime::new().unwrap();
    let judge = Judge { brain: &brain, rt: rt.handle() };
    let cfg = EpisodeConfig { perturb: Some(PerturbKind::Displace), ..EpisodeConfig::default() };
    let watch = Watch::new(&cfg.sense_cameras, 1, cfg.control_hz);
    let blind = run_episode(&task, 11, 0, &mut Primitives::new(&brain, rt.handle()), judge, &cfg).unwrap();
    assert_eq!(blind.meta.truth_success, Some(false), "unwatched, the grasp misses: {:?}", blind.meta.plan);
    let mut c = Primitives::new(&brain, rt.handle()).with_watch(Some(watch));
    let r = run_episode(&task, 11, 0, &mut c, judge, &cfg).unwrap();
    assert_eq!(r.meta.perturbations, blind.meta.perturbations, "the same displacement");
    let again = "plan again 1 (Pick('red block'): stopped: 'red block' was seen";
    assert!(r.meta.plan.iter().any(|l| l.starts_with(again)), "{:?}", r.meta.plan);
    assert!(!r.meta.plan.iter().any(|l| l.starts_with("retry")), "no retry spent: {:?}", r.meta.plan);
    assert_eq!(r.meta.truth_success, Some(true), "{:?}", r.meta.plan);
    let per_step = (1.0 / (r.meta.control_hz * bbsea::sim::PHYSICS_DT)).round() as u64;
    let fired = (r.meta.perturbations[0].step / per_step) as usize;
    let answered = r.meta.retries[0];
    assert!(answered > fired && answered <= fired + 3, "seen within 3 recorded steps: {fired} -> {answered}");
}

/// On a still table the watch only looks: the episode is the unwatched one to the byte.
#[test]
fn watching_a_still_table_changes_nothing() {
    let task = default_task("push the bowl towards the rear");
    let brain = Brain::new(Backend::Scripted, BrainConfig::default());
    let rt = tokio::runtime::Runtime::new().unwrap();
    let judge = Judge { brain: &brain, rt: rt.handle() };
    let cfg = EpisodeConfig::default();
    let dir = tempfile::tempdir().unwrap();
    let mut files = Vec::new();
    for watch in [None, Some(Watch::new(&cfg.sense_cameras, 1, cfg.control_hz))] {
        let mut c = Primitives::new(&brain, rt.handle()).with_watch(watch);
        let r = run_episode(&task, 5, 0, &mut c, judge, &cfg).unwrap();
        assert_eq!(r.meta.truth_success, Some(true), "{:?}", r.meta.plan);
        let path = dir.path().join(format!("{}.mcap", files.len()));
        write_episode(&path, &cfg.record_cameras, &r.steps, &r.meta).unwrap();
        files.push(std::fs::read(&path).unwrap());
    }
    assert!(files[0] == files[1], "watched and unwatched, byte for byte");
}

/// A retry is tried only when its plan can be executed on the scene as sensed then: a block out
/// of the arm's reach fails its pick, and the retry's new plan, failing the kinematic
/// preflight, is noted and not executed (the catapult's launched block is not come for).
#[test]
fn a_retry_whose_plan_is_out_of_reach_is_not_tried() {
    let mut spec = bbsea::sim::SceneSpec::builtin_default().unwrap();
    let red = spec.objects.iter_mut().find(|o| o.color == bbsea::sim::Color::Red).expect("the red block");
    red.position = vec![0.92, 0.3];
    red.randomize = None;
    let task = SuiteTask {
        task: "pick up the red block".into(),
        scene: bbsea::tasks::SceneRef::Inline(Box::new(spec)),
        success: Some(bbsea::tasks::Predicate::Lifted { object: "red block".into(), at_least_m: 0.05 }),
        paper: Default::default(),
        paraphrase_of: None,
    };
    let brain = Brain::new(Backend::Scripted, BrainConfig::default());
    let rt = tokio::runtime::Runtime::new().unwrap();
    let judge = Judge { brain: &brain, rt: rt.handle() };
    let cfg = EpisodeConfig { record: false, ..EpisodeConfig::default() };
    let r = run_episode(&task, 0, 0, &mut Primitives::new(&brain, rt.handle()).with_retries(1), judge, &cfg).unwrap();
    assert!(r.failure.is_some(), "out of reach: {:?}", r.meta.plan);
    assert!(
        r.meta.plan.iter().any(|l| l.starts_with("retry 1") && l.contains("not tried")),
        "the retry is noted, not tried: {:?}",
        r.meta.plan
    );
    assert!(r.meta.retries.is_empty(), "no retry executed: {:?}", r.meta.retries);
}
