//! The rapier world of one scene: table, arm, objects, articulations and the catapult latch.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rapier3d::prelude::*;

use super::SimError;
use super::convert::{from_pose, to_pose, vec};
use super::layout::{self, Placement};
use super::objects::{self, BodyGeom, JointGeom, ObjectGeom, PartKind, ShapeGeom};
use super::robot::{self, ArmHandles, ArmTargets, GripperCommand};
use super::spec::{ObjectKind, SceneSpec};
use crate::math::{Pose, Vec3};

/// Physics step, seconds.
pub const PHYSICS_DT: f64 = 1.0 / 240.0;
/// Solver iterations (rapier's substeps) per step: enough to hold a grasp at this step.
pub const SOLVER_ITERATIONS: usize = 2;
/// Speculative contact distance, metres.
const PREDICTION_M: f32 = 0.005;
/// Friction of the table top and of objects.
pub(crate) const TABLE_FRICTION: f32 = 0.6;
pub(crate) const OBJECT_FRICTION: f32 = 0.8;
/// The drawer slide resists with this force, newtons (it stays where it is left).
pub(crate) const DRAWER_FRICTION_N: f32 = 3.0;
/// Friction torque of a cupboard door's hinge, N·m.
pub(crate) const DOOR_FRICTION_NM: f32 = 0.4;
/// The catapult button's return spring: stiffness N/m, damping N·s/m, force bound N.
pub(crate) const BUTTON_SPRING: [f32; 3] = [400.0, 20.0, 6.0];
/// The catapult's latch holds its arm at rest: acceleration-based stiffness 1/s², damping 1/s.
pub(crate) const LATCH_SPRING: [f32; 2] = [1.0e4, 100.0];
/// The catapult releases when its button is pushed down this far, metres.
const BUTTON_TRIGGER_M: f64 = 0.6 * objects::BUTTON_TRAVEL_M;
/// The released catapult arm swings up at this speed (rad/s) with at most this torque (N·m).
pub(crate) const CATAPULT_SPEED: f32 = 8.0;
pub(crate) const CATAPULT_TORQUE: f32 = 2.0;

/// An object of the scene: its index in the scene file.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize, serde::Deserialize)]
pub struct ObjectId(pub u32);

/// A segmentation label: what a rendered pixel shows. 0 is the background.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize, serde::Deserialize)]
pub struct SegmentId(pub u16);

/// What a segment is, as the renderer's segmentation labels it.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub enum SegmentClass {
    /// The table top.
    Table,
    /// Any link of the arm or gripper.
    Robot,
    /// One part of one object.
    Object {
        /// The object.
        id: ObjectId,
        /// Its kind.
        kind: ObjectKind,
        /// Which part of it.
        part: PartKind,
    },
}

/// One entry of the segmentation's label table.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct SegmentLabel {
    /// The id pixels carry.
    pub id: SegmentId,
    /// What it is.
    pub class: SegmentClass,
    /// The scene-graph node it belongs to ("red block", "drawer handle"); empty for table and robot.
    pub node: String,
    /// The colour it is rendered in, linear RGB.
    pub rgb: [f32; 3],
}

pub(crate) struct ObjectEntry {
    pub id: ObjectId,
    pub name: String,
    pub kind: ObjectKind,
    pub bodies: Vec<RigidBodyHandle>,
    pub geom: ObjectGeom,
}

pub(crate) struct CatapultLatch {
    pub(crate) object: usize,
    arm_joint: ImpulseJointHandle,
    arm: RigidBodyHandle,
    button: RigidBodyHandle,
    button_rest_z: f64,
    pub(crate) latched: bool,
    /// What the arm carried when it was released during this run (none if it started released).
    pub(crate) fired: Option<CatapultFiring>,
}

/// The moment a catapult was released, by ground truth: the physics step, and the objects then
/// resting on its arm (in contact with it, above it) with their centres.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct CatapultFiring {
    /// The world's step count at the release.
    pub step: u64,
    /// Objects resting on the arm then: their id and their centre, metres.
    pub on_arm: Vec<(ObjectId, [f64; 3])>,
}

