//! The sensed scene as the policy reads it: the nodes of the scene graph the senses built at
//! the episode's start (name with state, the centre and size of its sensed points' box), read
//! back from the graph's text — the same text the brain read and the episode file keeps — and
//! their batches for the network's object attention ([`PolicyConfig::scene_slots`]).
//!
//! [`PolicyConfig::scene_slots`]: super::PolicyConfig::scene_slots

use super::config::{ActionScaling, OBJECT_GEOMETRY, PolicyConfig};
use super::norm::Norm;

/// The scale of box sizes for the network, metres.
const SIZE_SCALE_M: f32 = 0.1;

/// One node of a sensed scene graph.
#[derive(Clone, Debug, PartialEq)]
pub struct SceneObject {
    /// Its name with its state, as the text has it (`drawer (closed)`, `red block 2`).
    pub name: String,
    /// The centre of its sensed box, metres (world frame).
    pub centre: [f32; 3],
    /// The size of its sensed box, metres (0 when the text gives no box).
    pub size: [f32; 3],
}

/// Reads the `[Nodes]` of a scene graph's text (docs/architecture.md §3): one object per node line. A
/// line without a position is an error (the text was written without positions, and the
/// policy has nothing to locate); one without box ranges gets a zero size.
pub fn scene_objects(text: &str) -> Result<Vec<SceneObject>, String> {
    let mut out = Vec::new();
    let mut in_nodes = false;
    for (k, line) in text.lines().enumerate() {
        let line = line.trim();
        match line {
            "[Nodes]:" => in_nodes = true,
            "[Edges]:" => in_nodes = false,
            _ if in_nodes => {
                let Some(node) = line.strip_prefix("- ") else { continue };
                out.push(node_line(node).map_err(|e| format!("scene graph line {}: {e}: '{line}'", k + 1))?);
            }
            _ => {}
        }
    }
    Ok(out)
}

fn node_line(node: &str) -> Result<SceneObject, String> {
    let (name, fields) = node.split_once(" -- ").ok_or("no position (a graph written without positions)")?;
    let field = |key: &str| -> Result<Option<Vec<f32>>, String> {
        let Some(at) = fields.find(&format!("{key}: [")) else { return Ok(None) };
        let rest = &fields[at + key.len() + 3..];
        let end = rest.find(']').ok_or_else(|| format!("{key}: no closing bracket"))?;
        rest[..end]
            .split(',')
            .map(|v| v.trim().parse::<f32>().map_err(|e| format!("{key}: '{}': {e}", v.trim())))
            .collect::<Result<Vec<f32>, String>>()
            .map(Some)
    };
    let position = field("position")?.ok_or("no position")?;
    let [x, y, z] = position[..] else { return Err(format!("position has {} values, not 3", position.len())) };
    let mut size = [0.0f32; 3];
    for (j, key) in ["x_range", "y_range", "z_range"].iter().enumerate() {
        if let Some(r) = field(key)? {
            let [lo, hi] = r[..] else { return Err(format!("{key} has {} values, not 2", r.len())) };
            size[j] = hi - lo;
        }
    }
    Ok(SceneObject { name: name.trim().to_string(), centre: [x, y, z], size })
}

/// Numbers per object saying how the task's words name it ([`mentions`]).
pub const MENTION_FEATURES: usize = 7;

/// A word as mentions compare it: lower case, a plural's final "s" dropped.
fn stem(word: &str) -> String {
    let w = word.to_lowercase();
    match w.strip_suffix('s') {
        Some(base) if base.len() >= 3 && !base.ends_with('s') => base.to_string(),
        _ => w,
    }
}

/// The words that name an object: its name without the state in parentheses and without
/// numbers (`red block 2` and `drawer (open)` are named by `red block` and `drawer`).
fn name_words(name: &str) -> Vec<String> {
    let bare = name.split('(').next().unwrap_or(name);
    let mut w: Vec<String> =
        super::text::words(bare).iter().filter(|w| !w.chars().all(|c| c.is_ascii_digit())).map(|w| stem(w)).collect();
    w.sort();
    w.dedup();
    w
}

