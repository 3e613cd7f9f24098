//! Learned grounding (`text_encoder: minilm_tokens`): a scene slot taught on the objects'
//! own names finds them when a task calls them by other names, on a constructed scene whose
//! objects move between every sample, so neither a string nor a place can stand in for the name.

use bbsea::policy::{Norm, Policy, PolicyConfig, SceneBatch, SceneObject, text::TextEncoderKind};
use rand::{Rng, SeedableRng};
use tch::nn::OptimizerConfig;

use crate::text::text_model;

const NAMES: [&str; 5] = ["red block", "green block", "blue block", "bowl", "plate"];

fn scene(rng: &mut impl Rng) -> Vec<SceneObject> {
    NAMES
        .iter()
        .map(|n| {
            let size = if n.ends_with("block") { 0.04 } else { 0.12 };
            SceneObject {
                name: n.to_string(),
                centre: [rng.random_range(0.3..0.7), rng.random_range(-0.3..0.3), 0.05],
                size: [size, size, 0.04],
            }
        })
        .collect()
}

#[test]
fn a_task_that_names_an_object_by_a_synonym_attends_that_object() {
    let config = PolicyConfig {
        cameras: vec![],
        scene_slots: 1,
        text_encoder: TextEncoderKind::MinilmTokens,
        ..PolicyConfig::default()
    };
    let taught = [
        ("pick up the red block", 0),
        ("pick up the green block", 1),
        ("move the blue block onto the plate", 2),
        ("push the bowl towards the left", 3),
        ("push the plate towards the right", 4),
    ];
    let asked = [
        ("grab the red cube", 0),
        ("lift the green cube", 1),
        ("put the blue cube on the dish", 2),
        ("slide the container to the left", 3),
    ];
    let policy = Policy::fresh(config, vec![], Norm::identity(), vec![]);
    let texts: Vec<&str> = taught.iter().chain(&asked).map(|(t, _)| *t).chain(NAMES).collect();
    policy.prepare_tasks(&texts, Some(&text_model())).unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    let mut opt = tch::nn::Adam::default().build(&policy.vs, 3e-3).unwrap();
    for _ in 0..150 {
        let scenes: Vec<Vec<SceneObject>> = taught.iter().map(|_| scene(&mut rng)).collect();
        let refs: Vec<&[SceneObject]> = scenes.iter().map(Vec::as_slice).collect();
        let handled: Vec<[Option<usize>; 4]> = taught.iter().map(|(_, k)| [Some(*k), None, None, None]).collect();
        let batch = SceneBatch::new(&refs, &policy.norm, policy.net.config.action_scaling).with_handled(&handled);
        let tasks: Vec<&str> = taught.iter().map(|(t, _)| *t).collect();
        let loss = policy.net.grounding_loss(&tasks, &batch, 1, false).unwrap();
        opt.backward_step(&loss);
    }
    for (task, want) in asked {
        let objects = scene(&mut rng);
        let w = policy.scene_attention(task, &objects).unwrap();
        let best = (1..w[0].len()).max_by(|&a, &b| w[0][a].total_cmp(&w[0][b])).unwrap() - 1;
        assert_eq!(NAMES[best], NAMES[want], "'{task}' attends {:?}", w[0]);
    }
}