/// A running scene. Holds the rapier sets (state); `reset(seed)` rebuilds it from the spec.
pub struct World {
    spec: SceneSpec,
    urdf: urdf_rs::Robot,
    pub(crate) physics: PhysicsWorld,
    pub(crate) arm: ArmHandles,
    targets: ArmTargets,
    pub(crate) objects: Vec<ObjectEntry>,
    pub(crate) segments: Vec<SegmentLabel>,
    pub(crate) catapults: Vec<CatapultLatch>,
    steps: u64,
    seed: u64,
    noise: Option<NoiseState>,
    pub(crate) perturb: Option<super::perturb::Armed>,
    pub(crate) perturb_events: Vec<super::perturb::PerturbEvent>,
    /// Renders of the leading fixed colliders, one per camera, that every later render from the
    /// same camera starts from (`raycast::PrefixRenders`).
    pub(crate) prefix_renders: super::raycast::PrefixRenders,
}

/// Noise injected into the arm's joint set-points (DART): the motors track the set-point plus
/// an Ornstein–Uhlenbeck offset per joint, while [`World::arm_target_q`] keeps reporting the
/// clean set-point, so a recorded demonstration shows the arm off its path and the action that
/// leads back to it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TargetNoise {
    /// Stationary standard deviation of each joint's offset, radians.
    pub std_rad: f64,
    /// Correlation time of the offset, seconds.
    pub tau_s: f64,
    /// Seed of the noise.
    pub seed: u64,
}

#[derive(Debug)]
struct NoiseState {
    noise: TargetNoise,
    offset: [f64; 6],
    rng: rand_chacha::ChaCha8Rng,
}

