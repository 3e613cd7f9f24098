"""Where CPU time goes, by stage, from `perf script --no-inline` output.

`attempt`: one `bbsea collect` run, per attempt. `step`: one physics run (`examples/profile_step`),
per physics step, by part of rapier's pipeline.

Every sample's stack is walked from the leaf towards the root; the first frame that names a stage
decides it. Attempt stages:

- physics   rapier's pipeline step (the arm's multibody, contacts, joints)
- rendering the recorded cameras' ray casts (rendered for the MCAP episode)
- sensing   the scene-graph senses: the cameras rendered for `observe`, back-projection, clouds,
            states, relations, the graph's text
- planning  IK, RRT-Connect, collision checks, trajectories, the primitives' own logic
- writing   the episode file: image messages, zstd, MCAP
- brain     the scripted brain's parsing and planning, the judge
- start-up  the process's start (the dynamic loader, libtorch's operator registry): once a run,
            printed apart and left out of the per-attempt figures
- other     the kernel, the scheduler, allocation

Step stages: the arm's multibody (its joint-space mass matrix, factorised each substep, and
forward kinematics), the contact constraints, the joint constraints (the arm's motors and limits,
the objects' joints), the rest of the solver, collision detection (broad and narrow phase, parry),
CCD checks, the rest of the pipeline (islands, integration, bookkeeping), other.

Usage: python3 scripts/perf_stages.py attempt|step PERF_SCRIPT.txt SAMPLE_HZ COUNT
(COUNT: attempts or steps). Prints a Markdown table: CPU time per attempt (ms) or per step (µs)
and share of the samples per stage.
"""

import sys

ATTEMPT_STAGES = ["physics", "rendering", "sensing", "planning", "writing", "brain", "start-up", "other"]
STEP_STAGES = [
    "multibody (arm)",
    "contact constraints",
    "joint constraints",
    "solver, the rest",
    "collision detection",
    "CCD checks",
    "pipeline, the rest",
    "start-up",
    "other",
]
START_UP = [("_dl_", "start-up"), ("c10::", "start-up"), ("torch::", "start-up")]

# (substring of a frame, stage); the first match from the leaf up wins, except that a render
# frame looks further up for `observe`/`sense_graph` (then it is sensing).
ATTEMPT_FRAMES = [
    ("mcap::", "writing"),
    ("zstd", "writing"),
    ("ZSTD_", "writing"),
    ("bbsea::data::", "writing"),
    ("rapier3d::pipeline::physics_pipeline", "physics"),
    ("bbsea::sim::world::World::step", "physics"),
    ("bbsea::sense::render", "render"),
    ("bbsea::sim::raycast", "render"),
    ("bbsea::sense::camera", "render"),
    ("bbsea::sense::", "sensing"),
    ("bbsea::graph::", "sensing"),
    ("bbsea::collect::episode::sense_graph", "sensing"),
    ("bbsea::act::", "planning"),
    ("bbsea::collect::primitives", "planning"),
    ("bbsea::brain::", "brain"),
    ("bbsea::tasks::", "brain"),
    ("bbsea::collect::recorder", "rendering"),
] + START_UP
STEP_FRAMES = [
    ("multibody", "multibody (arm)"),
    ("quadform", "multibody (arm)"),
    ("linalg::lu", "multibody (arm)"),
    ("contact_constraint", "contact constraints"),
    ("joint_constraint", "joint constraints"),
    ("solver", "solver, the rest"),
    ("narrow_phase", "collision detection"),
    ("broad_phase", "collision detection"),
    ("parry3d", "collision detection"),
    ("RigidBodyCcd", "CCD checks"),
    ("ccd_solver", "CCD checks"),
    ("rapier3d", "pipeline, the rest"),
] + START_UP
SENSING_ABOVE = ("bbsea::sense::observe", "bbsea::collect::episode::sense_graph")


def samples(path):
    """Yields each sample's frames (symbol text), leaf first."""
    frames = []
    with open(path, errors="replace") as f:
        for line in f:
            if not line.strip():
                if frames:
                    yield frames
                frames = []
            elif line.startswith(("\t", " ")):
                frames.append(line.strip())
    if frames:
        yield frames


def stage_of(frames, table):
    for i, frame in enumerate(frames):
        for needle, stage in table:
            if needle in frame:
                if stage != "render":
                    return stage
                above = frames[i + 1 :]
                return "sensing" if any(s in f for f in above for s in SENSING_ABOVE) else "rendering"
    return "other"


def main():
    if len(sys.argv) != 5 or sys.argv[1] not in ("attempt", "step"):
        sys.exit(__doc__)
    mode, path, hz, count = sys.argv[1], sys.argv[2], float(sys.argv[3]), int(sys.argv[4])
    stages, table = (ATTEMPT_STAGES, ATTEMPT_FRAMES) if mode == "attempt" else (STEP_STAGES, STEP_FRAMES)
    unit, scale = ("ms", 1e3) if mode == "attempt" else ("µs", 1e6)
    counts = dict.fromkeys(stages, 0)
    for frames in samples(path):
        counts[stage_of(frames, table)] += 1
    total = sum(counts.values())
    if total == 0 or count <= 0:
        sys.exit(f"{path}: no samples (or a count of 0)")
    once = counts.pop("start-up")
    work = total - once
    per = work / hz / count
    print(f"| stage | CPU {unit} per {mode} | share |")
    print("|---|---|---|")
    for s in counts:
        share = counts[s] / max(work, 1)
        print(f"| {s} | {scale * per * share:.1f} | {100 * share:.1f} % |")
    print(f"| all ({count} {mode}s, {work} samples at {hz:.0f} Hz) | {scale * per:.1f} | 100 % |")
    print(f"\nStart-up (once per run: the dynamic loader, libtorch's registry): {once / hz:.2f} s.")


if __name__ == "__main__":
    main()
