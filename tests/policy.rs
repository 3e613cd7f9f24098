//! libtorch is linked, loads and trains.

#[test]
fn libtorch_tensor_op_and_optimiser_step() {
    let r = bbsea::policy::backend_check(100).expect("libtorch works");
    assert!(r.loss_before > 0.1, "the untrained layer is off: {}", r.loss_before);
    assert!(r.loss_after < r.loss_before * 0.01, "AdamW steps reduce the loss: {} -> {}", r.loss_before, r.loss_after);
}

use std::path::Path;

use bbsea::brain::{Backend, Brain, BrainConfig};
use bbsea::collect::{CollectConfig, run_collect};
use bbsea::eval::{EvalConfig, EvalController, run_suite};
use bbsea::policy::{DataSelection, Dataset, Observation, Policy, PolicyConfig, TrainConfig, train};
use bbsea::tasks::Suite;

use crate::util::{bbsea, one_task_suite, repo};

/// `bbsea paraphrase --data DIR` offline: the tasks' rewordings a real model gave, from the
/// recordings shipped in `rewordings/` (what the shipped recipes train on).
fn reword(demos: &Path) {
    let o = bbsea(demos.parent().unwrap(), &["paraphrase", "--data", demos.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(demos.join("rewordings.json").exists());
}

fn collect_demos(suite: &Path, out: &Path, demos: usize) {
    let suite = Suite::from_file(suite).unwrap();
    let brain = Brain::new(Backend::Scripted, BrainConfig::default());
    let rt = tokio::runtime::Runtime::new().unwrap();
    let cfg = CollectConfig {
        out: out.to_path_buf(),
        demos_per_task: demos,
        max_attempts: demos as u64 + 2,
        jobs: 2,
        ..CollectConfig::default()
    };
    run_collect(&suite, bbsea::collect::Judge { brain: &brain, rt: rt.handle() }, &cfg, &|_| {}).unwrap();
}

#[test]
fn overfit_on_one_task_then_the_rollouts_from_its_seeds_succeed() {
    let tmp = tempfile::tempdir().unwrap();
    let suite = one_task_suite(tmp.path());
    let demos = tmp.path().join("demos");
    collect_demos(&suite, &demos, 4);
    let data = Dataset::load(&demos, &PolicyConfig::default(), &DataSelection::default(), 0.0).unwrap();
    assert_eq!((data.tasks.len(), data.demos.len()), (1, 4));
    let twice = Dataset::load_all(&[&demos, &demos], &PolicyConfig::default(), &DataSelection::default(), 0.0).unwrap();
    assert_eq!((twice.tasks.len(), twice.demos.len()), (1, 8), "two collections read as one");
    // The same frames when they lie in a file rather than in memory; the file is unlinked.
    let frames_dir = tmp.path().join("frames");
    let sel = DataSelection { frames_dir: Some(frames_dir.clone()), ..DataSelection::default() };
    let filed = Dataset::load(&demos, &PolicyConfig::default(), &sel, 0.0).unwrap();
    assert_eq!(filed.frame_bytes(), data.frame_bytes());
    for (a, b) in data.demos.iter().zip(&filed.demos) {
        assert!((0..a.len()).all(|t| a.frame(t).equal(&b.frame(t))), "episode seed {}: frames differ", a.seed);
    }
    assert_eq!(std::fs::read_dir(&frames_dir).unwrap().count(), 0, "the frames' file has no name");
    drop(filed);
    let ckpt = tmp.path().join("ckpt");
    let cfg = TrainConfig { epochs: 25, steps_per_epoch: Some(8), ..TrainConfig::default() };
    let policy = train(&data, PolicyConfig::default(), &cfg, &ckpt, &|_| {}, None).unwrap();
    let l = &policy.state.train_loss;
    assert!(l[0] > 10.0 * l[l.len() - 1], "the training loss falls at least 10x: {l:?}");
    // Closed loop from the demonstrations' own seeds, judged by the ground-truth predicate.
    let suite = Suite::from_file(&suite).unwrap();
    let brain = Brain::new(Backend::Scripted, BrainConfig::default());
    let rt = tokio::runtime::Runtime::new().unwrap();
    let loaded = Policy::load(&ckpt).unwrap();
    let ecfg = EvalConfig {
        episodes: 4,
        seed_base: 0,
        record: Some(tmp.path().join("rollouts")),
        depth_noise: None,
        ..EvalConfig::default()
    };
    let controllers = [EvalController::Policy {
        policies: std::slice::from_ref(&loaded),
        max_steps: data.max_steps + 10,
        options: Default::default(),
    }];
    let report =
        run_suite(&suite, &controllers, bbsea::collect::Judge { brain: &brain, rt: rt.handle() }, &ecfg, &|_| {})
            .unwrap();
    let r = &report.results[0].tasks[0];
    let wins = r.episodes.iter().filter(|e| e.success).count();
    assert!(wins >= 1, "at least one rollout pushes the block right: {:?}", r.episodes);
    // Each rollout was recorded as an episode the reader takes back, with its outcome.
    for e in &r.episodes {
        let path = bbsea::collect::episode_path(&tmp.path().join("rollouts"), 0, &suite.tasks[0].task, e.seed);
        let ep = bbsea::data::read_episode(&path).unwrap_or_else(|err| panic!("{err}"));
        assert_eq!((ep.meta.truth_success, ep.meta.verdict.as_str()), (Some(e.success), e.judge.as_str()));
        assert!(ep.steps.len() >= e.steps && ep.steps.iter().all(|s| s.images.len() == 2));
    }
    // The open-loop report on the demonstrations it fitted: small errors; a push (gripper closed
    // from the start, opened at the end) has no grasp and no carry.
    let mut held = Dataset::load(&demos, &PolicyConfig::default(), &DataSelection::default(), 0.0).unwrap();
    held.val = (0..held.demos.len()).collect();
    let ol = bbsea::policy::open_loop(&loaded, &held).unwrap();
    assert_eq!(ol.episodes, 4);
    assert!(ol.overall.position_cm.is_finite() && ol.overall.position_cm < 5.0, "{ol:?}");
    use bbsea::policy::Segment;
    let kinds: Vec<Segment> = ol.segments.iter().map(|s| s.0).collect();
    assert_eq!(kinds, [Segment::Approach, Segment::Release, Segment::Retreat], "{ol:?}");
    assert!(ol.close_timing_s.is_none(), "{ol:?}");
    assert!(ol.grasp_foresight.is_empty() && r.episodes.iter().all(|e| e.first_close.is_none()), "a push has no grasp");
    assert!(ol.to_markdown().contains("| approach |"));
    // The rollout options run: temporal ensembling.
    let opts = bbsea::policy::RolloutOptions { ensemble: Some(0.1), ..Default::default() };
    let controllers =
        [EvalController::Policy { policies: std::slice::from_ref(&loaded), max_steps: 20, options: opts }];
    let ecfg = EvalConfig { episodes: 1, seed_base: 0, record: None, depth_noise: None, ..EvalConfig::default() };
    let r = run_suite(&suite, &controllers, bbsea::collect::Judge { brain: &brain, rt: rt.handle() }, &ecfg, &|_| {})
        .unwrap();
    assert_eq!(r.results[0].tasks[0].episodes[0].steps, 20);
    // A seed ensemble of the policy with itself averages equal chunks: the same joint angles,
    // step for step, as the policy alone; a policy of another chunk is refused by name.
    let twins = [Policy::load(&ckpt).unwrap(), Policy::load(&ckpt).unwrap()];
    let ecfg = EvalConfig {
        episodes: 2,
        seed_base: 0,
        record: Some(tmp.path().join("twins")),
        depth_noise: None,
        ..EvalConfig::default()
    };
    let controllers =
        [EvalController::Policy { policies: &twins, max_steps: data.max_steps + 10, options: Default::default() }];
    let t = run_suite(&suite, &controllers, bbsea::collect::Judge { brain: &brain, rt: rt.handle() }, &ecfg, &|_| {})
        .unwrap();
    for e in &t.results[0].tasks[0].episodes {
        let read = |dir: &str| {
            let path = bbsea::collect::episode_path(&tmp.path().join(dir), 0, &suite.tasks[0].task, e.seed);
            bbsea::data::read_episode(&path).unwrap_or_else(|err| panic!("{err}"))
        };
        let (one, two) = (read("rollouts"), read("twins"));
        assert_eq!(one.steps.len(), two.steps.len(), "seed {}", e.seed);
        assert!(
            one.steps.iter().zip(&two.steps).all(|(a, b)| a.q == b.q),
            "seed {}: the ensemble moved otherwise",
            e.seed
        );
    }
    let other = Policy::fresh(
        PolicyConfig { chunk: loaded.net.config.chunk + 1, ..loaded.net.config.clone() },
        loaded.net.text.vocab().to_vec(),
        loaded.norm.clone(),
        loaded.tasks.clone(),
    );
    let mixed = [Policy::load(&ckpt).unwrap(), other];
    let err = bbsea::policy::check_ensemble(&mixed).unwrap_err().to_string();
    assert!(err.contains("policy 2") && err.contains("chunk"), "{err}");
    // A killed (here: finished) run restarted on the directory resumes instead of retraining.
    let again = train(&data, PolicyConfig::default(), &cfg, &ckpt, &|_| panic!("no step is run again"), None).unwrap();
    assert_eq!(again.state.train_loss, policy.state.train_loss);
}

#[test]
fn segments_follow_the_recorded_gripper() {
    use bbsea::policy::{Segment, segments};
    let grip: Vec<bool> =
        [0, 0, 0, 0, 0, 0, 1, 1, 1, 1, 1, 1, 1, 1, 0, 0, 0, 0, 0, 0].iter().map(|&g| g == 1).collect();
    let s = segments(&grip);
    assert_eq!(&s[..3], &[Segment::Approach; 3]);
    assert_eq!(&s[3..10], &[Segment::Grasp; 7]);
    assert_eq!(s[10], Segment::Carry);
    assert_eq!(&s[11..18], &[Segment::Release; 7]);
    assert_eq!(&s[18..], &[Segment::Retreat; 2]);
    assert!(segments(&[false; 5]).iter().all(|s| *s == Segment::Approach));
    // Closed from the start (a push), opened at the end: approach, release, retreat.
    let push: Vec<bool> = (0..16).map(|t| t < 8).collect();
    let s = segments(&push);
    assert_eq!((s[0], s[5], s[15]), (Segment::Approach, Segment::Release, Segment::Retreat));
}

/// The wrist camera rides on the tool: collect records it as a third camera whose view changes
/// as the arm moves, and a policy takes it as a third input.
#[test]
fn the_wrist_camera_is_recorded_and_feeds_the_policy() {
    use bbsea::collect::EpisodeConfig;
    use bbsea::sense::Camera;
    let tmp = tempfile::tempdir().unwrap();
    let suite = one_task_suite(tmp.path());
    let demos = tmp.path().join("demos");
    let cams: Vec<Camera> = Camera::policy_pair(64).into_iter().chain([Camera::wrist(64)]).collect();
    let cfg = CollectConfig {
        out: demos.clone(),
        demos_per_task: 1,
        max_attempts: 3,
        episode: EpisodeConfig { record_cameras: cams, ..EpisodeConfig::default() },
        ..CollectConfig::default()
    };
    let brain = Brain::new(Backend::Scripted, BrainConfig::default());
    let rt = tokio::runtime::Runtime::new().unwrap();
    let s = Suite::from_file(&suite).unwrap();
    run_collect(&s, bbsea::collect::Judge { brain: &brain, rt: rt.handle() }, &cfg, &|_| {}).unwrap();
    let dir = bbsea::collect::episode_path(&demos, 0, &s.tasks[0].task, 0).parent().unwrap().to_path_buf();
    let path = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .find(|p| p.extension().is_some_and(|x| x == "mcap"))
        .unwrap();
    let ep = bbsea::data::read_episode(&path).unwrap_or_else(|e| panic!("{e}"));
    let wrist = |k: usize| ep.steps[k].images.iter().find(|i| i.camera == "wrist").map(|i| i.rgb.clone()).unwrap();
    let top = |k: usize| ep.steps[k].images.iter().find(|i| i.camera == "top").map(|i| i.rgb.clone()).unwrap();
    let n = ep.steps.len() / 2;
    let diff = |a: Vec<u8>, b: Vec<u8>| a.iter().zip(&b).filter(|(x, y)| x.abs_diff(**y) > 30).count();
    assert!(diff(wrist(0), wrist(n)) > 4 * diff(top(0), top(n)), "the wrist view moves with the tool");
    let pc = PolicyConfig { cameras: vec!["front".into(), "top".into(), "wrist".into()], ..PolicyConfig::default() };
    let data = Dataset::load(&demos, &pc, &DataSelection::default(), 0.0).unwrap();
    assert_eq!(data.demos[0].frame(0).size(), [12, 64, 64]);
    let tcfg = TrainConfig { epochs: 1, steps_per_epoch: Some(2), ..TrainConfig::default() };
    let policy = train(&data, pc, &tcfg, &tmp.path().join("ckpt"), &|_| {}, None).unwrap();
    let d = &data.demos[0];
    let a = policy.act(
        &s.tasks[0].task,
        &Observation { images: &d.frame(1), history: &[d.tcp[0], d.tcp[1]], scene: &[], releases: 0 },
    );
    assert!(a.len() == 16 && a.iter().all(|x| x.iter().all(|v| v.is_finite())));
    let only = PolicyConfig { cameras: vec!["wrist".into()], ..PolicyConfig::default() };
    let alone = Dataset::load(&demos, &only, &DataSelection::default(), 0.0).unwrap();
    assert_eq!(alone.demos[0].frame(n), d.frame(n).narrow(0, 8, 4), "the wrist's channels, alone");
    let policy = train(&alone, only, &tcfg, &tmp.path().join("wrist-only"), &|_| {}, None).unwrap();
    let a = policy.act(
        &s.tasks[0].task,
        &Observation { images: &alone.demos[0].frame(1), history: &[d.tcp[0], d.tcp[1]], scene: &[], releases: 0 },
    );
    assert!(a.len() == 16 && a.iter().all(|x| x.iter().all(|v| v.is_finite())), "a wrist-only policy acts");
}

/// One demonstration of the one-task suite, loaded with the default configuration, in a
/// temporary directory.
fn one_demonstration() -> (tempfile::TempDir, Dataset) {
    let tmp = tempfile::tempdir().unwrap();
    let suite = one_task_suite(tmp.path());
    let demos = tmp.path().join("demos");
    collect_demos(&suite, &demos, 1);
    let data = Dataset::load(&demos, &PolicyConfig::default(), &DataSelection::default(), 0.0).unwrap();
    (tmp, data)
}

/// EMA: the checkpoint holds the averaged weights (what `train` returns and `load` reads back),
/// the raw ones are beside it, and a run interrupted after its first epoch resumes from both.
#[test]
fn ema_weights_are_saved_returned_and_resumed() {
    let (tmp, data) = one_demonstration();
    let ckpt = tmp.path().join("ckpt");
    let cfg = TrainConfig { epochs: 2, steps_per_epoch: Some(4), ema: Some(0.9), ..TrainConfig::default() };
    // Stop the run in its second epoch, as a kill would.
    let stopped = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        train(&data, PolicyConfig::default(), &cfg, &ckpt, &|p| assert!(p.epoch < 2, "killed"), None)
    }));
    assert!(stopped.is_err(), "{:?}", stopped.map(|r| r.map(|p| p.state.epoch)));
    assert!(ckpt.join("train_weights.safetensors").exists());
    let trained = train(&data, PolicyConfig::default(), &cfg, &ckpt, &|_| {}, None).unwrap();
    assert_eq!(trained.state.epoch, 2);
    let loaded = Policy::load(&ckpt).unwrap();
    let d = &data.demos[0];
    let task = "push the red block towards the right";
    assert_eq!(
        trained
            .act(task, &Observation { images: &d.frame(2), history: &[d.tcp[1], d.tcp[2]], scene: &[], releases: 0 }),
        loaded.act(task, &Observation { images: &d.frame(2), history: &[d.tcp[1], d.tcp[2]], scene: &[], releases: 0 })
    );
    let raw = std::fs::read(ckpt.join("train_weights.safetensors")).unwrap();
    let avg = std::fs::read(ckpt.join("model.safetensors")).unwrap();
    assert_ne!(raw, avg, "the average is not the raw weights");
}