impl NoiseState {
    /// One Ornstein–Uhlenbeck step of `dt` seconds (exact discretisation).
    fn advance(&mut self, dt: f64) {
        use rand::Rng;
        let a = (-dt / self.noise.tau_s).exp();
        let s = self.noise.std_rad * (1.0 - a * a).sqrt();
        for o in &mut self.offset {
            // Box–Muller: one standard normal from two uniforms.
            let (u1, u2): (f64, f64) = (self.rng.random_range(f64::EPSILON..1.0), self.rng.random());
            let n = (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos();
            *o = a * *o + s * n;
        }
    }
}

/// Something that watches the world after every physics step (a recorder of demonstrations).
/// It is passed to each stepping call, as rapier passes its hooks, and sees the world
/// read-only; the world never keeps it. `()` watches nothing.
pub trait StepObserver {
    /// Called after each step.
    fn after_step(&mut self, world: &World);
    /// What is observed starts again from the world as it is now: a recording drops what it
    /// holds and begins here (a controller that hands over mid-episode). By default nothing.
    fn restart(&mut self, _world: &World) {}
    /// The body is about to come for `object` (its scene-graph name), which should stay where
    /// it was sensed until the tool touches it; `None`: the tool is at it now, or comes for
    /// nothing. By default nothing watches.
    fn approaching(&mut self, _object: Option<&str>) {}
    /// Why the motion under way should stop now (a watched object was seen to move), if it
    /// should. By default never.
    fn interrupted(&self) -> Option<String> {
        None
    }
}

impl StepObserver for () {
    fn after_step(&mut self, _world: &World) {}
}

/// The table's segmentation id.
pub const TABLE_SEGMENT: SegmentId = SegmentId(1);
/// The robot's segmentation id.
pub const ROBOT_SEGMENT: SegmentId = SegmentId(2);
const TABLE_RGB: [f32; 3] = [0.72, 0.58, 0.42];
const ROBOT_RGB: [f32; 3] = [0.62, 0.64, 0.68];

impl World {
    /// Builds the scene with the layout drawn from `seed`.
    pub fn load(spec: &SceneSpec, seed: u64) -> Result<World, SimError> {
        let (urdf_text, what) = match &spec.robot.urdf {
            None => (robot::BUILTIN_URDF.to_string(), "built-in".to_string()),
            Some(p) => (
                std::fs::read_to_string(p).map_err(|e| SimError::Io { path: p.clone(), source: e })?,
                p.display().to_string(),
            ),
        };
        let urdf = robot::parse_urdf(&urdf_text, &what)?;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let placed = layout::sample_layout(spec, &mut rng)?;

        let mut physics = PhysicsWorld::new();
        physics.gravity = Vector::new(0.0, 0.0, -9.81);
        physics.integration_parameters.dt = PHYSICS_DT as f32;
        physics.integration_parameters.num_solver_iterations = SOLVER_ITERATIONS;
        // rapier's contact stiffness defaults suit a 60 Hz step; scaled to ours they keep the
        // same ω·dt, so grip forces compress contacts by a millimetre, not a centimetre.
        let scale = (1.0 / 60.0) / PHYSICS_DT as f32;
        physics.integration_parameters.contact_softness.natural_frequency *= scale;
        physics.integration_parameters.static_contact_softness.natural_frequency *= scale;
        // Speculative contacts need only cover one step's travel: 5 mm is 1.2 m/s at 240 Hz
        // (rapier's 2 cm default made every nearby part a contact and halved the step rate).
        physics.integration_parameters.normalized_prediction_distance = PREDICTION_M;

        let mut segments = vec![
            SegmentLabel { id: TABLE_SEGMENT, class: SegmentClass::Table, node: String::new(), rgb: TABLE_RGB },
            SegmentLabel { id: ROBOT_SEGMENT, class: SegmentClass::Robot, node: String::new(), rgb: ROBOT_RGB },
        ];
        let t = &spec.table;
        let (hx, hy, hz) =
            (0.5 * (t.x_range[1] - t.x_range[0]), 0.5 * (t.y_range[1] - t.y_range[0]), 0.5 * t.thickness);
        let table = physics.insert_body(RigidBodyBuilder::fixed().translation(vec([
            0.5 * (t.x_range[0] + t.x_range[1]),
            0.5 * (t.y_range[0] + t.y_range[1]),
            -hz,
        ])));
        physics.insert_collider(
            ColliderBuilder::cuboid(hx as f32, hy as f32, hz as f32)
                .friction(TABLE_FRICTION)
                .user_data(TABLE_SEGMENT.0 as u128),
            Some(table),
        );

        let arm = robot::insert_arm(&mut physics, &urdf, &what, &spec.robot.home, |_| ROBOT_SEGMENT.0 as u128)?;

        let mut objects_out = Vec::with_capacity(spec.objects.len());
        let mut catapults = Vec::new();
        for (i, (o, p)) in spec.objects.iter().zip(&placed).enumerate() {
            let id = ObjectId(i as u32);
            let name = o.display_name();
            let geom = objects::object_geom(o);
            let object_pose = placement_pose(p);
            let mut part_segments = std::collections::HashMap::new();
            let mut bodies = Vec::with_capacity(geom.bodies.len());
            for (bi, b) in geom.bodies.iter().enumerate() {
                let mut pose = object_pose * b.pose;
                if bi == 1 && o.kind == ObjectKind::Drawer {
                    let opening = o.state.as_ref().map(|s| s.opening).unwrap_or(0.0) * objects::DRAWER_TRAVEL_M;
                    pose = object_pose * Pose::translation(-opening, 0.0, 0.0) * b.pose;
                }
                if bi == 1 && o.kind == ObjectKind::Cupboard {
                    // The door turns about its hinge (−z) from the closed pose.
                    let angle = o.state.as_ref().map(|s| s.opening).unwrap_or(0.0) * objects::DOOR_MAX_RAD;
                    pose = object_pose * b.pose * nalgebra::UnitQuaternion::from_axis_angle(&Vec3::z_axis(), -angle);
                }
                let h = insert_body(&mut physics, b, &pose, |part, rgb| {
                    *part_segments.entry(part).or_insert_with(|| {
                        let sid = SegmentId(segments.len() as u16 + 1);
                        segments.push(SegmentLabel {
                            id: sid,
                            class: SegmentClass::Object { id, kind: o.kind, part },
                            node: part.node_name(&name),
                            rgb,
                        });
                        sid
                    })
                });
                bodies.push(h);
            }
            let mut joints = Vec::new();
            for j in &geom.joints {
                joints.push(insert_joint(&mut physics, &geom, &bodies, j, o.kind));
            }
            if o.kind == ObjectKind::Catapult {
                let button_rest_z = object_pose.transform_point(&geom.bodies[2].pose.translation.vector.into()).z;
                let triggered = o.state.as_ref().map(|s| s.triggered).unwrap_or(false);
                let mut latch = CatapultLatch {
                    object: i,
                    arm_joint: joints[0],
                    arm: bodies[1],
                    button: bodies[2],
                    button_rest_z,
                    latched: true,
                    fired: None,
                };
                if triggered {
                    release(&mut physics, &mut latch);
                    // Start at the stop rather than swinging at reset.
                    let arm_pose = object_pose
                        * Pose::translation(geom.bodies[1].pose.translation.x, 0.0, geom.bodies[1].pose.translation.z)
                        * nalgebra::UnitQuaternion::from_axis_angle(&Vec3::y_axis(), objects::CATAPULT_ARM_MAX_RAD);
                    if let Some(rb) = physics.bodies.get_mut(bodies[1]) {
                        rb.set_position(from_pose(&arm_pose), true);
                    }
                }
                catapults.push(latch);
            }
            objects_out.push(ObjectEntry { id, name, kind: o.kind, bodies, geom });
        }
        let targets = ArmTargets { q: spec.robot.home, qd: [0.0; 6], gripper: GripperCommand::Open };
        Ok(World {
            spec: spec.clone(),
            urdf,
            physics,
            arm,
            targets,
            objects: objects_out,
            segments,
            catapults,
            steps: 0,
            seed,
            noise: None,
            perturb: None,
            perturb_events: Vec::new(),
            prefix_renders: Default::default(),
        })
    }

