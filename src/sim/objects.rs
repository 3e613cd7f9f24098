//! The geometry of every object kind, as plain data in the object's own frame: bodies, their
//! colliders (each with the part it belongs to, for the segmentation) and the joints between them.
//!
//! Frame of an object: origin at the centre of its outer box at rest, x along its length, z up.
//! A drawer opens towards its local -x; a catapult throws towards its local +x.

use nalgebra::{Translation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

use super::layout::Placement;
use super::spec::{Color, ObjectKind, ObjectSpec};
use crate::math::Pose;

/// How far a drawer slides out when fully open, metres.
pub const DRAWER_TRAVEL_M: f64 = 0.15;
/// How far the drawer handle's bar stands off the drawer front, metres.
const HANDLE_STANDOFF_M: f64 = 0.065;
/// Wall thickness of bowls, bins and the cabinet, metres.
const WALL_M: f64 = 0.008;
/// The catapult arm's released angle limit, radians.
pub const CATAPULT_ARM_MAX_RAD: f64 = 1.9;
/// How far a cupboard's door swings open, radians.
pub const DOOR_MAX_RAD: f64 = 1.75;
/// How far the catapult button travels down, metres.
pub const BUTTON_TRAVEL_M: f64 = 0.012;

/// Which part of an object a collider belongs to; the renderer's segmentation labels parts.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PartKind {
    /// The object itself (a block, a bowl, the stick...).
    Body,
    /// A drawer's fixed cabinet.
    Housing,
    /// A drawer's sliding tray.
    Tray,
    /// A drawer's or a cupboard's handle (node `<name> handle`).
    Handle,
    /// A cupboard's hinged door.
    Door,
    /// A catapult's fixed base.
    Base,
    /// A catapult's swinging arm.
    Arm,
    /// A catapult's button (node `<name> button`).
    Button,
}

impl PartKind {
    /// The scene-graph node a part belongs to, given its object's name.
    pub fn node_name(self, object: &str) -> String {
        match self {
            PartKind::Handle => format!("{object} handle"),
            PartKind::Button => format!("{object} button"),
            _ => object.to_string(),
        }
    }
}

/// A primitive shape in its body's frame.
#[derive(Clone, Copy, Debug)]
pub enum ShapeGeom {
    /// A box with these half-extents.
    Cuboid([f64; 3]),
    /// A cylinder along the body's z axis.
    CylinderZ {
        /// Half its length.
        half_height: f64,
        /// Its radius.
        radius: f64,
    },
    /// A cylinder along the body's y axis (wheels).
    CylinderY {
        /// Half its length.
        half_height: f64,
        /// Its radius.
        radius: f64,
    },
}

/// One collider of a body.
#[derive(Clone, Debug)]
pub struct ColliderGeom {
    /// Its shape.
    pub shape: ShapeGeom,
    /// Where it sits in the body's frame.
    pub pose: Pose,
    /// The part it belongs to.
    pub part: PartKind,
    /// Its colour, linear RGB.
    pub rgb: [f32; 3],
}

/// One rigid body of an object.
#[derive(Clone, Debug)]
pub struct BodyGeom {
    /// Fixed to the table, or free.
    pub fixed: bool,
    /// Mass in kg (dynamic bodies).
    pub mass: f64,
    /// The body's frame in the object's frame.
    pub pose: Pose,
    /// Its colliders.
    pub colliders: Vec<ColliderGeom>,
}

/// A joint between two bodies of one object (indices into [`ObjectGeom::bodies`]).
#[derive(Clone, Debug)]
pub enum JointGeom {
    /// The drawer slide: body2 moves along `axis` (object frame) within `[0, travel]`.
    Prismatic {
        /// The fixed body.
        body1: usize,
        /// The sliding body.
        body2: usize,
        /// Direction of positive travel, object frame.
        axis: [f64; 3],
        /// Limits, metres.
        limits: [f64; 2],
    },
    /// A hinge: body2 turns about `axis` through `anchor` (object frame) within `limits`.
    Revolute {
        /// The fixed body.
        body1: usize,
        /// The turning body.
        body2: usize,
        /// Hinge axis, object frame.
        axis: [f64; 3],
        /// A point on the axis, object frame.
        anchor: [f64; 3],
        /// Limits, radians.
        limits: [f64; 2],
    },
}

