//! Disturbances of a running episode, for evaluation: the task's object displaced on the table
//! as the tool comes for it (or once it has begun to slide under a push), or knocked out of the
//! gripper once it is lifted. A perturbation is armed on the world before the controller acts;
//! the world fires it at the first physics step its condition holds (the condition's thresholds
//! and the displacement drawn from the seed), at most once, and keeps what it did as an event
//! that the episode records. Every controller meets the same rule: nothing in it knows which
//! controller acts.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rapier3d::prelude::*;
use serde::{Deserialize, Serialize};

use super::convert::vec;
use super::world::World;
use crate::math::Aabb;

/// The fingers hold something when their gap is over this while closed, metres.
pub const EMPTY_GRIP_M: f64 = 0.004;
/// Displacements are drawn between these distances, metres (the 4–10 cm).
pub const DISPLACE_RANGE_M: [f64; 2] = [0.04, 0.10];
/// A displacement fires when the tool centre comes within a radius of the object's centre drawn
/// in this range, metres: on the way down to a grasp, or beside it for a push.
pub const APPROACH_RANGE_M: [f64; 2] = [0.06, 0.15];
/// A displacement also fires once the object has slid this far from where it rested (a push
/// that began outside the approach radius), metres.
const SLID_M: f64 = 0.01;
/// A knock fires once the held object is this much higher than it rested, drawn, metres.
pub const LIFT_RANGE_M: [f64; 2] = [0.02, 0.06];
/// A knocked object lands this far beyond its own footprint's radius from the tool, metres:
/// clear of the fingers whichever way it goes.
const KNOCK_CLEARANCE_M: f64 = 0.05;
/// A perturbed object's new footprint keeps this far from every other object's, metres.
const FREE_MARGIN_M: f64 = 0.01;
/// The new place stays within the region objects are placed in, grown by this much, metres.
const REGION_MARGIN_M: f64 = 0.05;
/// Directions tried before a perturbation gives up for want of a free place.
const TRIES: usize = 24;

/// What a perturbation does.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PerturbKind {
    /// The object is moved 4–10 cm in the table plane, in a drawn direction, as the tool comes
    /// within a drawn radius of it (before a grasp), or once a push has begun to slide it.
    Displace,
    /// Once the object is held and lifted a drawn height, it is taken out of the fingers and
    /// dropped beside the tool, once.
    Knock,
}

impl PerturbKind {
    /// Its name on the command line and in reports.
    pub fn name(self) -> &'static str {
        match self {
            PerturbKind::Displace => "displace",
            PerturbKind::Knock => "knock",
        }
    }
}

/// A perturbation to arm: its kind, the object it acts on (by its scene-graph name) and the
/// seed its draws come from.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Perturbation {
    /// What it does.
    pub kind: PerturbKind,
    /// The object's name (the first object of that name).
    pub object: String,
    /// The seed of its thresholds and direction.
    pub seed: u64,
}

/// What a fired perturbation did, as the episode records it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PerturbEvent {
    /// What it did.
    pub kind: PerturbKind,
    /// The object's name.
    pub object: String,
    /// Physics steps after it was armed (the recording's start) at which it fired.
    pub step: u64,
    /// The same in seconds.
    pub t_s: f64,
    /// The object's centre before, metres.
    pub from: [f64; 3],
    /// The object's centre after, metres.
    pub to: [f64; 3],
}

impl PerturbEvent {
    /// One line for a plan or a log: what moved where, and when.
    pub fn describe(&self) -> String {
        let d = [self.to[0] - self.from[0], self.to[1] - self.from[1]];
        format!(
            "perturbation: {} {} by ({:+.3}, {:+.3}) m at t = {:.3} s",
            self.kind.name(),
            self.object,
            d[0],
            d[1],
            self.t_s
        )
    }
}

