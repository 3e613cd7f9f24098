//! The world described for another simulator: every non-arm body with its shapes, mass and
//! current pose, the joints between object bodies with their drives, and the arm's motors.
//! `benches/peers.rs` writes it so that MuJoCo and PyBullet step the same scene as bbsea.
//! Not carried: how a pair's friction is combined (rapier averages the two coefficients; MuJoCo
//! takes the larger, Bullet multiplies them) and rapier's contact softness.

use serde::Serialize;

use super::objects::{JointGeom, ShapeGeom};
use super::robot;
use super::spec::ObjectKind;
use super::world::{self, PHYSICS_DT, World};
use crate::math::{Pose, Vec3};

/// A scene as another simulator needs it.
#[derive(Clone, Debug, Serialize)]
pub struct SceneExport {
    /// The scene's name.
    pub scene: String,
    /// Physics step, seconds.
    pub dt: f64,
    /// Gravity, m/s².
    pub gravity: [f64; 3],
    /// The arm.
    pub arm: ArmExport,
    /// Every rigid body but the arm's links; a joint's parent comes before its child.
    pub bodies: Vec<BodyExport>,
    /// Joints between object bodies.
    pub joints: Vec<JointExport>,
}

/// The arm: its URDF, its joints and how its motors hold them.
#[derive(Clone, Debug, Serialize)]
pub struct ArmExport {
    /// The URDF file the world loaded (the caller says where it wrote it).
    pub urdf: String,
    /// The six arm joints, base to wrist.
    pub joints: Vec<String>,
    /// The two finger joints (prismatic, moving as one).
    pub fingers: Vec<String>,
    /// The motors' current set-point, radians.
    pub home: [f64; 6],
    /// Each finger's opening, metres.
    pub finger_open_m: f64,
    /// The link the tool centre point rides on.
    pub gripper_link: String,
    /// The tool centre point, along the gripper link's z, metres.
    pub tcp_offset_m: f64,
    /// Friction of the links.
    pub friction: f64,
    /// Friction of the finger pads.
    pub finger_friction: f64,
    /// The joint motors.
    pub motor: MotorExport,
    /// The finger motors.
    pub finger_motor: MotorExport,
}

/// A PD motor.
#[derive(Clone, Debug, Serialize)]
pub struct MotorExport {
    /// Stiffness (1/s² when acceleration-based, N/m or N·m/rad when force-based).
    pub stiffness: f64,
    /// Damping, likewise.
    pub damping: f64,
    /// `acceleration` or `force`.
    pub kind: &'static str,
    /// The force bound, if any.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_force: Option<f64>,
}

/// One rigid body.
#[derive(Clone, Debug, Serialize)]
pub struct BodyExport {
    /// What it is ("table", "red block", "drawer #1").
    pub name: String,
    /// Fixed in the world.
    pub fixed: bool,
    /// Mass, kg (0 when fixed).
    pub mass: f64,
    /// Friction coefficient of its colliders.
    pub friction: f64,
    /// Its frame's origin in the world, metres.
    pub position: [f64; 3],
    /// Its frame's orientation, w first.
    pub quaternion_wxyz: [f64; 4],
    /// Its shapes, in its frame.
    pub colliders: Vec<ColliderExport>,
}

/// One shape of a body. Cylinders run along their own z axis.
#[derive(Clone, Debug, Serialize)]
#[serde(tag = "shape", rename_all = "lowercase")]
pub enum ColliderExport {
    /// A box.
    Box {
        /// Half-extents, metres.
        half_extents: [f64; 3],
        /// In the body's frame.
        position: [f64; 3],
        /// In the body's frame, w first.
        quaternion_wxyz: [f64; 4],
    },
    /// A cylinder along its z axis.
    Cylinder {
        /// Radius, metres.
        radius: f64,
        /// Half its length, metres.
        half_height: f64,
        /// In the body's frame.
        position: [f64; 3],
        /// In the body's frame, w first.
        quaternion_wxyz: [f64; 4],
    },
}

