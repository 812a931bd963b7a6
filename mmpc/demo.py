"""`make demo`: the best end-to-end job that exists (see README)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from mmpc import load_robot

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    robot = load_robot(ROOT / "urdf" / "planar_2dof.urdf")
    q = np.array([np.pi / 2, -np.pi / 2])
    v = np.array([0.5, -0.2])
    np.set_printoptions(precision=4, suppress=True)
    print(f"{robot.name}: nq={robot.nq} nv={robot.nv}")
    print("M(q) =\n", robot.mass_matrix(q))
    print("C(q, v) =\n", robot.coriolis_matrix(q, v))
    print("G(q) =", robot.gravity(q))


if __name__ == "__main__":
    main()