/// How a task's words name each object of a scene, by the objects' names: per object, the
/// share of its name's words in its best run of consecutive task words that all belong to the
/// name (`move the green block into the green bin`: `green block` 1 at words 2–3, `green bin` 1
/// at words 6–7, `red block` ½ at word 3); whether that run is the object's own (no object whose
/// run overlaps it names more of itself, or as much with more words: `the red block` is the red
/// block's, not the green block's); for those, the mention's order among them (first, second,
/// third, later: several objects of one run share it) and whether it is the last. A word never
/// seen in training still points at the object it names, so the scene slots can pick the
/// objects of a task in words they were never trained on.
pub fn mentions(task: &str, names: &[&str]) -> Vec<[f32; MENTION_FEATURES]> {
    TaskMentions::new(task, names).features()
}

/// The task with the words that name its objects left out ([`mentions`]: each object's own
/// run): `move the green block into the green bin` becomes `move the into the`, the words of
/// what to do without the objects to do it with, which the scene slots carry
/// ([`PolicyConfig::task_without_names`]).
///
/// [`PolicyConfig::task_without_names`]: super::PolicyConfig::task_without_names
pub fn without_names(task: &str, names: &[&str]) -> String {
    TaskMentions::new(task, names).without_names()
}

/// A task read against a scene's object names once, for both [`mentions`] and
/// [`without_names`]: its words and, per object, its best run of them and whether the run is
/// its own.
pub struct TaskMentions {
    words: Vec<String>,
    runs: Vec<Option<(usize, usize, f32)>>,
    own: Vec<bool>,
}

impl TaskMentions {
    /// Reads `task` against `names`.
    pub fn new(task: &str, names: &[&str]) -> TaskMentions {
        let words = super::text::words(task);
        let (runs, own) = mention_runs(&words, names);
        TaskMentions { words, runs, own }
    }

    /// The mention features of every object ([`mentions`]).
    pub fn features(&self) -> Vec<[f32; MENTION_FEATURES]> {
        let (runs, own) = (&self.runs, &self.own);
        let mut starts: Vec<usize> = (0..runs.len()).filter(|&k| own[k]).filter_map(|k| runs[k].map(|r| r.0)).collect();
        starts.sort_unstable();
        starts.dedup();
        (0..runs.len())
            .map(|k| {
                let mut f = [0.0f32; MENTION_FEATURES];
                let Some((start, _, share)) = runs[k] else { return f };
                f[0] = share;
                if own[k] {
                    f[1] = 1.0;
                    let order = starts.iter().position(|&s| s == start).unwrap_or(0);
                    f[2 + order.min(3)] = 1.0;
                    f[6] = f32::from(starts.last() == Some(&start));
                }
                f
            })
            .collect()
    }

    /// The task without the words of each object's own run ([`without_names`]).
    pub fn without_names(&self) -> String {
        self.names_as(None)
    }

    /// The task with each object's own run left out, or with `placeholder` given one word in
    /// its place (`move the object into the object`: the skill as a sentence).
    pub fn names_as(&self, placeholder: Option<&str>) -> String {
        let mut run_at = vec![None; self.words.len()];
        for (run, own) in self.runs.iter().zip(&self.own) {
            if let (Some((start, end, _)), true) = (run, own) {
                run_at[*start..*end].iter_mut().for_each(|r| *r = Some(*start));
            }
        }
        let mut out = Vec::with_capacity(self.words.len());
        for (i, w) in self.words.iter().enumerate() {
            match (run_at[i], placeholder) {
                (None, _) => out.push(w.as_str()),
                (Some(start), Some(word)) if start == i => out.push(word),
                (Some(_), _) => {}
            }
        }
        out.join(" ")
    }
}