/// Everything the world inserts for one object.
#[derive(Clone, Debug)]
pub struct ObjectGeom {
    /// Its bodies; the first is the object's main body.
    pub bodies: Vec<BodyGeom>,
    /// Its joints.
    pub joints: Vec<JointGeom>,
}

fn at(x: f64, y: f64, z: f64) -> Pose {
    Pose::from_parts(Translation3::new(x, y, z), UnitQuaternion::identity())
}

fn cuboid(size: [f64; 3], pose: Pose, part: PartKind, rgb: [f32; 3]) -> ColliderGeom {
    ColliderGeom { shape: ShapeGeom::Cuboid(size.map(|s| 0.5 * s)), pose, part, rgb }
}

fn shade(rgb: [f32; 3], k: f32) -> [f32; 3] {
    rgb.map(|c| (c * k).min(1.0))
}

/// The geometry of an object as its spec gives it.
pub fn object_geom(o: &ObjectSpec) -> ObjectGeom {
    let size = o.size();
    let [sx, sy, sz] = size;
    let rgb = o.color.rgb();
    let body = |colliders: Vec<ColliderGeom>| BodyGeom {
        fixed: o.kind.is_fixed(),
        mass: o.mass(),
        pose: Pose::identity(),
        colliders,
    };
    let one = |colliders| ObjectGeom { bodies: vec![body(colliders)], joints: vec![] };
    let b = PartKind::Body;
    match o.kind {
        ObjectKind::Block | ObjectKind::Stick | ObjectKind::Sticker | ObjectKind::Line => {
            one(vec![cuboid(size, Pose::identity(), b, rgb)])
        }
        ObjectKind::Plate => one(vec![ColliderGeom {
            shape: ShapeGeom::CylinderZ { half_height: 0.5 * sz, radius: 0.5 * sx.min(sy) },
            pose: Pose::identity(),
            part: b,
            rgb,
        }]),
        ObjectKind::Bowl => {
            let r = 0.5 * sx.min(sy);
            let floor = 0.01;
            let mut c = vec![ColliderGeom {
                shape: ShapeGeom::CylinderZ { half_height: 0.5 * floor, radius: r - WALL_M },
                pose: at(0.0, 0.0, -0.5 * sz + 0.5 * floor),
                part: b,
                rgb,
            }];
            let n = 16;
            let seg = 2.0 * std::f64::consts::PI * (r - 0.5 * WALL_M) / n as f64 * 1.08;
            for k in 0..n {
                let a = 2.0 * std::f64::consts::PI * k as f64 / n as f64;
                let rm = r - 0.5 * WALL_M;
                // Walls stand on the floor disc, not on the table: one contact manifold for the bowl.
                let pose = Pose::from_parts(
                    Translation3::new(rm * a.cos(), rm * a.sin(), 0.5 * floor),
                    UnitQuaternion::from_axis_angle(&Vector3::z_axis(), a),
                );
                c.push(cuboid([WALL_M, seg, sz - floor], pose, b, rgb));
            }
            one(c)
        }
        ObjectKind::Bin => {
            let w = WALL_M;
            // Walls stand on the bottom plate, so only the plate touches the table.
            let (wz, wh) = (0.5 * w, sz - w);
            one(vec![
                cuboid([sx, sy, w], at(0.0, 0.0, -0.5 * sz + 0.5 * w), b, rgb),
                cuboid([w, sy, wh], at(0.5 * (sx - w), 0.0, wz), b, rgb),
                cuboid([w, sy, wh], at(-0.5 * (sx - w), 0.0, wz), b, rgb),
                cuboid([sx - 2.0 * w, w, wh], at(0.0, 0.5 * (sy - w), wz), b, rgb),
                cuboid([sx - 2.0 * w, w, wh], at(0.0, -0.5 * (sy - w), wz), b, rgb),
            ])
        }
        ObjectKind::AirplaneToy => {
            let fz = -0.5 * sz + 0.012;
            one(vec![
                cuboid([sx, 0.024, 0.024], at(0.0, 0.0, fz), b, rgb),
                cuboid([0.035, sy, 0.006], at(0.005, 0.0, fz), b, rgb),
                cuboid([0.02, 0.05, 0.005], at(-0.5 * sx + 0.012, 0.0, fz), b, rgb),
                cuboid([0.02, 0.005, sz - 0.024], at(-0.5 * sx + 0.012, 0.0, 0.5 * sz - 0.5 * (sz - 0.024)), b, rgb),
            ])
        }
        ObjectKind::BusToy => {
            let wheel_r = 0.0125;
            let body_h = sz - wheel_r;
            let mut c = vec![cuboid([sx, sy, body_h], at(0.0, 0.0, 0.5 * sz - 0.5 * body_h), b, rgb)];
            for (wx, wy) in [(1.0, 1.0), (1.0, -1.0), (-1.0, 1.0), (-1.0, -1.0)] {
                c.push(ColliderGeom {
                    shape: ShapeGeom::CylinderY { half_height: 0.005, radius: wheel_r },
                    pose: at(wx * 0.32 * sx, wy * (0.5 * sy - 0.004), -0.5 * sz + wheel_r),
                    part: b,
                    rgb: Color::Black.rgb(),
                });
            }
            one(c)
        }
        ObjectKind::Drawer => drawer_geom(size, rgb),
        ObjectKind::Catapult => catapult_geom(size, rgb, o.mass()),
        ObjectKind::Cupboard => cupboard_geom(size, rgb),
    }
}