/// A joint between two bodies of one object.
#[derive(Clone, Debug, Serialize)]
pub struct JointExport {
    /// `slide` or `hinge`.
    #[serde(rename = "type")]
    pub kind: &'static str,
    /// Index of the parent body in [`SceneExport::bodies`].
    pub parent: usize,
    /// Index of the child body.
    pub child: usize,
    /// Unit axis, parent frame.
    pub axis: [f64; 3],
    /// A point of the axis (a slide's: the child's origin at rest), parent frame.
    pub anchor: [f64; 3],
    /// Limits relative to rest, metres or radians.
    pub limits: [f64; 2],
    /// The joint's current coordinate (the child's pose already includes it).
    pub value: f64,
    /// What drives it.
    pub drive: DriveExport,
}

/// A joint's drive.
#[derive(Clone, Debug, Serialize)]
#[serde(tag = "kind", rename_all = "lowercase")]
pub enum DriveExport {
    /// A velocity motor to zero with a bounded force: the joint stays where it is left.
    Friction {
        /// N or N·m.
        max_force: f64,
    },
    /// A velocity motor with a bounded force (a released catapult arm swinging up).
    Velocity {
        /// rad/s or m/s.
        speed: f64,
        /// N or N·m.
        max_force: f64,
    },
    /// A PD spring to `target`.
    Spring {
        /// Rest coordinate.
        target: f64,
        /// Stiffness.
        stiffness: f64,
        /// Damping.
        damping: f64,
        /// `force` (N/m) or `acceleration` (1/s²).
        model: &'static str,
        /// Force bound, if any.
        #[serde(skip_serializing_if = "Option::is_none")]
        max_force: Option<f64>,
    },
}

fn parts(p: &Pose) -> ([f64; 3], [f64; 4]) {
    let t = p.translation.vector;
    let q = p.rotation;
    ([t.x, t.y, t.z], [q.w, q.i, q.j, q.k])
}

impl World {
    /// The scene as another simulator needs it, as it is now; `urdf` names the arm's URDF file.
    pub fn export(&self, urdf: &str) -> SceneExport {
        let mut bodies = Vec::new();
        let t = &self.spec().table;
        bodies.push(BodyExport {
            name: "table".into(),
            fixed: true,
            mass: 0.0,
            friction: world::TABLE_FRICTION as f64,
            position: [0.5 * (t.x_range[0] + t.x_range[1]), 0.5 * (t.y_range[0] + t.y_range[1]), -0.5 * t.thickness],
            quaternion_wxyz: [1.0, 0.0, 0.0, 0.0],
            colliders: vec![ColliderExport::Box {
                half_extents: [
                    0.5 * (t.x_range[1] - t.x_range[0]),
                    0.5 * (t.y_range[1] - t.y_range[0]),
                    0.5 * t.thickness,
                ],
                position: [0.0; 3],
                quaternion_wxyz: [1.0, 0.0, 0.0, 0.0],
            }],
        });
        let mut joints = Vec::new();
        for (index, o) in self.objects.iter().enumerate() {
            let released = self.catapults.iter().any(|c| c.object == index && !c.latched);
            let first = bodies.len();
            for (bi, (b, &h)) in o.geom.bodies.iter().zip(&o.bodies).enumerate() {
                let colliders = b
                    .colliders
                    .iter()
                    .map(|c| {
                        let (position, quaternion_wxyz) = parts(&c.pose);
                        match c.shape {
                            ShapeGeom::Cuboid(half_extents) => {
                                ColliderExport::Box { half_extents, position, quaternion_wxyz }
                            }
                            ShapeGeom::CylinderZ { half_height, radius } => {
                                ColliderExport::Cylinder { radius, half_height, position, quaternion_wxyz }
                            }
                            ShapeGeom::CylinderY { half_height, radius } => {
                                // z turned onto y: −90° about x.
                                let turn = nalgebra::UnitQuaternion::from_axis_angle(
                                    &Vec3::x_axis(),
                                    -std::f64::consts::FRAC_PI_2,
                                );
                                let (position, quaternion_wxyz) = parts(&(c.pose * turn));
                                ColliderExport::Cylinder { radius, half_height, position, quaternion_wxyz }
                            }
                        }
                    })
                    .collect();
                let (position, quaternion_wxyz) = parts(&self.body_pose(h));
                bodies.push(BodyExport {
                    name: if bi == 0 { o.name.clone() } else { format!("{} #{bi}", o.name) },
                    fixed: b.fixed,
                    mass: if b.fixed { 0.0 } else { b.mass },
                    friction: world::OBJECT_FRICTION as f64,
                    position,
                    quaternion_wxyz,
                    colliders,
                });
            }
            for j in &o.geom.joints {
                joints.push(self.joint_export(o.kind, &o.geom, &o.bodies, first, j, released));
            }
        }
        let motor = |stiffness: f32, damping: f32, kind, max_force| MotorExport {
            stiffness: stiffness as f64,
            damping: damping as f64,
            kind,
            max_force,
        };
        SceneExport {
            scene: self.spec().name.clone(),
            dt: PHYSICS_DT,
            gravity: [0.0, 0.0, -9.81],
            arm: ArmExport {
                urdf: urdf.to_string(),
                joints: robot::ARM_JOINTS.iter().map(|s| s.to_string()).collect(),
                fingers: robot::FINGER_JOINTS.iter().map(|s| s.to_string()).collect(),
                home: self.arm_target_q(),
                finger_open_m: robot::FINGER_OPEN_M,
                gripper_link: robot::GRIPPER_LINK.into(),
                tcp_offset_m: robot::TCP_OFFSET_M,
                friction: robot::ARM_FRICTION as f64,
                finger_friction: robot::FINGER_FRICTION as f64,
                motor: motor(robot::ARM_STIFFNESS, robot::ARM_DAMPING, "acceleration", None),
                finger_motor: motor(
                    robot::FINGER_STIFFNESS,
                    robot::FINGER_DAMPING,
                    "force",
                    Some(robot::FINGER_MAX_FORCE_N),
                ),
            },
            bodies,
            joints,
        }
    }

