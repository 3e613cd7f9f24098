"""Shared helpers of the peer benchmarks (mujoco_work.py, pybullet_work.py, ompl_work.py).

They read the work bbsea exports (`cargo bench --bench peers -- export DIR`): the scenes
(`scene-<name>.json`), the cameras (`cameras-<size>.json`), the IK targets (`ik.json`) and the
planning problem (`rrt.json`); they hold the quaternion maths both simulators need to place
jointed bodies, the statistics bbsea uses (nearest-rank quantiles), the drift check that tells a
peer simulating nonsense, and the one-JSON-line-per-result output.

Quaternions are numpy arrays, w first, as in the export; PyBullet's x-y-z-w order is converted
only where PyBullet is called.
"""

import argparse
import json
import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np


class InputError(Exception):
    """Malformed or missing export input; the message names the file and field."""


# ---------------------------------------------------------------------------------------------
# Reading the export


def load_json(path):
    """The parsed JSON of `path`, or an InputError naming it."""
    try:
        return json.loads(Path(path).read_text())
    except FileNotFoundError:
        raise InputError(f"{path}: no such file") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise InputError(f"{path}: {e}") from None


def field(obj, key, where, kind, default=None):
    """`obj[key]` checked to be of `kind` ("num", "int", "str", "bool", "list", "dict", or an
    int n: a list of n numbers); `default` when absent and a default is given."""
    if not isinstance(obj, dict):
        raise InputError(f"{where}: expected an object")
    if key not in obj:
        if default is not None:
            return default
        raise InputError(f"{where}: missing field `{key}`")
    v = obj[key]
    ok = {
        "num": lambda x: isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x),
        "int": lambda x: isinstance(x, int) and not isinstance(x, bool),
        "str": lambda x: isinstance(x, str),
        "bool": lambda x: isinstance(x, bool),
        "list": lambda x: isinstance(x, list),
        "dict": lambda x: isinstance(x, dict),
    }
    if isinstance(kind, int):
        good = isinstance(v, list) and len(v) == kind and all(ok["num"](x) for x in v)
        if not good:
            raise InputError(f"{where}: `{key}` must be a list of {kind} numbers")
        return np.array(v, dtype=float)
    if not ok[kind](v):
        raise InputError(f"{where}: `{key}` must be of type {kind}")
    return float(v) if kind == "num" else v


def unit_quat(obj, key, where):
    """A w-first quaternion field, normalised (rejected if far from unit length)."""
    q = field(obj, key, where, 4)
    n = np.linalg.norm(q)
    if abs(n - 1.0) > 1e-3:
        raise InputError(f"{where}: `{key}` is not a unit quaternion (norm {n:.4f})")
    return q / n


@dataclass
class Collider:
    shape: str  # "box" or "cylinder" (along its own z)
    size: np.ndarray  # box: half extents; cylinder: [radius, half_height]
    pos: np.ndarray
    quat: np.ndarray

    def volume(self):
        if self.shape == "box":
            return 8.0 * float(np.prod(self.size))
        return 2.0 * math.pi * self.size[0] ** 2 * self.size[1]


@dataclass
class Body:
    name: str
    fixed: bool
    mass: float
    friction: float
    pos: np.ndarray
    quat: np.ndarray
    colliders: list


@dataclass
class Drive:
    kind: str  # "friction", "velocity" or "spring"
    max_force: float  # None when unbounded
    speed: float = 0.0
    target: float = 0.0
    stiffness: float = 0.0
    damping: float = 0.0
    model: str = "force"  # spring gains per unit force or per unit acceleration

    def pd(self):
        """A spring drive as a PD motor."""
        return Motor(self.stiffness, self.damping, self.model, self.max_force)


@dataclass
class Joint:
    type: str  # "slide" or "hinge"
    parent: int
    child: int
    axis: np.ndarray  # unit, parent frame
    anchor: np.ndarray  # parent frame
    limits: np.ndarray
    value: float
    drive: Drive


@dataclass
class Motor:
    stiffness: float
    damping: float
    kind: str  # "acceleration" or "force"
    max_force: float  # None when unbounded


