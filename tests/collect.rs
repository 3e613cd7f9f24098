//! Collection: episodes kept on the judge's yes and read back, the same output whatever the jobs
//! or shards, resume after kill -9, the Table 3 rates, an independent reader.

use std::path::{Path, PathBuf};

use bbsea::brain::{Backend, Brain, BrainConfig};
use bbsea::collect::{CollectConfig, Report, Shard, run_collect};
use bbsea::data::{DataError, read_episode, summarize};
use bbsea::tasks::Suite;

use crate::util::{bbsea, repo};

/// A suite of `tasks` (index into the Table 3 suite) written to `dir`.
fn table3_subset(dir: &Path, tasks: &[usize]) -> PathBuf {
    let full: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(repo().join("suites/table3.json")).unwrap()).unwrap();
    let scene = repo().join("scenes/table3.json");
    let picked: Vec<serde_json::Value> = tasks
        .iter()
        .map(|&i| {
            let mut t = full["tasks"][i].clone();
            t["scene"] = serde_json::Value::String(scene.to_string_lossy().into_owned());
            t
        })
        .collect();
    let path = dir.join("suite.json");
    std::fs::write(&path, serde_json::json!({ "name": "subset", "tasks": picked }).to_string()).unwrap();
    path
}

fn config(out: &Path, demos: usize, attempts: u64, jobs: usize, shard: Shard) -> CollectConfig {
    CollectConfig {
        out: out.to_path_buf(),
        demos_per_task: demos,
        max_attempts: attempts,
        jobs,
        shard,
        ..CollectConfig::default()
    }
}

fn collect(suite: &Path, cfg: &CollectConfig) -> Report {
    let suite = Suite::from_file(suite).expect("suite");
    let brain = Brain::new(Backend::Scripted, BrainConfig::default());
    let rt = tokio::runtime::Runtime::new().unwrap();
    run_collect(&suite, bbsea::collect::Judge { brain: &brain, rt: rt.handle() }, cfg, &|_| {}).expect("collect")
}

/// Every episode file under `dir`, relative, with its bytes. A file that is gone by the time
/// it is read (a running collect renamed its `.partial` to the episode's name) is left out.
fn episodes(dir: &Path) -> Vec<(PathBuf, Vec<u8>)> {
    let mut out = Vec::new();
    let root = dir.join("episodes");
    let Ok(tasks) = std::fs::read_dir(&root) else { return out };
    for t in tasks.flatten() {
        for f in std::fs::read_dir(t.path()).unwrap().flatten() {
            let p = f.path();
            let bytes = match std::fs::read(&p) {
                Ok(bytes) => bytes,
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => continue,
                Err(e) => panic!("{}: {e}", p.display()),
            };
            out.push((p.strip_prefix(dir).unwrap().to_path_buf(), bytes));
        }
    }
    out.sort();
    out
}

#[test]
fn kept_episodes_read_back_with_images_joints_and_actions() {
    let tmp = tempfile::tempdir().unwrap();
    let suite = table3_subset(tmp.path(), &[5, 3]);
    let out = tmp.path().join("out");
    let report = collect(&suite, &config(&out, 2, 3, 2, Shard::ALL));
    assert_eq!(report.tasks.len(), 2);
    let files = episodes(&out);
    let kept: usize = report.tasks.iter().map(|t| t.successes).sum();
    assert_eq!(files.len(), kept, "one file per kept episode");
    assert!(kept >= 3, "{}", report.table());
    for (rel, _) in &files {
        let e = read_episode(&out.join(rel)).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(e.meta.verdict, "yes");
        assert!(
            e.meta.task == "push the red block towards the right"
                || e.meta.task == "move the green block into the open drawer"
        );
        assert!(e.meta.graphs.len() >= 2 && !e.meta.plan.is_empty() && !e.meta.reasoning.is_empty());
        assert!(e.steps.len() > 20, "{} steps", e.steps.len());
        for s in &e.steps {
            assert_eq!(s.images.len(), 2);
            for img in &s.images {
                assert_eq!((img.width, img.height, img.rgb.len(), img.depth.len()), (64, 64, 64 * 64 * 3, 64 * 64));
                assert!(img.depth.iter().any(|d| *d > 0.3), "depth seen");
            }
        }
        // 10 Hz, in order, and the action is the next step's commanded pose: near where the
        // tool is one step later.
        for w in e.steps.windows(2) {
            assert!((w[1].t - w[0].t - 0.1).abs() < 1e-9);
            let d = ((w[0].action[0] - w[1].tcp[0]).powi(2)
                + (w[0].action[1] - w[1].tcp[1]).powi(2)
                + (w[0].action[2] - w[1].tcp[2]).powi(2))
            .sqrt();
            assert!(d < 0.03, "action {:?} vs next tcp {:?}", &w[0].action[..3], &w[1].tcp[..3]);
        }
        assert!(
            e.steps.iter().any(|s| s.action[9] == 1.0) && e.steps.iter().any(|s| s.action[9] == 0.0),
            "the gripper is commanded both ways"
        );
        let s = summarize(&out.join(rel)).unwrap();
        assert_eq!(s.steps as usize, e.steps.len());
    }
}

