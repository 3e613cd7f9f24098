//! The brain: the OpenAI-compatible client against a real local server, record/replay, and the
//! scripted baseline on every shipped scene.

use std::time::{Duration, Instant};

use bbsea::brain::{
    Answer, ApiKey, Backend, Brain, BrainConfig, Cassette, LlmError, LlmFormat, OpenAiClient, OpenAiConfig, PlanError,
    PrimitiveCall, SchemaShape, Stage,
};
use bbsea::graph::{SceneGraph, build_graph};
use bbsea::sense::{Camera, observe};
use bbsea::sim::{SceneSpec, World};

use crate::fake_llm::{FakeLlm, Reply, completion};
use crate::util::repo;

fn graph_of_spec(spec: &SceneSpec, seed: u64) -> SceneGraph {
    let mut w = World::load(spec, seed).expect("loads");
    w.run_for(0.5);
    build_graph(&observe(&w.snapshot(), &Camera::pair(160, 120), w.segments()).1)
}

fn graph_of(json: &str) -> SceneGraph {
    graph_of_spec(&crate::util::scene(json), 0)
}

fn default_graph() -> SceneGraph {
    graph_of_spec(&SceneSpec::from_file(&repo().join("scenes/default.json")).unwrap(), 0)
}

fn client(url: &str, retries: u32, timeout_s: f64, key: Option<&str>) -> OpenAiClient {
    OpenAiClient::new(OpenAiConfig {
        base_url: url.to_string(),
        api_key: key.and_then(|k| ApiKey::new(k.to_string())),
        timeout_s,
        max_retries: retries,
        backoff_s: 0.01,
        max_wait_s: 5.0,
        max_concurrent: 2,
        schema_shape: SchemaShape::JsonSchema,
    })
    .expect("client")
}

fn json_brain(url: &str, shape: SchemaShape) -> Brain {
    let client = OpenAiClient::new(OpenAiConfig {
        base_url: url.to_string(),
        timeout_s: 5.0,
        max_retries: 3,
        backoff_s: 0.01,
        schema_shape: shape,
        ..Default::default()
    })
    .expect("client");
    Brain::new(
        Backend::OpenAi(client),
        BrainConfig { model: "test-model".into(), format: LlmFormat::Json, ..Default::default() },
    )
}

fn sent_body(server: &FakeLlm, i: usize) -> serde_json::Value {
    serde_json::from_str(&server.bodies.lock().unwrap()[i]).expect("the request is JSON")
}

#[tokio::test]
async fn json_format_sends_each_stages_schema_in_the_shape_asked_for() {
    let plan = r#"{"reasoning": "pick then place", "subtasks": [{"description": "move it", "calls": [{"primitive": "Pick", "args": ["red block"]}, {"primitive": "PlaceOn", "args": ["bowl"]}]}]}"#;
    let server = FakeLlm::start(vec![Reply::Answer(plan.into())]).await;
    let g = default_graph();
    let d = json_brain(&server.url, SchemaShape::JsonSchema).decompose("move the red block into the bowl", &g).await;
    let steps = d.expect("an answer").plan.expect("a valid plan").steps;
    assert_eq!(steps[0].calls, [PrimitiveCall::Pick("red block".into()), PrimitiveCall::PlaceOn("bowl".into())]);
    let sent = sent_body(&server, 0);
    assert!(sent["messages"][0]["content"].as_str().unwrap().ends_with("answer:"), "the JSON construction");
    let rf = &sent["response_format"];
    assert_eq!(rf["type"], "json_schema");
    assert_eq!(rf["json_schema"]["name"], "decomposition");
    let calls =
        &rf["json_schema"]["schema"]["properties"]["subtasks"]["items"]["properties"]["calls"]["items"]["anyOf"];
    let shapes = calls.as_array().expect("one shape per primitive");
    let pick = shapes.iter().find(|c| c["properties"]["primitive"]["enum"][0] == "Pick").expect("Pick");
    let names = pick["properties"]["args"]["prefixItems"][0]["enum"].as_array().expect("an enum of names");
    let names: Vec<&str> = names.iter().filter_map(|v| v.as_str()).collect();
    let pickable: Vec<&str> =
        g.nodes.iter().filter(|n| !n.is_part && n.kind.pickable()).map(|n| n.name.as_str()).collect();
    assert!(!names.is_empty());
    assert_eq!(names, pickable, "Pick's argument is one of the graph's pickable objects");
    assert!(shapes.iter().all(|c| c["properties"]["primitive"]["enum"][0] != "RevoluteJointOpen"), "no cupboard here");

    let verdict = r#"{"success_metric": "in the bowl", "reasoning": "it is", "answer": "yes"}"#;
    let server = FakeLlm::start(vec![Reply::Answer(verdict.into())]).await;
    let v = json_brain(&server.url, SchemaShape::JsonObject).judge("move it", &[g.clone(), g.clone()]).await;
    assert_eq!(v.expect("an answer").answer, Answer::Yes);
    let rf = &sent_body(&server, 0)["response_format"];
    assert_eq!(rf["type"], "json_object");
    let raw = &server.bodies.lock().unwrap()[0];
    let (m, r, a) = (raw.find("\"success_metric\":{"), raw.find("\"reasoning\":{"), raw.find("\"answer\":{"));
    assert!(m.is_some() && m < r && r < a, "the schema's properties go out in writing order: {raw}");
}

