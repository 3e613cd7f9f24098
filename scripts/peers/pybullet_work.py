"""PyBullet's half of bbsea's peer benchmarks: the work bbsea exports, done by PyBullet.

Usage: pybullet_work.py --export DIR --work physics:<scene>|render:<size>|ik|all

physics:<scene> (steps/s) -- the exported scene in one DIRECT client: the arm by loadURDF (fixed
  base, the URDF's inertias, no self-collision, as bbsea's arm), every exported body by
  createMultiBody, one multibody per tree of jointed bodies (the root its base, each jointed child
  a link whose frame sits on its joint, the collision and inertial frames offset to match; links
  collide with everything but their parent, as bbsea disables contacts only across a joint);
  masses as exported, centres of mass from the colliders (uniform density), inertias PyBullet's
  own. The arm's six joints hold home with POSITION_CONTROL motors at the URDF's effort limits
  (PyBullet cannot switch gravity off per body as bbsea does for the arm, so the motors hold
  against it), the fingers with force-bounded POSITION_CONTROL motors and a JOINT_GEAR
  constraint coupling them; friction drives are VELOCITY_CONTROL to 0 with the exported bound,
  velocity drives VELOCITY_CONTROL at their speed, springs POSITION_CONTROL to their target with
  PyBullet's default gains (bound as exported, else 1000). Sleeping is disabled on every body;
  setTimeStep(dt) and otherwise PyBullet's defaults (the note gives the solver iterations).
  After settle_s of stepping, timed_steps steps are timed, 5 runs from the same saved start; a
  body that moves more than 2 cm in a timed run, or an arm off home by more than 1 cm, is
  reported on stderr.

render:<size> (frames/s per camera) -- the table3 scene after the settle, getCameraImage with
  ER_TINY_RENDERER from each camera of cameras-<size>.json (one call gives RGB, depth and
  segmentation; the depth buffer is turned into metres, as bbsea's depth is); collision shapes are
  what is drawn (the scene has no visual shapes). 7 runs of 40 frames per camera; a run's figure
  is the mean of the two cameras' rates.

ik (µs per solve) -- calculateInverseKinematics on the gripper link, the target being each
  tool-centre-point pose of ik.json moved back along the tool axis by tcp_offset_m; the arm is
  reset to seed_q before every call and only the call is timed. Success is checked with
  PyBullet's own forward kinematics against tol_m and tol_rad. samples = p10, p50, p90.
"""

import time
from importlib.metadata import version

import numpy as np
import pybullet as p

import common
from common import log, xyzw

TOOL = "pybullet"
RUNS = 5
RENDER_RUNS, RENDER_FRAMES = 7, 40
UNBOUNDED_N = 1000.0  # force bound of a spring the export leaves unbounded
IK_ITERATIONS, IK_RESIDUAL = 100, 1e-5
# PyBullet's default damping (0.1) leaves half the targets short of 1 mm in 100 iterations.
IK_DAMPING = 1e-3
IDENTITY = np.array([1.0, 0.0, 0.0, 0.0])


# ---------------------------------------------------------------------------------------------
# The arm