    /// Rebuilds the scene with the layout drawn from `seed`.
    pub fn reset(&mut self, seed: u64) -> Result<(), SimError> {
        *self = World::load(&self.spec, seed)?;
        Ok(())
    }

    /// Advances the simulation by one physics step, unobserved.
    pub fn step(&mut self) {
        self.step_observed(&mut ());
    }

    /// Advances the simulation by one physics step; `observer` sees the world after it.
    pub fn step_observed(&mut self, observer: &mut dyn StepObserver) {
        if let Some(n) = &mut self.noise {
            n.advance(PHYSICS_DT);
            let mut t = self.targets;
            t.q = std::array::from_fn(|i| t.q[i] + n.offset[i]);
            robot::apply_targets(&mut self.physics, &self.arm, &t);
        }
        self.physics.step();
        self.steps += 1;
        if self.perturb.is_some() {
            self.watch_perturbation();
        }
        observer.after_step(self);
        for k in 0..self.catapults.len() {
            let latch = &self.catapults[k];
            if !latch.latched {
                continue;
            }
            let z =
                self.physics.bodies.get(latch.button).map(|b| b.translation().z as f64).unwrap_or(latch.button_rest_z);
            if latch.button_rest_z - z > BUTTON_TRIGGER_M {
                let on_arm = self.resting_on(latch.arm);
                let latch = &mut self.catapults[k];
                latch.fired = Some(CatapultFiring { step: self.steps, on_arm });
                release(&mut self.physics, latch);
                tracing::debug!(object = latch.object, "catapult released");
            }
        }
    }

    /// Advances the simulation by `n` physics steps.
    pub fn step_n(&mut self, n: usize) {
        for _ in 0..n {
            self.step();
        }
    }

    /// Advances the simulation by at least `seconds`, unobserved.
    pub fn run_for(&mut self, seconds: f64) {
        self.run_for_observed(seconds, &mut ());
    }

    /// Advances the simulation by at least `seconds`; `observer` sees every step.
    pub fn run_for_observed(&mut self, seconds: f64, observer: &mut dyn StepObserver) {
        for _ in 0..(seconds / PHYSICS_DT).ceil() as usize {
            self.step_observed(observer);
        }
    }

    /// Sets the arm's joint position targets (radians) and target velocities (rad/s).
    /// Targets that are not finite are ignored (with a warning): they would poison the solver.
    pub fn set_arm_target(&mut self, q: [f64; 6], qd: [f64; 6]) {
        if q.iter().chain(&qd).any(|v| !v.is_finite()) {
            tracing::warn!(?q, ?qd, "a non-finite arm target was ignored");
            return;
        }
        self.targets.q = q;
        self.targets.qd = qd;
        robot::apply_targets(&mut self.physics, &self.arm, &self.targets);
    }