@dataclass
class Arm:
    urdf: str
    joints: list
    fingers: list
    home: np.ndarray
    finger_open_m: float
    gripper_link: str
    tcp_offset_m: float
    friction: float
    finger_friction: float
    motor: Motor
    finger_motor: Motor


@dataclass
class Scene:
    name: str
    dt: float
    gravity: np.ndarray
    settle_s: float
    timed_steps: int
    arm: Arm
    bodies: list
    joints: list

    def parent_joint(self):
        """Body index -> the joint that attaches it to its parent."""
        return {j.child: j for j in self.joints}


def _collider(c, where):
    shape = field(c, "shape", where, "str")
    if shape == "box":
        size = field(c, "half_extents", where, 3)
    elif shape == "cylinder":
        size = np.array([field(c, "radius", where, "num"), field(c, "half_height", where, "num")])
    else:
        raise InputError(f"{where}: unknown `shape` {shape!r} (box or cylinder)")
    if np.any(size <= 0):
        raise InputError(f"{where}: sizes must be positive")
    return Collider(shape, size, field(c, "position", where, 3), unit_quat(c, "quaternion_wxyz", where))


def _body(b, where):
    fixed = field(b, "fixed", where, "bool")
    mass = field(b, "mass", where, "num")
    colliders = [_collider(c, f"{where}.colliders[{i}]") for i, c in enumerate(field(b, "colliders", where, "list"))]
    if not fixed and mass <= 0:
        raise InputError(f"{where}: a dynamic body needs a positive `mass`")
    if not colliders:
        raise InputError(f"{where}: `colliders` is empty")
    return Body(
        field(b, "name", where, "str"),
        fixed,
        mass,
        field(b, "friction", where, "num"),
        field(b, "position", where, 3),
        unit_quat(b, "quaternion_wxyz", where),
        colliders,
    )


def _drive(d, where):
    kind = field(d, "kind", where, "str")
    bound = d.get("max_force")
    max_force = None if bound is None else field(d, "max_force", where, "num")
    if kind == "friction":
        return Drive(kind, field(d, "max_force", where, "num"))
    if kind == "velocity":
        return Drive(kind, field(d, "max_force", where, "num"), speed=field(d, "speed", where, "num"))
    if kind == "spring":
        model = field(d, "model", where, "str", default="force")
        if model not in ("force", "acceleration"):
            raise InputError(f"{where}: `model` must be force or acceleration")
        return Drive(
            kind,
            max_force,
            target=field(d, "target", where, "num"),
            stiffness=field(d, "stiffness", where, "num"),
            damping=field(d, "damping", where, "num"),
            model=model,
        )
    raise InputError(f"{where}: unknown drive `kind` {kind!r} (friction, velocity or spring)")


def _joint(j, where, n_bodies, bodies):
    jtype = field(j, "type", where, "str")
    if jtype not in ("slide", "hinge"):
        raise InputError(f"{where}: `type` must be slide or hinge")
    parent, child = field(j, "parent", where, "int"), field(j, "child", where, "int")
    if not (0 <= parent < child < n_bodies):
        raise InputError(f"{where}: `parent` must come before `child`, both indices into bodies")
    if bodies[child].fixed:
        raise InputError(f"{where}: child body {bodies[child].name!r} is fixed")
    axis = field(j, "axis", where, 3)
    if abs(np.linalg.norm(axis) - 1.0) > 1e-3:
        raise InputError(f"{where}: `axis` is not a unit vector")
    return Joint(
        jtype,
        parent,
        child,
        axis / np.linalg.norm(axis),
        field(j, "anchor", where, 3),
        field(j, "limits", where, 2),
        field(j, "value", where, "num"),
        _drive(field(j, "drive", where, "dict"), f"{where}.drive"),
    )


def _motor(m, where):
    bound = m.get("max_force")
    return Motor(
        field(m, "stiffness", where, "num"),
        field(m, "damping", where, "num"),
        field(m, "kind", where, "str", default="force"),
        None if bound is None else field(m, "max_force", where, "num"),
    )