#[tokio::test]
async fn a_server_that_refuses_the_schema_shape_says_which_flag_to_change_without_retrying() {
    let refusal = r#"{"error": {"message": "Unrecognized request argument: response_format.json_schema"}}"#;
    let server = FakeLlm::start(vec![Reply::Status(400, vec![], refusal.into())]).await;
    let err = json_brain(&server.url, SchemaShape::JsonSchema).propose(&default_graph()).await.expect_err("refused");
    let msg = err.to_string();
    assert!(msg.contains("refused response_format") && msg.contains("json_schema"), "{msg}");
    assert!(msg.contains("--llm-schema-shape json-object") && msg.contains("--llm-format text"), "{msg}");
    assert_eq!(server.hits(), 1, "a refusal is not retried");
    // llama-cpp-python answers the json_schema type with a 500 naming what it takes.
    let llama = r#"{"error":{"message":"1 validation error: ('body', 'response_format', 'type'), 'msg': \"Input should be 'text' or 'json_object'\"","type":"internal_server_error"}}"#;
    let server = FakeLlm::start(vec![Reply::Status(500, vec![], llama.into())]).await;
    let err = json_brain(&server.url, SchemaShape::JsonSchema).propose(&default_graph()).await.expect_err("refused");
    assert!(matches!(err, bbsea::brain::BrainError::Llm(LlmError::FormatRefused { status: 500, .. })), "{err}");
    assert_eq!(server.hits(), 1);
}

#[tokio::test]
async fn a_schema_valid_answer_naming_an_object_not_in_the_graph_is_no_plan() {
    let plan = r#"{"reasoning": "r", "subtasks": [{"description": "d", "calls": [{"primitive": "Pick", "args": ["purple teapot"]}]}]}"#;
    let server = FakeLlm::start(vec![Reply::Answer(plan.into())]).await;
    let d = json_brain(&server.url, SchemaShape::JsonObject).decompose("pick the teapot", &default_graph()).await;
    match d.expect("an answer").plan {
        Err(PlanError::Invalid(why)) => assert!(why.contains("no object named 'purple teapot'"), "{why}"),
        other => panic!("expected an invalid plan, got {other:?}"),
    }
    let tasks = r#"{"tasks": ["move the red block into the bowl", "Pick(green bin)"]}"#;
    let server = FakeLlm::start(vec![Reply::Answer(tasks.into())]).await;
    let p = json_brain(&server.url, SchemaShape::JsonObject).propose(&default_graph()).await.expect("an answer");
    assert_eq!(p.tasks.tasks, ["move the red block into the bowl"]);
    assert_eq!(p.tasks.rejected.len(), 1, "a primitive call is not a task");
}

fn brain(backend: Backend) -> Brain {
    Brain::new(backend, BrainConfig { model: "test-model".into(), ..Default::default() })
}

const TASKS_ANSWER: &str = "\n - move the red block into the bowl\n - push the plate towards the left\n";

#[tokio::test]
async fn a_normal_answer_is_parsed() {
    let server = FakeLlm::start(vec![Reply::Answer(TASKS_ANSWER.into())]).await;
    let b = brain(Backend::OpenAi(client(&server.url, 0, 5.0, None)));
    let p = b.propose(&default_graph()).await.expect("an answer");
    assert_eq!(p.tasks.tasks, vec!["move the red block into the bowl", "push the plate towards the left"]);
    let body = server.bodies.lock().unwrap()[0].clone();
    let sent: serde_json::Value = serde_json::from_str(&body).expect("the request is JSON");
    assert_eq!(sent["model"], "test-model");
    assert_eq!(sent["temperature"], 0.2);
    let prompt = sent["messages"][0]["content"].as_str().unwrap();
    assert!(prompt.ends_with("  [Edges]:\ntasks:"), "the paper's prompt construction");
}

#[tokio::test]
async fn too_many_requests_with_retry_after_is_retried() {
    let server = FakeLlm::start(vec![
        Reply::Status(429, vec![("retry-after", "1".into())], "{\"error\":\"slow down\"}".into()),
        Reply::Answer(TASKS_ANSWER.into()),
    ])
    .await;
    let b = brain(Backend::OpenAi(client(&server.url, 3, 5.0, None)));
    let t = Instant::now();
    let p = b.propose(&default_graph()).await.expect("retried to success");
    assert_eq!(p.tasks.tasks.len(), 2);
    assert_eq!(server.hits(), 2);
    assert!(t.elapsed() >= Duration::from_millis(950), "Retry-After: 1 was honoured ({:?})", t.elapsed());
}