    /// Starts (or with `None` stops) noise on the arm's set-points; see [`TargetNoise`].
    pub fn set_target_noise(&mut self, noise: Option<TargetNoise>) {
        use rand::SeedableRng;
        self.noise = noise.map(|n| NoiseState {
            noise: n,
            offset: [0.0; 6],
            rng: rand_chacha::ChaCha8Rng::seed_from_u64(n.seed ^ 0xDA27_0015_E000_0001),
        });
        robot::apply_targets(&mut self.physics, &self.arm, &self.targets);
    }

    /// The arm's joint position targets in force, radians (the controller's set-point).
    pub fn arm_target_q(&self) -> [f64; 6] {
        self.targets.q
    }

    /// Opens or closes the gripper.
    pub fn set_gripper(&mut self, cmd: GripperCommand) {
        self.targets.gripper = cmd;
        robot::apply_targets(&mut self.physics, &self.arm, &self.targets);
    }

    /// The gripper command in force.
    pub fn gripper_command(&self) -> GripperCommand {
        self.targets.gripper
    }

    /// The measured arm joint angles, radians.
    pub fn arm_q(&self) -> [f64; 6] {
        self.arm.joints.map(|h| robot::joint_value(&self.physics, h))
    }

    /// The measured distance between the finger pads, metres.
    pub fn gripper_width(&self) -> f64 {
        self.arm.fingers.iter().map(|h| robot::joint_value(&self.physics, *h)).sum()
    }

    /// The tool centre point's measured pose (proprioception: from the joint encoders).
    pub fn tcp_pose(&self) -> Pose {
        robot::tcp_pose(&self.physics, &self.arm)
    }

    /// The arm's URDF, for kinematic models.
    pub fn urdf(&self) -> &urdf_rs::Robot {
        &self.urdf
    }

    /// The scene spec this world was built from.
    pub fn spec(&self) -> &SceneSpec {
        &self.spec
    }

    /// The seed of the last reset.
    pub fn seed(&self) -> u64 {
        self.seed
    }

    /// Physics steps since the last reset.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// Simulated seconds since the last reset.
    pub fn time(&self) -> f64 {
        self.steps as f64 * PHYSICS_DT
    }

    /// Allows or forbids bodies at rest to sleep. Sleeping is on by default (resting objects
    /// cost nothing); benchmarks turn it off to measure the worst case.
    pub fn set_sleeping(&mut self, allowed: bool) {
        for (_, rb) in self.physics.bodies.iter_mut() {
            if rb.is_fixed() {
                continue;
            }
            *rb.activation_mut() =
                if allowed { RigidBodyActivation::active() } else { RigidBodyActivation::cannot_sleep() };
            rb.wake_up(true);
        }
    }

    /// One line per collider pair in contact, naming their segments and the contact count:
    /// for diagnosing slow or jittery scenes.
    pub fn contact_report(&self) -> Vec<String> {
        let name = |h: ColliderHandle| {
            let id = self.physics.colliders.get(h).map(|c| c.user_data as u16).unwrap_or(0);
            self.segments
                .iter()
                .find(|s| s.id.0 == id)
                .map(|s| format!("{}#{id}({:?})", s.node, s.class))
                .unwrap_or_default()
        };
        self.physics
            .narrow_phase
            .contact_pairs()
            .filter(|p| p.has_any_active_contact())
            .map(|p| {
                let n: Vec<String> =
                    p.manifolds().iter().flat_map(|m| m.points.iter().map(|q| format!("{:.4}", q.dist))).collect();
                format!("{} <-> {}: {n:?}", name(p.collider1), name(p.collider2))
            })
            .collect()
    }

    /// How many rigid bodies the world holds (arm links included).
    pub fn body_count(&self) -> usize {
        self.physics.bodies.len()
    }

    /// The segmentation's label table.
    pub fn segments(&self) -> &[SegmentLabel] {
        &self.segments
    }

    /// Every body's pose and velocity and every joint coordinate, as bytes: equal bytes mean
    /// bit-identical states.
    pub fn state_bytes(&self) -> Vec<u8> {
        let mut out = Vec::new();
        for (_, b) in self.physics.bodies.iter() {
            let p = b.position();
            let v = b.vels();
            for f in [
                p.translation.x,
                p.translation.y,
                p.translation.z,
                p.rotation.x,
                p.rotation.y,
                p.rotation.z,
                p.rotation.w,
            ]
            .into_iter()
            .chain([v.linvel.x, v.linvel.y, v.linvel.z, v.angvel.x, v.angvel.y, v.angvel.z])
            {
                out.extend_from_slice(&f.to_bits().to_le_bytes());
            }
        }
        for mb in self.physics.multibody_joints.multibodies() {
            for link in mb.links() {
                for c in link.joint.coords().iter() {
                    out.extend_from_slice(&c.to_bits().to_le_bytes());
                }
            }
        }
        out
    }

