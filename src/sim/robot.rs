//! The arm in the rapier world: loaded from its URDF into one multibody, its six joints and two
//! fingers driven by position motors. The controller compensates gravity (the links' gravity
//! scale is 0, as a real arm's controller cancels it); contacts and grip forces are simulated.

use rapier3d::prelude::*;
use rapier3d_urdf::{UrdfLoaderOptions, UrdfMultibodyOptions, UrdfRobot};

use super::SimError;
use super::convert::to_pose;
use crate::math::Pose;

/// The built-in arm: a UR5e-like arm with a parallel-jaw gripper (assets/ur5e_gripper.urdf).
pub const BUILTIN_URDF: &str = include_str!("../../assets/ur5e_gripper.urdf");
/// The six arm joints, base to wrist.
pub const ARM_JOINTS: [&str; 6] =
    ["shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint", "wrist_1_joint", "wrist_2_joint", "wrist_3_joint"];
/// The two finger joints (each 0 = closed to [`FINGER_OPEN_M`] = open).
pub const FINGER_JOINTS: [&str; 2] = ["left_finger_joint", "right_finger_joint"];
/// The link that carries the gripper; the tool centre point is fixed in it.
pub const GRIPPER_LINK: &str = "gripper_link";
/// The tool centre point in the gripper link's frame: this far along its z axis, metres.
pub const TCP_OFFSET_M: f64 = 0.10;
/// A finger's travel: each finger's joint value when the gripper is fully open, metres.
pub const FINGER_OPEN_M: f64 = 0.0425;
/// The home configuration: gripper pointing down, 0.42 m above the table at x = 0.22, clear of
/// the top camera's view of the workspace.
pub const HOME: [f64; 6] = [0.0, -2.2, 1.9, -1.2708, -std::f64::consts::FRAC_PI_2, 0.0];

/// Friction of the arm's links (the finger pads have their own).
pub(crate) const ARM_FRICTION: f32 = 0.8;
/// Joint-space gains of the arm motors (acceleration-based: 1/s² and 1/s).
pub(crate) const ARM_STIFFNESS: f32 = 6000.0;
pub(crate) const ARM_DAMPING: f32 = 160.0;
/// Finger motors are force-based so that the grip force is bounded: N/m, N·s/m, N.
pub(crate) const FINGER_STIFFNESS: f32 = 3000.0;
pub(crate) const FINGER_DAMPING: f32 = 40.0;
/// Each finger presses with at most this force, newtons.
pub const FINGER_MAX_FORCE_N: f64 = 25.0;
/// Friction coefficient of the finger pads.
pub(crate) const FINGER_FRICTION: f32 = 1.2;

/// What the gripper is told to do.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum GripperCommand {
    /// Fingers to the open stop.
    Open,
    /// Fingers towards each other with bounded force (they stop on whatever is between them).
    Close,
    /// Each finger this many millimetres from the middle (at most the open stop): a narrower
    /// opening for a grasp among walls. Recorded as open.
    Ajar {
        /// Millimetres from the middle to each finger's inner face.
        mm: u16,
    },
}

/// Handles of the arm inside the world; they never leave `sim/`.
#[derive(Clone, Debug)]
pub(crate) struct ArmHandles {
    pub joints: [MultibodyJointHandle; 6],
    pub fingers: [MultibodyJointHandle; 2],
    pub gripper: RigidBodyHandle,
}

/// The arm's motor targets.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct ArmTargets {
    pub q: [f64; 6],
    pub qd: [f64; 6],
    pub gripper: GripperCommand,
}

/// Parses a URDF text into the plain description the kinematics also use.
pub fn parse_urdf(text: &str, what: &str) -> Result<urdf_rs::Robot, SimError> {
    urdf_rs::read_from_string(text).map_err(|e| SimError::Urdf { what: what.into(), message: e.to_string() })
}

/// Inserts the arm at the origin and sets it to `home`.
pub(crate) fn insert_arm(
    world: &mut PhysicsWorld,
    urdf: &urdf_rs::Robot,
    what: &str,
    home: &[f64; 6],
    mut user_data: impl FnMut(&str) -> u128,
) -> Result<ArmHandles, SimError> {
    let options = UrdfLoaderOptions {
        make_roots_fixed: true,
        squeeze_empty_fixed_links: false,
        collider_blueprint: ColliderBuilder::default().density(0.0).friction(ARM_FRICTION),
        ..Default::default()
    };
    let robot = UrdfRobot::from_robot(urdf, options, std::path::Path::new("."));
    let joint_names: Vec<String> = robot.joints.iter().map(|j| urdf.joints[j.urdf_joint_index].name.clone()).collect();
    let link_names: Vec<String> = robot.links.iter().map(|l| urdf.links[l.urdf_link_index].name.clone()).collect();
    let handles = robot.insert_using_multibody_joints(
        &mut world.bodies,
        &mut world.colliders,
        &mut world.multibody_joints,
        UrdfMultibodyOptions::DISABLE_SELF_CONTACTS,
    );
    let missing = |name: &str| SimError::Urdf { what: what.into(), message: format!("no joint named `{name}`") };
    let find = |name: &str| -> Result<MultibodyJointHandle, SimError> {
        joint_names.iter().position(|n| n == name).and_then(|i| handles.joints[i].joint).ok_or_else(|| missing(name))
    };
    let mut joints = [MultibodyJointHandle::invalid(); 6];
    for (slot, name) in joints.iter_mut().zip(ARM_JOINTS) {
        *slot = find(name)?;
    }
    let fingers = [find(FINGER_JOINTS[0])?, find(FINGER_JOINTS[1])?];
    let links: Vec<(String, RigidBodyHandle)> =
        link_names.iter().cloned().zip(handles.links.iter().map(|l| l.body)).collect();
    let gripper = links
        .iter()
        .find(|(n, _)| n == GRIPPER_LINK)
        .map(|(_, h)| *h)
        .ok_or_else(|| SimError::Urdf { what: what.into(), message: format!("no link named `{GRIPPER_LINK}`") })?;
    for (name, link) in link_names.iter().zip(&handles.links) {
        if let Some(rb) = world.bodies.get_mut(link.body) {
            rb.set_gravity_scale(0.0, true);
        }
        let finger = FINGER_JOINTS.iter().any(|f| f.trim_end_matches("_joint") == name);
        for c in &link.colliders {
            if let Some(col) = world.colliders.get_mut(c.handle) {
                col.user_data = user_data(name);
                if finger {
                    col.set_friction(FINGER_FRICTION);
                }
            }
        }
    }
    // The fingers move as one, like a real parallel gripper's linkage: right = left.
    let ids = fingers.map(|h| world.multibody_joints.get(h).map(|(_, id)| id));
    if let (Some(l), Some(r)) = (ids[0], ids[1])
        && let Some((mb, _)) = world.multibody_joints.get_mut(fingers[0])
    {
        mb.add_dof_coupling(MultibodyDofCoupling {
            link1: l,
            dof1: 0,
            axis1: 0,
            link2: r,
            dof2: 0,
            axis2: 0,
            coeff: 1.0,
            offset: 0.0,
        });
    }
    let arm = ArmHandles { joints, fingers, gripper };
    set_configuration(world, &arm, home, FINGER_OPEN_M);
    apply_targets(world, &arm, &ArmTargets { q: *home, qd: [0.0; 6], gripper: GripperCommand::Open });
    Ok(arm)
}