/// The hinge of a cupboard's door in the object's frame: on the front (−x) face, at the +y edge.
pub fn door_hinge([sx, sy, _]: [f64; 3]) -> [f64; 3] {
    [-0.5 * sx - 0.006, 0.5 * sy - 0.004, 0.0]
}

fn cupboard_geom([sx, sy, sz]: [f64; 3], rgb: [f32; 3]) -> ObjectGeom {
    let housing = housing([sx, sy, sz], rgb);
    // The door's frame sits on the hinge axis; the panel reaches from it towards −y, clear of
    // the table and 2 cm below the cabinet's top (so the top surface is the cabinet's alone).
    let hinge = door_hinge([sx, sy, sz]);
    let width = sy - 0.008;
    let height = sz - 0.03;
    let panel_z = -0.5 * sz + 0.01 + 0.5 * height;
    let front = shade(rgb, 1.15);
    let grey = Color::Gray.rgb();
    let handle_y = -(width - 0.05);
    let hz = panel_z + 0.2 * height;
    let d = PartKind::Door;
    let mut colliders = vec![cuboid([0.01, width, height], at(0.0, -0.5 * width, panel_z), d, front)];
    // A bar parallel to the door, standing off it like the drawer's.
    let hx = -0.005 - HANDLE_STANDOFF_M;
    colliders.push(cuboid([0.015, 0.07, 0.015], at(hx, handle_y, hz), PartKind::Handle, grey));
    for py in [-0.028, 0.028] {
        colliders.push(cuboid(
            [HANDLE_STANDOFF_M, 0.012, 0.012],
            at(hx + 0.5 * HANDLE_STANDOFF_M, handle_y + py, hz),
            PartKind::Handle,
            grey,
        ));
    }
    let door = BodyGeom { fixed: false, mass: 0.3, pose: at(hinge[0], hinge[1], 0.0), colliders };
    ObjectGeom {
        bodies: vec![housing, door],
        joints: vec![JointGeom::Revolute {
            body1: 0,
            body2: 1,
            axis: [0.0, 0.0, -1.0],
            anchor: [hinge[0], hinge[1], 0.0],
            limits: [0.0, DOOR_MAX_RAD],
        }],
    }
}