#[tokio::test]
async fn server_error_every_time_gives_up_after_the_bounded_retries() {
    let server = FakeLlm::start(vec![Reply::Status(500, vec![], "internal".into())]).await;
    let b = brain(Backend::OpenAi(client(&server.url, 2, 5.0, None)));
    let err = b.propose(&default_graph()).await.expect_err("gives up");
    let msg = err.to_string();
    assert_eq!(server.hits(), 3, "one attempt and two retries");
    assert!(msg.contains("propose") && msg.contains("failed 3 times") && msg.contains("HTTP 500"), "{msg}");
}

#[tokio::test]
async fn an_answer_that_never_comes_times_out() {
    let server = FakeLlm::start(vec![Reply::Hang]).await;
    let b = brain(Backend::OpenAi(client(&server.url, 1, 0.5, None)));
    let t = Instant::now();
    let err = b.propose(&default_graph()).await.expect_err("times out");
    assert!(err.to_string().contains("timed out after 0.5 s"), "{err}");
    assert!(t.elapsed() < Duration::from_secs(5), "bounded: {:?}", t.elapsed());
}

#[tokio::test]
async fn a_body_that_is_not_json_is_a_clear_error() {
    let server = FakeLlm::start(vec![Reply::Status(200, vec![], "<html>gateway says hi</html>".into())]).await;
    let b = brain(Backend::OpenAi(client(&server.url, 2, 5.0, None)));
    let err = b.propose(&default_graph()).await.expect_err("not JSON");
    let msg = err.to_string();
    assert!(msg.contains("not a chat completion") && msg.contains("gateway says hi"), "{msg}");
    assert_eq!(server.hits(), 1, "a malformed body is not retried");
}

#[tokio::test]
async fn a_refused_key_says_so_without_the_key() {
    let secret = "sk-test-SECRET-0123456789";
    let server = FakeLlm::start(vec![Reply::Status(401, vec![], "{\"error\":\"bad key\"}".to_string())]).await;
    let b = brain(Backend::OpenAi(client(&server.url, 3, 5.0, Some(secret))));
    let err = b.propose(&default_graph()).await.expect_err("refused");
    let shown = format!("{err} {err:?} {b:?}");
    assert!(matches!(err, bbsea::brain::BrainError::Llm(LlmError::Unauthorized { status: 401, .. })), "{err}");
    assert!(err.to_string().contains("refused the API key"), "{err}");
    assert!(!shown.contains(secret) && !shown.contains("SECRET"), "the key never shows: {shown}");
    assert_eq!(server.auth.lock().unwrap()[0], format!("Bearer {secret}"), "but it was sent");
    assert_eq!(server.hits(), 1, "401 is not retried");
}

#[test]
fn the_cli_never_prints_the_key() {
    let rt = tokio::runtime::Runtime::new().unwrap();
    let server = rt.block_on(FakeLlm::start(vec![Reply::Status(401, vec![], "no".into())]));
    let dir = tempfile::tempdir().unwrap();
    let out = std::process::Command::new(crate::util::bbsea_bin())
        .args(["propose", "--llm", "openai", "--llm-url", &server.url, "--out", "t.json", "-vv"])
        .env("BBSEA_LLM_API_KEY", "sk-cli-SECRET-42")
        .current_dir(dir.path())
        .output()
        .unwrap();
    let all = format!("{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    assert!(!out.status.success());
    assert!(all.contains("refused the API key") && !all.contains("sk-cli-SECRET-42"), "{all}");
}

#[tokio::test]
async fn record_then_replay_without_the_server_gives_the_same_answers() {
    let plan = "reasoning: pick it, then place it.\nanswer:\n - 1. move the red block into the bowl | [Pick('red block'); PlaceOn('bowl')]\n";
    let verdict = "The red block is inside the bowl.\nreasoning: the edge is there.\nanswer:\n  yes\n";
    let server = FakeLlm::start(vec![
        Reply::Answer(TASKS_ANSWER.into()),
        Reply::Answer(plan.into()),
        Reply::Answer(verdict.into()),
    ])
    .await;
    let dir = tempfile::tempdir().unwrap();
    let g = default_graph();
    let task = "move the red block into the bowl";
    let rec = brain(Backend::Record(client(&server.url, 0, 5.0, None), Cassette::open(dir.path(), true).unwrap()));
    let (p1, d1, v1) = (
        rec.propose(&g).await.unwrap(),
        rec.decompose(task, &g).await.unwrap(),
        rec.judge(task, &[g.clone(), g.clone()]).await.unwrap(),
    );
    drop(server);
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 3, "one file per exchange");
    let rep = brain(Backend::Replay(Cassette::open(dir.path(), false).unwrap()));
    let (p2, d2, v2) = (
        rep.propose(&g).await.unwrap(),
        rep.decompose(task, &g).await.unwrap(),
        rep.judge(task, &[g.clone(), g.clone()]).await.unwrap(),
    );
    assert_eq!(p1.tasks, p2.tasks);
    assert_eq!(d1.plan, d2.plan);
    assert_eq!(
        d2.plan.as_ref().unwrap().calls().cloned().collect::<Vec<_>>(),
        vec![PrimitiveCall::Pick("red block".into()), PrimitiveCall::PlaceOn("bowl".into())]
    );
    assert_eq!(v1, v2);
    assert_eq!(v2.answer, Answer::Yes);
    let miss = rep.decompose("push the bowl towards the rear", &g).await.expect_err("not recorded");
    let msg = miss.to_string();
    assert!(msg.starts_with("decompose:") && msg.contains("misses"), "names the stage and the file: {msg}");
    let LlmError::CassetteMiss { prompt, .. } = (match miss {
        bbsea::brain::BrainError::Llm(e) => e,
        e => panic!("{e}"),
    }) else {
        panic!("a miss")
    };
    let text = std::fs::read_to_string(&prompt).expect("the unanswered prompt was written");
    assert!(text.contains("task description: push the bowl towards the rear"));
}