def _arm(a, where):
    joints = field(a, "joints", where, "list")
    fingers = field(a, "fingers", where, "list")
    if len(joints) != 6 or len(fingers) != 2 or not all(isinstance(n, str) for n in joints + fingers):
        raise InputError(f"{where}: `joints` must name 6 joints and `fingers` 2")
    urdf = field(a, "urdf", where, "str")
    if not Path(urdf).is_file():
        raise InputError(f"{where}: `urdf` {urdf!r} is not a file")
    return Arm(
        urdf,
        joints,
        fingers,
        field(a, "home", where, 6),
        field(a, "finger_open_m", where, "num"),
        field(a, "gripper_link", where, "str"),
        field(a, "tcp_offset_m", where, "num"),
        field(a, "friction", where, "num"),
        field(a, "finger_friction", where, "num"),
        _motor(field(a, "motor", where, "dict"), f"{where}.motor"),
        _motor(field(a, "finger_motor", where, "dict"), f"{where}.finger_motor"),
    )


def scene_names(export):
    """The scenes exported in `export`, sorted."""
    return sorted(p.name[len("scene-") : -len(".json")] for p in Path(export).glob("scene-*.json"))


def load_arm(export):
    """The arm of the export's first scene (ik.json and rrt.json do not repeat it)."""
    names = scene_names(export)
    if not names:
        raise InputError(f"{export}: no scene-<name>.json to take the arm from")
    return load_scene(export, names[0]).arm


def load_scene(export, name):
    """The scene `name` of the export directory."""
    path = Path(export) / f"scene-{name}.json"
    s = load_json(path)
    where = path.name
    raw_bodies = field(s, "bodies", where, "list")
    bodies = [_body(b, f"{where}: bodies[{i}]") for i, b in enumerate(raw_bodies)]
    joints = [
        _joint(j, f"{where}: joints[{i}]", len(bodies), bodies)
        for i, j in enumerate(field(s, "joints", where, "list"))
    ]
    children = [j.child for j in joints]
    if len(set(children)) != len(children):
        raise InputError(f"{where}: a body is the child of two joints")
    scene = Scene(
        field(s, "scene", where, "str"),
        field(s, "dt", where, "num"),
        field(s, "gravity", where, 3),
        field(s, "settle_s", where, "num", default=0.5),
        field(s, "timed_steps", where, "int", default=2400),
        _arm(field(s, "arm", where, "dict"), f"{where}: arm"),
        bodies,
        joints,
    )
    if scene.dt <= 0:
        raise InputError(f"{where}: `dt` must be positive")
    return scene


@dataclass
class Camera:
    name: str
    width: int
    height: int
    fov_y_deg: float
    eye: np.ndarray
    forward: np.ndarray
    up: np.ndarray
    max_depth: float

    def right(self):
        return np.cross(self.forward, self.up)


def load_cameras(export, size):
    """The cameras of `cameras-<size>.json`."""
    path = Path(export) / f"cameras-{size}.json"
    raw = load_json(path)
    if not isinstance(raw, list) or not raw:
        raise InputError(f"{path.name}: expected a non-empty list of cameras")
    cams = []
    for i, c in enumerate(raw):
        where = f"{path.name}: [{i}]"
        cam = Camera(
            field(c, "name", where, "str"),
            field(c, "width", where, "int"),
            field(c, "height", where, "int"),
            field(c, "fov_y_deg", where, "num"),
            field(c, "eye", where, 3),
            field(c, "forward", where, 3),
            field(c, "up", where, 3),
            field(c, "max_depth", where, "num", default=4.0),
        )
        if abs(np.dot(cam.forward, cam.up)) > 1e-3 or abs(np.linalg.norm(cam.forward) - 1) > 1e-3:
            raise InputError(f"{where}: `forward` and `up` must be unit and perpendicular")
        cams.append(cam)
    return cams


@dataclass
class IkProblem:
    positions: np.ndarray  # (n, 3) tool centre points
    quats: np.ndarray  # (n, 4) w first
    seed_q: np.ndarray
    tol_m: float
    tol_rad: float


