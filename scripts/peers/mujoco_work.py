"""MuJoCo's half of bbsea's peer benchmarks: the work bbsea exports, done by MuJoCo.

Usage: mujoco_work.py --export DIR --work physics:<scene>|render:<size>|all

physics:<scene> (steps/s) -- the exported scene built as an MjSpec: the arm from its URDF
  (static links kept as bodies, so the gripper link exists), every exported body with its boxes
  and cylinders, jointed children as hinge/slide bodies under their parent. As in bbsea: the arm's
  links do not collide with each other but do with everything else; gravity on the arm is
  compensated (bbsea sets the links' gravity scale to 0; here body gravcomp = 1); the six joints
  are held at home by acceleration-based PD motors, made here position actuators with
  kp = stiffness * M_ii and joint damping = damping * M_ii (M_ii the joint-space inertia at home,
  damping on the joint so that MuJoCo's Euler integrator treats it implicitly); each finger has a
  force-based PD (kp, damping, force bound as exported) and the two are coupled by a joint
  equality; friction drives are joint frictionloss; spring drives are position actuators (force-
  bounded when the export bounds them); velocity drives are their saturated torque; contacts
  between the bodies of a joint are excluded, as bbsea disables them. Bodies' masses are shared
  among their colliders by volume. Everything else is MuJoCo's default (Euler, Newton, 100
  iterations, sleeping off). After settle_s of stepping, timed_steps steps are timed (one
  mj_step(nstep=...) call: the loop runs in C, as bbsea's step_n runs in Rust), 5 runs from the
  same start; a body that moves more than 2 cm in a timed run, or an arm that leaves home by more
  than 1 cm, is reported on stderr.

render:<size> (frames/s per camera) -- the table3 scene after the settle, rendered by
  mujoco.Renderer from each camera of cameras-<size>.json (fixed cameras added to the model with
  the exported eye, forward, up and vertical field of view): one frame is update_scene plus three
  render passes, RGB, depth and segmentation, as bbsea's one ray cast gives all three. 7 runs of
  40 frames per camera; a run's figure is the mean of the two cameras' rates. The GL backend is
  MUJOCO_GL (egl by default here; osmesa is tried when egl cannot start); the note names it.

MuJoCo has no IK or planner of its own: no `ik` or `rrt` line.
"""

import os
import subprocess
import sys

os.environ.setdefault("MUJOCO_GL", "egl")  # must precede the import of mujoco

import mujoco  # noqa: E402
import numpy as np  # noqa: E402

import common  # noqa: E402
from common import log  # noqa: E402

TOOL = "mujoco"
RUNS = 5
RENDER_RUNS, RENDER_FRAMES = 7, 40
# Contact bits: arm geoms touch objects, never each other.
ARM_TYPE, ARM_AFFINITY = 2, 1
OBJECT_TYPE, OBJECT_AFFINITY = 1, 3
TORSION_ROLL = [0.005, 0.0001]  # MuJoCo's default torsional and rolling friction


# ---------------------------------------------------------------------------------------------
# Building the model


def colour(name):
    """A stable colour for a body's geoms (only the RGB image needs one)."""
    h = sum(ord(c) * (i + 1) for i, c in enumerate(name))
    return [0.3 + 0.6 * ((h * k) % 97) / 96 for k in (3, 5, 7)] + [1.0]


def add_arm(spec, arm):
    """Configures the URDF's arm in `spec`: contacts, gravity compensation, motors, coupling."""
    fingers = set(arm.fingers)
    for body in spec.bodies[1:]:
        finger = any(j.name in fingers for j in body.joints)
        body.gravcomp = 1.0
        for g in body.geoms:
            g.contype, g.conaffinity = ARM_TYPE, ARM_AFFINITY
            g.friction = [arm.finger_friction if finger else arm.friction, *TORSION_ROLL]
            g.rgba = [0.55, 0.57, 0.6, 1.0]
    for name in arm.joints:
        spec.joint(name).actfrclimited = mujoco.mjtLimited.mjLIMITED_FALSE  # bbsea's are unbounded
        add_pd(spec, name, f"motor:{name}", arm.motor)
    for name in arm.fingers:
        add_pd(spec, name, f"motor:{name}", arm.finger_motor)
    spec.add_equality(
        type=mujoco.mjtEq.mjEQ_JOINT, name1=arm.fingers[1], name2=arm.fingers[0], data=[0, 1, 0, 0, 0] + [0] * 7
    )