#[test]
fn same_episodes_whatever_the_jobs_or_the_shards() {
    let tmp = tempfile::tempdir().unwrap();
    let suite = table3_subset(tmp.path(), &[0, 5, 7]);
    let one = tmp.path().join("one");
    collect(&suite, &config(&one, 2, 3, 1, Shard::ALL));
    let two = tmp.path().join("two");
    collect(&suite, &config(&two, 2, 3, 2, Shard::ALL));
    let sharded = tmp.path().join("sharded");
    let r0 = collect(&suite, &config(&sharded, 2, 3, 1, Shard { index: 0, count: 2 }));
    let r1 = collect(&suite, &config(&sharded, 2, 3, 2, Shard { index: 1, count: 2 }));
    assert_eq!(r0.tasks.iter().map(|t| t.index).collect::<Vec<_>>(), vec![0, 2]);
    assert_eq!(r1.tasks.iter().map(|t| t.index).collect::<Vec<_>>(), vec![1]);
    let reference = episodes(&one);
    assert!(reference.len() >= 5, "{} episodes", reference.len());
    assert!(episodes(&two) == reference, "--jobs 2 differs from --jobs 1");
    assert!(episodes(&sharded) == reference, "the shards together differ from one run");
    assert!(sharded.join("report-shard-0-of-2.json").exists() && sharded.join("attempts-shard-1-of-2.jsonl").exists());
}