/// Why a perturbation could not be armed.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum PerturbError {
    /// No object has that name.
    #[error("the scene has no object named '{0}'")]
    NoObject(String),
    /// The object is not one free rigid body (a drawer, a cupboard, a catapult).
    #[error("'{0}' is articulated or fixed: it cannot be displaced or knocked")]
    NotFree(String),
}

/// An armed perturbation and the draws it fires by.
#[derive(Debug)]
pub(crate) struct Armed {
    kind: PerturbKind,
    object: usize,
    body: RigidBodyHandle,
    armed_at: u64,
    rest: [f64; 3],
    /// The approach radius (displace) or the lift height (knock), metres.
    threshold_m: f64,
    rng: ChaCha8Rng,
    region: Aabb,
}

impl World {
    /// Arms `p`: from the next physics step the world watches for its condition and fires it once.
    /// Replaces any armed one; events already fired are kept.
    pub fn arm_perturbation(&mut self, p: &Perturbation) -> Result<(), PerturbError> {
        let (index, entry) = self
            .objects
            .iter()
            .enumerate()
            .find(|(_, e)| e.name == p.object)
            .ok_or_else(|| PerturbError::NoObject(p.object.clone()))?;
        let body = match entry.bodies.as_slice() {
            [b] if self.physics.bodies.get(*b).is_some_and(|rb| rb.is_dynamic()) => *b,
            _ => return Err(PerturbError::NotFree(p.object.clone())),
        };
        let mut rng = ChaCha8Rng::seed_from_u64(p.seed ^ 0x9E27_BB5E_A000_0043);
        let range = match p.kind {
            PerturbKind::Displace => APPROACH_RANGE_M,
            PerturbKind::Knock => LIFT_RANGE_M,
        };
        let threshold_m = rng.random_range(range[0]..=range[1]);
        let rest = self.body_pose(body).translation.vector.into();
        let region = self.placement_region();
        self.perturb =
            Some(Armed { kind: p.kind, object: index, body, armed_at: self.steps(), rest, threshold_m, rng, region });
        Ok(())
    }

    /// Stops watching for an armed perturbation that has not fired.
    pub fn disarm_perturbation(&mut self) {
        self.perturb = None;
    }

    /// The perturbations fired since the last reset, in order.
    pub fn perturbations(&self) -> &[PerturbEvent] {
        &self.perturb_events
    }

    /// The rectangle (x, y) objects are placed in: every object's nominal centre, its random
    /// offsets and its footprint, grown by a margin; z spans everything.
    fn placement_region(&self) -> Aabb {
        let mut region = Aabb::EMPTY;
        let truth = self.ground_truth();
        for (o, t) in self.spec().objects.iter().zip(&truth.objects) {
            let r = o.randomize.as_ref().map_or([0.0, 0.0], |r| r.xy);
            let e = t.aabb.extents();
            let c = t.aabb.center();
            for sx in [-1.0, 1.0] {
                for sy in [-1.0, 1.0] {
                    let m = REGION_MARGIN_M;
                    region.grow([c[0] + sx * (r[0] + 0.5 * e[0] + m), c[1] + sy * (r[1] + 0.5 * e[1] + m), 0.0]);
                }
            }
        }
        region.min[2] = f64::NEG_INFINITY;
        region.max[2] = f64::INFINITY;
        region
    }

    /// Checks the armed perturbation's condition after a physics step and fires it.
    pub(crate) fn watch_perturbation(&mut self) {
        let Some(armed) = &self.perturb else { return };
        let centre: [f64; 3] = self.body_pose(armed.body).translation.vector.into();
        let tcp = self.tcp_pose().translation.vector;
        let to_tool = ((centre[0] - tcp.x).powi(2) + (centre[1] - tcp.y).powi(2) + (centre[2] - tcp.z).powi(2)).sqrt();
        let holding = self.gripper_command() == super::GripperCommand::Close && self.gripper_width() > EMPTY_GRIP_M;
        let fire = match armed.kind {
            PerturbKind::Displace => {
                let slid = (centre[0] - armed.rest[0]).hypot(centre[1] - armed.rest[1]);
                !holding && (to_tool <= armed.threshold_m || slid >= SLID_M)
            }
            PerturbKind::Knock => holding && to_tool <= 0.1 && centre[2] - armed.rest[2] >= armed.threshold_m,
        };
        if fire && let Some(armed) = self.perturb.take() {
            self.fire(armed, centre, [tcp.x, tcp.y, tcp.z]);
        }
    }