def add_pd(spec, joint, actuator, motor):
    """A PD motor on `joint`: a position actuator for the stiffness, joint damping for the
    damping (implicit in MuJoCo's Euler integrator). Acceleration-based gains are per unit
    inertia until scale_acceleration_gains multiplies them by the joint's."""
    spec.joint(joint).damping = [motor.damping, 0.0, 0.0]
    a = spec.add_actuator(name=actuator, target=joint, trntype=mujoco.mjtTrn.mjTRN_JOINT)
    a.set_to_position(kp=motor.stiffness)
    if motor.max_force is not None:
        a.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
        a.forcerange = [-motor.max_force, motor.max_force]


def add_geoms(mbody, body):
    masses = common.collider_masses(body) if not body.fixed else [0.0] * len(body.colliders)
    for c, m in zip(body.colliders, masses):
        g = mbody.add_geom()
        if c.shape == "box":
            g.type, g.size = mujoco.mjtGeom.mjGEOM_BOX, c.size
        else:
            g.type, g.size = mujoco.mjtGeom.mjGEOM_CYLINDER, [c.size[0], c.size[1], 0.0]
        g.pos, g.quat = c.pos, c.quat
        if not body.fixed:
            g.mass = m
        g.friction = [body.friction, *TORSION_ROLL]
        g.contype, g.conaffinity = OBJECT_TYPE, OBJECT_AFFINITY
        g.rgba = colour(body.name)


def add_joint(spec, mbody, scene, j):
    """The hinge or slide of joint `j` on the child's MuJoCo body (placed at rest), with its
    drive."""
    rest_p, rest_q = common.rest_pose(scene, j)
    inv = common.qconj(rest_q)
    jt = mbody.add_joint(
        name=f"joint:{j.child}",
        type=mujoco.mjtJoint.mjJNT_SLIDE if j.type == "slide" else mujoco.mjtJoint.mjJNT_HINGE,
        axis=common.qrot(inv, j.axis),
        pos=common.qrot(inv, j.anchor - rest_p),
        range=j.limits,
        limited=mujoco.mjtLimited.mjLIMITED_TRUE,
    )
    spec.add_exclude(bodyname1=f"body:{j.parent}", bodyname2=f"body:{j.child}")
    d = j.drive
    if d.kind == "friction":
        jt.frictionloss = d.max_force
    elif d.kind == "spring":
        add_pd(spec, jt.name, f"drive:{j.child}", d.pd())
    else:
        # A velocity motor below its speed pushes with its whole bound.
        a = spec.add_actuator(name=f"drive:{j.child}", target=jt.name, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        a.set_to_motor()
        a.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
        a.forcerange = [-d.max_force, d.max_force]


def add_bodies(spec, scene):
    """Every exported body: roots under the world (free unless fixed), children under their
    parent at rest with their joint."""
    parents = scene.parent_joint()
    made = {}
    for i, b in enumerate(scene.bodies):
        j = parents.get(i)
        if j is None:
            mb = spec.worldbody.add_body(name=f"body:{i}", pos=b.pos, quat=b.quat)
            if not b.fixed:
                mb.add_freejoint(name=f"free:{i}")
        else:
            p, q = common.rest_pose(scene, j)
            mb = made[j.parent].add_body(name=f"body:{i}", pos=p, quat=q)
        add_geoms(mb, b)
        if j is not None:
            add_joint(spec, mb, scene, j)
        made[i] = mb


def add_cameras(spec, cameras):
    for c in cameras:
        # A MuJoCo camera looks along its -z with +y up.
        r = np.column_stack([c.right(), c.up, -c.forward])
        spec.worldbody.add_camera(name=c.name, pos=c.eye, quat=common.qfrom_matrix(r), fovy=c.fov_y_deg)


def build(scene, cameras=()):
    """The compiled model of the scene, and a function that puts a fresh MjData in the
    exported start state."""
    spec = mujoco.MjSpec.from_file(scene.arm.urdf)
    spec.compiler.fusestatic = False  # keep the gripper link (a fixed joint) a body
    spec.option.timestep = scene.dt
    spec.option.gravity = scene.gravity
    add_arm(spec, scene.arm)
    add_bodies(spec, scene)
    add_cameras(spec, cameras)
    model = spec.compile()

    def start(data):
        mujoco.mj_resetData(model, data)
        arm = scene.arm
        for name, q in zip(arm.joints, arm.home):
            data.joint(name).qpos = q
            data.actuator(f"motor:{name}").ctrl = q
        for name in arm.fingers:
            data.joint(name).qpos = arm.finger_open_m
            data.actuator(f"motor:{name}").ctrl = arm.finger_open_m
        for j in scene.joints:
            data.joint(f"joint:{j.child}").qpos = j.value
            if j.drive.kind == "spring":
                data.actuator(f"drive:{j.child}").ctrl = j.drive.target
            elif j.drive.kind == "velocity":
                data.actuator(f"drive:{j.child}").ctrl = np.sign(j.drive.speed) * j.drive.max_force
        mujoco.mj_forward(model, data)

    scale_acceleration_gains(model, scene, start)
    return model, start


def scale_acceleration_gains(model, scene, start):
    """Acceleration-based PD gains times each joint's inertia at the start state (the arm's
    motors, and acceleration-model springs)."""
    data = mujoco.MjData(model)
    start(data)
    inertia = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, inertia)
    arm = scene.arm
    gains = [(f"motor:{n}", n, arm.motor) for n in arm.joints]
    gains += [(f"motor:{n}", n, arm.finger_motor) for n in arm.fingers]
    gains += [(f"drive:{j.child}", f"joint:{j.child}", j.drive.pd()) for j in scene.joints if j.drive.kind == "spring"]
    for actuator, joint, motor in gains:
        if motor.kind != "acceleration":
            continue
        dof = model.jnt_dofadr[model.joint(joint).id]
        a = model.actuator(actuator).id
        mii = inertia[dof, dof]
        model.actuator_gainprm[a, 0] = motor.stiffness * mii
        model.actuator_biasprm[a, 1] = -motor.stiffness * mii
        model.dof_damping[dof] = motor.damping * mii