#[test]
fn killed_collect_resumes_without_losing_or_duplicating_and_names_the_truncated_file() {
    let tmp = tempfile::tempdir().unwrap();
    let suite = table3_subset(tmp.path(), &[5, 0]);
    let out = tmp.path().join("out");
    let args = [
        "collect",
        "--tasks",
        suite.to_str().unwrap(),
        "--demos-per-task",
        "4",
        "--max-attempts",
        "6",
        "--jobs",
        "1",
        "--out",
        out.to_str().unwrap(),
    ];
    let mut child = std::process::Command::new(crate::util::bbsea_bin())
        .args(args)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let t0 = std::time::Instant::now();
    // Two finished attempts: their files written and their lines in the ledger (a kill between
    // the two leaves a file the ledger does not list, which the resume runs again).
    let ledger_lines = || std::fs::read_to_string(out.join("attempts.jsonl")).map_or(0, |t| t.lines().count());
    while episodes(&out).iter().filter(|(p, _)| p.extension().is_some_and(|e| e == "mcap")).count() < 2
        || ledger_lines() < 2
    {
        assert!(t0.elapsed().as_secs() < 60, "no episode written");
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    child.kill().unwrap(); // SIGKILL
    child.wait().unwrap();
    let before: Vec<PathBuf> =
        episodes(&out).into_iter().map(|(p, _)| p).filter(|p| p.extension().is_some_and(|e| e == "mcap")).collect();
    // What a kill in the middle of a write leaves: a partial file.
    let dir = out.join(before[0].parent().unwrap());
    let partial = dir.join("seed-000042.mcap.partial");
    std::fs::write(&partial, b"\x89MCAP0\r\n-cut-").unwrap();
    let second = bbsea(tmp.path(), &args);
    let stderr = String::from_utf8_lossy(&second.stderr);
    assert!(second.status.success(), "{stderr}");
    assert!(stderr.contains("seed-000042.mcap.partial"), "the truncated file is named: {stderr}");
    assert!(!partial.exists());
    let stdout = String::from_utf8_lossy(&second.stdout);
    let replayed: usize = stdout
        .split(" replayed)")
        .next()
        .and_then(|s| s.rsplit('(').next())
        .and_then(|n| n.trim().parse().ok())
        .unwrap_or(0);
    assert!(replayed >= 2, "the finished attempts are replayed, not run again: {stdout}");
    let after = episodes(&out);
    for p in &before {
        assert!(after.iter().any(|(q, _)| q == p), "{} was lost", p.display());
    }
    // The ledger has each attempt once, and the result equals an uninterrupted run's.
    let ledger = std::fs::read_to_string(out.join("attempts.jsonl")).unwrap();
    let mut keys: Vec<(u64, u64)> = ledger
        .lines()
        .map(|l| {
            let v: serde_json::Value = serde_json::from_str(l).unwrap();
            (v["task_index"].as_u64().unwrap(), v["attempt"].as_u64().unwrap())
        })
        .collect();
    let n = keys.len();
    keys.sort();
    keys.dedup();
    assert_eq!(keys.len(), n, "an attempt is in the ledger twice");
    let clean = tmp.path().join("clean");
    let clean_args = [
        "collect",
        "--tasks",
        suite.to_str().unwrap(),
        "--demos-per-task",
        "4",
        "--max-attempts",
        "6",
        "--jobs",
        "1",
        "--out",
        clean.to_str().unwrap(),
    ];
    assert!(bbsea(tmp.path(), &clean_args).status.success());
    assert!(episodes(&clean) == after, "the resumed run differs from an uninterrupted one");
}

#[test]
fn other_arguments_on_an_existing_directory_are_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let suite = table3_subset(tmp.path(), &[5]);
    let out = tmp.path().join("out");
    let base = ["collect", "--tasks", suite.to_str().unwrap(), "--max-attempts", "1", "--out", out.to_str().unwrap()];
    assert!(bbsea(tmp.path(), &base).status.success());
    let mut other = base.to_vec();
    other.extend(["--demos-per-task", "3"]);
    let o = bbsea(tmp.path(), &other);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && stderr.contains("run.json") && stderr.contains("demos_per_task"), "{stderr}");
}

#[test]
fn table3_collects_at_least_70_percent_and_the_truth_agrees_with_the_judge() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    let report = collect(&repo().join("suites/table3.json"), &config(&out, 20, 20, 2, Shard::ALL));
    let table = report.table();
    assert_eq!(report.tasks.len(), 8);
    let mean = report.tasks.iter().map(|t| t.rate).sum::<f64>() / 8.0;
    assert!(report.tasks.iter().all(|t| t.attempts == 20), "{table}");
    assert!(mean >= 0.70, "mean success {mean:.3}\n{table}");
    let (checked, agree) = report.tasks.iter().fold((0, 0), |(c, a), t| (c + t.truth_checked, a + t.truth_agrees));
    assert!(checked > 100 && agree as f64 >= 0.95 * checked as f64, "truth agrees {agree}/{checked}\n{table}");
}