/// Checkpoint selection: the last epochs are scored (here by a scorer that reads out a fixed
/// list, then by real rollouts on validation seeds), the best — the later one on a tie — is
/// written to `best/` and loads with that epoch's actions; a FiLM network with the full-frame
/// crop trains, saves and loads the same actions.
#[test]
fn the_best_scored_epoch_is_kept_beside_the_last_and_film_round_trips() {
    use bbsea::eval::{VALIDATION_SEED_BASE, policy_success};
    use bbsea::policy::BEST_DIR;
    let (tmp, data) = one_demonstration();
    let task = "push the red block towards the right";
    let pc = PolicyConfig { film: true, crop: 64, ..PolicyConfig::default() };
    let ckpt = tmp.path().join("ckpt");
    let cfg = TrainConfig { epochs: 4, steps_per_epoch: Some(2), select_last: 3, ..TrainConfig::default() };
    let scores = [0.25, 0.75, 0.75];
    let mut k = 0;
    let mut after_epoch = Vec::new();
    let d = &data.demos[0];
    let mut scorer = |p: &Policy| -> Result<f64, Box<dyn std::error::Error + Send + Sync>> {
        after_epoch.push(
            p.act(task, &Observation { images: &d.frame(3), history: &[d.tcp[2], d.tcp[3]], scene: &[], releases: 0 }),
        );
        k += 1;
        Ok(scores[k - 1])
    };
    let last = train(&data, pc.clone(), &cfg, &ckpt, &|_| {}, Some(&mut scorer)).unwrap();
    assert_eq!(last.state.selection, vec![(2, 0.25), (3, 0.75), (4, 0.75)]);
    assert_eq!(last.state.best_epoch, Some(4));
    let best = Policy::load(&ckpt.join(BEST_DIR)).unwrap();
    assert_eq!(best.net.config, pc);
    assert_eq!(
        best.act(task, &Observation { images: &d.frame(3), history: &[d.tcp[2], d.tcp[3]], scene: &[], releases: 0 }),
        after_epoch[2]
    );
    assert_eq!(
        Policy::load(&ckpt)
            .unwrap()
            .act(task, &Observation { images: &d.frame(3), history: &[d.tcp[2], d.tcp[3]], scene: &[], releases: 0 }),
        after_epoch[2]
    );
    // An earlier best stays in best/ while later epochs score lower.
    let ckpt2 = tmp.path().join("ckpt2");
    let scores = [0.5, 0.25];
    let mut k = 0;
    let mut firsts = Vec::new();
    let mut scorer = |p: &Policy| -> Result<f64, Box<dyn std::error::Error + Send + Sync>> {
        firsts.push(
            p.act(task, &Observation { images: &d.frame(3), history: &[d.tcp[2], d.tcp[3]], scene: &[], releases: 0 }),
        );
        k += 1;
        Ok(scores[k - 1])
    };
    let cfg2 = TrainConfig { epochs: 2, select_last: 2, ..cfg.clone() };
    train(&data, pc.clone(), &cfg2, &ckpt2, &|_| {}, Some(&mut scorer)).unwrap();
    let best = Policy::load(&ckpt2.join(BEST_DIR)).unwrap();
    assert_eq!((best.state.best_epoch, best.state.epoch), (Some(1), 1));
    assert_eq!(
        best.act(task, &Observation { images: &d.frame(3), history: &[d.tcp[2], d.tcp[3]], scene: &[], releases: 0 }),
        firsts[0]
    );
    assert_ne!(firsts[0], firsts[1]);
    // The real score: rollouts of the one task on validation seeds, by ground truth.
    let suite = Suite::from_file(&one_task_suite(tmp.path())).unwrap();
    let brain = Brain::new(Backend::Scripted, BrainConfig::default());
    let rt = tokio::runtime::Runtime::new().unwrap();
    let judge = bbsea::collect::Judge { brain: &brain, rt: rt.handle() };
    let s = policy_success(&best, &suite, 2, VALIDATION_SEED_BASE, judge).unwrap();
    assert!(s == 0.0 || s == 0.5 || s == 1.0, "{s}");
}