/// A fixed cabinet open at its front (−x): top, bottom, sides and back walls.
fn housing([sx, sy, sz]: [f64; 3], rgb: [f32; 3]) -> BodyGeom {
    let w = WALL_M;
    let h = PartKind::Housing;
    BodyGeom {
        fixed: true,
        mass: 1.0,
        pose: Pose::identity(),
        colliders: vec![
            cuboid([sx, sy, w], at(0.0, 0.0, 0.5 * sz - 0.5 * w), h, rgb),
            cuboid([sx, sy, w], at(0.0, 0.0, -0.5 * sz + 0.5 * w), h, rgb),
            cuboid([sx, w, sz - 2.0 * w], at(0.0, 0.5 * (sy - w), 0.0), h, rgb),
            cuboid([sx, w, sz - 2.0 * w], at(0.0, -0.5 * (sy - w), 0.0), h, rgb),
            cuboid([w, sy - 2.0 * w, sz - 2.0 * w], at(0.5 * (sx - w), 0.0, 0.0), h, rgb),
        ],
    }
}

fn drawer_geom([sx, sy, sz]: [f64; 3], rgb: [f32; 3]) -> ObjectGeom {
    let w = WALL_M;
    let housing = housing([sx, sy, sz], rgb);
    // The tray: its own frame at the cavity's centre; clearances keep it off the housing.
    let (cx, cy, cz) = (sx - w - 0.004, sy - 2.0 * w - 0.006, sz - 2.0 * w - 0.006);
    let tray_h = 0.6 * cz;
    let floor_z = -0.5 * cz + 0.5 * w;
    let t = PartKind::Tray;
    let front = shade(rgb, 1.15);
    let mut tray = vec![
        cuboid([cx, cy, w], at(0.0, 0.0, floor_z), t, front),
        cuboid([cx, w, tray_h], at(0.0, 0.5 * (cy - w), -0.5 * cz + 0.5 * tray_h), t, front),
        cuboid([cx, w, tray_h], at(0.0, -0.5 * (cy - w), -0.5 * cz + 0.5 * tray_h), t, front),
        cuboid([w, cy, tray_h], at(0.5 * (cx - w), 0.0, -0.5 * cz + 0.5 * tray_h), t, front),
        cuboid([w, sy - 0.004, sz - 0.004], at(-0.5 * cx - 0.5 * w, 0.0, 0.0), t, front),
    ];
    let grey = Color::Gray.rgb();
    // The bar stands off the front by more than an open finger's reach, so an open gripper
    // fits around it.
    let hx = -0.5 * cx - w - HANDLE_STANDOFF_M;
    let hz = 0.25 * sz;
    tray.push(cuboid([0.015, 0.11, 0.015], at(hx, 0.0, hz), PartKind::Handle, grey));
    for py in [-0.045, 0.045] {
        tray.push(cuboid(
            [HANDLE_STANDOFF_M, 0.012, 0.012],
            at(hx + 0.5 * HANDLE_STANDOFF_M, py, hz),
            PartKind::Handle,
            grey,
        ));
    }
    let tray = BodyGeom { fixed: false, mass: 0.4, pose: at(0.5 * w - 0.002 - 0.0, 0.0, 0.0), colliders: tray };
    ObjectGeom {
        bodies: vec![housing, tray],
        joints: vec![JointGeom::Prismatic {
            body1: 0,
            body2: 1,
            axis: [-1.0, 0.0, 0.0],
            limits: [0.0, DRAWER_TRAVEL_M],
        }],
    }
}