/// Per object, its best run of task words (start, end, share of its name) and whether the run
/// is its own (see [`mentions`]).
#[allow(clippy::type_complexity)]
fn mention_runs(words: &[String], names: &[&str]) -> (Vec<Option<(usize, usize, f32)>>, Vec<bool>) {
    let tokens: Vec<String> = words.iter().map(|w| stem(w)).collect();
    let runs: Vec<Option<(usize, usize, f32)>> = names
        .iter()
        .map(|name| {
            let own = name_words(name);
            let mut best: Option<(usize, usize, f32)> = None;
            for start in 0..tokens.len() {
                let end = (start..tokens.len()).find(|&j| !own.contains(&tokens[j])).unwrap_or(tokens.len());
                if end == start {
                    continue;
                }
                let mut covered: Vec<&String> = tokens[start..end].iter().collect();
                covered.sort();
                covered.dedup();
                let share = covered.len() as f32 / own.len() as f32;
                if best.is_none_or(|(s, e, b)| (share, end - start) > (b, e - s)) {
                    best = Some((start, end, share));
                }
            }
            best
        })
        .collect();
    let owns = |k: usize| -> bool {
        let Some((s, e, share)) = runs[k] else { return false };
        !runs.iter().flatten().any(|&(s2, e2, share2)| s2 < e && s < e2 && (share2, e2 - s2) > (share, e - s))
    };
    let own = (0..names.len()).map(owns).collect();
    (runs, own)
}

/// The objects a demonstration handles, from its recorded actions and its sensed objects: the
/// one under its first gripper close (what it grasps), the one under the first open after
/// that (where it lets go), then the same for its second close and the open after it (a
/// gather's second object and where it goes), each the object whose box, in the table plane,
/// is nearest the tool's target there (inside several: the smallest). A demonstration that
/// never closes the gripper (a push) handles the object that moved most in the table plane
/// between `scene` and `after` (the graph sensed at its end; objects matched by their order,
/// at least [`MOVED_M`]). `None` where there is no such object.
pub fn handled_objects(
    actions: &[[f32; 10]],
    scene: &[SceneObject],
    after: &[SceneObject],
) -> [Option<usize>; HANDLED] {
    let closed = |i: usize| actions[i][9] > 0.5;
    let close_after = |from: usize| (from.max(1)..actions.len()).find(|&i| closed(i) && !closed(i - 1));
    let open_after = |from: usize| (from..actions.len()).find(|&i| !closed(i));
    let close = close_after(1);
    let open = close.and_then(|c| open_after(c + 1));
    let second_close = open.and_then(|o| close_after(o + 1));
    let second_open = second_close.and_then(|c| open_after(c + 1));
    let under = |i: usize| -> Option<usize> {
        let [x, y] = [actions[i][0], actions[i][1]];
        let gap = |o: &SceneObject| {
            let dx = ((x - o.centre[0]).abs() - 0.5 * o.size[0]).max(0.0);
            let dy = ((y - o.centre[1]).abs() - 0.5 * o.size[1]).max(0.0);
            (dx.hypot(dy), o.size[0] * o.size[1])
        };
        (0..scene.len())
            .min_by(|&a, &b| gap(&scene[a]).partial_cmp(&gap(&scene[b])).unwrap_or(std::cmp::Ordering::Equal))
    };
    if close.is_none() && after.len() == scene.len() {
        let moved = |k: usize| (scene[k].centre[0] - after[k].centre[0]).hypot(scene[k].centre[1] - after[k].centre[1]);
        let most =
            (0..scene.len()).max_by(|&a, &b| moved(a).partial_cmp(&moved(b)).unwrap_or(std::cmp::Ordering::Equal));
        return [most.filter(|&k| moved(k) >= MOVED_M), None, None, None];
    }
    [close, open, second_close, second_open].map(|i| i.and_then(under))
}

/// How many handled objects [`handled_objects`] finds: two grasps, each with where it lets go.
pub const HANDLED: usize = 4;

/// How far an object must move in the table plane to be what a push handled, metres.
pub const MOVED_M: f32 = 0.03;

impl PolicyConfig {
    /// What a task's vector is made from in a scene whose objects have these names: the task
    /// as written, or without the names ([`PolicyConfig::task_without_names`], with a scene
    /// attention; each replaced by [`PolicyConfig::task_name_placeholder`] when set).
    pub fn task_text(&self, task: &str, names: &[&str]) -> String {
        if self.rewrites_tasks() {
            TaskMentions::new(task, names).names_as(self.task_name_placeholder.as_deref())
        } else {
            task.to_string()
        }
    }