#[tokio::test]
async fn identical_requests_are_answered_once() {
    let server = FakeLlm::start(vec![Reply::Answer(TASKS_ANSWER.into())]).await;
    let b = brain(Backend::OpenAi(client(&server.url, 0, 5.0, None)));
    let g = default_graph();
    for _ in 0..3 {
        b.propose(&g).await.unwrap();
    }
    assert_eq!(server.hits(), 1);
    let _ = completion("unused");
}

/// The primitives the scene's objects allow, by what is in the graph.
fn allowed(g: &SceneGraph) -> Vec<&'static str> {
    use bbsea::sim::ObjectKind as K;
    let has = |f: &dyn Fn(K, bool) -> bool| g.nodes.iter().any(|n| f(n.kind, n.is_part));
    let mut v = vec![];
    if has(&|k, p| !p && k.pickable()) {
        v.extend(["Pick", "PlaceOn", "PlaceAt"]);
    }
    if has(&|k, p| !p && k.pushable()) {
        v.push("Push");
    }
    if has(&|k, _| k == K::Drawer) {
        v.extend(["PrismaticJointOpen", "PrismaticJointClose"]);
    }
    if has(&|k, p| k == K::Cupboard && !p) {
        v.push("RevoluteJointOpen");
    }
    if has(&|k, p| k == K::Catapult && p) {
        v.push("Press");
    }
    v
}

#[tokio::test]
async fn scripted_brain_proposes_diverse_tasks_that_all_decompose_on_every_scene() {
    let b = brain(Backend::Scripted);
    for entry in std::fs::read_dir(repo().join("scenes")).unwrap() {
        let path = entry.unwrap().path();
        let g = graph_of_spec(&SceneSpec::from_file(&path).unwrap(), 0);
        let p = b.propose(&g).await.unwrap();
        assert!(p.tasks.tasks.len() >= 10, "{}: {} tasks", path.display(), p.tasks.tasks.len());
        assert!(p.tasks.rejected.is_empty(), "{}: rejected {:?}", path.display(), p.tasks.rejected);
        let mut used = std::collections::BTreeSet::new();
        for t in &p.tasks.tasks {
            assert!(bbsea::brain::parse::task_rejection(t).is_none(), "{t}");
            let d = b.decompose(t, &g).await.unwrap();
            let plan =
                d.plan.unwrap_or_else(|e| panic!("{}: `{t}` does not decompose: {e}\n{}", path.display(), d.raw));
            used.extend(plan.calls().map(|c| c.name()));
        }
        for prim in allowed(&g) {
            assert!(used.contains(prim), "{}: no proposed task uses {prim} (used {used:?})", path.display());
        }
    }
}

async fn judged(task: &str, before: &SceneGraph, after: &SceneGraph) -> Answer {
    brain(Backend::Scripted).judge(task, &[before.clone(), after.clone()]).await.unwrap().answer
}