#[test]
fn save_then_load_gives_identical_actions() {
    let (tmp, data) = one_demonstration();
    let wide = PolicyConfig { encoder_channels: [8, 24], keypoints: 12, hidden: 96, ..PolicyConfig::default() };
    let fine = PolicyConfig { conv2_stride: 1, keypoints: 16, ..PolicyConfig::default() };
    for (name, config) in [("ckpt", PolicyConfig::default()), ("wide", wide), ("fine", fine)] {
        let ckpt = tmp.path().join(name);
        let cfg = TrainConfig { epochs: 1, steps_per_epoch: Some(3), ..TrainConfig::default() };
        let trained = train(&data, config.clone(), &cfg, &ckpt, &|_| {}, None).unwrap();
        let loaded = Policy::load(&ckpt).unwrap();
        let c = &loaded.net.config;
        assert_eq!(c, &config, "{name}: the configuration comes back");
        let d = &data.demos[0];
        let hist = [d.tcp[3], d.tcp[4]];
        for task in
            ["push the red block towards the right", "push the bowl towards the rear", "an entirely unknown wording"]
        {
            let a = trained.act(task, &Observation { images: &d.frame(4), history: &hist, scene: &[], releases: 0 });
            let b = loaded.act(task, &Observation { images: &d.frame(4), history: &hist, scene: &[], releases: 0 });
            assert_eq!(a, b, "{name}: {task}");
            assert_eq!(a.len(), 16);
            assert!(a.iter().all(|x| x.iter().all(|v| v.is_finite()) && (0.0..=1.0).contains(&x[9])));
        }
        assert_eq!(
            loaded.train,
            TrainConfig { device: loaded.train.device, ..cfg.clone() },
            "{name}: how it was trained"
        );
        for f in ["model.safetensors", "train_config.json", "norm.json", "vocab.json", "tasks.json", "train_state.json"]
        {
            assert!(ckpt.join(f).exists(), "{name}: {f}");
        }
    }
}

