"""The oracle of ``croco.PeerMPC``'s computing delay: a fake peer (a PD law, a fixed "solve time") through PeerMPC,
called every 1 ms and re-solving every 10 ms, against the same law as an mmpc controller with
``control_period = 10 ms`` and ``sim.compute_delay`` = that time rounded up to 1 ms. Prints max |Δq|, max |Δτ|.

    MMPC_NATIVE=0 .venv/bin/python bench/croco_delay_check.py   # the Python general loop: 0 and 0

(With the native kernel's general loop the simulator applies a late command only at the next control tick:
mmpc/sim/native_general.py does not call ``_ComputeDelay.at`` between ticks; the Python loop does.)
"""

import sys
from pathlib import Path

import numpy as np

from mmpc.robot import load_robot
from mmpc.sim import ArmPlant, SimSettings, simulate

sys.path.insert(0, str(Path(__file__).resolve().parent))
import croco

ROOT = Path(__file__).resolve().parents[1]


def law(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    return np.array([-30 * q[0] - 3 * v[0], -20 * (q[1] - 0.3) - 2 * v[1]])


class FakePeer(croco.PeerMPC):
    """PeerMPC's scheduling with the law in place of the subprocess."""

    def __init__(self, cpu: float) -> None:
        self.cpu, self.dt, self.every, self.delay = cpu, 1e-3, 10, "measured"
        self.reset(0.0, np.zeros(2), np.zeros(2))

    def _ask(self, msg: dict) -> dict:
        if "q" in msg:
            tau = law(np.array(msg["q"]), np.array(msg["v"]))
            return {"tau": tau.tolist(), "cpu": self.cpu, "wall": self.cpu, "iter": 1}
        return {}


class Law:
    def reset(self, *args: object) -> None:
        pass

    def __call__(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        return law(q, v)


def main() -> None:
    robot = load_robot(str(ROOT / "urdf/planar_2dof.urdf"), load_visuals=False)
    z = np.zeros(2)
    for cpu, fixed in ((0.0, None), (1e-3, 1e-3), (2.5e-3, 3e-3)):
        st = SimSettings(dt=1e-3, duration=0.5, integrator="rk4")
        a = simulate(ArmPlant(robot), FakePeer(cpu), z, z, st)
        st = SimSettings(dt=1e-3, duration=0.5, integrator="rk4", control_period=1e-2, compute_delay=fixed)
        b = simulate(ArmPlant(robot), Law(), z, z, st)
        print(
            f"solve {1e3 * cpu:g} ms: max |dq| {np.abs(a.q - b.q).max():.3g}, "
            f"max |dtau| {np.abs(a.tau - b.tau).max():.3g}"
        )


if __name__ == "__main__":
    main()