#[test]
fn an_independent_reader_and_the_official_schemas_accept_the_files() {
    let tmp = tempfile::tempdir().unwrap();
    let suite = table3_subset(tmp.path(), &[1, 6]);
    let out = tmp.path().join("out");
    collect(&suite, &config(&out, 1, 2, 2, Shard::ALL));
    let python = repo().join(".venv/bin/python");
    assert!(python.exists(), "scripts/test.sh installs the Python reader into .venv");
    let o = std::process::Command::new(python).arg(repo().join("scripts/validate_mcap.py")).arg(&out).output().unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{stdout}{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(stdout.lines().filter(|l| l.starts_with("ok ")).count(), 2, "{stdout}");
    assert!(
        stdout.contains("foxglove.RawImage")
            && stdout.contains("foxglove.JointStates")
            && stdout.contains("bbsea.Step"),
        "{stdout}"
    );
}

#[test]
fn inspect_summarises_and_names_a_truncated_file() {
    let tmp = tempfile::tempdir().unwrap();
    let suite = table3_subset(tmp.path(), &[5]);
    let out = tmp.path().join("out");
    collect(&suite, &config(&out, 2, 2, 1, Shard::ALL));
    let o = bbsea(tmp.path(), &["inspect", out.to_str().unwrap()]);
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{stdout}");
    assert!(
        stdout.contains("2 episodes, 1 tasks") && stdout.contains("push the red block towards the right | 2"),
        "{stdout}"
    );
    let (rel, bytes) = episodes(&out).remove(0);
    let cut = out.join(rel).with_file_name("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    assert!(matches!(read_episode(&cut), Err(DataError::Truncated { .. })));
    let o = bbsea(tmp.path(), &["inspect", out.to_str().unwrap()]);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && stderr.contains("cut.mcap") && stderr.contains("truncated"), "{stderr}");
    std::fs::write(&cut, b"not an mcap file at all").unwrap();
    assert!(read_episode(&cut).is_err());
}

#[test]
fn a_run_that_cannot_reach_its_brain_prints_the_whole_chain_of_causes() {
    let tmp = tempfile::tempdir().unwrap();
    let suite = table3_subset(tmp.path(), &[1]);
    // A port nobody listens on: bound, then released.
    let port = std::net::TcpListener::bind("127.0.0.1:0").unwrap().local_addr().unwrap().port();
    let out = tmp.path().join("demos");
    let url = format!("http://127.0.0.1:{port}");
    let o = bbsea(
        tmp.path(),
        &[
            "collect",
            "--tasks",
            suite.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--jobs",
            "1",
            "--llm",
            "openai",
            "--llm-url",
            &url,
            "--llm-retries",
            "0",
        ],
    );
    let e = String::from_utf8_lossy(&o.stderr);
    let line = e.lines().last().unwrap_or_default();
    assert_eq!(o.status.code(), Some(1), "{e}");
    let chain = format!(
        "bbsea: collect into {}: attempt 0 of 'close the drawer': brain: decompose: {url}/v1/chat/completions failed 1 times; last: could not connect",
        out.display()
    );
    assert_eq!(line, chain, "the chain, outermost first");
}

/// The collection array of `deploy/` (Slurm, Kubernetes): `deploy/collect-shard.sh` run once per
/// index as separate processes at once, each into its own folder, gives together the same
/// episodes, byte for byte, as one machine collecting the whole suite; training reads the
/// folders as one collection.
#[test]
fn the_deploy_array_run_as_separate_processes_merges_to_one_machines_run() {
    let tmp = tempfile::tempdir().unwrap();
    let suite = table3_subset(tmp.path(), &[0, 5, 7]);
    let suite = suite.to_str().unwrap();
    let small = ["--demos-per-task", "2", "--max-attempts", "3"];
    let one = bbsea(
        tmp.path(),
        &[&["collect", "--recipe", "table3", "--tasks", suite, "--out", "one"][..], &small[..]].concat(),
    );
    assert!(one.status.success(), "{}", String::from_utf8_lossy(&one.stderr));
    let script = repo().join("deploy/collect-shard.sh");
    let shards: Vec<std::process::Child> = (0..3)
        .map(|i| {
            std::process::Command::new("bash")
                .arg(&script)
                .args([&i.to_string(), "3", "array", suite])
                .args(small)
                .env("BBSEA", crate::util::bbsea_bin())
                .current_dir(tmp.path())
                .stdout(std::process::Stdio::null())
                .spawn()
                .unwrap()
        })
        .collect();
    for mut s in shards {
        assert!(s.wait().unwrap().success());
    }
    let mut merged: Vec<(PathBuf, Vec<u8>)> =
        (0..3).flat_map(|i| episodes(&tmp.path().join(format!("array/shard-{i}")))).collect();
    merged.sort();
    let reference = episodes(&tmp.path().join("one"));
    assert!(reference.len() >= 5, "{} episodes", reference.len());
    assert!(merged == reference, "the array's shards together differ from one machine's run");
    let cfg = bbsea::policy::PolicyConfig::default();
    let dirs: Vec<PathBuf> = (0..3).map(|i| tmp.path().join(format!("array/shard-{i}"))).collect();
    let dirs: Vec<&Path> = dirs.iter().map(PathBuf::as_path).collect();
    let sel = bbsea::policy::DataSelection::default();
    let data = bbsea::policy::Dataset::load_all(&dirs, &cfg, &sel, 0.0).unwrap();
    let whole = bbsea::policy::Dataset::load(&tmp.path().join("one"), &cfg, &sel, 0.0).unwrap();
    assert_eq!((data.demos.len(), data.train_samples()), (whole.demos.len(), whole.train_samples()));
}