    /// Pushes an object's main body by a velocity change (for tests and disturbances), m/s.
    pub fn nudge(&mut self, id: ObjectId, dv: [f64; 3]) {
        if let Some(e) = self.objects.get(id.0 as usize)
            && let Some(rb) = self.physics.bodies.get_mut(e.bodies[0])
        {
            let v = rb.linvel() + vec(dv);
            rb.set_linvel(v, true);
        }
    }
}

fn placement_pose(p: &Placement) -> Pose {
    Pose::from_parts(
        nalgebra::Translation3::new(p.center[0], p.center[1], p.center[2]),
        nalgebra::UnitQuaternion::from_axis_angle(&Vec3::z_axis(), p.yaw),
    )
}

fn shape_volume(s: &ShapeGeom) -> f64 {
    match *s {
        ShapeGeom::Cuboid(h) => 8.0 * h[0] * h[1] * h[2],
        ShapeGeom::CylinderZ { half_height, radius } | ShapeGeom::CylinderY { half_height, radius } => {
            std::f64::consts::PI * radius * radius * 2.0 * half_height
        }
    }
}

/// The rapier shape of a primitive and the rotation that puts rapier's y-axis cylinder upright.
pub(crate) fn rapier_shape(s: &ShapeGeom) -> (SharedShape, Pose) {
    match *s {
        ShapeGeom::Cuboid(h) => (SharedShape::cuboid(h[0] as f32, h[1] as f32, h[2] as f32), Pose::identity()),
        ShapeGeom::CylinderZ { half_height, radius } => (
            SharedShape::cylinder(half_height as f32, radius as f32),
            Pose::from_parts(
                nalgebra::Translation3::identity(),
                nalgebra::UnitQuaternion::from_axis_angle(&Vec3::x_axis(), std::f64::consts::FRAC_PI_2),
            ),
        ),
        ShapeGeom::CylinderY { half_height, radius } => {
            (SharedShape::cylinder(half_height as f32, radius as f32), Pose::identity())
        }
    }
}

fn insert_body(
    physics: &mut PhysicsWorld,
    b: &BodyGeom,
    pose: &Pose,
    mut segment: impl FnMut(PartKind, [f32; 3]) -> SegmentId,
) -> RigidBodyHandle {
    let builder = if b.fixed { RigidBodyBuilder::fixed() } else { RigidBodyBuilder::dynamic() };
    let h = physics.insert_body(builder.pose(from_pose(pose)));
    let volume: f64 = b.colliders.iter().map(|c| shape_volume(&c.shape)).sum();
    let density = if b.fixed { 1000.0 } else { b.mass / volume.max(1e-9) };
    for c in &b.colliders {
        let (shape, fix) = rapier_shape(&c.shape);
        let sid = segment(c.part, c.rgb);
        physics.insert_collider(
            ColliderBuilder::new(shape)
                .position(from_pose(&(c.pose * fix)))
                .density(density as f32)
                .friction(OBJECT_FRICTION)
                .user_data(sid.0 as u128),
            Some(h),
        );
    }
    h
}

fn insert_joint(
    physics: &mut PhysicsWorld,
    geom: &ObjectGeom,
    bodies: &[RigidBodyHandle],
    j: &JointGeom,
    kind: ObjectKind,
) -> ImpulseJointHandle {
    match *j {
        JointGeom::Prismatic { body1, body2, axis, limits } => {
            // Anchors: body2's origin at rest, in body1's frame (objects' bodies are not rotated).
            let rest = geom.bodies[body2].pose.translation.vector - geom.bodies[body1].pose.translation.vector;
            let mut joint = PrismaticJointBuilder::new(vec(axis).normalize())
                .local_anchor1(vec([rest.x, rest.y, rest.z]))
                .local_anchor2(Vector::ZERO)
                .limits([limits[0] as f32, limits[1] as f32])
                // The joint keeps the parts apart; their contacts would only cost time.
                .contacts_enabled(false);
            joint = if kind == ObjectKind::Drawer {
                joint.motor_velocity(0.0, 1.0).motor_max_force(DRAWER_FRICTION_N).motor_model(MotorModel::ForceBased)
            } else {
                // The button's return spring.
                joint
                    .motor_position(0.0, BUTTON_SPRING[0], BUTTON_SPRING[1])
                    .motor_model(MotorModel::ForceBased)
                    .motor_max_force(BUTTON_SPRING[2])
            };
            physics.insert_impulse_joint(bodies[body1], bodies[body2], joint)
        }
        JointGeom::Revolute { body1, body2, axis, anchor, limits } => {
            let b1 = geom.bodies[body1].pose.translation.vector;
            let b2 = geom.bodies[body2].pose.translation.vector;
            let joint = RevoluteJointBuilder::new(vec(axis).normalize())
                .local_anchor1(vec([anchor[0] - b1.x, anchor[1] - b1.y, anchor[2] - b1.z]))
                .local_anchor2(vec([anchor[0] - b2.x, anchor[1] - b2.y, anchor[2] - b2.z]))
                .limits([limits[0] as f32, limits[1] as f32])
                .contacts_enabled(false);
            let joint = if kind == ObjectKind::Cupboard {
                // Hinge friction: the door stays where it is left.
                joint.motor_velocity(0.0, 1.0).motor_max_force(DOOR_FRICTION_NM).motor_model(MotorModel::ForceBased)
            } else {
                // The latch: held at 0 until the button releases it.
                joint.motor_position(0.0, LATCH_SPRING[0], LATCH_SPRING[1]).motor_model(MotorModel::AccelerationBased)
            };
            physics.insert_impulse_joint(bodies[body1], bodies[body2], joint)
        }
    }
}

fn release(physics: &mut PhysicsWorld, latch: &mut CatapultLatch) {
    latch.latched = false;
    if let Some(j) = physics.impulse_joints.get_mut(latch.arm_joint, true) {
        j.data.set_motor_model(JointAxis::AngX, MotorModel::ForceBased);
        j.data.set_motor(JointAxis::AngX, 0.0, CATAPULT_SPEED, 0.0, 1.0);
        j.data.set_motor_max_force(JointAxis::AngX, CATAPULT_TORQUE);
    }
}

/// Ground-truth readers of the world, for `eval/` and tests only (never for `sense/`).
impl World {
    /// The objects resting on a body: in active contact with it and their bottom above its
    /// lowest point (so a block on the table or the catapult's base beside it is not on it),
    /// with their centres.
    fn resting_on(&self, body: RigidBodyHandle) -> Vec<(ObjectId, [f64; 3])> {
        let lowest = |h: RigidBodyHandle| -> f64 {
            let Some(b) = self.physics.bodies.get(h) else { return f64::INFINITY };
            b.colliders()
                .iter()
                .filter_map(|&c| self.physics.colliders.get(c))
                .map(|c| c.compute_aabb().mins.z as f64)
                .fold(f64::INFINITY, f64::min)
        };
        let Some(b) = self.physics.bodies.get(body) else { return Vec::new() };
        let floor = lowest(body);
        let mut out: Vec<(ObjectId, [f64; 3])> = Vec::new();
        for &c in b.colliders() {
            for pair in self.physics.narrow_phase.contact_pairs_with(c).filter(|p| p.has_any_active_contact()) {
                let other = if pair.collider1 == c { pair.collider2 } else { pair.collider1 };
                let Some(parent) = self.physics.colliders.get(other).and_then(|c| c.parent()) else { continue };
                let Some(e) = self.objects.iter().find(|e| e.bodies.contains(&parent) && !e.bodies.contains(&body))
                else {
                    continue;
                };
                let bottom = e.bodies.iter().map(|&h| lowest(h)).fold(f64::INFINITY, f64::min);
                if bottom > floor && !out.iter().any(|(id, _)| *id == e.id) {
                    out.push((e.id, self.body_pose(e.bodies[0]).translation.vector.into()));
                }
            }
        }
        out
    }

    pub(crate) fn body_pose(&self, h: RigidBodyHandle) -> Pose {
        self.physics.bodies.get(h).map(|b| to_pose(b.position())).unwrap_or_else(Pose::identity)
    }
}
