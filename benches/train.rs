//! Policy benchmarks: training throughput (samples/s: sampling with augmentation, forward,
//! backward, AdamW step) with two and with three (wrist) 64×64 RGB-D views at batch 64 on
//! synthetic episodes (and, with three views, with the full-frame crop, with FiLM, and the chosen
//! networks with the sensed scene's attention over eight synthetic objects, and the main job's
//! recipe as shipped — MiniLM word pieces, learned grounding, four wordings a task — when
//! `BBSEA_TEXT_MODEL` names the encoder), and the wall time of one closed-loop episode (100
//! control steps, the cameras rendered each time the policy looks) on the Table 3 scene; and
//! what the closed loop over the scene costs (`policy.scene_refresh`: the scene graph sensed
//! again before every chunk) against the same episode reading the scene once.
//! `cargo bench --bench train` (release; OMP_WAIT_POLICY=PASSIVE); `-- closed-loop` runs the
//! last alone.

use std::time::Instant;

use rand::{Rng, SeedableRng};
use tch::Tensor;
use tch::nn::OptimizerConfig;

use bbsea::act::ArmModel;
use bbsea::policy::text::{TextEncoderKind, WordOrder};
use bbsea::policy::{Dataset, Demo, Instruction, Norm, Policy, PolicyConfig, SceneObject, loss, rollout, sample_batch};
use bbsea::sim::{SceneSpec, World};

fn main() {
    if std::env::args().any(|a| a == "closed-loop") {
        closed_loop_cost();
        return;
    }
    println!(
        "libtorch threads: {}, OMP_WAIT_POLICY={}",
        tch::get_num_threads(),
        std::env::var("OMP_WAIT_POLICY").unwrap_or_default()
    );
    bench(&["front", "top"], PolicyConfig::default());
    bench(&["front", "top", "wrist"], PolicyConfig::default());
    bench(&["front", "top", "wrist"], PolicyConfig { crop: 64, ..PolicyConfig::default() });
    bench(&["front", "top", "wrist"], PolicyConfig { film: true, ..PolicyConfig::default() });
    // The main job's network before the scene: FiLM and the ordered word encoder.
    let main_job = PolicyConfig { film: true, word_order: WordOrder::Gru, ..PolicyConfig::default() };
    bench(&["front", "top", "wrist"], main_job.clone());
    // The chosen networks: Table 3's (the sensed scene, 4 anchored slots) and the main job's.
    let scene = PolicyConfig { scene_slots: 4, scene_anchor: true, ..PolicyConfig::default() };
    bench(&["front", "top", "wrist"], scene);
    bench(&["front", "top", "wrist"], PolicyConfig { scene_slots: 4, scene_anchor: true, ..main_job });
    match std::env::var_os("BBSEA_TEXT_MODEL") {
        Some(_) => {
            let main = bbsea::recipe::Recipe::load("main", &[]).expect("the shipped main recipe");
            bench(&["front", "top", "wrist"], main.policy);
        }
        None => println!("the main recipe (minilm_tokens): skipped, BBSEA_TEXT_MODEL is not set"),
    }
    closed_loop_cost();
}

/// One closed-loop episode of the anchored scene network on the Table 3 scene, reading the
/// sensed scene once and re-sensing it before every chunk (execute 1 and 16), 3 seeds each.
fn closed_loop_cost() {
    let root = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let spec = SceneSpec::from_file(&root.join("scenes/table3.json")).expect("scene");
    let cameras = bbsea::sense::Camera::pair(320, 240);
    let task = "push the red block towards the right";
    for execute in [16, 1] {
        let mut walls = [0.0f64; 2];
        for (k, refresh) in [false, true].into_iter().enumerate() {
            let cfg = PolicyConfig {
                cameras: vec!["front".into(), "top".into(), "wrist".into()],
                scene_slots: 4,
                scene_anchor: true,
                execute,
                scene_refresh: refresh,
                ..PolicyConfig::default()
            };
            for seed in 0..3 {
                let mut w = World::load(&spec, seed).expect("world");
                w.run_for(0.5);
                let scene = bbsea::eval::rescan(&w, &cameras).expect("scene");
                let names: Vec<String> = scene.iter().map(|o| o.name.clone()).collect();
                let vocab = bbsea::policy::text::vocabulary(&[vec![task.to_string()], names].concat());
                let policy = Policy::fresh(cfg.clone(), vocab, Norm::identity(), vec![task.to_string()]);
                let arm = ArmModel::from_urdf(w.urdf()).expect("arm");
                let sense = |w: &World| bbsea::eval::rescan(w, &cameras);
                let t = Instant::now();
                rollout(
                    &mut w,
                    &mut (),
                    &arm,
                    std::slice::from_ref(&policy),
                    Instruction { task, scene: &scene, rescan: Some(&sense) },
                    100,
                    &Default::default(),
                )
                .expect("rollout");
                walls[k] += t.elapsed().as_secs_f64() / 3.0;
            }
        }
        println!(
            "closed loop over the scene, execute {execute}: an episode of 100 control steps in {:.2} s reading the scene once, {:.2} s re-sensing it before every chunk ({:.2}x)",
            walls[0],
            walls[1],
            walls[1] / walls[0]
        );
    }
}