#[tokio::test]
async fn scripted_judge_is_right_on_constructed_before_and_after_graphs() {
    let apart = graph_of(
        r#"{ "name": "b", "objects": [ { "kind": "bowl", "color": "white", "position": [0.5, -0.2] }, { "kind": "block", "color": "red", "position": [0.5, 0.05] } ] }"#,
    );
    let inside = graph_of(
        r#"{ "name": "b", "objects": [ { "kind": "bowl", "color": "white", "position": [0.5, -0.2] }, { "kind": "block", "color": "red", "position": [0.5, -0.2], "on": "bowl" } ] }"#,
    );
    assert_eq!(judged("move the red block into the bowl", &apart, &inside).await, Answer::Yes);
    assert_eq!(judged("move the red block into the bowl", &apart, &apart).await, Answer::No);

    let closed =
        graph_of(r#"{ "name": "d", "objects": [ { "kind": "drawer", "color": "brown", "position": [0.65, 0.1] } ] }"#);
    let open = graph_of(
        r#"{ "name": "d", "objects": [ { "kind": "drawer", "color": "brown", "position": [0.65, 0.1], "state": { "opening": 0.8 } } ] }"#,
    );
    assert_eq!(judged("open the drawer", &closed, &open).await, Answer::Yes);
    assert_eq!(judged("open the drawer", &closed, &closed).await, Answer::No);
    assert_eq!(judged("close the drawer", &open, &closed).await, Answer::Yes);

    let at = |y: f64| {
        graph_of(&format!(
            r#"{{ "name": "p", "objects": [ {{ "kind": "block", "color": "red", "position": [0.5, {y}] }} ] }}"#
        ))
    };
    let (mid, left, right) = (at(0.0), at(-0.1), at(0.1));
    assert_eq!(judged("push the red block towards the left", &mid, &left).await, Answer::Yes);
    assert_eq!(judged("push the red block towards the right", &mid, &left).await, Answer::No);
    assert_eq!(judged("push the red block towards the right", &mid, &right).await, Answer::Yes);
    assert_eq!(judged("push the red block towards the right", &mid, &mid).await, Answer::No);
    assert_eq!(judged("do a little dance", &mid, &mid).await, Answer::NotSure, "the baseline says when it cannot tell");
}

#[tokio::test]
async fn scripted_brain_declines_tasks_it_does_not_understand() {
    let d = brain(Backend::Scripted).decompose("juggle the bowl", &default_graph()).await.unwrap();
    assert!(matches!(d.plan, Err(PlanError::Infeasible(_))), "{:?}", d.plan);
    let _ = Stage::Judge;
}

#[test]
fn propose_runs_offline_on_the_default_scene() {
    let dir = tempfile::tempdir().unwrap();
    let t = Instant::now();
    let out = crate::util::bbsea(dir.path(), &["propose"]);
    let elapsed = t.elapsed();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("move the red block into the bowl"), "{stdout}");
    assert!(elapsed < Duration::from_secs(2), "under 2 s: {elapsed:?}");
    let file: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("out/tasks.json")).unwrap()).unwrap();
    assert_eq!(file["backend"], "scripted");
    assert!(file["graph_text"].as_str().unwrap().contains("[Nodes]"));
    assert!(file["tasks"].as_array().unwrap().len() >= 10);
}

#[tokio::test]
async fn the_papers_table_3_and_4_tasks_decompose_with_the_scripted_brain() {
    let b = brain(Backend::Scripted);
    let table3 = graph_of_spec(&SceneSpec::from_file(&repo().join("scenes/table3.json")).unwrap(), 0);
    for t in [
        "push the bowl towards the rear",
        "close the drawer",
        "align the red block with the stick",
        "move the green block into the open drawer",
        "push the red block towards the drawer",
        "push the red block towards the right",
        "launch the green block using the catapult",
        "move the red block to the left of the stick",
    ] {
        let d = b.decompose(t, &table3).await.unwrap();
        assert!(d.plan.is_ok(), "table 3: `{t}`: {:?}\n{}", d.plan, d.raw);
    }
    let bus = graph_of_spec(&SceneSpec::from_file(&repo().join("scenes/bus.json")).unwrap(), 0);
    for t in [
        "move the green block into the green bin",
        "gather the red block and the green block into the green bin",
        "push the block towards rear",
    ] {
        let d = b.decompose(t, &bus).await.unwrap();
        assert!(d.plan.is_ok(), "table 4: `{t}`: {:?}", d.plan);
    }
    let lines = graph_of_spec(&SceneSpec::from_file(&repo().join("scenes/airplane.json")).unwrap(), 0);
    let d = b.decompose("move the turbo airplane toy towards the line", &lines).await.unwrap();
    let calls: Vec<PrimitiveCall> = d.plan.expect("the toy towards the line is planned").calls().cloned().collect();
    let Some(PrimitiveCall::PlaceAt(to)) = calls.last() else { panic!("a pick and place: {calls:?}") };
    let at = |name: &str| lines.nodes.iter().find(|n| n.name == name).map(|n| n.position).unwrap();
    let (toy, line) = (at("turbo airplane toy"), at("blue line"));
    let gap = |p: [f64; 3]| (p[0] - line[0]).hypot(p[1] - line[1]);
    assert!(gap(toy) - gap(*to) >= 0.06, "a flat line is no obstacle: the toy comes well closer ({toy:?} → {to:?})");
}

