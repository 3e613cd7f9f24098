"""OMPL's half of bbsea's peer benchmarks: the planning problem of rrt.json, solved by OMPL.

Usage: ompl_work.py --export DIR --work rrt|rrt+simplify|ompl+mujoco:rrt|all

rrt (ms per plan) -- OMPL's RRTConnect in a 6-D RealVectorStateSpace bounded by lower/upper,
  from start to goal, range = range_rad, edges checked every resolution_rad (given to OMPL as a
  fraction of the space's maximum extent). A state is valid when no arm link (fingers at
  fingers_m) comes within margin_m of an obstacle box: PyBullet's getClosestPoints(distance =
  margin_m) between the arm (loadURDF, joints set by resetJointStatesMultiDof) and each box, the
  links named in table_exempt_links not checked against the table. One plan per seed: OMPL's
  RNG is seeded once (RNG.setSeed must precede every other OMPL call), so the `seeds` plans are
  that many successive draws, the same in every run. Only solve() is timed (setup() is not).
  Differences from bbsea's RRT-Connect: OMPL measures range and edge resolution in the L2 norm
  where bbsea uses the max-norm (L2 >= max-norm, so OMPL's steps are shorter and its edges checked
  at least as densely); OMPL's margin is a true distance (a rounded inflation of each box) where
  bbsea inflates the box's sides (sharp corners); and bbsea's figure includes its 60 random
  shortcuts, so it compares with rrt+simplify.

rrt+simplify (ms per plan) -- the same plans, solve() plus simplifySolution() (OMPL's full
  simplifier: vertex reduction, shortcutting, B-spline smoothing, which does more than bbsea's
  60 shortcuts). Running `rrt` or `rrt+simplify` prints both lines (they come from the same plans).

ompl+mujoco:rrt -- the same planner and timing with MuJoCo's collision detection as the checker,
  printed as tool "ompl+mujoco", works rrt and rrt+simplify: the arm's geoms and the boxes in one
  model, geom margin = margin_m on the boxes, mj_kinematics then mj_collision; a contact between a
  checked link and a box makes the state invalid. On 5000 random states of the exported problem
  it disagreed with the PyBullet checker on 11, every one within 0.5 mm of the margin. The arm's
  base, welded to the world, is never tested against the boxes (bbsea tests it against the wall,
  which it cannot reach).
"""

import time
from importlib.metadata import version

from ompl import base as ob
from ompl import geometric as og
from ompl import util as ou

ou.RNG.setSeed(1)  # before any other OMPL object draws its seed
ou.setLogLevel(ou.LOG_WARN)

import mujoco  # noqa: E402
import pybullet as p  # noqa: E402

import common  # noqa: E402
from common import log  # noqa: E402

TOOL = "ompl"
SOLVE_LIMIT_S = 30.0


# ---------------------------------------------------------------------------------------------
# Validity checkers


class BulletChecker:
    """Arm and obstacle boxes in a PyBullet DIRECT client; counts its checks."""

    name = "PyBullet getClosestPoints"

    def __init__(self, arm, prob):
        p.connect(p.DIRECT)
        self.body = p.loadURDF(arm.urdf, useFixedBase=True)
        info = [p.getJointInfo(self.body, i) for i in range(p.getNumJoints(self.body))]
        joint_of = {j[1].decode(): j[0] for j in info}
        link_of = {j[12].decode(): j[0] for j in info}
        link_of[p.getBodyInfo(self.body)[0].decode()] = -1
        unknown = [n for n in prob.table_exempt_links if n not in link_of]
        if unknown:
            raise common.InputError(f"rrt.json: `table_exempt_links` names no link of the arm: {unknown}")
        self.joints = [joint_of[n] for n in arm.joints]
        for n in arm.fingers:
            p.resetJointState(self.body, joint_of[n], prob.fingers_m)
        exempt = {link_of[n] for n in prob.table_exempt_links}
        self.obstacles = [(self.box(o), exempt if o.name == "table" else set()) for o in prob.obstacles]
        self.margin = prob.margin_m
        self.checks = 0

    @staticmethod
    def box(o):
        shape = p.createCollisionShape(p.GEOM_BOX, halfExtents=list(0.5 * (o.hi - o.lo)))
        return p.createMultiBody(0.0, shape, basePosition=list(0.5 * (o.hi + o.lo)))

    def __call__(self, state):
        self.checks += 1
        p.resetJointStatesMultiDof(self.body, self.joints, [[state[i]] for i in range(6)])
        for box, exempt in self.obstacles:
            for pt in p.getClosestPoints(self.body, box, self.margin):
                if pt[3] not in exempt:
                    return False
        return True

    def close(self):
        p.disconnect()