#[test]
fn bad_data_checkpoints_and_suites_fail_with_clear_errors() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let empty = dir.join("empty");
    std::fs::create_dir_all(&empty).unwrap();
    let o = bbsea(dir, &["train", "--data", empty.to_str().unwrap(), "--out", dir.join("c").to_str().unwrap()]);
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.code() == Some(1) && e.contains("no .mcap episodes"), "{e}");

    let corrupt = dir.join("corrupt");
    std::fs::create_dir_all(&corrupt).unwrap();
    std::fs::write(corrupt.join("bad.mcap"), b"\x89MCAP0\r\nnot really").unwrap();
    let o = bbsea(dir, &["train", "--data", corrupt.to_str().unwrap(), "--out", dir.join("c").to_str().unwrap()]);
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.code() == Some(1) && e.contains("bad.mcap"), "{e}");

    // A checkpoint whose weights do not fit its configuration.
    let suite = one_task_suite(dir);
    let demos = dir.join("demos");
    collect_demos(&suite, &demos, 1);
    reword(&demos);
    let ckpt = dir.join("ckpt");
    assert!(
        bbsea(
            dir,
            &[
                "train",
                "--data",
                demos.to_str().unwrap(),
                "--out",
                ckpt.to_str().unwrap(),
                "--epochs",
                "1",
                "--steps-per-epoch",
                "2",
                "--set",
                "policy.cameras=[\"front\",\"top\"]"
            ]
        )
        .status
        .success()
    );
    let mut cfg: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(ckpt.join("train_config.json")).unwrap()).unwrap();
    cfg["policy"]["hidden"] = serde_json::json!(128);
    let other = dir.join("other");
    std::fs::create_dir_all(&other).unwrap();
    for f in ["model.safetensors", "norm.json", "vocab.json", "tasks.json", "train_state.json", "sentences.json"] {
        std::fs::copy(ckpt.join(f), other.join(f)).unwrap();
    }
    std::fs::write(other.join("train_config.json"), cfg.to_string()).unwrap();
    let o = bbsea(
        dir,
        &["eval", "--policy", other.to_str().unwrap(), "--tasks", suite.to_str().unwrap(), "--episodes", "1"],
    );
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.code() == Some(1) && e.contains("another configuration"), "{e}");

    // A selection suite without predicates is refused before any training, naming the field.
    let unjudged = dir.join("unjudged.json");
    let scene = repo().join("scenes/table3_suite.json");
    std::fs::write(
        &unjudged,
        format!(r#"{{ "name": "u", "tasks": [ {{ "task": "t", "scene": "{}" }} ] }}"#, scene.display()),
    )
    .unwrap();
    let fresh = dir.join("fresh");
    let o = bbsea(
        dir,
        &[
            "train",
            "--data",
            demos.to_str().unwrap(),
            "--out",
            fresh.to_str().unwrap(),
            "--select",
            unjudged.to_str().unwrap(),
        ],
    );
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.code() == Some(1) && e.contains("tasks[0].success"), "{e}");
    assert!(!fresh.join("train_state.json").exists(), "nothing was trained");

    // Zero-shot refuses a task the policy was trained on, by name.
    let o = bbsea(
        dir,
        &[
            "eval",
            "--policy",
            ckpt.to_str().unwrap(),
            "--tasks",
            suite.to_str().unwrap(),
            "--episodes",
            "1",
            "--zero-shot",
        ],
    );
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.code() == Some(1) && e.contains("push the red block towards the right"), "{e}");

    // Suites: an unknown scene file, an unknown object, an unknown predicate.
    let scene = repo().join("scenes/table3_suite.json");
    for (success, scene, expect) in [
        (
            r#"{ "moved": { "object": "red block", "direction": [0, 1], "at_least_m": 0.05 } }"#.to_string(),
            "nowhere.json".to_string(),
            "tasks[0].scene",
        ),
        (
            r#"{ "moved": { "object": "purple unicorn", "direction": [0, 1], "at_least_m": 0.05 } }"#.to_string(),
            scene.to_string_lossy().into_owned(),
            "purple unicorn",
        ),
        (
            r#"{ "levitates": { "object": "red block" } }"#.to_string(),
            scene.to_string_lossy().into_owned(),
            "tasks[0].success",
        ),
    ] {
        let path = dir.join("bad_suite.json");
        std::fs::write(
            &path,
            format!(r#"{{ "name": "bad", "tasks": [ {{ "task": "t", "scene": "{scene}", "success": {success} }} ] }}"#),
        )
        .unwrap();
        let o = bbsea(
            dir,
            &["eval", "--policy", ckpt.to_str().unwrap(), "--tasks", path.to_str().unwrap(), "--episodes", "1"],
        );
        let e = String::from_utf8_lossy(&o.stderr);
        assert!(o.status.code() == Some(1) && e.contains("bad_suite.json") && e.contains(expect), "{expect}: {e}");
    }
}

