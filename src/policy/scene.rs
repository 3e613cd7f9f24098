//! The sensed scene as the policy reads it: the nodes of the scene graph the senses built at
//! the episode's start (name with state, the centre and size of its sensed points' box), read
//! back from the graph's text — the same text the brain read and the episode file keeps — and
//! their batches for the network's object attention ([`PolicyConfig::scene_slots`]).
//!
//! [`PolicyConfig::scene_slots`]: super::PolicyConfig::scene_slots

use super::dataset::Norm;
use super::net::ActionScaling;

/// Numbers per object the network reads: the box's centre (x, y, z), then its size.
pub const OBJECT_GEOMETRY: usize = 6;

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

/// Reads the `[Nodes]` of a scene graph's text (DESIGN.md §3): one object per node line. A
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

/// The objects a demonstration handles, from its recorded actions and its sensed objects: the
/// one under its first gripper close (what it grasps) and the one under the first open after
/// that (where it lets go), each the object whose box, in the table plane, is nearest the
/// tool's target there (inside several: the smallest). `None` where the demonstration has no
/// such change (a push that starts with the gripper closed).
pub fn handled_objects(actions: &[[f32; 10]], scene: &[SceneObject]) -> [Option<usize>; 2] {
    let closed = |i: usize| actions[i][9] > 0.5;
    let close = (1..actions.len()).find(|&i| closed(i) && !closed(i - 1));
    let open = close.and_then(|c| (c + 1..actions.len()).find(|&i| !closed(i)));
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
    [close.and_then(under), open.and_then(under)]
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
    /// [B·2]: per sample, the attention column (1 + object index; column 0 is "nothing") of the
    /// object its demonstration grasps and of the one it lets go over (see
    /// [`handled_objects`]), −1 where there is none: the grounding targets of slots 0 and 1.
    pub handled: Vec<i64>,
    /// [B·objects·3]: the centre scaled as the (absolute) action positions are, for the anchored
    /// outputs ([`PolicyConfig::scene_anchor`]).
    ///
    /// [`PolicyConfig::scene_anchor`]: super::PolicyConfig::scene_anchor
    pub anchor: Vec<f32>,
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
                    }
                    None => {
                        b.index.push(0);
                        b.geometry.extend([0.0; OBJECT_GEOMETRY]);
                        b.present.push(0.0);
                        b.anchor.extend([0.0; 3]);
                    }
                }
            }
        }
        b.names = names;
        b.handled = vec![-1; 2 * scenes.len()];
        b
    }

    /// Sets the grounding targets: one pair per sample, in batch order.
    pub fn with_handled(mut self, handled: &[[Option<usize>; 2]]) -> SceneBatch {
        self.handled = handled.iter().flat_map(|h| h.map(|o| o.map_or(-1, |k| k as i64 + 1))).collect();
        self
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
        assert_eq!(handled_objects(&actions, &scene), [Some(2), Some(0)]);
        let inside_both = [at(0.3, 0.0, 0.0), at(0.46, 0.30, 1.0)];
        assert_eq!(handled_objects(&inside_both, &scene), [Some(1), None], "the handle, smaller than the drawer");
        let pushing = [at(0.3, 0.0, 1.0), at(0.5, 0.0, 1.0)];
        assert_eq!(handled_objects(&pushing, &scene), [None, None]);
    }
}