/// Real answers of Qwen2.5-Coder-1.5B-Instruct (recorded by scripts/record-real-answers.sh)
/// replay through the whole CLI path offline: same sensing, same graph text, same key.
#[test]
fn recorded_real_answers_replay_through_the_cli() {
    let dir = tempfile::tempdir().unwrap();
    let cassette = repo().join("tests/fixtures/cassettes/qwen2.5-coder-1.5b");
    let common = [
        "--llm",
        "replay",
        "--cassette",
        cassette.to_str().unwrap(),
        "--model",
        "qwen2.5-coder-1.5b-instruct-q4_k_m.gguf",
        "--width",
        "160",
        "--height",
        "120",
    ];
    let table3 = repo().join("scenes/table3.json");
    let mut args = vec!["decompose", "--scene", table3.to_str().unwrap(), "--task", "close the drawer"];
    args.extend(common);
    let out = crate::util::bbsea(dir.path(), &args);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert_eq!(
        String::from_utf8_lossy(&out.stdout),
        " - 1. open the drawer | [PrismaticJointOpen('drawer handle')]\n - 2. close the drawer | [PrismaticJointClose('drawer handle')]\n"
    );
    let mut args = vec!["propose", "--scene", table3.to_str().unwrap(), "--out", "t.json"];
    args.extend(common);
    let out = crate::util::bbsea(dir.path(), &args);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(!out.status.success(), "the model re-listed the scene instead of proposing: {stdout}");
    assert!(stdout.contains("rejected: Drawer: Open (state: open) (repeats the scene graph"), "{stdout}");
    assert!(String::from_utf8_lossy(&out.stderr).contains("proposed no usable task"));
}

/// The fields of a collect ledger line that a replay must reproduce.
fn ledger_outcomes(path: &std::path::Path) -> Vec<serde_json::Value> {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut rows: Vec<serde_json::Value> = text
        .lines()
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            let e: serde_json::Value = serde_json::from_str(l).expect("a ledger line");
            serde_json::json!({
                "task": e["task"], "seed": e["seed"], "kept": e["kept"], "failure": e["failure"],
                "verdict": e["verdict"], "truth_success": e["truth_success"],
            })
        })
        .collect();
    rows.sort_by_key(|r| (r["task"].to_string(), r["seed"].as_u64()));
    rows
}