#[test]
fn a_killed_training_resumes_from_its_last_epoch() {
    let tmp = tempfile::tempdir().unwrap();
    let suite = one_task_suite(tmp.path());
    let demos = tmp.path().join("demos");
    collect_demos(&suite, &demos, 2);
    reword(&demos);
    let ckpt = tmp.path().join("ckpt");
    let args = [
        "train",
        "--data",
        demos.to_str().unwrap(),
        "--out",
        ckpt.to_str().unwrap(),
        "--epochs",
        "4",
        "--steps-per-epoch",
        "25",
        "--set",
        "policy.cameras=[\"front\",\"top\"]",
    ];
    let mut child = std::process::Command::new(crate::util::bbsea_bin())
        .args(args)
        .env("OMP_WAIT_POLICY", "PASSIVE")
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let state = ckpt.join("train_state.json");
    let t0 = std::time::Instant::now();
    let epoch = |p: &Path| -> u64 {
        std::fs::read_to_string(p)
            .ok()
            .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
            .and_then(|v| v["epoch"].as_u64())
            .unwrap_or(0)
    };
    while epoch(&state) < 1 {
        assert!(t0.elapsed().as_secs() < 120, "no epoch finished");
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    child.kill().unwrap(); // SIGKILL
    child.wait().unwrap();
    let done = epoch(&state);
    assert!(done < 4, "killed before the end (after epoch {done})");
    let o = bbsea(tmp.path(), &args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let p = Policy::load(&ckpt).unwrap();
    assert_eq!((p.state.epoch, p.state.train_loss.len()), (4, 4), "resumed after epoch {done} and finished");
}

/// The bag of words cannot tell a task from its swap; the GRU reads the words in order and can.
/// Unknown words are dropped by both; a task of only unknown words is the zero vector.
#[test]
fn the_ordered_word_encoder_tells_a_task_from_its_swap() {
    use bbsea::policy::text::{TextEncoder, WordBag, WordOrder, vocabulary};
    let tasks = ["move the red block onto the blue block".to_string(), "move the blue block onto the red block".into()];
    let vocab = vocabulary(&tasks);
    for order in [WordOrder::Bag, WordOrder::Gru] {
        let vs = tch::nn::VarStore::new(tch::Device::Cpu);
        let enc = WordBag::new(vs.root(), vocab.clone(), 32, order);
        let v = enc.encode(&[&tasks[0], &tasks[1], "move the red zorp block onto the blue block", "zorp qux"]);
        assert_eq!(v.size(), [4, 32]);
        let diff = |i: i64, j: i64| (v.get(i) - v.get(j)).abs().max().double_value(&[]);
        match order {
            WordOrder::Bag => assert!(diff(0, 1) < 1e-6, "the bag loses order"),
            WordOrder::Gru => assert!(diff(0, 1) > 1e-3, "the GRU keeps it"),
        }
        assert!(diff(0, 2) < 1e-6, "{order:?}: an unknown word is dropped");
        assert!(v.get(3).abs().max().double_value(&[]) == 0.0, "{order:?}: all unknown is zero");
    }
}

#[test]
fn training_settings_out_of_range_are_refused_by_name() {
    use bbsea::policy::TrainConfig;
    let slots = PolicyConfig { scene_slots: 4, ..PolicyConfig::default() };
    for (cfg, field) in [
        (TrainConfig { epochs: 0, ..TrainConfig::default() }, "train.epochs"),
        (TrainConfig { steps_per_epoch: Some(0), ..TrainConfig::default() }, "train.steps_per_epoch"),
        (TrainConfig { val_fraction: 0.5, ..TrainConfig::default() }, "train.val_fraction"),
        (TrainConfig { lr: 0.0, ..TrainConfig::default() }, "train.lr"),
        (TrainConfig { ema: Some(1.0), ..TrainConfig::default() }, "train.ema"),
        (TrainConfig { proprio_noise_m: -0.01, ..TrainConfig::default() }, "train.proprio_noise_m"),
        (TrainConfig { scene_ground_slots: 5, ..TrainConfig::default() }, "train.scene_ground_slots"),
        (TrainConfig { scene_ground_nothing: true, ..TrainConfig::default() }, "train.scene_ground_nothing"),
        (TrainConfig { select_last: 0, ..TrainConfig::default() }, "train.select_last"),
    ] {
        let e = cfg.validate(&slots).expect_err(field).to_string();
        assert!(e.contains(field), "{e}");
    }
    let grounded = TrainConfig { scene_ground_weight: 1.0, ..TrainConfig::default() };
    let e = grounded.validate(&PolicyConfig::default()).unwrap_err().to_string();
    assert!(e.contains("train.scene_ground_weight needs policy.scene_slots"), "{e}");
    assert!(grounded.validate(&slots).is_ok() && TrainConfig::default().validate(&PolicyConfig::default()).is_ok());
}

/// A sentence-encoder policy: trains, saves the vectors of its tasks in `sentences.json`,
/// loads and gives the same actions without the model; a new wording is refused by name until
/// the model is given, then encoded (a paraphrase near its task's vector gets near actions).
#[test]
fn a_sentence_encoder_policy_round_trips_and_encodes_new_wordings() {
    use bbsea::policy::text::TextEncoderKind;
    let (tmp, data) = one_demonstration();
    let task = "push the red block towards the right";
    let model = crate::text::text_model();
    let pc = PolicyConfig { text_encoder: TextEncoderKind::Minilm, film: true, ..PolicyConfig::default() };
    let ckpt = tmp.path().join("ckpt");
    let cfg = TrainConfig { epochs: 1, steps_per_epoch: Some(4), ..TrainConfig::default() };
    let Err(err) = train(&data, pc.clone(), &cfg, &ckpt, &|_| {}, None).map(|_| ()) else {
        panic!("trained without a sentence encoder")
    };
    let err = err.to_string();
    assert!(err.contains(task) && err.contains("--text-model"), "{err}");
    let cfg = TrainConfig { text_model: Some(model.clone()), ..cfg };
    let trained = train(&data, pc, &cfg, &ckpt, &|_| {}, None).unwrap();
    let saved: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(ckpt.join("sentences.json")).unwrap()).unwrap();
    assert_eq!(saved["vectors"][task].as_array().map(Vec::len), Some(384));
    assert_eq!(saved["model"].as_str().map(std::path::PathBuf::from), Some(model.clone()));
    let d = &data.demos[0];
    let act = |p: &Policy, t: &str| {
        p.act(t, &Observation { images: &d.frame(2), history: &[d.tcp[1], d.tcp[2]], scene: &[], releases: 0 })
    };
    // Loaded with the model's directory gone from the record: its own task still runs.
    let mut loaded = Policy::load(&ckpt).unwrap();
    loaded.text_model = None;
    assert_eq!(act(&trained, task), act(&loaded, task));
    let paraphrase = "slide the red cube to the right";
    let err = loaded.prepare_tasks(&[paraphrase], None).unwrap_err().to_string();
    assert!(err.contains(paraphrase) && err.contains("BBSEA_TEXT_MODEL"), "{err}");
    loaded.prepare_tasks(&[paraphrase], Some(&model)).unwrap();
    let (a, b) = (act(&loaded, task), act(&loaded, paraphrase));
    assert_ne!(a, b, "another sentence, another vector");
    assert!(a.iter().zip(&b).all(|(x, y)| x.iter().zip(y).all(|(u, v)| u.is_finite() && v.is_finite())));
}

/// DAgger's relabelling: the policy acts first, then the brain's plan takes over from the scene
/// it left; the episode is recorded from the hand-over (its first step where the policy left
/// the arm, at t = 0), it succeeds by ground truth, and the run's identity names the controller.
#[test]
fn dagger_relabelling_records_the_primitives_from_where_the_policy_left_the_arm() {
    use bbsea::collect::{CollectController, Controller, Judge, run_collect_with};
    use bbsea::eval::Relabel;
    let tmp = tempfile::tempdir().unwrap();
    let suite_path = one_task_suite(tmp.path());
    let demos = tmp.path().join("demos");
    collect_demos(&suite_path, &demos, 2);
    let data = Dataset::load(&demos, &PolicyConfig::default(), &DataSelection::default(), 0.0).unwrap();
    let cfg = TrainConfig { epochs: 1, steps_per_epoch: Some(4), ..TrainConfig::default() };
    let ckpt = tmp.path().join("ckpt");
    train(&data, PolicyConfig::default(), &cfg, &ckpt, &|_| {}, None).unwrap();
    let suite = Suite::from_file(&suite_path).unwrap();
    let brain = Brain::new(Backend::Scripted, BrainConfig::default());
    let rt = tokio::runtime::Runtime::new().unwrap();
    let judge = Judge { brain: &brain, rt: rt.handle() };
    let relabel = |_seed: u64, _attempt: u64| -> Result<Box<dyn Controller + '_>, bbsea::collect::EpisodeError> {
        Ok(Box::new(Relabel {
            policy: Policy::load(&ckpt).unwrap(),
            policy_steps: 20,
            options: Default::default(),
            brain: &brain,
            rt: rt.handle(),
            expert: Default::default(),
            scene: Vec::new(),
        }))
    };
    let controller = CollectController { label: "dagger test".into(), make: &relabel };
    let out = tmp.path().join("dagger");
    let dcfg =
        CollectConfig { out: out.clone(), demos_per_task: 2, max_attempts: 6, jobs: 2, ..CollectConfig::default() };
    let report = run_collect_with(&suite, judge, &dcfg, Some(&controller), &|_| {}).unwrap();
    assert!(report.tasks[0].successes >= 1, "{}", report.table());
    let first_demo =
        bbsea::data::read_episode(&bbsea::collect::episode_path(&demos, 0, &suite.tasks[0].task, 0)).unwrap();
    let home = first_demo.steps[0].tcp;
    let mut seen = 0;
    for seed in 0..6 {
        let path = bbsea::collect::episode_path(&out, 0, &suite.tasks[0].task, seed);
        if !path.exists() {
            continue;
        }
        seen += 1;
        let ep = bbsea::data::read_episode(&path).unwrap();
        assert_eq!(ep.meta.truth_success, Some(true));
        assert!(ep.meta.plan[0].starts_with("DAgger:"), "{:?}", ep.meta.plan);
        assert_eq!(ep.steps[0].t, 0.0);
        let t = ep.steps[0].tcp;
        let moved = ((t[0] - home[0]).powi(2) + (t[1] - home[1]).powi(2) + (t[2] - home[2]).powi(2)).sqrt();
        assert!(moved > 0.01, "the recording starts where the policy left the tool, {moved:.4} m from home");
    }
    assert!(seen >= 1);
    // The directory belongs to this controller: the primitives alone are refused on it.
    let err = bbsea::collect::run_collect(&suite, judge, &dcfg, &|_| {}).unwrap_err();
    assert!(bbsea::error_chain(&err).contains("controller"), "{}", bbsea::error_chain(&err));
}