class ArmHandle:
    """The loaded arm: body id and joint and link indices by name."""

    def __init__(self, arm):
        self.arm = arm
        self.body = p.loadURDF(arm.urdf, useFixedBase=True, flags=p.URDF_USE_INERTIA_FROM_FILE)
        info = [p.getJointInfo(self.body, i) for i in range(p.getNumJoints(self.body))]
        self.joint_of = {j[1].decode(): j[0] for j in info}
        self.link_of = {j[12].decode(): j[0] for j in info}
        self.link_of[p.getBodyInfo(self.body)[0].decode()] = -1
        self.max_force = {j[0]: j[10] for j in info}
        for name in arm.joints + arm.fingers:
            if name not in self.joint_of:
                raise common.InputError(f"{arm.urdf}: no joint named {name!r}")
        if arm.gripper_link not in self.link_of:
            raise common.InputError(f"{arm.urdf}: no link named {arm.gripper_link!r}")
        self.joints = [self.joint_of[n] for n in arm.joints]
        self.fingers = [self.joint_of[n] for n in arm.fingers]
        self.gripper = self.link_of[arm.gripper_link]
        # calculateInverseKinematics answers one value per movable joint, in index order.
        movable = [j[0] for j in info if j[2] != p.JOINT_FIXED]
        self.ik_slots = [movable.index(i) for i in self.joints]
        self.ik_damping = [IK_DAMPING] * len(movable)

    def set_q(self, q, fingers_m):
        for i, v in zip(self.joints, q):
            p.resetJointState(self.body, i, v)
        for i in self.fingers:
            p.resetJointState(self.body, i, fingers_m)

    def tcp(self):
        """The tool centre point's pose by PyBullet's forward kinematics."""
        s = p.getLinkState(self.body, self.gripper, computeForwardKinematics=True)
        return common.tcp_from_gripper(np.array(s[4]), common.wxyz(s[5]), self.arm.tcp_offset_m)

    def hold_home(self):
        """Motors on the home pose and open fingers, friction, fingers coupled."""
        arm = self.arm
        forces = [self.max_force[i] for i in self.joints]
        p.setJointMotorControlArray(self.body, self.joints, p.POSITION_CONTROL, targetPositions=arm.home, forces=forces)
        fm = arm.finger_motor
        bound = UNBOUNDED_N if fm.max_force is None else fm.max_force
        p.setJointMotorControlArray(
            self.body, self.fingers, p.POSITION_CONTROL, targetPositions=[arm.finger_open_m] * 2, forces=[bound] * 2
        )
        left, right = self.fingers
        gear = p.createConstraint(self.body, left, self.body, right, p.JOINT_GEAR, [0, 1, 0], [0] * 3, [0] * 3)
        p.changeConstraint(gear, gearRatio=-1, maxForce=UNBOUNDED_N)  # -1: right = left
        for link in self.link_of.values():
            f = arm.finger_friction if link in self.fingers else arm.friction
            p.changeDynamics(self.body, link, lateralFriction=f)
        p.changeDynamics(self.body, -1, activationState=p.ACTIVATION_STATE_DISABLE_SLEEPING)


# ---------------------------------------------------------------------------------------------
# The objects


def collision_shape(body, frame_p, frame_q):
    """The body's colliders as one shape, placed by the frame (body in link frame)."""
    kinds, radii, halves, lengths, pos, quat = [], [], [], [], [], []
    for c in body.colliders:
        cp, cq = common.compose(frame_p, frame_q, c.pos, c.quat)
        box = c.shape == "box"
        kinds.append(p.GEOM_BOX if box else p.GEOM_CYLINDER)
        halves.append(list(c.size) if box else [0.0] * 3)
        radii.append(0.0 if box else c.size[0])
        lengths.append(0.0 if box else 2.0 * c.size[1])
        pos.append(list(cp))
        quat.append(xyzw(cq))
    return p.createCollisionShapeArray(
        shapeTypes=kinds,
        radii=radii,
        halfExtents=halves,
        lengths=lengths,
        collisionFramePositions=pos,
        collisionFrameOrientations=quat,
    )


class Tree:
    """The links of one multibody: bodies[k] is link k - 1 (0 is the base); offsets[i] is body
    i's frame in its link frame."""

    def __init__(self, root):
        self.bodies = [root]
        self.offsets = {root: (np.zeros(3), IDENTITY)}
        self.id = None


def link_frame(scene, joint, tree):
    """The child's link frame in its parent's link frame, the child's body frame in its link
    frame, and the joint axis in the link frame."""
    rp, rq = common.rest_pose(scene, joint)
    op, oq = tree.offsets[joint.parent]
    jp = rp if joint.type == "slide" else joint.anchor  # a hinge's link frame sits on its axis
    lp, lq = common.compose(op, oq, jp, rq)
    offset = (common.qrot(common.qconj(rq), rp - jp), IDENTITY)
    return (lp, lq), offset, common.qrot(common.qconj(rq), joint.axis)


