//! The arm's kinematic chain read from its URDF: forward kinematics and the geometric Jacobian
//! of the tool centre point, both pure functions of the six joint angles.

use nalgebra::{Matrix6, Translation3, UnitQuaternion, Vector3};

use super::ActError;
use crate::math::Pose;
use crate::sim::robot::{ARM_JOINTS, GRIPPER_LINK, TCP_OFFSET_M};

#[derive(Clone, Debug)]
struct ChainJoint {
    origin: Pose,
    /// Index into q for a revolute joint; None for fixed.
    dof: Option<usize>,
    axis: Vector3<f64>,
    /// The link this joint moves.
    child: String,
}

/// The serial chain from the base to the tool centre point.
#[derive(Clone, Debug)]
pub struct ArmModel {
    chain: Vec<ChainJoint>,
    tool: Pose,
    /// Joint limits, radians, `[lower, upper]` per joint.
    pub limits: [[f64; 2]; 6],
    /// The chain's root link (the fixed base).
    pub root: String,
}

fn origin_pose(o: &urdf_rs::Pose) -> Pose {
    Pose::from_parts(
        Translation3::new(o.xyz[0], o.xyz[1], o.xyz[2]),
        UnitQuaternion::from_euler_angles(o.rpy[0], o.rpy[1], o.rpy[2]),
    )
}

impl ArmModel {
    /// Builds the chain from the URDF: the joints from the root to the gripper link, of which
    /// the six named in [`ARM_JOINTS`] move.
    pub fn from_urdf(robot: &urdf_rs::Robot) -> Result<ArmModel, ActError> {
        let mut chain = Vec::new();
        let mut link = GRIPPER_LINK.to_string();
        let mut limits = [[0.0; 2]; 6];
        while let Some(j) = robot.joints.iter().find(|j| j.child.link == link) {
            let dof = ARM_JOINTS.iter().position(|n| *n == j.name);
            match (&j.joint_type, dof) {
                (urdf_rs::JointType::Revolute, Some(i)) => limits[i] = [j.limit.lower, j.limit.upper],
                (urdf_rs::JointType::Fixed, None) => {}
                (t, _) => {
                    return Err(ActError::Model(format!(
                        "joint `{}` ({t:?}) between base and gripper is not one of the six arm joints",
                        j.name
                    )));
                }
            }
            let axis = Vector3::new(j.axis.xyz[0], j.axis.xyz[1], j.axis.xyz[2]).normalize();
            chain.push(ChainJoint { origin: origin_pose(&j.origin), dof, axis, child: j.child.link.clone() });
            link = j.parent.link.clone();
        }
        chain.reverse();
        let root = link;
        let found: Vec<usize> = chain.iter().filter_map(|c| c.dof).collect();
        if found != [0, 1, 2, 3, 4, 5] {
            return Err(ActError::Model(format!(
                "expected the joints {ARM_JOINTS:?} in order from the base to `{GRIPPER_LINK}`"
            )));
        }
        Ok(ArmModel { chain, tool: Pose::translation(0.0, 0.0, TCP_OFFSET_M), limits, root })
    }

    /// The built-in arm's model.
    pub fn builtin() -> ArmModel {
        let robot = urdf_rs::read_from_string(crate::sim::robot::BUILTIN_URDF).expect("the built-in URDF parses");
        ArmModel::from_urdf(&robot).expect("the built-in URDF is a 6-DOF chain")
    }

    /// The tool centre point in the last link's (the gripper's) frame.
    pub fn tool(&self) -> Pose {
        self.tool
    }

    /// Forward kinematics: the tool centre point's pose at `q`.
    pub fn fk(&self, q: &[f64; 6]) -> Pose {
        let mut t = Pose::identity();
        for c in &self.chain {
            t *= c.origin;
            if let Some(i) = c.dof {
                t *= UnitQuaternion::from_axis_angle(&nalgebra::Unit::new_unchecked(c.axis), q[i]);
            }
        }
        t * self.tool
    }

    /// Every link of the chain with its pose at `q`, root first, the gripper link last.
    pub fn link_poses(&self, q: &[f64; 6]) -> Vec<(&str, Pose)> {
        let mut out = Vec::with_capacity(self.chain.len() + 1);
        let mut t = Pose::identity();
        out.push((self.root.as_str(), t));
        for c in &self.chain {
            t *= c.origin;
            if let Some(i) = c.dof {
                t *= UnitQuaternion::from_axis_angle(&nalgebra::Unit::new_unchecked(c.axis), q[i]);
            }
            out.push((c.child.as_str(), t));
        }
        out
    }

    /// The tool centre point's pose and the 6x6 geometric Jacobian (rows: linear, angular; world frame).
    pub fn fk_jacobian(&self, q: &[f64; 6]) -> (Pose, Matrix6<f64>) {
        let mut t = Pose::identity();
        let mut axes = [(Vector3::zeros(), Vector3::zeros()); 6];
        for c in &self.chain {
            t *= c.origin;
            if let Some(i) = c.dof {
                axes[i] = (t.translation.vector, t.rotation * c.axis);
                t *= UnitQuaternion::from_axis_angle(&nalgebra::Unit::new_unchecked(c.axis), q[i]);
            }
        }
        let tcp = t * self.tool;
        let p = tcp.translation.vector;
        let mut j = Matrix6::zeros();
        for (i, (o, z)) in axes.iter().enumerate() {
            let lin = z.cross(&(p - o));
            j.fixed_view_mut::<3, 1>(0, i).copy_from(&lin);
            j.fixed_view_mut::<3, 1>(3, i).copy_from(z);
        }
        (tcp, j)
    }
}