/// Where the gripper first closes, beside the object to grasp: the primitives close over the
/// block's centre on every seed (the eval table lists it), and the spread's slope is 1 for a
/// gripper that follows the object and 0 for one that closes in one place.
#[test]
fn the_first_close_is_recorded_over_the_object_and_its_slope_tells_following_from_staying() {
    use bbsea::eval::{CloseAt, CloseSpread};
    let full: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(repo().join("suites/table3.json")).unwrap()).unwrap();
    let mut t = full["tasks"][3].clone();
    t["scene"] = serde_json::Value::String(repo().join("scenes/table3_suite.json").to_string_lossy().into_owned());
    let tmp = tempfile::tempdir().unwrap();
    let path = tmp.path().join("drawer.json");
    std::fs::write(&path, serde_json::json!({ "name": "one", "tasks": [t] }).to_string()).unwrap();
    let suite = Suite::from_file(&path).unwrap();
    let brain = Brain::new(Backend::Scripted, BrainConfig::default());
    let rt = tokio::runtime::Runtime::new().unwrap();
    let ecfg = EvalConfig { episodes: 2, seed_base: 0, record: None, depth_noise: None, ..EvalConfig::default() };
    let report = run_suite(
        &suite,
        &[EvalController::Primitives],
        bbsea::collect::Judge { brain: &brain, rt: rt.handle() },
        &ecfg,
        &|_| {},
    )
    .unwrap();
    let task = &report.results[0].tasks[0];
    for e in &task.episodes {
        let c = e.first_close.unwrap_or_else(|| panic!("seed {}: no close recorded", e.seed));
        let xy = (c.tool[0] - c.object[0]).hypot(c.tool[1] - c.object[1]);
        assert!(xy < 0.015, "seed {}: closed {xy:.3} m from the block's centre", e.seed);
    }
    assert!(report.to_markdown().contains("first closed the gripper"), "{}", report.to_markdown());
    let objects = [[0.40, -0.10, 0.02], [0.44, -0.07, 0.02], [0.42, -0.12, 0.02]];
    let following: Vec<CloseAt> = objects.iter().map(|&o| CloseAt { tool: [o[0], o[1], 0.04], object: o }).collect();
    let staying: Vec<CloseAt> = objects.iter().map(|&o| CloseAt { tool: [0.42, -0.10, 0.04], object: o }).collect();
    let (f, s) = (CloseSpread::of(&following).unwrap(), CloseSpread::of(&staying).unwrap());
    assert!((f.slope - 1.0).abs() < 1e-9 && f.xy_offset_cm < 1e-9 && (f.z_offset_cm - 2.0).abs() < 1e-6, "{f:?}");
    assert!(s.slope.abs() < 1e-9 && s.xy_offset_cm > 1.0, "{s:?}");
    assert!(CloseSpread::of(&[]).is_none());
}