def trees_of(scene):
    """One Tree per root body, its jointed descendants in export order."""
    parents = scene.parent_joint()
    tree_of, trees = {}, []
    for i in range(len(scene.bodies)):
        j = parents.get(i)
        if j is None:
            tree_of[i] = Tree(i)
            trees.append(tree_of[i])
        else:
            tree_of[i] = tree_of[j.parent]
            tree_of[i].bodies.append(i)
    return trees


def create_tree(scene, tree):
    parents = scene.parent_joint()
    root = scene.bodies[tree.bodies[0]]
    links = {k: [] for k in ("masses", "shapes", "pos", "quat", "com", "parents", "types", "axes")}
    for i in tree.bodies[1:]:
        j, b = parents[i], scene.bodies[i]
        (lp, lq), offset, axis = link_frame(scene, j, tree)
        tree.offsets[i] = offset
        links["masses"].append(b.mass)
        links["shapes"].append(collision_shape(b, *offset))
        links["pos"].append(list(lp))
        links["quat"].append(xyzw(lq))
        links["com"].append(list(offset[0] + common.centre_of_mass(b)))
        links["parents"].append(tree.bodies.index(j.parent))
        links["types"].append(p.JOINT_PRISMATIC if j.type == "slide" else p.JOINT_REVOLUTE)
        links["axes"].append(list(axis))
    n = len(links["masses"])
    tree.id = p.createMultiBody(
        baseMass=0.0 if root.fixed else root.mass,
        baseCollisionShapeIndex=collision_shape(root, np.zeros(3), IDENTITY),
        basePosition=list(root.pos),
        baseOrientation=xyzw(root.quat),
        baseInertialFramePosition=[0.0] * 3 if root.fixed else list(common.centre_of_mass(root)),
        linkMasses=links["masses"],
        linkCollisionShapeIndices=links["shapes"],
        linkVisualShapeIndices=[-1] * n,
        linkPositions=links["pos"],
        linkOrientations=links["quat"],
        linkInertialFramePositions=links["com"],
        linkInertialFrameOrientations=[[0, 0, 0, 1]] * n,
        linkParentIndices=links["parents"],
        linkJointTypes=links["types"],
        linkJointAxis=links["axes"],
        flags=p.URDF_USE_SELF_COLLISION | p.URDF_USE_SELF_COLLISION_EXCLUDE_PARENT,
    )


def drive_tree(scene, tree):
    """Friction, limits, drives and joint values of a created tree."""
    parents = scene.parent_joint()
    for link, i in enumerate(tree.bodies):
        p.changeDynamics(tree.id, link - 1, lateralFriction=scene.bodies[i].friction)
    p.changeDynamics(tree.id, -1, activationState=p.ACTIVATION_STATE_DISABLE_SLEEPING)
    for link, i in enumerate(tree.bodies[1:]):
        j = parents[i]
        p.changeDynamics(tree.id, link, jointLowerLimit=j.limits[0], jointUpperLimit=j.limits[1])
        p.resetJointState(tree.id, link, j.value)
        d = j.drive
        bound = UNBOUNDED_N if d.max_force is None else d.max_force
        if d.kind == "friction":
            p.setJointMotorControl2(tree.id, link, p.VELOCITY_CONTROL, targetVelocity=0.0, force=bound)
        elif d.kind == "velocity":
            p.setJointMotorControl2(tree.id, link, p.VELOCITY_CONTROL, targetVelocity=d.speed, force=bound)
        else:
            p.setJointMotorControl2(tree.id, link, p.POSITION_CONTROL, targetPosition=d.target, force=bound)


