"""The nominal step responses of issue #18's controllers next to the thesis's law with the same omega0
(docs/robustness.md, docs/figures/robust_step.png): the thesis's 2-DOF move (section 2.4.2's law) and Panda's.

Run: python tools/robust_step_figure.py [OUT.png]   (prints each run's settling time and max |tau|)
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

from mmpc.app.experiment import run_spec
from mmpc.app.spec import load_spec

ROOT = Path(__file__).resolve().parents[1]
ADAPTIVE_2DOF = [
    "controller.kind='fl-adaptive'",
    "controller.omega0=3.5",
    "controller.gamma=3.0",
    "controller.length=1.0",
    "sim.tau_limit=100.0",
]
RUNS = {
    "thesis 2-DOF (section 2.4.2 law, omega0 = 3.5)": [
        ("fl-mpc (thesis)", "thesis_2dof_mpc_97nm.toml", []),
        ("fl-dob (spec)", "thesis_2dof_robust.toml", []),
        ("fl-mpci", "thesis_2dof_robust.toml", ["controller.kind='fl-mpci'"]),
        ("fl-adaptive (zeta = 1, tau <= 100 N m)", "thesis_2dof_97nm_adaptive", ADAPTIVE_2DOF),
    ],
    "Panda (omega0 = 5, zeta = 0.7)": [
        ("fl-mpc (thesis law)", "panda_mpc.toml", []),
        ("fl-dob (spec)", "panda_robust.toml", []),
    ],
}


def spec_of(name: str, sets: list[str]):
    if name == "thesis_2dof_97nm_adaptive":  # the 97 N m task with the adaptive law (its own keys)
        text = (ROOT / "controllers" / "thesis_2dof_mpc_97nm.toml").read_text()
        head = text[: text.index("[controller]")]
        head = head.replace('"../urdf/', f'"{ROOT / "urdf"}/')
        with tempfile.TemporaryDirectory() as d:
            tmp = Path(d) / "adaptive_step.toml"
            tmp.write_text(head + "[controller]\nkind = 'fl-adaptive'\nomega0 = 3.5\n\n[sim]\ndt = 1e-3\n")
            return load_spec(tmp, sets[1:])
    return load_spec(ROOT / "controllers" / name, sets)


def main(out: Path) -> None:
    fig, axes = plt.subplots(1, len(RUNS), figsize=(12, 4))
    for ax, (title, runs) in zip(axes, RUNS.items(), strict=True):
        for label, name, sets in runs:
            res = run_spec(spec_of(name, sets))
            rec, m = res.recording, res.metrics
            ts = m.step.settling_time if hasattr(m, "step") else m.settling_time
            settled = None if None in ts else max(ts)
            print(f"{title} | {label}: settling {settled} s, max |tau| {m.max_abs_tau:.4g} N m")
            e = abs(rec.q - res.extras["q_goal"]).max(axis=1)
            ax.semilogy(rec.t, e, label=f"{label}: Ts {settled:.2f} s" if settled else label)
        ax.set(title=title, xlabel="t [s]", ylabel="max_j |q_goal - q_j| [rad]")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    print(f"wrote {out}")


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else ROOT / "docs" / "figures" / "robust_step.png")