/// The scene attention: the dataset reads each demonstration's first sensed graph (the one the
/// brain planned from, kept in the episode file) as objects; the network's slots attend over
/// them and its positions are anchored on them, so moving the task's block moves the predicted
/// chunk; the weights of each slot sum to one over "nothing" and the objects; save → load gives
/// identical actions; a policy without slots ignores the scene. The slots also read how the
/// task names the objects, the task vector is made without those names, and the push's
/// grounding target is the block it moved; the head reads how far the slots and the tool's
/// history are from the tool (`scene_relative`, `scene_distances`), without the slots' sizes.
#[test]
fn the_scene_attention_reads_the_sensed_objects_and_round_trips() {
    let tmp = tempfile::tempdir().unwrap();
    let suite = one_task_suite(tmp.path());
    let demos = tmp.path().join("demos");
    collect_demos(&suite, &demos, 1);
    let pc = PolicyConfig {
        scene_slots: 2,
        scene_anchor: true,
        scene_mentions: true,
        task_without_names: true,
        release_count: true,
        scene_exclusion: true,
        scene_faces: true,
        scene_relative: true,
        scene_distances: true,
        scene_without_sizes: true,
        ..PolicyConfig::default()
    };
    let data = Dataset::load(&demos, &pc, &DataSelection::default(), 0.0).unwrap();
    let d = &data.demos[0];
    let file = walk_mcap(&demos).remove(0);
    let meta = bbsea::data::read_episode(&file).unwrap().meta;
    assert_eq!(d.scene, bbsea::policy::scene_objects(&meta.graphs[0]).unwrap());
    let block = d.scene.iter().position(|o| o.name == "red block").expect("the red block was sensed");
    assert!(d.scene[block].size.iter().all(|s| *s > 0.01 && *s < 0.1), "{:?}", d.scene[block]);
    assert!(data.scene_names().contains(&"red block".to_string()));
    assert_eq!(d.handled, [Some(block), None, None, None], "the push handles the object it moved most");
    let ckpt = tmp.path().join("ckpt");
    let cfg = TrainConfig {
        epochs: 1,
        steps_per_epoch: Some(3),
        scene_ground_weight: 1.0,
        scene_ground_slots: 4,
        ..TrainConfig::default()
    };
    let trained = train(&data, pc, &cfg, &ckpt, &|_| {}, None).unwrap();
    assert!(trained.state.train_loss.iter().all(|l| l.is_finite()), "{:?}", trained.state.train_loss);
    let task = &data.tasks[0];
    let hist = [d.tcp[3], d.tcp[4]];
    let here = trained.act(task, &Observation { images: &d.frame(4), history: &hist, scene: &d.scene, releases: 0 });
    let mut moved = d.scene.clone();
    moved[block].centre[1] += 0.1;
    assert_ne!(
        here,
        trained.act(task, &Observation { images: &d.frame(4), history: &hist, scene: &moved, releases: 0 }),
        "the chunk follows the sensed block"
    );
    assert_ne!(
        here,
        trained.act(task, &Observation { images: &d.frame(4), history: &hist, scene: &d.scene, releases: 1 }),
        "the head reads the releases so far"
    );
    let weights = trained.scene_attention(task, &d.scene).unwrap();
    assert_eq!(weights.len(), 2);
    for w in &weights {
        assert_eq!(w.len(), 1 + d.scene.len());
        assert!((w.iter().sum::<f64>() - 1.0).abs() < 1e-5, "{w:?}");
    }
    let loaded = Policy::load(&ckpt).unwrap();
    assert_eq!((loaded.net.config.scene_slots, loaded.net.config.scene_anchor), (2, true));
    assert!(loaded.net.config.scene_mentions && loaded.net.config.task_without_names);
    assert!(loaded.net.config.release_count && loaded.net.config.scene_exclusion && loaded.net.config.scene_faces);
    assert!(loaded.net.config.scene_relative && loaded.net.config.scene_distances);
    assert!(loaded.net.config.scene_without_sizes);
    let lines = bbsea::eval::attended_objects(&loaded, task, &d.scene);
    assert!(lines.len() == 2 && lines[0].starts_with("scene slot 1: "), "{lines:?}");
    assert_eq!(
        loaded.act(task, &Observation { images: &d.frame(4), history: &hist, scene: &d.scene, releases: 0 }),
        here
    );
    let plain = Policy::fresh(PolicyConfig::default(), vec!["push".into()], data.norm.clone(), vec![]);
    assert_eq!(
        plain.act(task, &Observation { images: &d.frame(4), history: &hist, scene: &d.scene, releases: 0 }),
        plain.act(task, &Observation { images: &d.frame(4), history: &hist, scene: &[], releases: 0 })
    );
    assert_eq!(plain.scene_attention(task, &d.scene), None);
    let mut held = data;
    held.val = vec![0];
    let ol = bbsea::policy::open_loop(&loaded, &held).unwrap();
    assert_eq!(ol.scene_attention.len(), 1, "{ol:?}");
    assert_eq!(ol.scene_attention[0].1.len(), 2, "one most attended object per slot");
    assert!(ol.to_markdown().contains("Scene attention"));
}

fn walk_mcap(dir: &Path) -> Vec<std::path::PathBuf> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            out.extend(walk_mcap(&p));
        } else if p.extension().is_some_and(|x| x == "mcap") {
            out.push(p);
        }
    }
    out.sort();
    out
}

/// Instruction augmentation end to end: `bbsea paraphrase` asks a model over real HTTP for
/// rewordings of a collection's task, the meaning check drops the one that turned the push
/// around, training samples every kept wording (the original among them; validation reads the
/// original only) and the checkpoint reads them without the sentence encoder's files.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn training_samples_the_rewordings_a_model_gave_over_http() {
    use bbsea::policy::sample_batch;
    use bbsea::policy::text::TextEncoderKind;
    use rand::SeedableRng;
    let answer = r#"{"rewordings": ["shove the red cube to the right", "push the red block to the left", "nudge the red block rightwards"]}"#;
    let server = crate::fake_llm::FakeLlm::start(vec![crate::fake_llm::Reply::Answer(answer.into())]).await;
    let (tmp, mut data) = tokio::task::spawn_blocking(one_demonstration).await.unwrap();
    let demos = tmp.path().join("demos");
    let err = data.read_wordings(&[&demos]).unwrap_err().to_string();
    assert!(err.contains("rewordings.json") && err.contains("bbsea paraphrase"), "{err}");
    let args: Vec<String> = ["paraphrase", "--data", &demos.to_string_lossy(), "--llm", "openai", "--llm-url"]
        .iter()
        .map(|s| s.to_string())
        .chain([server.url.clone(), "--model".into(), "m".into(), "--llm-format".into(), "json".into()])
        .collect();
    let dir = tmp.path().to_path_buf();
    let out = tokio::task::spawn_blocking(move || bbsea(&dir, &args.iter().map(String::as_str).collect::<Vec<_>>()))
        .await
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("2 rewordings kept, 1 dropped"), "{stdout}");
    let sent: serde_json::Value = serde_json::from_str(&server.bodies.lock().unwrap()[0]).unwrap();
    let prompt = sent["messages"][0]["content"].as_str().unwrap();
    assert!(prompt.contains("task description: push the red block towards the right") && prompt.contains("red block"));
    assert!(prompt.contains("number of rewordings: 8") && prompt.ends_with("answer:"), "{prompt}");
    let file = bbsea::data::RewordingsFile::read(&demos.join("rewordings.json")).unwrap();
    assert_eq!(file.tasks[0].kept, ["shove the red cube to the right", "nudge the red block rightwards"]);
    assert!(file.tasks[0].dropped[0].why.contains("directions"), "{:?}", file.tasks[0].dropped);
    assert!(file.brain.contains("openai m (json)") && file.command.is_some(), "{file:?}");
    assert_eq!(data.read_wordings(&[&demos]).unwrap(), 1);
    let task = data.tasks[0].clone();
    let pc = PolicyConfig { text_encoder: TextEncoderKind::MinilmTokens, ..PolicyConfig::default() };
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    let drawn: std::collections::BTreeSet<String> =
        (0..20).flat_map(|_| sample_batch(&data, &pc, &mut rng, 4, false, true).unwrap().tasks).collect();
    assert_eq!(drawn.len(), 3, "the original and both kept rewordings: {drawn:?}");
    data.val = data.train[0].clone();
    let val = sample_batch(&data, &pc, &mut rng, 8, true, false).unwrap().tasks;
    assert!(val.iter().all(|t| *t == task), "{val:?}");
    let cfg = TrainConfig {
        epochs: 1,
        steps_per_epoch: Some(3),
        rewordings: true,
        text_model: Some(crate::text::text_model()),
        ..TrainConfig::default()
    };
    let ckpt = tmp.path().join("ckpt");
    let trained = tokio::task::spawn_blocking(move || train(&data, pc, &cfg, &ckpt, &|_| {}, None).map(|p| (p, data)));
    let (trained, data) = trained.await.unwrap().unwrap();
    let mut loaded = Policy::load(&tmp.path().join("ckpt")).unwrap();
    loaded.text_model = None;
    let d = &data.demos[0];
    let obs = Observation { images: &d.frame(2), history: &[d.tcp[1], d.tcp[2]], scene: &[], releases: 0 };
    let rewording = "nudge the red block rightwards";
    loaded.prepare_tasks(&[rewording], None).expect("a trained wording is in the checkpoint");
    assert_eq!(trained.act(rewording, &obs), loaded.act(rewording, &obs));
}