class World:
    """A scene built in the connected client."""

    def __init__(self, scene):
        self.scene = scene
        p.resetSimulation()
        p.setGravity(*scene.gravity)
        p.setTimeStep(scene.dt)
        self.arm = ArmHandle(scene.arm)
        self.arm.set_q(scene.arm.home, scene.arm.finger_open_m)
        self.arm.hold_home()
        self.trees = trees_of(scene)
        for t in self.trees:
            create_tree(scene, t)
            drive_tree(scene, t)
        self.where = {i: (t, k - 1) for t in self.trees for k, i in enumerate(t.bodies)}
        self.check_start()
        self.start = p.saveState()

    def body_pose(self, i):
        """Body i's frame in the world (not its centre of mass or link frame)."""
        tree, link = self.where[i]
        if link < 0:
            cp, cq = p.getBasePositionAndOrientation(tree.id)
            com = p.getDynamicsInfo(tree.id, -1)[3]
            fp, fq = common.compose(np.array(cp), common.wxyz(cq), -np.array(com), IDENTITY)
        else:
            s = p.getLinkState(tree.id, link, computeForwardKinematics=True)
            fp, fq = np.array(s[4]), common.wxyz(s[5])
        return common.compose(fp, fq, *tree.offsets[i])

    def positions(self):
        return {b.name: self.body_pose(i)[0] for i, b in enumerate(self.scene.bodies)}

    def check_start(self):
        """The built scene must put every body where the export has it."""
        for i, b in enumerate(self.scene.bodies):
            bp, bq = self.body_pose(i)
            dp, da = np.linalg.norm(bp - b.pos), common.qangle(bq, b.quat)
            if dp > 1e-3 or da > 1e-3:
                log(f"WARNING {TOOL}: {b.name!r} built {1000 * dp:.1f} mm / {da:.4f} rad off its exported pose")

    def step(self, n):
        for _ in range(n):
            p.stepSimulation()

    def settle(self):
        self.step(round(self.scene.settle_s / self.scene.dt))


# ---------------------------------------------------------------------------------------------
# Physics


def physics_run(world, tcp_home, label):
    scene = world.scene
    p.restoreState(world.start)
    exported = {b.name: b.pos for b in scene.bodies}
    world.settle()
    common.warn_drift(TOOL, f"{label} settle", exported, world.positions())
    before = world.positions()
    n = scene.timed_steps
    seconds = common.timed(lambda: world.step(n))
    drift = common.warn_drift(TOOL, label, before, world.positions())
    off = float(np.linalg.norm(world.arm.tcp()[0] - tcp_home))
    if off > 0.01:
        log(f"WARNING {TOOL} {label}: the tool centre point is {100 * off:.1f} cm off home")
    return n / seconds, drift, off


def physics(export, name):
    scene = common.load_scene(export, name)
    p.connect(p.DIRECT)
    world = World(scene)
    tcp_home = world.arm.tcp()[0]
    runs = [physics_run(world, tcp_home, f"physics:{name}") for _ in range(RUNS)]
    params = p.getPhysicsEngineParameters()
    multibodies = len(world.trees) + 1
    p.disconnect()
    note = (
        f"PyBullet {version('pybullet')}, DIRECT, setTimeStep {scene.dt:.6g} s, default "
        f"{params['numSolverIterations']} solver iterations, {len(scene.bodies)} bodies in {multibodies} "
        f"multibodies with the arm (POSITION_CONTROL at URDF efforts, against gravity), sleeping disabled; worst drift {100 * max(r[1] for r in runs):.2f} cm, "
        f"TCP off home {1000 * max(r[2] for r in runs):.2f} mm"
    )
    common.emit(TOOL, f"physics:{name}", "steps/s", [r[0] for r in runs], note)


# ---------------------------------------------------------------------------------------------
# Rendering


NEAR_M = 0.01


def camera_matrices(cam):
    view = p.computeViewMatrix(list(cam.eye), list(cam.eye + cam.forward), list(cam.up))
    proj = p.computeProjectionMatrixFOV(cam.fov_y_deg, cam.width / cam.height, NEAR_M, cam.max_depth)
    return view, proj


