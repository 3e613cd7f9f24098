//! Conversions between rapier's glam math (f32) and the crate's nalgebra boundary types (f64).

use nalgebra::{Quaternion, Translation3, UnitQuaternion};
use rapier3d::math::{Pose as RPose, Rotation, Vector};

use crate::math::Pose;

/// A rapier pose as a boundary pose.
pub fn to_pose(p: &RPose) -> Pose {
    let t = p.translation;
    let r = p.rotation;
    Pose::from_parts(
        Translation3::new(t.x as f64, t.y as f64, t.z as f64),
        UnitQuaternion::new_normalize(Quaternion::new(r.w as f64, r.x as f64, r.y as f64, r.z as f64)),
    )
}

/// A boundary pose as a rapier pose.
pub fn from_pose(p: &Pose) -> RPose {
    let t = p.translation.vector;
    let q = p.rotation.quaternion();
    RPose::from_parts(
        Vector::new(t.x as f32, t.y as f32, t.z as f32),
        Rotation::from_xyzw(q.i as f32, q.j as f32, q.k as f32, q.w as f32).normalize(),
    )
}

/// A boundary vector as a rapier vector.
pub fn vec(v: [f64; 3]) -> Vector {
    Vector::new(v[0] as f32, v[1] as f32, v[2] as f32)
}
