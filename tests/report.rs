//! The analyses and the run report: feasibility by graph view (paper Table 1), task diversity
//! (appendix B), and `bbsea report` opened in headless Chromium.

use std::path::Path;

use bbsea::eval::{diversity, hull_area, kmeans, load_tasks, mds2, tfidf};

use crate::util::{bbsea, repo};

fn ok(out: &std::process::Output) -> String {
    assert!(out.status.success(), "{}\n{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    String::from_utf8_lossy(&out.stdout).to_string()
}

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display())))
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

#[test]
fn feasibility_proposes_plans_and_checks_each_task_by_ground_truth_per_view() {
    let dir = tempfile::tempdir().unwrap();
    let scene = repo().join("scenes/drawer.json");
    let out = bbsea(
        dir.path(),
        &[
            "analyze",
            "feasibility",
            "--scenes",
            scene.to_str().unwrap(),
            "--views",
            "full,no-bbox-position",
            "--attempts",
            "2",
            "--max-tasks",
            "3",
            "--out",
            "a",
        ],
    );
    let text = ok(&out);
    assert!(text.contains("| full |") && text.contains("| no-bbox-position |"), "{text}");
    assert!(text.contains("Paper Table 1"), "{text}");
    let f = json(&dir.path().join("a/feasibility.json"));
    let cells = f["cells"].as_array().unwrap();
    assert_eq!(cells.len(), 2, "a row per view");
    for row in cells {
        let c = &row[0];
        let (p, v, fe, u) = (
            c["proposed"].as_u64().unwrap(),
            c["valid_plans"].as_u64().unwrap(),
            c["feasible"].as_u64().unwrap(),
            c["unjudged"].as_u64().unwrap(),
        );
        assert_eq!(p, 3, "three tasks checked");
        assert!(fe <= v && v <= p && fe + u <= p, "{c}");
    }
    assert!(cells[0][0]["feasible"].as_u64().unwrap() >= 1, "the full graph's tasks are achieved: {}", cells[0][0]);
    for c in f["checks"].as_array().unwrap() {
        if c["feasible"] == true {
            assert!(c["truth"].get("Ok").is_some(), "feasible only by a predicate: {c}");
            assert!(c["valid_plan"] == true, "{c}");
        }
        if c["truth"].get("Err").is_some() {
            assert!(c["feasible"].is_null(), "a task without a predicate is unjudged, never feasible: {c}");
        }
    }
    let bad = bbsea(dir.path(), &["analyze", "feasibility", "--scenes", "nope.json"]);
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("nope.json"), "{}", String::from_utf8_lossy(&bad.stderr));
    let zero = bbsea(dir.path(), &["analyze", "feasibility", "--scenes", scene.to_str().unwrap(), "--attempts", "0"]);
    assert!(!zero.status.success());
    assert!(String::from_utf8_lossy(&zero.stderr).contains("--attempts"), "{}", String::from_utf8_lossy(&zero.stderr));
}

