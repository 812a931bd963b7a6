"""The torque-only QPs of the fast 2-DOF spec's run, replayed in isolation through the two compiled routes the
kernel could take (docs/design.md "fl-cmpc's QP stage in the kernel: DAQP's C API"):

* DAQP's C API through the kernel's route (``mmpc_daqp_solve``: update + solve, one ctypes call with addresses
  prepared beforehand), the route shipped;
* ProxQP (the alternative, its C++ API not built): its own C++ timer ``info.run_time`` (update + solve), through
  its binding but without the binding's time.

The QPs are recorded from a run of ``controllers/thesis_2dof_cmpc_fast.toml`` with the measured delay (the staged
solve in Python, so each torque-only QP and its warm start is seen), then solved in order with the run's warm
starts, ``--passes`` times on fresh workspaces: per pass the median and p99 per QP [µs], and the iterations.

    .venv/bin/python bench/cmpc_qp_route.py [--passes 5]
"""

from __future__ import annotations

import argparse
import ctypes
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import near_limit

import mmpc.control.constrained_native as constrained_native
from mmpc.app.tasks.joint import joint_task
from mmpc.control import staged_qp
from mmpc.native import daqp_c, library

QP = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray | None, np.ndarray | None]


def record() -> tuple[np.ndarray, list[QP]]:
    """H and the run's torque-only QPs (g, C, lo, hi, x0, z0), the QP stage in Python."""
    seen: list[QP] = []
    solve_qp = staged_qp.StagedSolve._solve_qp

    def spy(self, g):  # type: ignore[no-untyped-def]
        nz = self._nz
        x0, z0 = self._warm("z_tau")
        rows = (self._C[:nz], self._lo[:nz], self._hi[:nz])
        seen.append((g.copy(), *(r.copy() for r in rows), None if x0 is None else x0.copy(), z0))
        return solve_qp(self, g)

    compile_qp = constrained_native.NativeStep._compile_qp
    try:
        staged_qp.StagedSolve._solve_qp = spy  # type: ignore[method-assign]
        constrained_native.NativeStep._compile_qp = lambda self, c: None  # type: ignore[method-assign]
        ctrl, _ = near_limit.run_cmpc(joint_task(near_limit.fast_spec()), "measured", 1e-3)
    finally:
        staged_qp.StagedSolve._solve_qp = solve_qp  # type: ignore[method-assign]
        constrained_native.NativeStep._compile_qp = compile_qp  # type: ignore[method-assign]
    return ctrl._qp_tau.H, seen


def daqp_pass(H: np.ndarray, qps: list[QP]) -> tuple[np.ndarray, np.ndarray]:
    lib, functions = library(), daqp_c.api()
    if lib is None or functions is None:
        raise SystemExit("the kernel's DAQP route is not available here (mmpc doctor says why)")
    nz = H.shape[0]
    ws = daqp_c.DaqpWorkspace(lib, functions, H, nz, 1e-6, 1000)
    x, lam, it = np.zeros(nz), np.zeros(nz), ctypes.c_int(0)
    out = (x.ctypes.data, lam.ctypes.data, ctypes.addressof(it))
    keep = [
        [np.ascontiguousarray(a) for a in (g, C, lo, hi) + (() if z0 is None else (z0,))] for g, C, lo, hi, _, z0 in qps
    ]
    calls = [([a.ctypes.data for a in k[:4]], k[4].ctypes.data if len(k) > 4 else None) for k in keep]
    times, iterations = [], []
    for addresses, z in calls:
        t0 = time.thread_time_ns()
        lib.mmpc_daqp_solve(ws.handle, *addresses, z, *out)
        times.append(time.thread_time_ns() - t0)
        iterations.append(it.value)
    return np.asarray(times) / 1e3, np.asarray(iterations)


def proxqp_pass(H: np.ndarray, qps: list[QP]) -> tuple[np.ndarray, np.ndarray]:
    import proxsuite

    px = proxsuite.proxqp
    nz = H.shape[0]
    qp = px.dense.QP(nz, 0, nz)
    s = qp.settings
    s.eps_abs, s.eps_rel, s.max_iter, s.verbose, s.compute_timings = 1e-6, 0.0, 1000, False, True
    times, iterations = [], []
    for i, (g, C, lo, hi, x0, z0) in enumerate(qps):
        if i == 0:
            qp.init(H, g, None, None, C, lo, hi)
        else:
            qp.update(g=g, C=C, l=lo, u=hi)
        if x0 is not None:
            qp.settings.initial_guess = px.InitialGuess.WARM_START
            qp.solve(x0, None, z0)
        else:
            qp.settings.initial_guess = px.InitialGuess.NO_INITIAL_GUESS
            qp.solve()
        times.append(qp.results.info.run_time)  # [µs]
        iterations.append(qp.results.info.iter)
    return np.asarray(times), np.asarray(iterations)


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--passes", type=int, default=5)
    args = p.parse_args(argv)
    H, qps = record()
    print(f"{len(qps)} torque-only QPs of {H.shape[0]} variables and rows ({near_limit.load()})")
    print("| route | median per QP, per pass [µs] | p99, per pass [µs] | iterations: median, total |")
    print("|---|---|---|---|")
    for name, run in (("DAQP, the kernel's C route", daqp_pass), ("ProxQP, its C++ run_time", proxqp_pass)):
        passes = [run(H, qps) for _ in range(args.passes)]
        med = [float(np.median(t)) for t, _ in passes]
        p99 = [float(np.percentile(t, 99)) for t, _ in passes]
        its = passes[0][1]
        print(
            f"| {name} | {min(med):.1f}–{max(med):.1f} | {min(p99):.0f}–{max(p99):.0f} "
            f"| {np.median(its):.0f}, {its.sum()} |"
        )


if __name__ == "__main__":
    main()