    /// Whether [`PolicyConfig::task_text`] can differ from the task as written.
    pub fn rewrites_tasks(&self) -> bool {
        self.task_without_names && self.scene_slots > 0
    }
}

/// The scenes of a batch as the network takes them: every distinct object name once (its text
/// is encoded once), and per sample and object slot the name's index, the normalised geometry
/// and whether the slot holds an object (samples with fewer objects are padded).
#[derive(Clone, Debug, Default)]
pub struct SceneBatch {
    /// The distinct names.
    pub names: Vec<String>,
    /// Object slots per sample.
    pub objects: usize,
    /// [B·objects] index into `names` (0 for padding).
    pub index: Vec<i64>,
    /// [B·objects·OBJECT_GEOMETRY]: the centre standardised like the tool's measured position,
    /// the size in units of 10 cm.
    pub geometry: Vec<f32>,
    /// [B·objects]: 1 for an object, 0 for padding.
    pub present: Vec<f32>,
    /// [B·HANDLED]: per sample, the attention column (1 + object index; column 0 is "nothing")
    /// of the object its demonstration grasps first, of the one it lets go over, then of its
    /// second grasp and release (see [`handled_objects`]), −1 where there is none: the
    /// grounding targets of slots 0, 1, 2 and 3.
    pub handled: Vec<i64>,
    /// [B·objects·3]: the centre scaled as the (absolute) action positions are, for the anchored
    /// outputs ([`PolicyConfig::scene_anchor`]).
    ///
    /// [`PolicyConfig::scene_anchor`]: super::PolicyConfig::scene_anchor
    pub anchor: Vec<f32>,
    /// [B·objects·2]: half the box's size along x and y, scaled as the action positions are,
    /// for the side anchors ([`PolicyConfig::scene_faces`]).
    ///
    /// [`PolicyConfig::scene_faces`]: super::PolicyConfig::scene_faces
    pub half_size: Vec<f32>,
}

impl SceneBatch {
    /// The batch of `scenes` (one per sample): centres standardised as `norm` standardises the
    /// tool's position, and scaled as `scaling` scales action positions for the anchors.
    pub fn new(scenes: &[&[SceneObject]], norm: &Norm, scaling: ActionScaling) -> SceneBatch {
        let objects = scenes.iter().map(|s| s.len()).max().unwrap_or(0);
        let mut names: Vec<String> = scenes.iter().flat_map(|s| s.iter().map(|o| o.name.clone())).collect();
        names.sort();
        names.dedup();
        let affine: Vec<(f32, f32)> = (0..3).map(|j| (norm.proprio_mean[j], norm.proprio_std[j])).collect();
        let action: Vec<(f32, f32)> = (0..3).map(|j| norm.action_affine(j, scaling)).collect();
        let mut b = SceneBatch { objects, ..Default::default() };
        for scene in scenes {
            for k in 0..objects {
                match scene.get(k) {
                    Some(o) => {
                        b.index.push(names.binary_search(&o.name).unwrap_or(0) as i64);
                        b.geometry
                            .extend(o.centre.iter().zip(&affine).map(|(v, (offset, scale))| (v - offset) / scale));
                        b.geometry.extend(o.size.iter().map(|v| v / SIZE_SCALE_M));
                        b.present.push(1.0);
                        b.anchor.extend(o.centre.iter().zip(&action).map(|(v, (offset, scale))| (v - offset) / scale));
                        b.half_size.extend(o.size.iter().zip(&action).take(2).map(|(v, (_, scale))| 0.5 * v / scale));
                    }
                    None => {
                        b.index.push(0);
                        b.geometry.extend([0.0; OBJECT_GEOMETRY]);
                        b.present.push(0.0);
                        b.anchor.extend([0.0; 3]);
                        b.half_size.extend([0.0; 2]);
                    }
                }
            }
        }
        b.names = names;
        b.handled = vec![-1; HANDLED * scenes.len()];
        b
    }