#[test]
fn diversity_distances_clusters_and_mds_are_what_they_claim() {
    let v = tfidf(&["push the red block".into(), "push the red block".into(), "open drawer".into()]);
    let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
    assert!((dot(&v[0], &v[1]) - 1.0).abs() < 1e-9, "the same words: distance 0");
    assert!(dot(&v[0], &v[2]).abs() < 1e-9, "no shared word: distance 1");
    let pts = vec![vec![1.0, 0.0], vec![0.98, 0.02], vec![0.0, 1.0], vec![0.03, 0.97]];
    let c = kmeans(&pts, 2, 0);
    assert_eq!(c[0], c[1]);
    assert_eq!(c[2], c[3]);
    assert_ne!(c[0], c[2]);
    // A 3-4-5 triangle comes back with its distances.
    let d = vec![vec![0.0, 3.0, 4.0], vec![3.0, 0.0, 5.0], vec![4.0, 5.0, 0.0]];
    let (m, kept) = mds2(&d);
    for i in 0..3 {
        for j in 0..3 {
            let e = ((m[i][0] - m[j][0]).powi(2) + (m[i][1] - m[j][1]).powi(2)).sqrt();
            assert!((e - d[i][j]).abs() < 1e-6, "{i}-{j}: {e} vs {}", d[i][j]);
        }
    }
    assert!((kept - 1.0).abs() < 1e-9);
    assert!((hull_area(&[[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0], [0.5, 0.5]]) - 1.0).abs() < 1e-12);
    assert_eq!(hull_area(&[[0.0, 0.0], [1.0, 1.0]]), 0.0);

    let files = [repo().join("suites/train10.json"), repo().join("suites/train60.json")];
    let tasks = load_tasks(&files).expect("suites read");
    assert!(tasks.len() >= 60, "{} tasks", tasks.len());
    let d = diversity(tasks, 5, 0).expect("measured");
    let again = diversity(load_tasks(&files).unwrap(), 5, 0).unwrap();
    assert_eq!(d.clusters, again.clusters, "deterministic");
    assert_eq!(d.cluster_names.len(), 5);
    let area = |name: &str| d.per_source.iter().find(|s| s.0 == name).map(|s| s.3).unwrap();
    assert!(area("train60") > area("train10"), "60 tasks span more of the plane than 10 of them");

    let dir = tempfile::tempdir().unwrap();
    let args: Vec<&str> =
        ["analyze", "diversity"].into_iter().chain(files.iter().map(|f| f.to_str().unwrap())).collect();
    let text = ok(&bbsea(dir.path(), &[args.as_slice(), &["--out", "d"]].concat()));
    assert!(text.contains("TF-IDF") && text.contains("train60"), "{text}");
    let svg = std::fs::read_to_string(dir.path().join("d/diversity.svg")).unwrap();
    assert!(svg.starts_with("<svg") && svg.matches("<circle").count() >= 60, "a point per task");
    std::fs::write(dir.path().join("bad.json"), r#"{"name": "x"}"#).unwrap();
    let bad = bbsea(dir.path(), &["analyze", "diversity", "bad.json"]);
    assert!(!bad.status.success());
    let err = String::from_utf8_lossy(&bad.stderr);
    assert!(err.contains("bad.json") && err.contains("tasks"), "{err}");
}

/// Headless Chromium's flags on a closed network, as root.
const CHROMIUM_FLAGS: &[&str] = &[
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
];

fn chromium(profile: &Path, args: &[&str]) -> std::process::Output {
    let bin = Path::new("/usr/bin/chromium");
    assert!(bin.exists(), "/usr/bin/chromium is missing: scripts/test.sh installs Debian's chromium package");
    let profile = format!("--user-data-dir={}", profile.display());
    std::process::Command::new(bin).args(CHROMIUM_FLAGS).arg(profile).args(args).output().expect("chromium runs")
}

#[test]
fn the_run_report_opens_in_headless_chromium_with_every_image_loaded() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    // The main job, small: every proposed task once, a few gradient steps, one episode a task.
    let args = ["run", "--out", "run", "--demos-per-task", "1", "--max-attempts", "2", "--epochs", "2"];
    let text = ok(&bbsea(dir.path(), &[args.as_slice(), &["--steps-per-epoch", "2", "--episodes", "1"]].concat()));
    assert!(text.contains("the run report"), "the main job writes its report:\n{text}");
    let written = std::fs::read_to_string(run.join("report.html")).unwrap();
    let text = ok(&bbsea(dir.path(), &["report", "run"]));
    assert!(text.contains("report.html"), "{text}");
    assert_eq!(std::fs::read_to_string(run.join("report.html")).unwrap(), written, "the same page from the same files");
    let page = run.join("report.html");
    let html = std::fs::read_to_string(&page).unwrap();
    assert!(!html.contains("http://") && !html.contains("https://"), "self-contained: no network address");
    let md = std::fs::read_to_string(run.join("report.md")).unwrap();
    for section in
        ["## Scenes", "## Proposed tasks", "## Collection", "## Training", "## Evaluation", "## Task diversity"]
    {
        assert!(md.contains(section), "{section} missing:\n{md}");
    }
    for img in ["scene-default-front.png", "scene-default-top.png", "collection.svg", "training.svg", "evaluation.svg"]
    {
        assert!(md.contains(img) && run.join("report").join(img).is_file(), "{img}");
    }
    let url = format!("file://{}", page.display());
    let dom = chromium(&dir.path().join("profile1"), &["--virtual-time-budget=5000", "--dump-dom", &url]);
    let dom = String::from_utf8_lossy(&dom.stdout);
    let loaded = dom.split("data-images=\"").nth(1).and_then(|s| s.split('"').next()).unwrap_or("");
    let (n, total) = loaded.split_once('/').unwrap_or(("", ""));
    assert!(!total.is_empty() && n == total && total.parse::<usize>().unwrap_or(0) >= 7, "images loaded: '{loaded}'");
    let shot = dir.path().join("shot.png");
    // Headless chromium now and then exits without a screenshot when both cores are loaded by
    // the other tests: up to three tries, each with a fresh profile.
    let mut errors = Vec::new();
    for attempt in 0..3 {
        let o = chromium(
            &dir.path().join(format!("profile-shot-{attempt}")),
            &["--window-size=1200,2400", &format!("--screenshot={}", shot.display()), &url],
        );
        if shot.is_file() {
            break;
        }
        errors.push(String::from_utf8_lossy(&o.stderr).into_owned());
    }
    assert!(shot.is_file(), "no screenshot in three tries: {}", errors.join("\n---\n"));
    let img = image::open(&shot).expect("a PNG").to_rgb8();
    let ink = img.pixels().filter(|p| p.0.iter().any(|c| *c < 200)).count();
    let share = ink as f64 / (img.width() * img.height()) as f64;
    assert!(share > 0.03, "the page is blank: {:.1} % of its pixels are not white", 100.0 * share);
    let colours: std::collections::BTreeSet<[u8; 3]> = img.pixels().map(|p| p.0).collect();
    assert!(colours.len() > 200, "renders and charts in colour: {} colours", colours.len());
}