def render_frame(cam, view, proj):
    """RGB, depth (in metres) and segmentation of one camera: one frame."""
    _, _, rgb, depth, seg = p.getCameraImage(cam.width, cam.height, view, proj, renderer=p.ER_TINY_RENDERER)
    far = cam.max_depth
    return rgb, far * NEAR_M / (far - (far - NEAR_M) * np.asarray(depth)), seg


def render(export, size):
    cameras = common.load_cameras(export, size)
    scene = common.load_scene(export, "table3")
    p.connect(p.DIRECT)
    world = World(scene)
    world.settle()
    mats = [camera_matrices(c) for c in cameras]
    rates = []
    for _ in range(RENDER_RUNS):
        per_cam = []
        for c, (view, proj) in zip(cameras, mats):
            s = common.timed(lambda: [render_frame(c, view, proj) for _ in range(RENDER_FRAMES)])
            per_cam.append(RENDER_FRAMES / s)
        rates.append(sum(per_cam) / len(per_cam))
    p.disconnect()
    note = (
        f"getCameraImage ER_TINY_RENDERER (CPU, one thread), RGB + depth + segmentation per call, "
        f"depth linearised, {cameras[0].width}x{cameras[0].height}, mean of {len(cameras)} cameras"
    )
    common.emit(TOOL, f"render:{size}", "frames/s", rates, note)


# ---------------------------------------------------------------------------------------------
# Inverse kinematics


def ik_solve(arm, target_p, target_q, seed):
    """Seconds of one calculateInverseKinematics call from `seed`, and its six joint values."""
    arm.set_q(seed, arm.arm.finger_open_m)
    gp, gq = common.gripper_from_tcp(target_p, target_q, arm.arm.tcp_offset_m)
    t = time.perf_counter()
    q = p.calculateInverseKinematics(
        arm.body,
        arm.gripper,
        list(gp),
        xyzw(gq),
        maxNumIterations=IK_ITERATIONS,
        residualThreshold=IK_RESIDUAL,
        jointDamping=arm.ik_damping,
    )
    seconds = time.perf_counter() - t
    return seconds, [q[k] for k in arm.ik_slots]


def ik_errors(arm, q, target_p, target_q):
    arm.set_q(q, arm.arm.finger_open_m)
    tp, tq = arm.tcp()
    return float(np.linalg.norm(tp - target_p)), common.qangle(tq, target_q)


def ik(export):
    prob = common.load_ik(export)
    p.connect(p.DIRECT)
    arm = ArmHandle(common.load_arm(export))
    us, within_m, within_both = [], 0, 0
    for tp, tq in zip(prob.positions, prob.quats):
        seconds, q = ik_solve(arm, tp, tq, prob.seed_q)
        us.append(1e6 * seconds)
        dm, da = ik_errors(arm, q, tp, tq)
        within_m += dm < prob.tol_m
        within_both += dm < prob.tol_m and da < prob.tol_rad
    p.disconnect()
    n = len(us)
    note = (
        f"calculateInverseKinematics (DLS) on {arm.arm.gripper_link}, maxNumIterations={IK_ITERATIONS}, "
        f"residualThreshold={IK_RESIDUAL:g}, jointDamping={IK_DAMPING:g}, from seed_q each time; "
        f"{within_m} of {n} within {1000 * prob.tol_m:g} mm, {within_both} of {n} within {1000 * prob.tol_m:g} mm and "
        f"{1000 * prob.tol_rad:g} mrad (PyBullet FK)"
    )
    samples = [common.quantile(us, 0.1), common.median(us), common.quantile(us, 0.9)]
    common.emit(TOOL, "ik", "µs", samples, note, value=samples[1])


def items(export):
    out = [(f"physics:{n}", lambda n=n: physics(export, n)) for n in common.scene_names(export)]
    out += [(f"render:{s}", lambda s=s: render(export, s)) for s in (128, 256)]
    out.append(("ik", lambda: ik(export)))
    return out


if __name__ == "__main__":
    common.main(TOOL, items)
