//! The data-collection policy watching what it comes for: while a primitive approaches its
//! object (a Pick before the fingers close, a Push before the tool meets it), the scene is
//! sensed again every few control steps, and when the object is seen away from where the plan
//! found it the motion stops, so the controller can plan again from the scene it sees then
//! (instead of finishing the old plan blind and failing first). What it reads is the cameras'
//! graph, never the simulator's poses.

use super::episode::sense_graph;
use crate::graph::SceneGraph;
use crate::sense::Camera;
use crate::sim::{PHYSICS_DT, StepObserver, World};

/// An object seen farther than this from where the plan found it has moved, metres (the
/// perturbations move objects 4–10 cm; sensing an object the tool is over shifts its centre
/// by well under 1 cm).
pub const MOVED_M: f64 = 0.025;

/// How to watch: the cameras and how often they sense while a primitive approaches.
#[derive(Clone, Debug)]
pub struct Watch {
    cameras: Vec<Camera>,
    every_steps: u64,
}

impl Watch {
    /// Sensing with `cameras` (the brain's, at half their resolution) every `every` recorded
    /// steps at `control_hz`.
    pub fn new(cameras: &[Camera], every: usize, control_hz: f64) -> Watch {
        let cameras = cameras
            .iter()
            .map(|c| Camera { width: (c.width / 2).max(8), height: (c.height / 2).max(8), ..c.clone() })
            .collect();
        let per_control = (1.0 / (control_hz * PHYSICS_DT)).round().max(1.0) as u64;
        Watch { cameras, every_steps: per_control * every.max(1) as u64 }
    }
}

/// A step observer that passes every step on to `inner` and watches the object a primitive
/// approaches, against the graph the call was planned from (with no [`Watch`], nothing).
pub struct Watching<'a> {
    inner: &'a mut dyn StepObserver,
    watch: Option<&'a Watch>,
    reference: SceneGraph,
    target: Option<(String, [f64; 2])>,
    since: u64,
    fired: Option<String>,
    /// Sensings made, for the cost.
    pub sensed: usize,
}

impl<'a> Watching<'a> {
    /// Watching as `watch` says, with `reference` the graph the next call was planned from.
    pub fn new(inner: &'a mut dyn StepObserver, watch: Option<&'a Watch>, reference: SceneGraph) -> Watching<'a> {
        Watching { inner, watch, reference, target: None, since: 0, fired: None, sensed: 0 }
    }

    /// The next call is planned from `reference`: nothing is watched until it approaches.
    pub fn plan_from(&mut self, reference: SceneGraph) {
        self.reference = reference;
        self.target = None;
    }
}

impl StepObserver for Watching<'_> {
    fn after_step(&mut self, world: &World) {
        self.inner.after_step(world);
        let (Some(watch), Some((name, was))) = (self.watch, &self.target) else { return };
        if self.fired.is_some() {
            return;
        }
        self.since += 1;
        if !self.since.is_multiple_of(watch.every_steps) {
            return;
        }
        self.sensed += 1;
        let now = sense_graph(world, &watch.cameras);
        let Some(n) = now.node(name).filter(|n| !n.points.is_empty()) else { return };
        let c = n.bbox.center();
        let moved = (c[0] - was[0]).hypot(c[1] - was[1]);
        if moved > MOVED_M {
            self.fired = Some(format!("'{name}' was seen {moved:.3} m from where the plan found it"));
        }
    }

    fn restart(&mut self, world: &World) {
        self.inner.restart(world);
    }

    fn approaching(&mut self, object: Option<&str>) {
        self.since = 0;
        self.target = object.filter(|_| self.watch.is_some()).and_then(|name| {
            let n = self.reference.node(name)?;
            let c = n.bbox.center();
            Some((name.to_string(), [c[0], c[1]]))
        });
    }

    fn interrupted(&self) -> Option<String> {
        self.fired.clone()
    }
}