/// Every topic the shipped Foxglove layout shows is a topic of a recorded episode.
#[test]
fn the_foxglove_layout_names_only_topics_an_episode_has() {
    let layout = json(&repo().join("assets/foxglove-layout.json"));
    let mut wanted = std::collections::BTreeSet::new();
    for (id, panel) in layout["configById"].as_object().expect("configById") {
        let mut found = Vec::new();
        if let Some(t) = panel["imageMode"]["imageTopic"].as_str() {
            found.push(t.to_string());
        }
        if let Some(t) = panel["topicPath"].as_str() {
            found.push(t.to_string());
        }
        for p in panel["paths"].as_array().into_iter().flatten() {
            let v = p["value"].as_str().unwrap_or_default();
            found.push(v.split('.').next().unwrap_or_default().to_string());
        }
        assert!(found.len() <= 6, "{id}");
        wanted.extend(found);
        let text = serde_json::to_string(&layout["layout"]).unwrap();
        assert!(text.contains(&format!("\"{id}\"")), "panel {id} is not placed in the layout");
    }
    let dir = tempfile::tempdir().unwrap();
    let scene = repo().join("scenes/default.json");
    let suite = format!(
        r#"{{ "name": "one", "tasks": [ {{ "task": "move the red block onto the plate", "scene": "{}" }} ] }}"#,
        scene.display()
    );
    std::fs::write(dir.path().join("one.json"), suite).unwrap();
    ok(&bbsea(dir.path(), &["collect", "--tasks", "one.json", "--demos-per-task", "1", "--wrist", "--out", "d"]));
    let file = std::fs::read_dir(dir.path().join("d/episodes/000-move-the-red-block-onto-the-plate"))
        .unwrap()
        .filter_map(Result::ok)
        .map(|e| e.path())
        .find(|p| p.extension().is_some_and(|x| x == "mcap"))
        .expect("an episode");
    let bytes = std::fs::read(&file).unwrap();
    let summary = mcap::Summary::read(&bytes).expect("reads").expect("a summary");
    let topics: std::collections::BTreeSet<String> = summary.channels.values().map(|c| c.topic.clone()).collect();
    for t in &wanted {
        assert!(topics.contains(t), "the layout shows {t}, the episode has {topics:?}");
    }
    let episode = mcap::MessageStream::new(&bytes)
        .unwrap()
        .filter_map(Result::ok)
        .find(|m| m.channel.topic == "/bbsea/episode")
        .expect("the plan and verdict as a message");
    let v: serde_json::Value = serde_json::from_slice(&episode.data).unwrap();
    assert_eq!(v["task"], "move the red block onto the plate");
    assert_eq!(v["verdict"], "yes");
    assert!(!v["plan"].as_array().unwrap().is_empty());
}

#[test]
fn the_local_model_feasibility_replays_offline_to_the_recorded_table() {
    let dir = tempfile::tempdir().unwrap();
    let cassette = repo().join("tests/fixtures/cassettes/qwen-feasibility");
    let scenes: Vec<String> = ["default", "drawer", "catapult_loaded"]
        .iter()
        .map(|s| repo().join(format!("scenes/{s}.json")).to_str().unwrap().to_string())
        .collect();
    let mut args = vec!["analyze", "feasibility", "--scenes"];
    args.extend(scenes.iter().map(String::as_str));
    args.extend([
        "--attempts",
        "3",
        "--max-tasks",
        "2",
        "--llm",
        "replay",
        "--cassette",
        cassette.to_str().unwrap(),
        "--model",
        "qwen2.5-coder-1.5b-instruct",
        "--out",
        "f",
    ]);
    ok(&bbsea(dir.path(), &args));
    let got = std::fs::read_to_string(dir.path().join("f/feasibility.md")).unwrap();
    let want = std::fs::read_to_string(repo().join("tests/fixtures/cassettes/qwen-feasibility.expected.md")).unwrap();
    assert_eq!(got.split_once('\n').map(|(_, rest)| rest), Some(want.as_str()), "the recorded table, offline");
}
