//! Recipes as files: the shipped ones parse whole, `bbsea train --recipe` trains exactly what
//! the file says and saves it beside the weights, a changed setting on resume is refused, a bad
//! field is named with its file and path, and `bbsea inspect` prints how a checkpoint was made.

use bbsea::policy::{Policy, PolicyConfig, TrainConfig};
use bbsea::recipe::{Recipe, SHIPPED};

use crate::util::{bbsea, one_task_suite, repo};

fn stdout(o: &std::process::Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn stderr(o: &std::process::Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn every_shipped_recipe_is_its_file_whole_and_valid() {
    for (name, built_in) in SHIPPED {
        let path = repo().join("recipes").join(format!("{name}.json"));
        let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        assert_eq!(text, built_in, "{name}: the binary carries the file as it is");
        let from_file = Recipe::load(path.to_str().unwrap(), &[]).unwrap();
        assert_eq!(from_file, Recipe::shipped(name).unwrap(), "{name}");
        // Whole: every field is written, none is filled in by a default.
        let value: serde_json::Value = serde_json::from_str(&text).unwrap();
        let policy = serde_json::to_value(PolicyConfig::default()).unwrap();
        let train = serde_json::to_value(TrainConfig::default()).unwrap();
        for (section, fields) in [("policy", &policy), ("train", &train)] {
            for key in fields.as_object().unwrap().keys() {
                assert!(value[section].get(key).is_some(), "{name}: {section}.{key} is not written");
            }
        }
    }
    let script = std::fs::read_to_string(repo().join("scripts/reproduce-tables.sh")).unwrap();
    for name in ["table3", "table45", "zero-shot"] {
        assert!(script.contains(&format!("--recipe recipes/{name}.json")), "the script reads recipes/{name}.json");
    }
    assert!(!script.contains("--scene-slots") && !script.contains("--proprio-noise"), "no flag-list recipe");
}

#[test]
fn a_bad_recipe_field_is_named_with_its_file_and_path() {
    let tmp = tempfile::tempdir().unwrap();
    let good: serde_json::Value = serde_json::from_str(SHIPPED[1].1).unwrap();
    type Edit = fn(&mut serde_json::Value);
    let cases: [(&str, Edit, &str); 4] = [
        ("wrong-type", |v| v["policy"]["scene_slots"] = "four".into(), "policy.scene_slots"),
        ("unknown", |v| v["train"]["learning_rate"] = 0.1.into(), "learning_rate"),
        ("missing", |v| drop(v["policy"].as_object_mut().unwrap().remove("crop")), "crop"),
        ("no-slots", |v| v["policy"]["scene_slots"] = 0.into(), "policy.scene_anchor needs scene_slots"),
    ];
    for (name, edit, field) in cases {
        let mut v = good.clone();
        edit(&mut v);
        let path = tmp.path().join(format!("{name}.json"));
        std::fs::write(&path, v.to_string()).unwrap();
        let e = Recipe::load(path.to_str().unwrap(), &[]).map(|_| ()).map_err(|e| e.to_string()).expect_err(name);
        assert!(e.contains(&path.display().to_string()) && e.contains(field), "{name}: {e}");
    }
    let e = Recipe::load("table3", &["policy.no_such=1".into()]).unwrap_err().to_string();
    assert!(e.contains("recipes/table3.json") && e.contains("no field `policy.no_such`"), "{e}");
    let e = Recipe::load("table3", &["policy.history=99".into()]).unwrap_err().to_string();
    assert!(e.contains("policy.history must be in 1..=8"), "{e}");
    let e = Recipe::load("no-such-recipe", &[]).unwrap_err().to_string();
    assert!(e.contains("main, table3, table45, zero-shot"), "{e}");
    let r = Recipe::load("table3", &["policy.cameras=[\"wrist\"]".into(), "train.seed=7".into()]).unwrap();
    assert_eq!((r.policy.cameras, r.train.seed), (vec!["wrist".to_string()], 7));
    // Through the binary: the message names the file and the field, exit code 1.
    let o = bbsea(tmp.path(), &["train", "--data", ".", "--recipe", "wrong-type.json"]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("wrong-type.json") && stderr(&o).contains("policy.scene_slots"), "{}", stderr(&o));
}

/// `bbsea train --recipe recipes/table3.json` trains the file's configuration (what
/// `scripts/reproduce-tables.sh 3` trains) and saves it whole; a resume with any other setting
/// is refused naming the field and both values; `bbsea inspect` prints it; a checkpoint of the
/// older format is refused by name.
#[test]
fn train_by_recipe_saves_its_config_refuses_a_changed_resume_and_inspect_prints_it() {
    let tmp = tempfile::tempdir().unwrap();
    let suite = one_task_suite(tmp.path());
    let suite = suite.to_str().unwrap();
    let o =
        bbsea(tmp.path(), &["collect", "--recipe", "table3", "--tasks", suite, "--demos-per-task", "1", "--out", "d"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = bbsea(tmp.path(), &["train", "--recipe", "table3", "--data", "d", "--out", "p0", "--epochs", "1"]);
    assert!(!o.status.success() && stderr(&o).contains("bbsea paraphrase --data"), "{}", stderr(&o));
    let o = bbsea(tmp.path(), &["paraphrase", "--data", "d"]);
    assert!(o.status.success() && stdout(&o).contains("rewordings kept"), "{}", stderr(&o));
    let recipe = repo().join("recipes/table3.json");
    let args = ["train", "--recipe", recipe.to_str().unwrap(), "--data", "d", "--out", "p", "--steps-per-epoch", "2"];
    let o = bbsea(tmp.path(), &[&args[..], &["--epochs", "1"]].concat());
    assert!(o.status.success(), "{}", stderr(&o));
    let made = Policy::read_train_config(&tmp.path().join("p")).unwrap();
    let expected =
        Recipe::load(recipe.to_str().unwrap(), &["train.steps_per_epoch=2".into(), "train.epochs=1".into()]).unwrap();
    assert_eq!(
        (made.format, &made.policy, &made.train),
        (bbsea::policy::CHECKPOINT_FORMAT, &expected.policy, &expected.train)
    );
    assert_eq!(made.policy.cameras, ["front", "top", "wrist"], "Table 3 reads the wrist camera");
    // Resuming the same run is fine (nothing left to do); another setting is refused.
    let o = bbsea(tmp.path(), &[&args[..], &["--epochs", "1"]].concat());
    assert!(o.status.success(), "{}", stderr(&o));
    let o = bbsea(tmp.path(), &[&args[..], &["--epochs", "1", "--set", "train.proprio_noise_m=0.2"]].concat());
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(e.contains("train.proprio_noise_m = 0.1") && e.contains("asks 0.2"), "{e}");
    let o = bbsea(tmp.path(), &[&args[..], &["--epochs", "2"]].concat());
    assert!(stderr(&o).contains("train.epochs = 1, this one asks 2"), "{}", stderr(&o));
    let o = bbsea(tmp.path(), &["inspect", "p"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let printed = String::from_utf8_lossy(&o.stdout);
    assert!(printed.contains("\"proprio_noise_m\": 0.1") && printed.contains("\"format\": 2"), "{printed}");
    assert!(printed.contains("1 of 1 epochs"), "{printed}");
    // A checkpoint of format 1 (config.json, no train_config.json) is refused by name.
    let old = tmp.path().join("p");
    std::fs::rename(old.join("train_config.json"), old.join("config.json")).unwrap();
    let e = Policy::load(&old).map(|_| ()).unwrap_err().to_string();
    assert!(e.contains("format 1") && e.contains("retrain"), "{e}");
}
