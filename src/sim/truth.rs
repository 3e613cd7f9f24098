//! Ground truth read from the simulator's bodies and joints: what `eval/` and the tests compare
//! the senses and the judge against. `sense/` never imports it.

use serde::Serialize;

use super::objects::{self, PartKind};
use super::spec::{Color, ObjectKind};
use super::world::{CatapultFiring, ObjectId, World};
use crate::math::{Aabb, Pose};

/// The true state of one object.
#[derive(Clone, Debug, Serialize)]
pub struct ObjectTruth {
    /// Its id.
    pub id: ObjectId,
    /// Its name in the scene file (instances are not numbered here).
    pub name: String,
    /// Its kind.
    pub kind: ObjectKind,
    /// Its colour.
    pub color: Color,
    /// Its main body's pose (the cabinet's for a drawer, the base's for a catapult).
    pub pose: Pose,
    /// The world box around all its colliders.
    pub aabb: Aabb,
    /// The world box of each of its parts (a drawer's housing and tray, a catapult's arm).
    pub parts: Vec<(PartKind, Aabb)>,
    /// Drawer: how far the tray is out, metres.
    pub opening_m: Option<f64>,
    /// Cupboard: how far its door is swung open, radians.
    pub door_angle_rad: Option<f64>,
    /// Catapult: the arm's angle from its latched rest, radians.
    pub arm_angle_rad: Option<f64>,
    /// Catapult: its release in this run, if its button released it (with what its arm held).
    pub firing: Option<CatapultFiring>,
}

/// The true box of one scene-graph node (an object, or a named part such as a drawer handle).
#[derive(Clone, Debug, Serialize)]
pub struct NodeTruth {
    /// The object it belongs to.
    pub object: ObjectId,
    /// The node's name (before instance numbering).
    pub node: String,
    /// The world box around the node's colliders.
    pub aabb: Aabb,
}

/// The whole scene's ground truth at one instant.
#[derive(Clone, Debug, Serialize)]
pub struct GroundTruth {
    /// Every object, in scene-file order.
    pub objects: Vec<ObjectTruth>,
    /// Every node (objects and named parts).
    pub nodes: Vec<NodeTruth>,
    /// The tool centre point.
    pub tcp: Pose,
    /// The distance between the finger pads, metres.
    pub gripper_width_m: f64,
    /// The world's physics step count when this was read.
    pub step: u64,
    /// The table top's extent along x and y, metres.
    pub table: [[f64; 2]; 2],
}

impl ObjectTruth {
    /// The box of one of its parts, if it has that part.
    pub fn part(&self, kind: PartKind) -> Option<&Aabb> {
        self.parts.iter().find(|(k, _)| *k == kind).map(|(_, b)| b)
    }
}

impl GroundTruth {
    /// Every object with this name (instances share it), in scene-file order.
    pub fn objects_named<'a>(&'a self, name: &'a str) -> impl Iterator<Item = &'a ObjectTruth> {
        self.objects.iter().filter(move |o| o.name == name)
    }

    /// The object with this name (the first, if several share it).
    pub fn object(&self, name: &str) -> Option<&ObjectTruth> {
        self.objects.iter().find(|o| o.name == name)
    }

    /// The same truth with the first object of this name, its parts and its nodes moved by
    /// `delta` (metres): the reference a task is judged from when a perturbation displaced the
    /// object before the controller could act on it.
    pub fn with_object_moved(&self, name: &str, delta: [f64; 3]) -> GroundTruth {
        let mut out = self.clone();
        let shift = |b: &mut Aabb| {
            for (k, d) in delta.iter().enumerate() {
                b.min[k] += d;
                b.max[k] += d;
            }
        };
        let Some(o) = out.objects.iter_mut().find(|o| o.name == name) else { return out };
        o.pose.translation.vector += nalgebra::Vector3::from(delta);
        shift(&mut o.aabb);
        o.parts.iter_mut().for_each(|(_, b)| shift(b));
        let id = o.id;
        out.nodes.iter_mut().filter(|n| n.object == id).for_each(|n| shift(&mut n.aabb));
        out
    }
}