# ---------------------------------------------------------------------------------------------
# Physics


def object_positions(data, scene):
    return {b.name: data.body(f"body:{i}").xpos.copy() for i, b in enumerate(scene.bodies)}


def check_start(data, scene):
    """The built model must put every body where the export has it."""
    for i, b in enumerate(scene.bodies):
        mb = data.body(f"body:{i}")
        dp, da = np.linalg.norm(mb.xpos - b.pos), common.qangle(mb.xquat, b.quat)
        if dp > 1e-3 or da > 1e-3:
            log(f"WARNING {TOOL}: {b.name!r} built {1000 * dp:.1f} mm / {da:.4f} rad off its exported pose")


def tcp_position(data, arm):
    g = data.body(arm.gripper_link)
    return g.xpos + g.xmat.reshape(3, 3)[:, 2] * arm.tcp_offset_m


def check_hold(data, scene, tcp_home, label):
    """Warns when the arm is off home by more than 1 cm at the tool centre point."""
    off = float(np.linalg.norm(tcp_position(data, scene.arm) - tcp_home))
    if off > 0.01:
        log(f"WARNING {TOOL} {label}: the tool centre point is {100 * off:.1f} cm off home")
    return off


def settle(model, data, scene):
    mujoco.mj_step(model, data, nstep=round(scene.settle_s / scene.dt))


def physics_run(model, data, start, scene, tcp_home, label):
    """One run: start state, settle, then the timed steps; the rate and the worst drift."""
    start(data)
    exported = {b.name: b.pos for b in scene.bodies}
    settle(model, data, scene)
    common.warn_drift(TOOL, f"{label} settle", exported, object_positions(data, scene))
    before = object_positions(data, scene)
    n = scene.timed_steps
    seconds = common.timed(lambda: mujoco.mj_step(model, data, nstep=n))
    drift = common.warn_drift(TOOL, label, before, object_positions(data, scene))
    off = check_hold(data, scene, tcp_home, label)
    return n / seconds, drift, off