class MujocoChecker:
    """Arm geoms and obstacle boxes in one MuJoCo model; counts its checks."""

    name = "MuJoCo mj_collision"

    def __init__(self, arm, prob):
        spec = mujoco.MjSpec.from_file(arm.urdf)
        spec.compiler.fusestatic = False
        for body in spec.bodies[1:]:
            for g in body.geoms:
                g.contype, g.conaffinity = 1, 0  # arm geoms meet boxes only
        for o in prob.obstacles:
            spec.worldbody.add_geom(
                name=f"obstacle:{o.name}",
                type=mujoco.mjtGeom.mjGEOM_BOX,
                size=0.5 * (o.hi - o.lo),
                pos=0.5 * (o.hi + o.lo),
                margin=prob.margin_m,
                contype=0,
                conaffinity=1,
            )
        self.model = spec.compile()
        self.data = mujoco.MjData(self.model)
        m = self.model
        self.qadr = [m.jnt_qposadr[m.joint(n).id] for n in arm.joints]
        for n in arm.fingers:
            self.data.qpos[m.jnt_qposadr[m.joint(n).id]] = prob.fingers_m
        unknown = [n for n in prob.table_exempt_links if mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, n) < 0]
        if unknown:
            raise common.InputError(f"rrt.json: `table_exempt_links` names no link of the arm: {unknown}")
        exempt_bodies = {m.body(n).id for n in prob.table_exempt_links}
        table = {m.geom(f"obstacle:{o.name}").id for o in prob.obstacles if o.name == "table"}
        self.exempt = {(g, t) for g in range(m.ngeom) if m.geom_bodyid[g] in exempt_bodies for t in table}
        self.checks = 0

    def __call__(self, state):
        self.checks += 1
        d = self.data
        d.qpos[self.qadr] = [state[i] for i in range(6)]
        mujoco.mj_kinematics(self.model, d)
        mujoco.mj_collision(self.model, d)
        geom = d.contact.geom[: d.ncon]
        return all((a, b) in self.exempt or (b, a) in self.exempt for a, b in geom)

    def close(self):
        pass


# ---------------------------------------------------------------------------------------------
# Planning


def state_of(space, q):
    s = space.allocState()
    for i, v in enumerate(q):
        s[i] = float(v)
    return s


def setup(prob, checker):
    space = ob.RealVectorStateSpace(6)
    bounds = ob.RealVectorBounds(6)
    for i in range(6):
        bounds.setLow(i, float(prob.lower[i]))
        bounds.setHigh(i, float(prob.upper[i]))
    space.setBounds(bounds)
    ss = og.SimpleSetup(space)
    ss.setStateValidityChecker(checker)
    si = ss.getSpaceInformation()
    si.setStateValidityCheckingResolution(prob.resolution_rad / space.getMaximumExtent())
    planner = og.RRTConnect(si)
    planner.setRange(prob.range_rad)
    ss.setPlanner(planner)
    ss.setStartAndGoalStates(state_of(space, prob.start), state_of(space, prob.goal))
    ss.setup()
    return ss


def plan(prob, checker):
    """One plan: (solve seconds, simplify seconds, collision checks) or None when it fails."""
    ss = setup(prob, checker)
    checker.checks = 0
    t = time.perf_counter()
    status = ss.solve(SOLVE_LIMIT_S)
    solve_s = time.perf_counter() - t
    if status.getStatus() != ob.PlannerStatus.EXACT_SOLUTION:
        log(f"{TOOL}: no exact solution ({status.asString()}) after {solve_s:.1f} s")
        return None
    checks = checker.checks
    t = time.perf_counter()
    ss.simplifySolution()
    return solve_s, time.perf_counter() - t, checks


def plans(prob, checker):
    runs = [plan(prob, checker) for _ in range(prob.seeds)]
    checker.close()
    done = [r for r in runs if r is not None]
    if not done:
        log(f"{TOOL}: every plan failed")
        raise SystemExit(1)
    return done, len(runs) - len(done)


def rrt(export, tool, checker_type):
    prob = common.load_rrt(export)
    checker = checker_type(common.load_arm(export), prob)
    done, failed = plans(prob, checker)
    checks = common.median([r[2] for r in done])
    note = (
        f"OMPL {version('ompl')} RRTConnect, solve() timed, range {prob.range_rad:g}, "
        f"resolution {prob.resolution_rad:g} rad (L2), "
        f"validity by {checker.name} (margin {1000 * prob.margin_m:g} mm), Python callback, "
        f"{checks:.0f} collision checks (median), {len(done)} of {len(done) + failed} plans solved, RNG seed 1"
    )
    common.emit(tool, "rrt", "ms", [1e3 * r[0] for r in done], note)
    common.emit(tool, "rrt+simplify", "ms", [1e3 * (r[0] + r[1]) for r in done], note + "; + simplifySolution()")


def items(export):
    both = lambda: rrt(export, TOOL, BulletChecker)  # noqa: E731
    return [
        ("rrt", both),
        ("rrt+simplify", both),
        ("ompl+mujoco:rrt", lambda: rrt(export, "ompl+mujoco", MujocoChecker)),
    ]


if __name__ == "__main__":
    common.main(TOOL, items)