impl World {
    /// Reads the ground truth. For evaluation and tests only.
    pub fn ground_truth(&self) -> GroundTruth {
        let mut out = Vec::with_capacity(self.objects.len());
        let mut nodes: Vec<NodeTruth> = Vec::new();
        for e in &self.objects {
            let mut aabb = Aabb::EMPTY;
            let mut parts: Vec<(PartKind, Aabb)> = Vec::new();
            for (bi, &h) in e.bodies.iter().enumerate() {
                let Some(body) = self.physics.bodies.get(h) else { continue };
                for (ci, &ch) in body.colliders().iter().enumerate() {
                    let Some(c) = self.physics.colliders.get(ch) else { continue };
                    let b = c.compute_aabb();
                    let (lo, hi) = ([b.mins.x, b.mins.y, b.mins.z], [b.maxs.x, b.maxs.y, b.maxs.z]);
                    aabb.grow(lo.map(|v| v as f64));
                    aabb.grow(hi.map(|v| v as f64));
                    let part = e.geom.bodies[bi].colliders.get(ci).map(|g| g.part).unwrap_or(PartKind::Body);
                    let slot = match parts.iter_mut().find(|(k, _)| *k == part) {
                        Some(slot) => slot,
                        None => {
                            parts.push((part, Aabb::EMPTY));
                            parts.last_mut().expect("just pushed")
                        }
                    };
                    slot.1.grow(lo.map(|v| v as f64));
                    slot.1.grow(hi.map(|v| v as f64));
                    let node = part.node_name(&e.name);
                    let entry = match nodes.iter_mut().find(|n| n.object == e.id && n.node == node) {
                        Some(n) => n,
                        None => {
                            nodes.push(NodeTruth { object: e.id, node, aabb: Aabb::EMPTY });
                            nodes.last_mut().expect("just pushed")
                        }
                    };
                    entry.aabb.grow(lo.map(|v| v as f64));
                    entry.aabb.grow(hi.map(|v| v as f64));
                }
            }
            let pose = self.body_pose(e.bodies[0]);
            let door_angle_rad = (e.kind == ObjectKind::Cupboard).then(|| {
                let rel = pose.inverse() * self.body_pose(e.bodies[1]);
                // The door's local −y runs from the hinge to its free edge; closed it is −y.
                let edge = rel.rotation * nalgebra::Vector3::new(0.0, -1.0, 0.0);
                // Opening swings the free edge towards −x (out of the front).
                (-edge.x).atan2(-edge.y)
            });
            let (opening_m, arm_angle_rad) = match e.kind {
                ObjectKind::Drawer => {
                    let rest = pose * e.geom.bodies[1].pose;
                    let now = self.body_pose(e.bodies[1]);
                    let out_axis = pose.rotation * nalgebra::Vector3::new(-1.0, 0.0, 0.0);
                    (Some((now.translation.vector - rest.translation.vector).dot(&out_axis)), None)
                }
                ObjectKind::Catapult => {
                    let rel = pose.inverse() * self.body_pose(e.bodies[1]);
                    let (_, pitch, _) = rel.rotation.euler_angles();
                    let x = rel.rotation * nalgebra::Vector3::x();
                    // Pitch loses the quadrant past 90°; the arm's x axis keeps it.
                    let angle = if x.x < 0.0 { std::f64::consts::PI - pitch } else { pitch };
                    (None, Some(angle.clamp(-0.1, objects::CATAPULT_ARM_MAX_RAD + 0.2)))
                }
                _ => (None, None),
            };
            out.push(ObjectTruth {
                id: e.id,
                name: e.name.clone(),
                kind: e.kind,
                color: self.spec().objects[e.id.0 as usize].color,
                pose,
                aabb,
                parts,
                opening_m,
                door_angle_rad,
                arm_angle_rad,
                firing: self.catapults.iter().find(|l| l.object == e.id.0 as usize).and_then(|l| l.fired.clone()),
            });
        }
        GroundTruth {
            objects: out,
            nodes,
            tcp: self.tcp_pose(),
            gripper_width_m: self.gripper_width(),
            step: self.steps(),
            table: [self.spec().table.x_range, self.spec().table.y_range],
        }
    }
}