/// Teleports the arm to `q` with open fingers (reset only; it is not a motion).
pub(crate) fn set_configuration(world: &mut PhysicsWorld, arm: &ArmHandles, q: &[f64; 6], finger: f64) {
    let Some((mb, _)) = world.multibody_joints.get_mut(arm.joints[0]) else { return };
    let mut disp = vec![0.0f32; mb.ndofs()];
    let targets = q.iter().map(|v| *v as f32).chain([finger as f32; 2]);
    let handles = arm.joints.iter().chain(&arm.fingers);
    let mut slots = Vec::new();
    for (h, target) in handles.zip(targets) {
        if let Some((mb, link_id)) = world.multibody_joints.get(*h)
            && let Some(link) = mb.link(link_id)
        {
            let revolute = link.joint.data.locked_axes.contains(JointAxesMask::LIN_X);
            let now = if revolute { link.joint.coords()[3] } else { link.joint.coords()[0] };
            slots.push((link.assembly_id(), target - now));
        }
    }
    let Some((mb, _)) = world.multibody_joints.get_mut(arm.joints[0]) else { return };
    for (i, d) in slots {
        disp[i] = d;
    }
    mb.apply_displacements(&disp);
    mb.generalized_velocity_mut().fill(0.0);
    mb.forward_kinematics(&world.bodies, false);
    mb.update_rigid_bodies(&mut world.bodies, true);
}

/// Sets every motor's target, waking the arm (a multibody at rest sleeps, and new motor
/// targets alone do not wake it).
pub(crate) fn apply_targets(world: &mut PhysicsWorld, arm: &ArmHandles, t: &ArmTargets) {
    world.wake_up(arm.gripper, true);
    for (i, h) in arm.joints.iter().enumerate() {
        if let Some((mb, link_id)) = world.multibody_joints.get_mut(*h)
            && let Some(link) = mb.link_mut(link_id)
        {
            link.joint.data.set_motor_model(JointAxis::AngX, MotorModel::AccelerationBased);
            link.joint.data.set_motor(JointAxis::AngX, t.q[i] as f32, t.qd[i] as f32, ARM_STIFFNESS, ARM_DAMPING);
        }
    }
    let target = match t.gripper {
        GripperCommand::Open => FINGER_OPEN_M as f32,
        GripperCommand::Ajar { mm } => (f64::from(mm) / 1000.0).min(FINGER_OPEN_M) as f32,
        // Past the closed stop, so the motor keeps squeezing at its force bound.
        GripperCommand::Close => -0.02,
    };
    for h in &arm.fingers {
        if let Some((mb, link_id)) = world.multibody_joints.get_mut(*h)
            && let Some(link) = mb.link_mut(link_id)
        {
            link.joint.data.set_motor_model(JointAxis::LinX, MotorModel::ForceBased);
            link.joint.data.set_motor(JointAxis::LinX, target, 0.0, FINGER_STIFFNESS, FINGER_DAMPING);
            link.joint.data.set_motor_max_force(JointAxis::LinX, FINGER_MAX_FORCE_N as f32);
        }
    }
}

/// The joint value (angle or slide) of one multibody joint.
pub(crate) fn joint_value(world: &PhysicsWorld, h: MultibodyJointHandle) -> f64 {
    world
        .multibody_joints
        .get(h)
        .and_then(|(mb, id)| mb.link(id))
        .map(|l| {
            let revolute = l.joint.data.locked_axes.contains(JointAxesMask::LIN_X);
            if revolute { l.joint.coords()[3] as f64 } else { l.joint.coords()[0] as f64 }
        })
        .unwrap_or(0.0)
}

/// The tool centre point's pose, from the gripper link's simulated pose.
pub(crate) fn tcp_pose(world: &PhysicsWorld, arm: &ArmHandles) -> Pose {
    let g = world.bodies.get(arm.gripper).map(|b| to_pose(b.position())).unwrap_or_else(Pose::identity);
    g * Pose::translation(0.0, 0.0, TCP_OFFSET_M)
}