def physics(export, name):
    scene = common.load_scene(export, name)
    model, start = build(scene)
    data = mujoco.MjData(model)
    start(data)
    check_start(data, scene)
    tcp_home = tcp_position(data, scene.arm).copy()
    runs = [physics_run(model, data, start, scene, tcp_home, f"physics:{name}") for _ in range(RUNS)]
    o = model.opt
    solver = mujoco.mjtSolver(o.solver).name.removeprefix("mjSOL_")
    integrator = mujoco.mjtIntegrator(o.integrator).name.removeprefix("mjINT_")
    note = (
        f"MuJoCo {mujoco.__version__} defaults ({integrator}, {solver}, {o.iterations} iterations, "
        f"cone {mujoco.mjtCone(o.cone).name.removeprefix('mjCONE_')}), timestep {o.timestep:.6g} s, "
        f"{len(scene.bodies)} bodies + the arm (gravcomp, position actuators kp = "
        f"{scene.arm.motor.stiffness:g}·M_ii), sleeping off; worst drift {100 * max(r[1] for r in runs):.2f} cm, "
        f"TCP off home {1000 * max(r[2] for r in runs):.2f} mm"
    )
    common.emit(TOOL, f"physics:{name}", "steps/s", [r[0] for r in runs], note)


# ---------------------------------------------------------------------------------------------
# Rendering


def render_frame(renderer, data, camera):
    """RGB, depth and segmentation of one camera: one frame."""
    renderer.update_scene(data, camera=camera)
    renderer.render()
    renderer.enable_depth_rendering()
    renderer.render()
    renderer.disable_depth_rendering()
    renderer.enable_segmentation_rendering()
    renderer.render()
    renderer.disable_segmentation_rendering()


def render_rates(renderer, data, cameras):
    rates = []
    for _ in range(RENDER_RUNS):
        per_cam = []
        for c in cameras:
            s = common.timed(lambda: [render_frame(renderer, data, c.name) for _ in range(RENDER_FRAMES)])
            per_cam.append(RENDER_FRAMES / s)
        rates.append(sum(per_cam) / len(per_cam))
    return rates


def gl_description():
    backend = os.environ["MUJOCO_GL"]
    if backend in ("egl", "osmesa"):
        from OpenGL import GL

        renderer = GL.glGetString(GL.GL_RENDERER).decode()
        threads = os.environ.get("LP_NUM_THREADS", "default")
        return f"MUJOCO_GL={backend} ({renderer}, LP_NUM_THREADS={threads})"
    return f"MUJOCO_GL={backend}"


def render_elsewhere(export, work):
    """Runs this render item again under osmesa, when egl cannot start."""
    env = dict(os.environ, MUJOCO_GL="osmesa", PYOPENGL_PLATFORM="osmesa")
    cmd = [sys.executable, __file__, "--export", str(export), "--work", work]
    code = subprocess.run(cmd, env=env).returncode
    if code:
        sys.exit(code)


def render(export, size):
    work = f"render:{size}"
    cameras = common.load_cameras(export, size)
    scene = common.load_scene(export, "table3")
    model, start = build(scene, cameras)
    data = mujoco.MjData(model)
    start(data)
    settle(model, data, scene)
    try:
        renderer = mujoco.Renderer(model, cameras[0].height, cameras[0].width)
    except Exception as e:  # the GL backend could not start
        if os.environ["MUJOCO_GL"] != "egl":
            raise
        log(f"{TOOL}: MUJOCO_GL=egl failed ({e}); trying osmesa")
        return render_elsewhere(export, work)
    rates = render_rates(renderer, data, cameras)
    note = (
        f"mujoco.Renderer, update_scene + RGB, depth, segmentation passes per frame, "
        f"{cameras[0].width}x{cameras[0].height}, {gl_description()}, mean of {len(cameras)} cameras"
    )
    renderer.close()
    common.emit(TOOL, work, "frames/s", rates, note)


def items(export):
    out = [(f"physics:{n}", lambda n=n: physics(export, n)) for n in common.scene_names(export)]
    out += [(f"render:{s}", lambda s=s: render(export, s)) for s in (128, 256)]
    return out


if __name__ == "__main__":
    common.main(TOOL, items)