def load_ik(export):
    """The IK targets of `ik.json`."""
    path = Path(export) / "ik.json"
    raw = load_json(path)
    where = path.name
    targets = field(raw, "tcp_targets", where, "list")
    if not targets:
        raise InputError(f"{where}: `tcp_targets` is empty")
    pos = [field(t, "position", f"{where}: tcp_targets[{i}]", 3) for i, t in enumerate(targets)]
    quat = [unit_quat(t, "quaternion_wxyz", f"{where}: tcp_targets[{i}]") for i, t in enumerate(targets)]
    return IkProblem(
        np.array(pos),
        np.array(quat),
        field(raw, "seed_q", where, 6),
        field(raw, "tol_m", where, "num"),
        field(raw, "tol_rad", where, "num"),
    )


@dataclass
class Obstacle:
    name: str
    lo: np.ndarray
    hi: np.ndarray


@dataclass
class RrtProblem:
    start: np.ndarray
    goal: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    obstacles: list
    margin_m: float
    range_rad: float
    resolution_rad: float
    seeds: int
    table_exempt_links: list
    fingers_m: float


def load_rrt(export):
    """The planning problem of `rrt.json`."""
    path = Path(export) / "rrt.json"
    raw = load_json(path)
    where = path.name
    obstacles = []
    for i, o in enumerate(field(raw, "obstacles", where, "list")):
        w = f"{where}: obstacles[{i}]"
        ob = Obstacle(field(o, "name", w, "str"), field(o, "min", w, 3), field(o, "max", w, 3))
        if np.any(ob.hi <= ob.lo):
            raise InputError(f"{w}: `max` must exceed `min` on every axis")
        obstacles.append(ob)
    exempt = field(raw, "table_exempt_links", where, "list")
    if not all(isinstance(n, str) for n in exempt):
        raise InputError(f"{where}: `table_exempt_links` must be link names")
    p = RrtProblem(
        field(raw, "start", where, 6),
        field(raw, "goal", where, 6),
        field(raw, "lower", where, 6),
        field(raw, "upper", where, 6),
        obstacles,
        field(raw, "margin_m", where, "num"),
        field(raw, "range_rad", where, "num"),
        field(raw, "resolution_rad", where, "num"),
        field(raw, "seeds", where, "int"),
        exempt,
        field(raw, "fingers_m", where, "num"),
    )
    if np.any(p.upper <= p.lower):
        raise InputError(f"{where}: `upper` must exceed `lower` on every joint")
    return p


# ---------------------------------------------------------------------------------------------
# Quaternions (w first) and poses


def qmul(a, b):
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return np.array(
        [
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ]
    )


def qconj(q):
    return np.array([q[0], -q[1], -q[2], -q[3]])


def qrot(q, v):
    """`v` turned by `q`."""
    return qmul(qmul(q, np.array([0.0, *v])), qconj(q))[1:]


def qaxis(axis, angle):
    """The turn by `angle` about the unit `axis`."""
    s = math.sin(0.5 * angle)
    return np.array([math.cos(0.5 * angle), *(s * np.asarray(axis, dtype=float))])


def qangle(a, b):
    """The angle of the turn from `a` to `b`, radians."""
    d = qmul(qconj(a), b)
    return 2.0 * math.atan2(float(np.linalg.norm(d[1:])), abs(float(d[0])))