/// The closed loop over the scene: a collection with `scene_every` records the scene track, a
/// `scene_refresh` policy trains on each step's latest sensing (and refuses a collection
/// without one, naming the file), and its rollouts sense the scene again before every chunk
/// while a policy without it never does.
#[test]
fn a_scene_track_is_recorded_trained_on_and_re_sensed_before_every_chunk() {
    let tmp = tempfile::tempdir().unwrap();
    let suite_path = one_task_suite(tmp.path());
    let suite = Suite::from_file(&suite_path).unwrap();
    let brain = Brain::new(Backend::Scripted, BrainConfig::default());
    let rt = tokio::runtime::Runtime::new().unwrap();
    let judge = bbsea::collect::Judge { brain: &brain, rt: rt.handle() };
    let (plain, tracked) = (tmp.path().join("plain"), tmp.path().join("tracked"));
    for (out, every) in [(&plain, 0), (&tracked, 4)] {
        let mut cfg =
            CollectConfig { out: out.clone(), demos_per_task: 1, max_attempts: 3, ..CollectConfig::default() };
        cfg.episode.scene_every = every;
        run_collect(&suite, judge, &cfg, &|_| {}).unwrap();
    }
    let file = walk_mcap(&tracked).remove(0);
    let e = bbsea::data::read_episode(&file).unwrap();
    let steps: Vec<usize> = e.meta.scene_track.iter().map(|s| s.step).collect();
    assert_eq!(steps, (0..e.steps.len()).step_by(4).collect::<Vec<_>>(), "every 4 recorded steps from the first");
    let plain_meta = bbsea::data::read_episode(&walk_mcap(&plain).remove(0)).unwrap().meta;
    assert!(plain_meta.scene_track.is_empty());
    assert_eq!(plain_meta.graphs, e.meta.graphs, "tracking changes nothing else");
    let pc = PolicyConfig { scene_slots: 2, scene_anchor: true, scene_refresh: true, ..PolicyConfig::default() };
    let err = Dataset::load(&plain, &pc, &DataSelection::default(), 0.0).err().expect("no track, refused").to_string();
    assert!(err.contains("scene track") && err.contains(".mcap"), "{err}");
    let data = Dataset::load(&tracked, &pc, &DataSelection::default(), 0.0).unwrap();
    let d = &data.demos[0];
    assert_eq!(d.track.len(), steps.len());
    let last = d.len() - 1;
    let block = |s: &[bbsea::policy::SceneObject]| s.iter().find(|o| o.name == "red block").map(|o| o.centre);
    assert_eq!(block(d.scene_at(0)), block(&d.scene), "at the start, the scene before the task");
    let (start, end) = (block(d.scene_at(0)).unwrap(), block(d.scene_at(last)).unwrap());
    assert!(
        (end[1] - start[1]).abs() > 0.03 || (end[0] - start[0]).abs() > 0.03,
        "the pushed block moves along the track"
    );
    let h = d.handled_at(last)[0].expect("the handled block is found at the end");
    assert_eq!(d.scene_at(last)[h].name, "red block");
    let task = data.tasks[0].clone();
    let trained = train(
        &data,
        pc,
        &TrainConfig { epochs: 1, steps_per_epoch: Some(2), ..TrainConfig::default() },
        &tmp.path().join("ckpt"),
        &|_| {},
        None,
    )
    .unwrap();
    let static_policy = Policy::fresh(
        PolicyConfig { scene_slots: 2, scene_anchor: true, ..PolicyConfig::default() },
        bbsea::policy::text::vocabulary(std::slice::from_ref(&task)),
        data.norm.clone(),
        vec![task.clone()],
    );
    for (policy, wanted) in [(&trained, 100usize.div_ceil(16) - 1), (&static_policy, 0)] {
        let spec = suite.tasks[0].spec().unwrap();
        let mut w = bbsea::collect::reset_settled(spec, 5, 0.5).unwrap();
        let cameras = bbsea::sense::Camera::pair(320, 240);
        let scene = bbsea::eval::rescan(&w, &cameras).unwrap();
        let calls = std::cell::Cell::new(0);
        let sense = |w: &bbsea::sim::World| {
            calls.set(calls.get() + 1);
            bbsea::eval::rescan(w, &cameras)
        };
        let arm = bbsea::act::ArmModel::from_urdf(w.urdf()).unwrap();
        let instruction = bbsea::policy::Instruction { task: &task, scene: &scene, rescan: Some(&sense) };
        bbsea::policy::rollout(
            &mut w,
            &mut (),
            &arm,
            std::slice::from_ref(policy),
            instruction,
            100,
            &Default::default(),
        )
        .unwrap();
        assert_eq!(
            calls.get(),
            wanted,
            "re-sensed before every chunk but the first, refresh {}",
            policy.net.config.scene_refresh
        );
    }
}

/// A state in a sensed name changes along the scene track ("drawer (open)" to "drawer
/// (closed)"): training prepares the text of every name the track holds, not only the first
/// scene's, so a closed-loop policy never reads a name it has no vector for.
#[test]
fn the_names_a_scene_track_holds_are_all_prepared_for_training() {
    let tmp = tempfile::tempdir().unwrap();
    let full: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(repo().join("suites/table3.json")).unwrap()).unwrap();
    let mut t = full["tasks"][1].clone();
    assert_eq!(t["task"], "close the drawer");
    t["scene"] = serde_json::Value::String(repo().join("scenes/table3_suite.json").to_string_lossy().into_owned());
    let suite_path = tmp.path().join("one.json");
    std::fs::write(&suite_path, serde_json::json!({ "name": "one", "tasks": [t] }).to_string()).unwrap();
    let suite = Suite::from_file(&suite_path).unwrap();
    let brain = Brain::new(Backend::Scripted, BrainConfig::default());
    let rt = tokio::runtime::Runtime::new().unwrap();
    let judge = bbsea::collect::Judge { brain: &brain, rt: rt.handle() };
    let out = tmp.path().join("tracked");
    let mut cfg = CollectConfig { out: out.clone(), demos_per_task: 1, max_attempts: 3, ..CollectConfig::default() };
    cfg.episode.scene_every = 4;
    run_collect(&suite, judge, &cfg, &|_| {}).unwrap();
    let pc = PolicyConfig { scene_slots: 2, scene_anchor: true, scene_refresh: true, ..PolicyConfig::default() };
    let data = Dataset::load(&out, &pc, &DataSelection::default(), 0.0).unwrap();
    let first: Vec<&str> = data.demos[0].scene.iter().map(|o| o.name.as_str()).collect();
    let last: Vec<&str> = data.demos[0].scene_at(data.demos[0].len() - 1).iter().map(|o| o.name.as_str()).collect();
    assert!(first.contains(&"drawer (open)") && last.contains(&"drawer (closed)"), "{first:?} -> {last:?}");
    let names = data.scene_names();
    assert!(names.iter().any(|n| n == "drawer (closed)") && names.iter().any(|n| n == "drawer (open)"), "{names:?}");
}