    fn joint_export(
        &self,
        kind: ObjectKind,
        geom: &super::objects::ObjectGeom,
        handles: &[rapier3d::prelude::RigidBodyHandle],
        first: usize,
        j: &JointGeom,
        released: bool,
    ) -> JointExport {
        let rel = |b1: usize, b2: usize| self.body_pose(handles[b1]).inverse() * self.body_pose(handles[b2]);
        let rest = |b1: usize, b2: usize| geom.bodies[b1].pose.inverse() * geom.bodies[b2].pose;
        match *j {
            JointGeom::Prismatic { body1, body2, axis, limits } => {
                let axis = Vec3::from(axis).normalize();
                let anchor = rest(body1, body2).translation.vector;
                let value = (rel(body1, body2).translation.vector - anchor).dot(&axis);
                let drive = if kind == ObjectKind::Drawer {
                    DriveExport::Friction { max_force: world::DRAWER_FRICTION_N as f64 }
                } else {
                    DriveExport::Spring {
                        target: 0.0,
                        stiffness: world::BUTTON_SPRING[0] as f64,
                        damping: world::BUTTON_SPRING[1] as f64,
                        model: "force",
                        max_force: Some(world::BUTTON_SPRING[2] as f64),
                    }
                };
                JointExport {
                    kind: "slide",
                    parent: first + body1,
                    child: first + body2,
                    axis: axis.into(),
                    anchor: anchor.into(),
                    limits,
                    value,
                    drive,
                }
            }
            JointGeom::Revolute { body1, body2, axis, anchor, limits } => {
                let axis = Vec3::from(axis).normalize();
                let b1 = geom.bodies[body1].pose.translation.vector;
                // The child's turn from rest, in the parent's frame (where the axis is).
                let turn = rel(body1, body2).rotation * rest(body1, body2).rotation.inverse();
                let value = turn.scaled_axis().dot(&axis);
                let drive = if kind == ObjectKind::Cupboard {
                    DriveExport::Friction { max_force: world::DOOR_FRICTION_NM as f64 }
                } else if released {
                    DriveExport::Velocity {
                        speed: world::CATAPULT_SPEED as f64,
                        max_force: world::CATAPULT_TORQUE as f64,
                    }
                } else {
                    DriveExport::Spring {
                        target: 0.0,
                        stiffness: world::LATCH_SPRING[0] as f64,
                        damping: world::LATCH_SPRING[1] as f64,
                        model: "acceleration",
                        max_force: None,
                    }
                };
                JointExport {
                    kind: "hinge",
                    parent: first + body1,
                    child: first + body2,
                    axis: axis.into(),
                    anchor: [anchor[0] - b1.x, anchor[1] - b1.y, anchor[2] - b1.z],
                    limits,
                    value,
                    drive,
                }
            }
        }
    }
}