def qfrom_matrix(r):
    """The unit quaternion of a rotation matrix."""
    t = np.trace(r)
    if t > 0:
        s = 2.0 * math.sqrt(t + 1.0)
        q = [0.25 * s, (r[2, 1] - r[1, 2]) / s, (r[0, 2] - r[2, 0]) / s, (r[1, 0] - r[0, 1]) / s]
    else:
        i = int(np.argmax(np.diag(r)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * math.sqrt(1.0 + r[i, i] - r[j, j] - r[k, k])
        q = [0.0] * 4
        q[0] = (r[k, j] - r[j, k]) / s
        q[1 + i] = 0.25 * s
        q[1 + j] = (r[j, i] + r[i, j]) / s
        q[1 + k] = (r[k, i] + r[i, k]) / s
    q = np.array(q)
    return q / np.linalg.norm(q)


def xyzw(q):
    """PyBullet's order of a w-first quaternion."""
    return [q[1], q[2], q[3], q[0]]


def wxyz(q):
    """A w-first quaternion from PyBullet's order."""
    return np.array([q[3], q[0], q[1], q[2]])


def compose(pa, qa, pb, qb):
    """Pose a * pose b."""
    return pa + qrot(qa, pb), qmul(qa, qb)


def relative(pa, qa, pb, qb):
    """Pose b in the frame of pose a: a^-1 * b."""
    qi = qconj(qa)
    return qrot(qi, pb - pa), qmul(qi, qb)


def rest_pose(scene, joint):
    """The child's pose in its parent's frame at joint coordinate 0 (its rest)."""
    parent, child = scene.bodies[joint.parent], scene.bodies[joint.child]
    p, q = relative(parent.pos, parent.quat, child.pos, child.quat)
    if joint.type == "slide":
        return p - joint.value * joint.axis, q
    undo = qaxis(joint.axis, -joint.value)
    return joint.anchor + qrot(undo, p - joint.anchor), qmul(undo, q)


def collider_masses(body):
    """The body's mass shared among its colliders by volume (uniform density)."""
    vols = np.array([c.volume() for c in body.colliders])
    return body.mass * vols / vols.sum()


def centre_of_mass(body):
    """The body's centre of mass in its frame, colliders of uniform density."""
    m = collider_masses(body)
    return sum(mi * c.pos for mi, c in zip(m, body.colliders)) / m.sum()


def tcp_from_gripper(pos, quat, offset):
    """The tool centre point of a gripper-link pose."""
    return compose(pos, quat, np.array([0.0, 0.0, offset]), np.array([1.0, 0.0, 0.0, 0.0]))


def gripper_from_tcp(pos, quat, offset):
    """The gripper-link pose of a tool-centre-point pose."""
    return compose(pos, quat, np.array([0.0, 0.0, -offset]), np.array([1.0, 0.0, 0.0, 0.0]))


# ---------------------------------------------------------------------------------------------
# Statistics, checks and output


def quantile(v, q):
    """The `q` quantile of `v`, nearest rank (as bbsea's benches compute it)."""
    s = sorted(v)
    return s[int(math.floor((len(s) - 1) * q + 0.5))]  # halves away from zero, as Rust's round


def median(v):
    return quantile(v, 0.5)


def log(*parts):
    print(*parts, file=sys.stderr, flush=True)


def warn_drift(tool, label, before, after, limit_m=0.02):
    """Warns about every body that moved more than `limit_m` between two {name: position}
    maps; returns the largest displacement."""
    worst = 0.0
    for name, p in before.items():
        d = float(np.linalg.norm(after[name] - p))
        worst = max(worst, d)
        if d > limit_m:
            log(f"WARNING {tool} {label}: {name!r} moved {100 * d:.1f} cm during the timed run")
    return worst


def emit(tool, work, unit, samples, note, value=None):
    """Prints one result line; `value` defaults to the median of the samples."""
    line = {
        "tool": tool,
        "work": work,
        "value": float(median(samples) if value is None else value),
        "unit": unit,
        "samples": [float(x) for x in samples],
        "note": note,
    }
    print(json.dumps(line, ensure_ascii=False), flush=True)


def timed(fn):
    """Seconds that `fn()` takes."""
    t = time.perf_counter()
    fn()
    return time.perf_counter() - t


def main(tool, items_of):
    """Command line of a peer script: `--export DIR --work ID|all`. `items_of(export)` lists
    (work id, function) pairs; each function prints its own lines."""
    ap = argparse.ArgumentParser(description=f"{tool} peer of bbsea's benchmarks")
    ap.add_argument("--export", required=True, help="directory written by `peers export`")
    ap.add_argument("--work", required=True, help="a work id, or `all`")
    args = ap.parse_args()
    try:
        if not Path(args.export).is_dir():
            raise InputError(f"{args.export}: not a directory")
        items = items_of(args.export)
        chosen = [(w, f) for w, f in items if args.work in ("all", w)]
        if args.work == "all":  # items that print the same lines run once
            chosen = [(w, f) for k, (w, f) in enumerate(chosen) if all(f is not g for _, g in chosen[:k])]
        if not chosen:
            known = ", ".join(w for w, _ in items)
            log(f"{tool}: unknown work item {args.work!r}; this script runs: {known}, all")
            sys.exit(2)
        for _, fn in chosen:
            fn()
    except InputError as e:
        log(f"{tool}: bad input: {e}")
        sys.exit(3)