fn catapult_geom([sx, sy, sz]: [f64; 3], rgb: [f32; 3], _mass: f64) -> ObjectGeom {
    let plate = 0.015;
    let base = BodyGeom {
        fixed: true,
        mass: 1.0,
        pose: Pose::identity(),
        colliders: vec![
            cuboid([sx, sy, plate], at(0.0, 0.0, -0.5 * sz + 0.5 * plate), PartKind::Base, rgb),
            cuboid([0.02, 0.012, sz - plate], at(0.5 * sx - 0.02, 0.04, 0.5 * plate), PartKind::Base, rgb),
        ],
    };
    // The arm lies flat on the base when latched, hinged near the +x end; its cup is at -x.
    // The button sits at the -x end (towards the robot), where the rising arm leaves room.
    let arm_len = 0.15;
    let hinge = [0.5 * sx - 0.03, 0.0, -0.5 * sz + plate + 0.006];
    let arm_rgb = shade(rgb, 0.8);
    let a = PartKind::Arm;
    let cup = 0.05;
    let cup_x = -arm_len + 0.5 * cup;
    let arm = BodyGeom {
        fixed: false,
        mass: 0.05,
        pose: at(hinge[0], hinge[1], hinge[2]),
        colliders: vec![
            cuboid([arm_len, 0.05, 0.008], at(-0.5 * arm_len, 0.0, 0.0), a, arm_rgb),
            cuboid([0.006, cup, 0.014], at(cup_x - 0.5 * cup - 0.003, 0.0, 0.011), a, arm_rgb),
            cuboid([0.006, cup, 0.014], at(cup_x + 0.5 * cup + 0.003, 0.0, 0.011), a, arm_rgb),
        ],
    };
    let bs = 0.028;
    let button = BodyGeom {
        fixed: false,
        mass: 0.02,
        // Seated on the plate; pressed, it sinks into it (the joint disables their contacts).
        pose: at(-0.5 * sx + 0.5 * bs + 0.006, 0.0, -0.5 * sz + plate + 0.5 * bs),
        colliders: vec![cuboid([bs, bs, bs], Pose::identity(), PartKind::Button, Color::Red.rgb())],
    };
    ObjectGeom {
        bodies: vec![base, arm, button],
        joints: vec![
            JointGeom::Revolute {
                body1: 0,
                body2: 1,
                axis: [0.0, 1.0, 0.0],
                anchor: hinge,
                limits: [0.0, CATAPULT_ARM_MAX_RAD],
            },
            JointGeom::Prismatic { body1: 0, body2: 2, axis: [0.0, 0.0, -1.0], limits: [0.0, BUTTON_TRAVEL_M] },
        ],
    }
}

/// The object's footprint in its own frame, `([xmin, ymin], [xmax, ymax])`, including the
/// space a drawer needs to open.
pub fn local_footprint(kind: ObjectKind, [sx, sy, _]: [f64; 3]) -> ([f64; 2], [f64; 2]) {
    match kind {
        ObjectKind::Drawer => {
            ([-0.5 * sx - DRAWER_TRAVEL_M - HANDLE_STANDOFF_M - 0.01, -0.5 * sy], [0.5 * sx, 0.5 * sy])
        }
        // The door sweeps a quarter circle in front of the cabinet.
        ObjectKind::Cupboard => ([-0.5 * sx - sy - 0.01, -0.5 * sy], [0.5 * sx, 0.5 * sy]),
        _ => ([-0.5 * sx, -0.5 * sy], [0.5 * sx, 0.5 * sy]),
    }
}

/// The height at which something resting on (or in) this object has its bottom.
pub fn support_height(o: &ObjectSpec, p: &Placement) -> f64 {
    let [_, _, sz] = o.size();
    let bottom = p.center[2] - 0.5 * sz;
    match o.kind {
        ObjectKind::Bowl => bottom + 0.01,
        ObjectKind::Bin => bottom + WALL_M,
        ObjectKind::Drawer => {
            let cz = sz - 2.0 * WALL_M - 0.006;
            p.center[2] - 0.5 * cz + WALL_M
        }
        ObjectKind::Catapult => bottom + 0.015 + 0.006 + 0.004,
        _ => bottom + sz,
    }
}
