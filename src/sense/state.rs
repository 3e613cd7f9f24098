//! Object states from sensed geometry (the paper's STATE_DICT): a drawer is open when its tray's
//! points reach past its cabinet's front; a catapult is triggered when its arm's points rise
//! above its base; a cupboard is open when its door's points stand out of its cabinet's box.
//! Joint values are never read.

use serde::Serialize;

use super::PartCloud;
use crate::sim::{ObjectId, PartKind};

/// A tray reaching this far past the cabinet front makes the drawer open, metres.
const DRAWER_OPEN_M: f64 = 0.03;
/// A door reaching this far out of the cabinet's box makes the cupboard open, metres.
const DOOR_OPEN_M: f64 = 0.03;
/// An arm rising this far above the base top makes the catapult triggered, metres.
const CATAPULT_RAISED_M: f64 = 0.05;

/// The state of an articulated object, in the paper's words.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum ObjectState {
    /// A drawer pulled out, a cupboard's door swung open.
    Open,
    /// A drawer pushed in, a cupboard's door shut.
    Closed,
    /// A catapult whose arm has been released.
    Triggered,
    /// A catapult still latched.
    NotTriggered,
}

impl ObjectState {
    /// The words of the scene-graph text.
    pub fn words(self) -> &'static str {
        match self {
            ObjectState::Open => "open",
            ObjectState::Closed => "closed",
            ObjectState::Triggered => "triggered",
            ObjectState::NotTriggered => "not triggered",
        }
    }
}

fn centroid(points: &[[f32; 3]]) -> [f64; 3] {
    let n = points.len().max(1) as f64;
    let mut c = [0.0; 3];
    for p in points {
        for k in 0..3 {
            c[k] += p[k] as f64 / n;
        }
    }
    c
}

/// Detects the state of every drawer and catapult whose parts were seen.
pub fn detect_states(clouds: &[PartCloud]) -> Vec<(ObjectId, ObjectState)> {
    let mut objects: Vec<ObjectId> = clouds.iter().map(|c| c.object).collect();
    objects.dedup();
    let mut out = Vec::new();
    for id in objects {
        let part = |k: PartKind| clouds.iter().find(|c| c.object == id && c.part == k && !c.points.is_empty());
        if let (Some(housing), Some(door)) = (part(PartKind::Housing), part(PartKind::Door)) {
            let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
            for p in &housing.points {
                for k in 0..2 {
                    lo[k] = lo[k].min(p[k] as f64);
                    hi[k] = hi[k].max(p[k] as f64);
                }
            }
            let out_by = door
                .points
                .iter()
                .map(|p| (0..2).map(|k| (lo[k] - p[k] as f64).max(p[k] as f64 - hi[k])).fold(0.0, f64::max))
                .fold(0.0, f64::max);
            out.push((id, if out_by > DOOR_OPEN_M { ObjectState::Open } else { ObjectState::Closed }));
        } else if let (Some(housing), Some(handle)) = (part(PartKind::Housing), part(PartKind::Handle)) {
            // The pull direction: from the cabinet's centre towards its handle, on the table plane.
            let (hc, gc) = (centroid(&housing.points), centroid(&handle.points));
            let (ax, ay) = (gc[0] - hc[0], gc[1] - hc[1]);
            let norm = (ax * ax + ay * ay).sqrt().max(1e-9);
            let along = |p: &[f32; 3]| (p[0] as f64 * ax + p[1] as f64 * ay) / norm;
            let front = housing.points.iter().map(along).fold(f64::NEG_INFINITY, f64::max);
            let reach = part(PartKind::Tray).map(|t| t.points.iter().map(along).fold(f64::NEG_INFINITY, f64::max));
            let open = reach.is_some_and(|r| r - front > DRAWER_OPEN_M);
            out.push((id, if open { ObjectState::Open } else { ObjectState::Closed }));
        } else if let Some(base) = part(PartKind::Base) {
            let top = base.points.iter().map(|p| p[2] as f64).fold(f64::NEG_INFINITY, f64::max);
            let arm_top =
                part(PartKind::Arm).map(|a| a.points.iter().map(|p| p[2] as f64).fold(f64::NEG_INFINITY, f64::max));
            let raised = arm_top.is_some_and(|z| z - top > CATAPULT_RAISED_M);
            out.push((id, if raised { ObjectState::Triggered } else { ObjectState::NotTriggered }));
        }
    }
    out
}