/// Eight synthetic sensed objects, the size of Table 3's scene graph.
fn synthetic_scene(rng: &mut impl Rng) -> Vec<SceneObject> {
    let names =
        ["red block", "green block", "bowl", "stick", "drawer (open)", "drawer handle", "catapult", "catapult button"];
    names
        .iter()
        .map(|n| SceneObject {
            name: n.to_string(),
            centre: [rng.random_range(0.3..0.7), rng.random_range(-0.4..0.4), 0.03],
            size: [0.05, 0.05, 0.04],
        })
        .collect()
}

/// Training throughput and closed-loop episodes with these cameras and this network.
fn bench(cameras: &[&str], base: PolicyConfig) {
    let cfg = PolicyConfig { cameras: cameras.iter().map(|c| c.to_string()).collect(), ..base };
    let channels = 4 * cameras.len();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    let tasks: Vec<String> = (0..8).map(|i| format!("push the block number {i} towards the right")).collect();
    let demos: Vec<Demo> = (0..40)
        .map(|i| {
            let t = 80;
            let bytes: Vec<u8> = (0..t * channels * 64 * 64).map(|_| rng.random()).collect();
            let row = |k: usize| -> [f32; 10] { std::array::from_fn(|j| ((k + j) as f32 * 0.01).sin()) };
            let mut demo = Demo::new(
                i % 8,
                i as u64,
                &Tensor::from_slice(&bytes).view([t as i64, channels as i64, 64, 64]),
                (0..t).map(row).collect(),
                (0..t).map(row).collect(),
            )
            .expect("demo");
            if cfg.scene_slots > 0 {
                demo.scene = synthetic_scene(&mut rng);
            }
            demo
        })
        .collect();
    let train = (0..8).map(|t| (0..40).filter(|i| i % 8 == t).collect()).collect();
    let norm = Norm::identity();
    let tokens = cfg.text_encoder == TextEncoderKind::MinilmTokens;
    let wordings: Vec<Vec<String>> = (0..8)
        .map(|i| match tokens {
            true => (0..4).map(|k| format!("wording {k} of pushing block {i} to the right")).collect(),
            false => Vec::new(),
        })
        .collect();
    let data = Dataset { tasks: tasks.clone(), demos, train, val: vec![], norm: norm.clone(), max_steps: 80, wordings };
    let vocab = bbsea::policy::text::vocabulary(&[tasks.clone(), data.scene_names()].concat());
    let mut policy = Policy::fresh(cfg.clone(), vocab, norm, tasks);
    if tokens {
        let texts = [data.all_wordings(), data.scene_names()].concat();
        let model = std::env::var_os("BBSEA_TEXT_MODEL").map(std::path::PathBuf::from);
        policy.prepare_tasks(&texts.iter().map(String::as_str).collect::<Vec<_>>(), model.as_deref()).expect("encoder");
    }
    let mut opt = tch::nn::AdamW::default().build(&policy.vs, 1e-3).expect("optimiser");
    let batch = 64;
    let mut step = |policy: &mut Policy| {
        let b = sample_batch(&data, &cfg, &mut rng, batch, false, true).expect("batch");
        let tasks: Vec<&str> = b.tasks.iter().map(String::as_str).collect();
        let l = loss(&policy.net.forward(&b.images, &b.proprio, &tasks, Some(&b.scene)), &b.target, &cfg);
        opt.backward_step_clip_norm(&l, 1.0);
    };
    for _ in 0..5 {
        step(&mut policy);
    }
    let n = 60;
    let t = Instant::now();
    for _ in 0..n {
        step(&mut policy);
    }
    let s = t.elapsed().as_secs_f64();
    println!(
        "training, batch {batch}, chunk {}, crop {}, film {}, text {:?} {:?}, scene slots {} (anchored {}), 64x64 RGB-D views {cameras:?}: {:.0} samples/s ({:.1} ms a step)",
        cfg.chunk,
        cfg.crop,
        cfg.film,
        cfg.text_encoder,
        cfg.word_order,
        cfg.scene_slots,
        cfg.scene_anchor,
        (n * batch) as f64 / s,
        1e3 * s / n as f64
    );

    let root = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let spec = SceneSpec::from_file(&root.join("scenes/table3.json")).expect("scene");
    let mut times = Vec::new();
    for seed in 0..3 {
        let mut w = World::load(&spec, seed).expect("world");
        w.run_for(0.5);
        let arm = ArmModel::from_urdf(w.urdf()).expect("arm");
        let t = Instant::now();
        let r = rollout(
            &mut w,
            &mut (),
            &arm,
            std::slice::from_ref(&policy),
            Instruction { task: "push the block number 1 towards the right", scene: &[], rescan: None },
            100,
            &Default::default(),
        )
        .expect("rollout");
        times.push((t.elapsed().as_secs_f64(), r.steps));
    }
    for (s, steps) in &times {
        println!("closed-loop episode, views {cameras:?}: {steps} control steps (10 s of sim) in {s:.2} s wall");
    }
}