    fn fire(&mut self, mut armed: Armed, centre: [f64; 3], tcp: [f64; 3]) {
        let own = self.body_footprint(armed.body);
        let others: Vec<Aabb> = (0..self.objects.len())
            .filter(|&i| i != armed.object)
            .flat_map(|i| self.objects[i].bodies.clone())
            .map(|h| self.body_footprint(h))
            .collect();
        let radius = 0.5 * own.extents()[0].hypot(own.extents()[1]);
        let mut placed = None;
        for _ in 0..TRIES {
            let angle = armed.rng.random_range(0.0..std::f64::consts::TAU);
            let (origin, distance) = match armed.kind {
                PerturbKind::Displace => (centre, armed.rng.random_range(DISPLACE_RANGE_M[0]..=DISPLACE_RANGE_M[1])),
                PerturbKind::Knock => ([tcp[0], tcp[1], centre[2]], radius + KNOCK_CLEARANCE_M),
            };
            let to = [origin[0] + distance * angle.cos(), origin[1] + distance * angle.sin(), centre[2]];
            let shift = [to[0] - centre[0], to[1] - centre[1], 0.0];
            let moved = Aabb {
                min: [own.min[0] + shift[0], own.min[1] + shift[1], own.min[2]],
                max: [own.max[0] + shift[0], own.max[1] + shift[1], own.max[2]],
            };
            let inside = (0..2).all(|k| moved.min[k] >= armed.region.min[k] && moved.max[k] <= armed.region.max[k]);
            if inside && others.iter().all(|o| clear_in_plane(o, &moved, FREE_MARGIN_M)) {
                placed = Some(to);
                break;
            }
        }
        let name = self.objects[armed.object].name.clone();
        let step = self.steps() - armed.armed_at;
        let Some(to) = placed else {
            tracing::warn!(object = %name, "perturbation: no free place within reach; not applied");
            return;
        };
        if let Some(rb) = self.physics.bodies.get_mut(armed.body) {
            let mut p = *rb.position();
            p.translation = vec(to);
            rb.set_position(p, true);
            rb.set_linvel(Vector::ZERO, true);
            rb.set_angvel(Vector::ZERO, true);
        }
        // The colliders follow now, so what is rendered or read after this step sees the move.
        self.physics.bodies.propagate_modified_body_positions_to_colliders(&mut self.physics.colliders);
        let event = PerturbEvent {
            kind: armed.kind,
            object: name,
            step,
            t_s: step as f64 * super::PHYSICS_DT,
            from: centre,
            to,
        };
        tracing::debug!("{}", event.describe());
        self.perturb_events.push(event);
    }

    /// A body's box in the table plane, over every collider it has (z over its height).
    fn body_footprint(&self, h: RigidBodyHandle) -> Aabb {
        let mut out = Aabb::EMPTY;
        if let Some(b) = self.physics.bodies.get(h) {
            for c in b.colliders().iter().filter_map(|&c| self.physics.colliders.get(c)) {
                let a = c.compute_aabb();
                out.grow([a.mins.x as f64, a.mins.y as f64, a.mins.z as f64]);
                out.grow([a.maxs.x as f64, a.maxs.y as f64, a.maxs.z as f64]);
            }
        }
        out
    }
}

/// Whether two boxes are at least `margin` apart along x or y.
fn clear_in_plane(a: &Aabb, b: &Aabb, margin: f64) -> bool {
    (0..2).any(|k| a.min[k] - margin >= b.max[k] || b.min[k] - margin >= a.max[k])
}
