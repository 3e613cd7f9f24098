"""Runs bbsea's benchmark work and the peers' equivalent work alternately, round by round, and
prints the ratio table (Markdown). Called by scripts/bench-peers.sh, which sets everything up.

Each round runs every work item once per tool, one process at a time, tools in turn, so that
bbsea and its peer meet the machine in the same state; a ratio is formed within a round and the
table gives the median over rounds with the spread (min–max). Ratios are speed ratios: above 1
bbsea is faster.

Usage: run.py --bbsea BIN --export DIR --rounds N --out RESULTS.jsonl
"""

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))

# work item -> (peer tool, the peer's work item, what the row says)
ROWS = [
    ("physics:table3", "mujoco", "physics:table3", "physics, table3 scene (the busiest), nothing asleep"),
    ("physics:table3", "pybullet", "physics:table3", "physics, table3, nothing asleep"),
    ("physics:default", "mujoco", "physics:default", "physics, default scene, nothing asleep"),
    ("physics:default", "pybullet", "physics:default", "physics, default scene, nothing asleep"),
    ("render:128", "mujoco", "render:128", "RGB + depth + segmentation, 128², per camera"),
    ("render:128", "pybullet", "render:128", "RGB + depth + segmentation, 128², per camera"),
    ("render:256", "mujoco", "render:256", "RGB + depth + segmentation, 256², per camera"),
    ("render:256", "pybullet", "render:256", "RGB + depth + segmentation, 256², per camera"),
    ("ik", "pybullet", "ik", "IK to < 1 mm / 2 mrad from home, per solve"),
    ("rrt", "ompl", "rrt", "RRT-Connect around a wall (bbsea: shortcut included; OMPL: solve only)"),
    ("rrt", "ompl", "rrt+simplify", "RRT-Connect around a wall (OMPL: solve + simplifySolution)"),
]
SCRIPTS = {"mujoco": "mujoco_work.py", "pybullet": "pybullet_work.py", "ompl": "ompl_work.py"}
RATE_UNITS = {"steps/s", "frames/s"}


def run_one(cmd, env=None):
    """Runs one work item and returns its JSON lines."""
    p = subprocess.run(cmd, capture_output=True, text=True, env=env)
    if p.returncode != 0:
        sys.exit(f"{' '.join(cmd)} failed ({p.returncode}):\n{p.stderr[-2000:]}")
    lines = [json.loads(l) for l in p.stdout.splitlines() if l.strip().startswith("{")]
    if not lines:
        sys.exit(f"{' '.join(cmd)} printed no result:\n{p.stderr[-2000:]}")
    return lines


def speed_ratio(bbsea, peer):
    """Above 1: bbsea is faster."""
    if bbsea["unit"] in RATE_UNITS:
        return bbsea["value"] / peer["value"]
    return peer["value"] / bbsea["value"]


def fmt(v, unit=""):
    text = f"{v:,.0f}" if unit in RATE_UNITS or v >= 100 else f"{v:.3g}"
    return f"{text} {unit}".strip()


def spread(values, unit):
    """The median over rounds, and the range when there are several."""
    text = fmt(statistics.median(values), unit)
    return text + (f" ({fmt(min(values))}–{fmt(max(values))})" if len(values) > 1 else "")


def machine():
    model = "?"
    try:
        with open("/proc/cpuinfo") as f:
            model = next(l.split(":", 1)[1].strip() for l in f if l.startswith("model name"))
    except (OSError, StopIteration):
        pass
    return f"{os.cpu_count()} cores, {model}, {platform.system()} {platform.release()}"


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--bbsea", required=True, help="the peers bench binary")
    ap.add_argument("--export", required=True)
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--out", required=True)
    ap.add_argument("--only", default="", help="comma-separated work items (default: all)")
    a = ap.parse_args()
    items = sorted({r[0] for r in ROWS}, key=[r[0] for r in ROWS].index)
    if a.only:
        items = [i for i in items if i in a.only.split(",")]
    peers = {}
    for item, tool, _, _ in ROWS:
        peers.setdefault(item, set()).add(tool)
    results = []  # (round, item, line)
    with open(a.out, "w") as out:
        for rnd in range(a.rounds):
            for item in items:
                cmds = [("bbsea", [a.bbsea, "run", item])]
                for tool in sorted(peers[item]):
                    script = os.path.join(HERE, SCRIPTS[tool])
                    cmds.append((tool, [sys.executable, script, "--export", a.export, "--work", item]))
                # Who goes first turns with the round, so no tool always meets a warm (or cold) machine.
                shift = rnd % len(cmds)
                cmds = cmds[shift:] + cmds[:shift]
                for tool, cmd in cmds:
                    t = time.time()
                    for line in run_one(cmd):
                        line["round"] = rnd
                        results.append((rnd, item, line))
                        out.write(json.dumps(line) + "\n")
                        out.flush()
                    print(f"round {rnd + 1}/{a.rounds} {item} {tool}: {time.time() - t:.1f} s", file=sys.stderr)
    print(f"Measured {time.strftime('%Y-%m-%d')} on {machine()}, {a.rounds} rounds "
          "(each tool in turn within a round, the first turning with the round; median over rounds, min–max in brackets; "
          "ratio = bbsea's speed / the peer's, above 1 bbsea is faster).\n")
    print("| work | bbsea | peer | peer figure | ratio |")
    print("|---|---|---|---|---|")
    notes = []
    for item, tool, peer_item, what in ROWS:
        if item not in items:
            continue
        ours = {r: l for r, i, l in results if i == item and l["tool"] == "bbsea" and l["work"] == item}
        theirs = {r: l for r, i, l in results if i == item and l["tool"] == tool and l["work"] == peer_item}
        rounds = sorted(set(ours) & set(theirs))
        if not rounds:
            print(f"| {what} | – | {tool} | no result | – |")
            continue
        unit = ours[rounds[0]]["unit"]
        ratios = [speed_ratio(ours[r], theirs[r]) for r in rounds]
        for who, line in (("bbsea", ours[rounds[0]]), (tool, theirs[rounds[0]])):
            note = f"{who} `{line['work']}`: {line.get('note', '')}"
            if line.get("note") and note not in notes:
                notes.append(note)
        print(f"| {what} | {spread([ours[r]['value'] for r in rounds], unit)} | {tool} | "
              f"{spread([theirs[r]['value'] for r in rounds], theirs[rounds[0]]['unit'])} | "
              f"**{statistics.median(ratios):.2f}×** ({min(ratios):.2f}–{max(ratios):.2f}) |")
    print("\nHow each ran:\n")
    for note in notes:
        print(f"- {note}")


if __name__ == "__main__":
    main()