#[test]
fn the_local_models_json_table_3_collection_replays_offline_with_its_verdicts() {
    let cassette = repo().join("tests/fixtures/cassettes/qwen-json-table3");
    let dir = tempfile::tempdir().unwrap();
    let suite = repo().join("suites/table3.json");
    let (suite, cassette) = (suite.to_str().unwrap(), cassette.to_str().unwrap());
    let out = crate::util::bbsea(
        dir.path(),
        &[
            "collect",
            "--tasks",
            suite,
            "--demos-per-task",
            "3",
            "--max-attempts",
            "3",
            "--jobs",
            "2",
            "--out",
            "run",
            "--llm",
            "replay",
            "--cassette",
            cassette,
            "--llm-format",
            "json",
            "--llm-schema-shape",
            "json-object",
            "--model",
            "qwen2.5-coder-1.5b-instruct",
        ],
    );
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let replayed = ledger_outcomes(&dir.path().join("run/attempts.jsonl"));
    let recorded: Vec<serde_json::Value> = serde_json::from_str(
        &std::fs::read_to_string(repo().join("tests/fixtures/cassettes/qwen-json-table3.expected.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(replayed.len(), 24, "3 attempts of each of the 8 tasks");
    assert_eq!(replayed, recorded, "the recorded plans, verdicts and outcomes, reproduced offline");
    assert!(replayed.iter().any(|r| r["verdict"] != ""), "the judge's recorded verdicts were used");
}

#[test]
fn the_brain_analysis_of_the_local_model_replays_offline_to_the_same_table() {
    let dir = tempfile::tempdir().unwrap();
    let suite = repo().join("suites/table3.json");
    let suite = suite.to_str().unwrap();
    // The episodes judged: the primitives' and the idle arm's, one per task (deterministic) ...
    let out = crate::util::bbsea(
        dir.path(),
        &[
            "eval",
            "--primitives",
            "--baseline",
            "idle",
            "--tasks",
            suite,
            "--episodes",
            "1",
            "--record",
            "--out",
            "eps",
        ],
    );
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    // ... eight of them: the idle arm on the first four tasks, the primitives on the last four.
    let mut episodes = Vec::new();
    for (who, range) in [("idle", 0..4), ("primitives", 4..8)] {
        let d = dir.path().join(format!("eps/rollouts/{who}/episodes"));
        let mut found: Vec<String> = std::fs::read_dir(&d)
            .unwrap()
            .filter_map(|e| e.ok().map(|e| e.path().to_string_lossy().into_owned()))
            .collect();
        found.sort();
        episodes.extend(found[range].iter().cloned());
    }
    let cassette = repo().join("tests/fixtures/cassettes/qwen-analysis");
    let scenes: Vec<String> = ["table3_suite", "default", "drawer"]
        .iter()
        .map(|s| repo().join(format!("scenes/{s}.json")).to_string_lossy().into_owned())
        .collect();
    let mut args = vec!["analyze", "brain", "--llm", "replay", "--cassette", cassette.to_str().unwrap()];
    args.extend(["--llm-format", "json", "--compare-formats", "--model", "qwen2.5-coder-1.5b-instruct"]);
    args.extend(["--tasks", suite, "--seeds", "1", "--out", "analysis", "--scenes"]);
    args.extend(scenes.iter().map(String::as_str));
    args.push("--episodes");
    args.extend(episodes.iter().map(String::as_str));
    let out = crate::util::bbsea(dir.path(), &args);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let table = std::fs::read_to_string(dir.path().join("analysis/brain_analysis.md")).unwrap();
    let recorded = std::fs::read_to_string(repo().join("tests/fixtures/cassettes/qwen-analysis.expected.md")).unwrap();
    assert_eq!(table, recorded, "the README's text-against-JSON table, reproduced offline");
}

/// The paraphrase stage over real HTTP in text: the construction, the list read back, the
/// meaning check; then record and replay give the same rewordings without the server.
#[tokio::test]
async fn the_paraphrase_stage_asks_reads_checks_records_and_replays() {
    let answer = "Here are some:\nrewordings:\n - put the red cube on the dish\n - 2. place the green block on the plate\n - set the red block down on top of the plate.\n";
    let server = FakeLlm::start(vec![Reply::Answer(answer.into())]).await;
    let dir = tempfile::tempdir().unwrap();
    let objects: Vec<String> = ["red block", "green block", "bowl", "plate"].map(String::from).to_vec();
    let task = "move the red block onto the plate";
    let rec = brain(Backend::Record(client(&server.url, 0, 5.0, None), Cassette::open(dir.path(), true).unwrap()));
    let r = rec.paraphrase(task, &objects, 3).await.unwrap();
    assert_eq!(r.kept, ["put the red cube on the dish", "set the red block down on top of the plate"]);
    assert_eq!(r.dropped.len(), 1);
    assert!(r.dropped[0].why.contains("colours"), "{:?}", r.dropped);
    let body: serde_json::Value = serde_json::from_str(&server.bodies.lock().unwrap()[0]).unwrap();
    let prompt = body["messages"][0]["content"].as_str().unwrap();
    let tail = "task description: move the red block onto the plate\nnumber of rewordings: 3\nrewordings:";
    assert!(prompt.ends_with(tail), "{prompt}");
    assert!(!prompt.contains("green block"), "the scene's other objects are not in the prompt: {prompt}");
    drop(server);
    let rep = brain(Backend::Replay(Cassette::open(dir.path(), false).unwrap()));
    assert_eq!(rep.paraphrase(task, &objects, 3).await.unwrap(), r);
    let miss = rep.paraphrase(task, &objects, 4).await.expect_err("not recorded").to_string();
    assert!(miss.starts_with("paraphrase:"), "names the stage: {miss}");
}

/// The offline brain's rewordings are a real model's, recorded for every task the main job
/// proposes: the scripted backend answers each with the recorded answer, the check (with its
/// file-wide rule over the sentence encoder) keeps what the file says it kept, and at least 24
/// wordings of the hand-written test suite are held out (not among the kept rewordings).
#[tokio::test]
async fn the_scripted_brain_rewords_every_main_job_task_as_the_real_model_did() {
    use bbsea::brain::paraphrase::{Embed, graph_object_names, reword_all};
    let file = bbsea::data::RewordingsFile::read(&repo().join("rewordings/default.json")).unwrap();
    assert!(file.brain.starts_with("record qwen2.5-coder-1.5b") && file.command.is_some(), "{}", file.brain);
    let scripted = Brain::new(Backend::Scripted, BrainConfig::default());
    let g = default_graph();
    let objects = graph_object_names(&g.to_text(bbsea::graph::Detail::Full));
    assert!(objects.contains(&"bowl".to_string()), "{objects:?}");
    let proposed = scripted.propose(&g).await.unwrap().tasks.tasks;
    assert_eq!(proposed.len(), file.tasks.len());
    let test = bbsea::tasks::Suite::from_file(&repo().join("suites/default-paraphrases-test.json")).unwrap();
    let kept: Vec<String> = file.tasks.iter().flat_map(|t| &t.kept).map(|k| k.to_lowercase()).collect();
    let held_out = test.tasks.iter().filter(|t| !kept.contains(&t.task.to_lowercase())).count();
    assert!(held_out >= 24, "{held_out} of {} test wordings held out", test.tasks.len());
    let encoder = bbsea::policy::SentenceEncoder::load(&crate::text::text_model()).unwrap();
    let embed = |t: &[&str]| encoder.unit_vectors(t).map_err(|e| e.to_string());
    let asked: Vec<(String, Vec<String>)> = proposed.iter().map(|t| (t.clone(), objects.clone())).collect();
    let again = reword_all(&scripted, &asked, file.k, Some(&embed as &Embed<'_>), &|_, _| {}).await.unwrap();
    for task in &proposed {
        let recorded = file.tasks.iter().find(|t| &t.task == task).expect("every proposed task is recorded");
        let r = again.tasks.iter().find(|t| &t.task == task).unwrap();
        assert_eq!((&r.kept, &r.dropped), (&recorded.kept, &recorded.dropped), "{task}");
    }
    let nearer = file.tasks.iter().flat_map(|t| &t.dropped).filter(|d| d.why.starts_with("nearer the task")).count();
    assert!(nearer > 0, "the file-wide rule dropped none");
    let none = file.tasks.iter().filter(|t| t.kept.is_empty()).count();
    assert!(none <= 8, "{none} of {} tasks without a kept rewording", file.tasks.len());
    let unknown = scripted.paraphrase("juggle the teapot", &objects, 8).await.unwrap();
    assert!(unknown.kept.is_empty() && unknown.raw.is_empty(), "no recording, no rewordings: {unknown:?}");
}

/// Table 3's recorded rewordings read back the same through the check with its file-wide rule:
/// what `rewordings/table3.json` says it kept is what Table 3's training is given.
#[tokio::test]
async fn table_3s_recorded_rewordings_stand_under_the_file_wide_rule() {
    use bbsea::brain::paraphrase::{Embed, graph_object_names, reword_all};
    let file = bbsea::data::RewordingsFile::read(&repo().join("rewordings/table3.json")).unwrap();
    let scripted = Brain::new(Backend::Scripted, BrainConfig::default());
    let g = graph_of_spec(&SceneSpec::from_file(&repo().join("scenes/table3.json")).unwrap(), 0);
    let objects = graph_object_names(&g.to_text(bbsea::graph::Detail::Full));
    let suite = bbsea::tasks::Suite::from_file(&repo().join("suites/table3.json")).unwrap();
    let asked: Vec<(String, Vec<String>)> = suite.tasks.iter().map(|t| (t.task.clone(), objects.clone())).collect();
    let encoder = bbsea::policy::SentenceEncoder::load(&crate::text::text_model()).unwrap();
    let embed = |t: &[&str]| encoder.unit_vectors(t).map_err(|e| e.to_string());
    let again = reword_all(&scripted, &asked, file.k, Some(&embed as &Embed<'_>), &|_, _| {}).await.unwrap();
    assert_eq!(again.tasks.len(), file.tasks.len());
    for recorded in &file.tasks {
        let r = again.tasks.iter().find(|t| t.task == recorded.task).expect("every Table 3 task is asked");
        assert_eq!((&r.kept, &r.dropped), (&recorded.kept, &recorded.dropped), "{}", recorded.task);
    }
}

/// Appendix D's recorded rewordings (`rewordings/train60.json`, for the zero-shot recipe) read
/// back the same through the check with its file-wide rule, each task with its own scene's
/// objects: what the file says it kept is what the 60-task policies are given.
#[tokio::test]
async fn appendix_ds_recorded_rewordings_stand_under_the_file_wide_rule() {
    use bbsea::brain::paraphrase::{Embed, graph_object_names, reword_all};
    let file = bbsea::data::RewordingsFile::read(&repo().join("rewordings/train60.json")).unwrap();
    assert!(file.brain.starts_with("record qwen2.5-coder-1.5b") && file.command.is_some(), "{}", file.brain);
    let suite = bbsea::tasks::Suite::from_file(&repo().join("suites/train60.json")).unwrap();
    let mut graphs: Vec<(String, Vec<String>)> = Vec::new();
    let mut asked: Vec<(String, Vec<String>)> = Vec::new();
    for recorded in &file.tasks {
        let t = suite.tasks.iter().find(|t| t.task == recorded.task).expect("every recorded task is appendix D's");
        let spec = t.spec().expect("a loaded scene");
        let key = serde_json::to_string(spec).unwrap();
        if !graphs.iter().any(|(k, _)| *k == key) {
            let g = graph_of_spec(spec, 0);
            graphs.push((key.clone(), graph_object_names(&g.to_text(bbsea::graph::Detail::Full))));
        }
        let objects = graphs.iter().find(|(k, _)| *k == key).unwrap().1.clone();
        asked.push((recorded.task.clone(), objects));
    }
    let scripted = Brain::new(Backend::Scripted, BrainConfig::default());
    let encoder = bbsea::policy::SentenceEncoder::load(&crate::text::text_model()).unwrap();
    let embed = |t: &[&str]| encoder.unit_vectors(t).map_err(|e| e.to_string());
    let again = reword_all(&scripted, &asked, file.k, Some(&embed as &Embed<'_>), &|_, _| {}).await.unwrap();
    for recorded in &file.tasks {
        let r = again.tasks.iter().find(|t| t.task == recorded.task).unwrap();
        assert_eq!((&r.kept, &r.dropped), (&recorded.kept, &recorded.dropped), "{}", recorded.task);
    }
    let none = file.tasks.iter().filter(|t| t.kept.is_empty()).count();
    assert!(none <= 10, "{none} of {} tasks without a kept rewording", file.tasks.len());
}