    /// Sets the grounding targets: [`HANDLED`] per sample, in batch order.
    pub fn with_handled(mut self, handled: &[[Option<usize>; HANDLED]]) -> SceneBatch {
        self.handled = handled.iter().flat_map(|h| h.map(|o| o.map_or(-1, |k| k as i64 + 1))).collect();
        self
    }

    /// The names of sample `b`'s objects, in order (padding left out).
    pub fn sample_names(&self, b: usize) -> Vec<&str> {
        (b * self.objects..(b + 1) * self.objects)
            .filter(|&k| self.present.get(k).is_some_and(|p| *p > 0.0))
            .map(|k| self.names.get(self.index[k] as usize).map_or("", String::as_str))
            .collect()
    }

    /// Samples in the batch.
    pub fn len(&self) -> usize {
        self.present.len().checked_div(self.objects).unwrap_or(0)
    }

    /// Whether it has no sample with an object.
    pub fn is_empty(&self) -> bool {
        self.objects == 0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_graph_text_reads_back_as_objects() {
        let text = "  [Nodes]:\n    - red block 1 -- position: [0.40, -0.20, 0.08], x_range: [0.37, 0.43], y_range: [-0.23, -0.17], z_range: [0.05, 0.11]\n    - drawer (closed) -- position: [0.10, 0.30, 0.12]\n  [Edges]:\n    - red block 1 -> on top of -> drawer\n";
        let o = scene_objects(text).unwrap();
        assert_eq!(o.len(), 2);
        assert_eq!(o[0].name, "red block 1");
        assert_eq!(o[0].centre, [0.40, -0.20, 0.08]);
        assert!((o[0].size[0] - 0.06).abs() < 1e-6 && (o[0].size[2] - 0.06).abs() < 1e-6);
        assert_eq!(o[1].name, "drawer (closed)");
        assert_eq!(o[1].size, [0.0; 3]);
        let bad = scene_objects("  [Nodes]:\n    - bowl -- position: [0.1, x, 0.2]\n").unwrap_err();
        assert!(bad.contains("line 2") && bad.contains("position"), "{bad}");
        assert!(scene_objects("  [Nodes]:\n    - bowl\n").unwrap_err().contains("no position"));
    }

    #[test]
    fn the_handled_objects_are_under_the_first_close_and_the_open_after_it() {
        let object = |name: &str, centre: [f32; 3], size: [f32; 3]| SceneObject { name: name.into(), centre, size };
        let scene = [
            object("drawer", [0.66, 0.30, 0.08], [0.34, 0.26, 0.16]),
            object("drawer handle", [0.45, 0.30, 0.12], [0.07, 0.10, 0.01]),
            object("green block", [0.61, 0.02, 0.02], [0.05, 0.05, 0.04]),
        ];
        let at = |x: f32, y: f32, g: f32| [x, y, 0.1, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, g];
        let actions =
            [at(0.3, 0.0, 0.0), at(0.6, 0.03, 0.0), at(0.6, 0.03, 1.0), at(0.62, 0.29, 1.0), at(0.62, 0.29, 0.0)];
        assert_eq!(handled_objects(&actions, &scene, &scene), [Some(2), Some(0), None, None]);
        let inside_both = [at(0.3, 0.0, 0.0), at(0.46, 0.30, 1.0)];
        assert_eq!(
            handled_objects(&inside_both, &scene, &[]),
            [Some(1), None, None, None],
            "the handle, smaller than the drawer"
        );
        let mut twice = actions.to_vec();
        twice.extend([at(0.45, 0.3, 0.0), at(0.45, 0.3, 1.0), at(0.6, 0.0, 1.0), at(0.6, 0.0, 0.0)]);
        assert_eq!(handled_objects(&twice, &scene, &scene), [Some(2), Some(0), Some(1), Some(2)], "a second grasp");
        let pushing = [at(0.3, 0.0, 1.0), at(0.5, 0.0, 1.0)];
        assert_eq!(handled_objects(&pushing, &scene, &scene), [None; 4], "nothing moved");
        let mut pushed = scene.clone();
        pushed[2].centre[0] -= 0.1;
        pushed[0].centre[1] += 0.01;
        assert_eq!(handled_objects(&pushing, &scene, &pushed), [Some(2), None, None, None], "the block moved 10 cm");
    }
    #[test]
    fn mentions_point_at_the_objects_a_task_names_in_order() {
        let names = ["green block", "red block", "bowl", "stick", "green bin"];
        let m = mentions("Move the green block into the green bin", &names);
        assert_eq!(m[0], [1.0, 1.0, 1.0, 0.0, 0.0, 0.0, 0.0], "the green block, named first");
        assert_eq!(m[4], [1.0, 1.0, 0.0, 1.0, 0.0, 0.0, 1.0], "the green bin, named second and last");
        assert_eq!(m[1], [0.5, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0], "'block' belongs to the green block's run");
        assert_eq!(m[2], [0.0; MENTION_FEATURES]);
        let g = mentions("gather the red block and the green block into the green bin", &names);
        assert_eq!((g[1][2], g[0][3], g[4][4], g[4][6]), (1.0, 1.0, 1.0, 1.0), "red, green, then the bin");
        let airplane = ["drawer (closed)", "drawer handle", "turbo airplane toy", "red block", "blue line"];
        let a = mentions("move the turbo airplane toy towards the line", &airplane);
        assert_eq!((a[2][0], a[2][2], a[4][0], a[4][3]), (1.0, 1.0, 0.5, 1.0), "the airplane, then the line");
        let d = mentions("open the drawer", &airplane);
        assert_eq!((d[0][1], d[1][0], d[1][1]), (1.0, 0.5, 0.0), "the drawer, not its handle");
        let blocks = mentions("stack all the red blocks", &["red block 1", "red block 2", "green block 1"]);
        assert_eq!((blocks[0][2], blocks[1][2], blocks[2][1]), (1.0, 1.0, 0.0), "both red blocks, first");
        assert_eq!(without_names("Move the green block into the green bin", &names), "move the into the");
        assert_eq!(without_names("push the block towards rear", &airplane), "push the towards rear");
        assert_eq!(without_names("open the drawer", &airplane), "open the");
        assert_eq!(without_names("press the button", &airplane), "press the button");
    }

    #[test]
    fn releases_count_the_gripper_opening_after_a_close() {
        use super::super::{release_features, releases_before};
        let g = |v: f32| [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, v];
        let gather = [g(0.0), g(1.0), g(1.0), g(0.0), g(0.0), g(1.0), g(0.0), g(0.0)];
        let counts: Vec<usize> = (0..=gather.len()).map(|t| releases_before(&gather, t)).collect();
        assert_eq!(counts, [0, 0, 0, 0, 1, 1, 1, 2, 2], "before step t: the opens among steps 0..t");
        assert_eq!(releases_before(&[g(1.0), g(1.0)], 2), 0, "a push holds the gripper closed");
        assert_eq!((release_features(0), release_features(7)), ([1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]));
    }

    #[test]
    fn the_task_text_leaves_out_names_as_configured() {
        let airplane = ["turbo airplane toy", "red block", "blue line"];
        let task = "push the block towards rear";
        let words = PolicyConfig { scene_slots: 4, task_without_names: true, ..PolicyConfig::default() };
        assert_eq!(words.task_text(task, &airplane), "push the towards rear");
        assert!(!PolicyConfig::default().rewrites_tasks() && words.rewrites_tasks());
        assert_eq!(PolicyConfig::default().task_text(task, &airplane), task, "as written");
        let placeholder = PolicyConfig { task_name_placeholder: Some("object".into()), ..words.clone() };
        assert_eq!(placeholder.task_text(task, &airplane), "push the object towards rear");
        assert_eq!(
            placeholder.task_text("move the turbo airplane toy to the right side of the red block", &airplane),
            "move the object to the right side of the object",
            "one word for each name, however many words it has"
        );
    }
}
