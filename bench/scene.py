"""The scene's shipped specs in full (issue 20): the numbers of docs/scene.md and its figures.

    python bench/scene.py [OUT_DIR]     (default docs/figures)

Runs thesis_mmr_6dof (literal), thesis_mmr_6dof_safe, mmr_obstacles, tiago_obstacles, ur5_omni_obstacles and the
safe thesis task with a user's obstacle between the arm's start and goal (the arm planner, a 5 mm support margin);
prints, per run, the minimum
clearance (overall and per kind of pair), the contacts, the end effector's final error, the planning time and
the clearance computation's share of the run (CPU time); writes scene_path.png (the planned and the driven
base paths among the obstacles), scene_clearance.png (the clearance over time, per kind) and scene_omni.png (the
omni base's planned and driven poses, its heading against the path's).
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure
from matplotlib.patches import Circle, Rectangle

from mmpc.app.experiment import run_spec
from mmpc.app.spec import load_spec

ROOT = Path(__file__).resolve().parents[1]
LAMP = 'scene.obstacles=[{shape = "sphere", size = [0.15], xyz = [30.165, 50.278, 1.357]}]'
RUNS = (
    ("thesis_mmr_6dof (literal)", "thesis_mmr_6dof", []),
    ("thesis_mmr_6dof_safe", "thesis_mmr_6dof_safe", []),
    # the arm's path around the lamp keeps a static support margin of 8 mm only: the spec's 2 cm is refused
    # (docs/errors.md), 5 mm slows the planned path 3.6 times
    (
        "safe + an obstacle across the arm's motion (support margin 5 mm)",
        "thesis_mmr_6dof_safe",
        [LAMP, "task.support_margin=0.005", "task.duration=100.0"],
    ),
    ("mmr_obstacles", "mmr_obstacles", []),
    ("tiago_obstacles", "tiago_obstacles", []),
    ("ur5_omni_obstacles", "ur5_omni_obstacles", []),
)


def _obstacles(ax, obstacles) -> None:
    for ob in obstacles:
        x, y = ob["xyz"][:2]
        if ob["shape"] == "box":
            lx, ly = ob["size"][:2]
            yaw = ob.get("rpy", [0, 0, 0])[2]
            c, s = np.cos(yaw), np.sin(yaw)
            corner = (x - (c * lx - s * ly) / 2, y - (s * lx + c * ly) / 2)
            ax.add_patch(Rectangle(corner, lx, ly, angle=np.degrees(yaw), color="0.6"))
        else:
            ax.add_patch(Circle((x, y), ob["size"][0], color="0.6"))


def main(out: Path) -> None:
    results = {}
    for label, name, sets in RUNS:
        spec = load_spec(name, sets)
        c0 = time.process_time()
        res = run_spec(spec)
        cpu = time.process_time() - c0
        m = res.summary["metrics"]
        plan = res.extras.get("scene_plan") or {}  # with its wall-clock seconds (the summary has none)
        seconds = res.extras["clearance_seconds"]
        share = seconds / cpu
        by_kind = ", ".join(f"{k} {v:.4f}" for k, v in m["min_clearance_by_kind"].items())
        print(
            f"{label}: min clearance {m['min_clearance']:.4f} m ({m['min_clearance_at']['kind']}, "
            f"{' / '.join(m['min_clearance_at']['links'])}, t = {m['min_clearance_at']['t']:.2f} s); by kind: "
            f"{by_kind}; contacts {m['collisions']}; ee error {1e3 * m['ee_final_error']:.3f} mm; planning "
            f"{plan.get('seconds', 0.0):.3f} s; base path {plan.get('base_path', {}).get('planner', '-')}; arm "
            f"{plan.get('arm', {}).get('motion', '-')}; clearance {seconds:.3f} s of "
            f"{cpu:.2f} s CPU ({100 * share:.1f} %)"
        )
        results[label] = res
    fig = Figure(figsize=(11, 4.8))
    for ax, label in zip(fig.subplots(1, 2), ("mmr_obstacles", "tiago_obstacles"), strict=True):
        res = results[label]
        rec, plan = res.recording, res.extras["plan"]
        _obstacles(ax, rec.metadata["scene"]["obstacles"])
        ref = plan.phases[0].reference
        c = ref.sample_many(np.linspace(0.0, ref.duration, 400)).pos
        ax.plot(c[:, 0], c[:, 1], "--", label="planned path of C")
        ax.plot(rec.q[:, 0], rec.q[:, 1], label="base (axle midpoint)")
        a, m, n = plan.base_start, plan.standoff.point, plan.target
        ax.plot(*a, "ko")
        ax.plot(*m, "ks")
        ax.plot(*n[:2], "r*", ms=10)
        ax.annotate("A", a, xytext=(4, 4), textcoords="offset points")
        ax.annotate("M", m, xytext=(4, -12), textcoords="offset points")
        ax.annotate("N", n[:2], xytext=(4, 4), textcoords="offset points")
        ax.set_aspect("equal")
        ax.set_title(label)
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.legend(loc="upper left", fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "scene_path.png", dpi=110)
    fig = Figure(figsize=(11, 4.2))
    for ax, label in zip(fig.subplots(1, 2), ("thesis_mmr_6dof (literal)", "mmr_obstacles"), strict=True):
        cl = results[label].recording.metadata["clearance"]
        for kind, series in cl["by_kind"].items():
            ax.plot(cl["t"], series, label=kind)
        ax.axhline(0.0, color="k", lw=0.8)
        ax.set_title(f"{label}: clearance at {cl['rate']:g} Hz")
        ax.set_xlabel("t [s]")
        ax.set_ylabel("smallest distance [m]")
        ax.set_ylim(-1.0, 2.0)
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "scene_clearance.png", dpi=110)
    omni_figure(results["ur5_omni_obstacles"], out / "scene_omni.png")
    print(f"wrote {out / 'scene_path.png'}, {out / 'scene_clearance.png'} and {out / 'scene_omni.png'}")


def omni_figure(res, path: Path) -> None:
    """The omni base among the obstacles: the planned poses (arrows: the heading) and the driven path; the
    heading over the base phase against the path's heading reference."""
    rec, plan = res.recording, res.extras["plan"]
    ref = plan.phases[0].reference
    heading = ref.heading_reference()
    fig = Figure(figsize=(11, 4.2))
    ax, bx = fig.subplots(1, 2)
    _obstacles(ax, rec.metadata["scene"]["obstacles"])
    ts = np.linspace(0.0, ref.duration, 400)
    c, th = ref.sample_many(ts).pos, heading.sample_many(ts).pos[:, 0]
    ax.plot(c[:, 0], c[:, 1], "--", label="planned path (SE(2))")
    k = slice(None, None, 25)
    ax.quiver(c[k, 0], c[k, 1], np.cos(th[k]), np.sin(th[k]), width=0.004, scale=25, label="planned heading")
    ax.plot(rec.q[:, 0], rec.q[:, 1], label="base (driven)")
    a, m, n = plan.base_start, plan.standoff.point, plan.target
    ax.plot(*a, "ko")
    ax.plot(*m, "ks")
    ax.plot(*n[:2], "r*", ms=10)
    ax.set_aspect("equal")
    ax.set_title("ur5_omni_obstacles")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.legend(loc="upper left", fontsize=8)
    ph0 = rec.phase == 0
    bx.plot(rec.t[ph0], np.unwrap(rec.q[ph0, 2]), label="heading (driven)")
    bx.plot(rec.t[ph0], heading.sample_many(rec.t[ph0]).pos[:, 0], "--", label="the path's heading")
    bx.set_xlabel("t [s]")
    bx.set_ylabel("heading [rad]")
    bx.set_title("base phase: the heading follows the planned path's")
    bx.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else ROOT / "docs" / "figures")
