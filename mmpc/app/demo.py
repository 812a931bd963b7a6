"""`make demo`: the thesis's mobile-manipulator task (chapter 4) end to end.

Runs controllers/thesis_mmr_6dof.toml (base A → M, then the arm to N, on the coupled plant), writes the
animation out/thesis_mmr_6dof.html and the figures out/figures/*.png, and prints a short summary.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

from mmpc.errors import MmpcError

SPEC_NAME = "thesis_mmr_6dof"


def main(out: Path = Path("out")) -> int:
    from mmpc.app.experiment import run_spec
    from mmpc.app.resources import shipped_spec
    from mmpc.app.spec import load_spec
    from mmpc.viz.figures import write_figures
    from mmpc.viz.render import render_result

    t0 = time.perf_counter()
    spec_path = shipped_spec(SPEC_NAME)
    print(f"mmpc demo: controllers/{spec_path.name}")
    result = run_spec(load_spec(spec_path), progress=True)
    t_sim = time.perf_counter() - t0
    s = result.summary
    m, plan = s["metrics"], s["plan"]
    print(f"  simulated {result.recording.duration:.1f} s of the coupled robot in {t_sim:.1f} s")
    print(
        f"  standoff point M = ({plan['standoff'][0]:.4f}, {plan['standoff'][1]:.4f}) m, "
        f"alpha = {plan['alpha'] * 180 / 3.141592653589793:.2f} deg"
    )
    for p in plan["phases"]:
        print(f"  phase {p['name']:<5} {p['t_start']:7.3f} s -> {p['t_end']:7.3f} s")
    print(f"  end effector to N at the end: {m['ee_final_error'] * 1000:.2f} mm; task done at {m['task_time']} s")
    print(f"  max |tau|: wheels {m['wheel_max_abs_tau']:.2f} N m, arm {m['arm_max_abs_tau']:.2f} N m")
    html = render_result(result, out / "thesis_mmr_6dof.html")
    print(f"  wrote {html.path} ({html.size_bytes / 1e6:.2f} MB, {html.n_frames} frames)")
    figures = write_figures(result, out / "figures", formats=("png",))
    print(f"  wrote {len(figures)} figures in {out / 'figures'}")
    print(f"done in {time.perf_counter() - t0:.1f} s")
    return 0


if __name__ == "__main__":
    try:
        raise SystemExit(main())
    except MmpcError as exc:
        sys.stderr.write(f"mmpc demo: error: {exc}\n")
        raise SystemExit(2) from None
