//! Collision checks of the arm against the scene, with parry: the arm's links (the URDF's
//! collision primitives, fingers at a given opening, and a held object's box) against obstacle
//! boxes (from sensed scene-graph boxes) and the table top. Kinematics by [`ArmModel::link_poses`].
//!
//! Limitations: no self-collision check (the arm's joint limits and top-down tasks keep links
//! apart); the base and shoulder are not checked against the table they stand on.

use parry3d::math::Pose as PPose;
use parry3d::query;
use parry3d::shape::{Cuboid, Cylinder, SharedShape};

use super::ArmModel;
use crate::math::{Aabb, Pose};
use crate::sim::convert::{from_pose, vec};
use crate::sim::robot::FINGER_JOINTS;

/// One collision shape fixed to a link.
#[derive(Clone)]
struct LinkShape {
    link: usize,
    local: Pose,
    shape: SharedShape,
    /// Checked against the table top.
    vs_table: bool,
}

/// A box the arm must not touch.
#[derive(Clone, Debug)]
pub struct Obstacle {
    /// What it is, for messages.
    pub name: String,
    /// Its box, world frame.
    pub aabb: Aabb,
}

/// The arm's collision model and the scene's obstacles.
#[derive(Clone)]
pub struct CollisionModel {
    arm: ArmModel,
    links: Vec<LinkShape>,
    obstacles: Vec<(Obstacle, SharedShape, PPose)>,
    /// Margin added to every obstacle, metres.
    pub margin: f64,
}

fn urdf_shape(g: &urdf_rs::Geometry) -> Option<(SharedShape, Pose)> {
    match g {
        urdf_rs::Geometry::Box { size } => Some((
            SharedShape::cuboid(0.5 * size[0] as f32, 0.5 * size[1] as f32, 0.5 * size[2] as f32),
            Pose::identity(),
        )),
        // URDF cylinders run along z; parry's along y.
        urdf_rs::Geometry::Cylinder { radius, length } => Some((
            SharedShape::new(Cylinder::new(0.5 * *length as f32, *radius as f32)),
            Pose::from_parts(
                nalgebra::Translation3::identity(),
                nalgebra::UnitQuaternion::from_axis_angle(&nalgebra::Vector3::x_axis(), std::f64::consts::FRAC_PI_2),
            ),
        )),
        urdf_rs::Geometry::Sphere { radius } => Some((SharedShape::ball(*radius as f32), Pose::identity())),
        _ => None,
    }
}

fn origin(o: &urdf_rs::Pose) -> Pose {
    Pose::from_parts(
        nalgebra::Translation3::new(o.xyz[0], o.xyz[1], o.xyz[2]),
        nalgebra::UnitQuaternion::from_euler_angles(o.rpy[0], o.rpy[1], o.rpy[2]),
    )
}

impl CollisionModel {
    /// The arm's shapes from its URDF, fingers at `finger_m` each from the centre line.
    pub fn new(arm: &ArmModel, urdf: &urdf_rs::Robot, finger_m: f64) -> CollisionModel {
        let names: Vec<String> = arm.link_poses(&[0.0; 6]).iter().map(|(n, _)| n.to_string()).collect();
        let gripper = names.len() - 1;
        let mut links = Vec::new();
        for (i, name) in names.iter().enumerate() {
            let Some(l) = urdf.links.iter().find(|l| &l.name == name) else { continue };
            for c in &l.collision {
                if let Some((shape, fix)) = urdf_shape(&c.geometry) {
                    links.push(LinkShape { link: i, local: origin(&c.origin) * fix, shape, vs_table: i >= 2 });
                }
            }
        }
        // Fingers ride on the gripper link along ±y.
        for (k, jname) in FINGER_JOINTS.iter().enumerate() {
            let Some(j) = urdf.joints.iter().find(|j| j.name == *jname) else { continue };
            let Some(l) = urdf.links.iter().find(|l| l.name == j.child.link) else { continue };
            let sign = if k == 0 { 1.0 } else { -1.0 };
            let slide = Pose::translation(0.0, sign * finger_m, 0.0);
            for c in &l.collision {
                if let Some((shape, fix)) = urdf_shape(&c.geometry) {
                    links.push(LinkShape {
                        link: gripper,
                        local: origin(&j.origin) * slide * origin(&c.origin) * fix,
                        shape,
                        vs_table: true,
                    });
                }
            }
        }
        CollisionModel { arm: arm.clone(), links, obstacles: Vec::new(), margin: 0.005 }
    }

    /// Adds an obstacle box.
    pub fn add_obstacle(&mut self, o: Obstacle) {
        let e = o.aabb.extents();
        let c = o.aabb.center();
        let m = self.margin;
        let shape = SharedShape::new(Cuboid::new(vec([0.5 * e[0] + m, 0.5 * e[1] + m, 0.5 * e[2] + m])));
        let pose = from_pose(&Pose::translation(c[0], c[1], c[2]));
        self.obstacles.push((o, shape, pose));
    }

    /// Attaches a held object to the gripper: a box of these half-extents, centred `below_tcp_m`
    /// under the tool centre point. It is checked against the obstacles and the table.
    pub fn attach_box(&mut self, half_extents: [f64; 3], below_tcp_m: f64) {
        let gripper = self.arm.link_poses(&[0.0; 6]).len() - 1;
        let tcp_in_gripper = self.arm.tool();
        // The tool's z points down, out of the gripper: "below" is along its +z.
        let local = tcp_in_gripper * Pose::translation(0.0, 0.0, below_tcp_m);
        let shape = SharedShape::new(Cuboid::new(vec(half_extents)));
        self.links.push(LinkShape { link: gripper, local, shape, vs_table: true });
    }

    /// Adds the table top (a slab under z = 0) as an obstacle for the links that can reach it.
    pub fn add_table(&mut self, x: [f64; 2], y: [f64; 2]) {
        self.add_obstacle(Obstacle {
            name: "table".into(),
            aabb: Aabb { min: [x[0], y[0], -0.05], max: [x[1], y[1], -self.margin] },
        });
    }

    /// The first obstacle a configuration touches, with the link index, if any.
    pub fn first_contact(&self, q: &[f64; 6]) -> Option<(usize, &str)> {
        let poses = self.arm.link_poses(q);
        for s in &self.links {
            let p = from_pose(&(poses[s.link].1 * s.local));
            for (o, shape, op) in &self.obstacles {
                if o.name == "table" && !s.vs_table {
                    continue;
                }
                if query::intersection_test(&p, s.shape.as_ref(), op, shape.as_ref())
                    .map(|r| r.intersecting)
                    .unwrap_or(true)
                {
                    return Some((s.link, &o.name));
                }
            }
        }
        None
    }

    /// Whether a configuration is clear of every obstacle.
    pub fn is_free(&self, q: &[f64; 6]) -> bool {
        self.first_contact(q).is_none()
    }
}
