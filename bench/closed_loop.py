"""Closed-loop cost per robot-step: mmpc against the bare Pinocchio floor, MuJoCo and Drake, in one run.

One task for every contender: the robot (UR5 from example-robot-data, or the thesis 6-DOF arm), computed
torque with the predictive law (cost "velocity", ω0 = 5 rad/s, ζ = 0.8: kp = 25, kd = 8) toward a set point,
the torque held over each step (dt = 1 ms), 10 s from rest, semi-implicit Euler unless stated.

    .venv/bin/python bench/closed_loop.py [--robot ur5|arm_6dof] [--reps 5] [--json]

Contenders, timed round-robin in process CPU time (``--clock wall`` for the wall clock): µs per robot-step, best
and median of the repetitions; ratios are the median over repetitions of the ratio within one repetition.

* mmpc: ``mmpc.sim.simulate`` (semi-implicit Euler; and RK4), recording every step (and, to show what the
  recording costs, one step in 100; the other engines record nothing): the native kernel
  (mmpc/native, C++ on Pinocchio's compiled rnea/aba) when it is built, and the Python loop
  (``MMPC_NATIVE=0``).
* floor: exactly the Pinocchio calls one step needs, nothing else, on the states of mmpc's run: in C++
  (``rnea`` + ``aba``, the native kernel's ``mmpc_floor``: the floor of the native loop) and from Python
  (``rnea`` + ``aba`` + ``integrate``: the floor of the Python loop); RK4: 3 more ``aba``. Beside it, the same
  work as the native loop does it (mmpc/native/shared_pass.hpp: one forward sweep shared by ``rnea`` and ``aba``,
  the same accelerations bit for bit), to show what the regrouping buys.
* hand loop: the obvious Python loop with numpy glue (how far the floor is from naive code).
* MuJoCo (optional): the same URDF, contacts and constraints off, Euler, ``mj_inverse`` + ``mj_step``; and
  ``mj_step1`` + ``mj_rne`` + ``mj_step2`` (no second position pass). The faster is ``mujoco_us``.
* Drake (optional): Python loops (``CalcInverseDynamics`` + ``CalcMassMatrix``/solve, or + the ABA
  acceleration port) and whole C++ diagrams (``InverseDynamics`` + a stateless PD ``AffineSystem`` +
  the plant, run by ``Simulator.AdvanceTo``: discrete plant, or continuous plant with the semi-explicit
  Euler integrator). The fastest is ``drake_us``.
* batch: ``mmpc.sim.batch.simulate_batch`` with B = 100 identical candidates, and its floor (one
  ``rneaInParallel`` + one ``abaInParallel`` per step), per robot-step.
* capability: a subclass of ``ComputedTorque`` that overrides nothing, through ``simulate``, against the built-in
  (it keeps the fast path: target <= 1.2 x).
* trivial controller: a Python PD law in joint space (tau = kp (q_goal − q) − kd v, three numpy operations, no
  dynamics) through ``simulate``'s general loop (the plant's step in the kernel, mmpc.sim.native_general), the same
  through the Python general loop (the kernel's step refused: what the general loop cost before), its calls and the
  plant's rates alone, and its calls alone; against the fused loop (the built-in law, ``mmpc simulate``). The
  difference to "calls + plant rates alone" is what the general loop adds per step (target <= 2 us on UR5).
* own controller: a researcher's Python controller (the README's, with the task's gains) through ``simulate``'s
  general loop, against the same controller calls and plant rates alone on the run's states: the difference is
  what the general loop adds per step (integrator arithmetic, ``integrate``, recording, divergence test).

Every contender's state is compared with mmpc's at t = 0.5 s (mid-transient) and at the end.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import warnings
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pinocchio as pin
from _common import DT, DURATION, Task, Timing, engine_task, interleaved, machine, paired_ratio, root_link

from mmpc import native
from mmpc.control import ComputedTorque
from mmpc.plan import JointSetpoint
from mmpc.sim import ArmPlant, SimSettings, loop_kind, simulate

Result = tuple[np.ndarray, np.ndarray]  # q at the check step, q at the end
MMPC = "mmpc simulate (semi-implicit Euler)"
MMPC_PY = "mmpc simulate, Python loop"
FLOOR = "floor: rnea + aba + integrate"
FLOOR_RK4 = "floor RK4: rnea + 4 aba + 4 integrate"
FLOOR_CPP = "floor C++: rnea + aba"
FLOOR_CPP_RK4 = "floor C++ RK4: rnea + 4 aba"
SHARED_CPP = "C++ rnea + aba sharing one sweep"
BATCH_FLOOR = "batch floor"
SUBCLASS = "mmpc simulate, ComputedTorque subclass"
OWN = "own Python controller, simulate"
OWN_FLOOR = "own controller calls + plant rates alone"
TRIVIAL = "trivial Python controller, simulate"
TRIVIAL_PY = "trivial controller, Python general loop"
TRIVIAL_FLOOR = "trivial controller calls + plant rates alone"
TRIVIAL_CALLS = "trivial controller calls alone"
Runner = Callable[[], Result]


class Subclassed(ComputedTorque):
    """A researcher's subclass that overrides nothing: it keeps the fast path (a capability, not a type)."""


class OwnController:
    """The README's own controller (computed torque by hand), with the task's gains."""

    def __init__(self, robot: object, reference: JointSetpoint, kp: np.ndarray, kd: np.ndarray) -> None:
        self.robot, self.reference, self.kp, self.kd = robot, reference, kp, kd

    def reset(self, t0: float, q: np.ndarray, w: np.ndarray) -> None:
        pass

    def __call__(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        ref = self.reference.sample(t)
        a_cmd = ref.acc + self.kp * (ref.pos - q) + self.kd * (ref.vel - v)
        return self.robot.inverse_dynamics(q, v, a_cmd)  # type: ignore[attr-defined]


class TrivialPD:
    """The trivial Python controller: a joint-space PD, no dynamics (three numpy operations)."""

    def __init__(self, goal: np.ndarray, kp: np.ndarray, kd: np.ndarray) -> None:
        self.goal, self.kp, self.kd = goal, kp, kd

    def reset(self, t0: float, q: np.ndarray, w: np.ndarray) -> None:
        pass

    def __call__(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        return self.kp * (self.goal - q) - self.kd * v


class Loop:
    """The task and its step counts; builds one runner per contender."""

    def __init__(self, tk: Task, duration: float) -> None:
        self.tk = tk
        self.n = tk.robot.nv
        self.steps = round(duration / DT)
        self.check = min(500, self.steps // 2)  # the mid-transient comparison step (0.5 s)
        self.kp, self.kd, self.goal, self.q0 = tk.law.kp, tk.law.kd, tk.q_goal, tk.q0
        self.mmpc("semi_implicit_euler", keep=True)()  # the recorded run: the floor replays its states
        self.reference = self.mmpc("semi_implicit_euler")

    # --- mmpc ----------------------------------------------------------------------------------------
    def mmpc(
        self,
        integrator: str,
        keep: bool = False,
        python: bool = False,
        record_every: int = 1,
        cls: type[ComputedTorque] = ComputedTorque,
    ) -> Runner:
        """``python``: the Python loop even when the native kernel is built; ``cls``: the controller's class."""
        tk, check = self.tk, self.check
        settings = SimSettings(dt=DT, duration=self.steps * DT, integrator=integrator, record_every=record_every)

        def run() -> Result:
            saved = os.environ.get("MMPC_NATIVE")
            os.environ["MMPC_NATIVE"] = "0" if python else "1"
            try:
                ctrl = cls(tk.robot, tk.law, JointSetpoint(tk.q_goal))
                rec = simulate(ArmPlant(tk.robot), ctrl, tk.q0, np.zeros(self.n), settings)
            finally:
                if saved is None:
                    del os.environ["MMPC_NATIVE"]
                else:
                    os.environ["MMPC_NATIVE"] = saved
            if keep:
                self.rec = rec
            return rec.q[check // record_every].copy(), rec.q[-1].copy()

        return run

    def own(self) -> dict[str, Runner]:
        """The README's own controller through ``simulate`` (general loop), and its calls + the plant's rates alone
        on the states of that run (what the loop cannot avoid)."""
        tk, check = self.tk, self.check
        settings = SimSettings(dt=DT, duration=self.steps * DT, integrator="semi_implicit_euler")

        def controller() -> OwnController:
            return OwnController(tk.robot, JointSetpoint(tk.q_goal), self.kp, self.kd)

        plant = ArmPlant(tk.robot)
        if loop_kind(plant, controller(), settings) != "general":
            raise RuntimeError("the own controller should run in the general loop")
        rec = simulate(plant, controller(), tk.q0, np.zeros(self.n), settings)
        states = list(zip(range(self.steps), list(rec.q[:-1]), list(rec.w[:-1]), strict=True))

        def through_simulate() -> Result:
            r = simulate(ArmPlant(tk.robot), controller(), tk.q0, np.zeros(self.n), settings)
            return r.q[check].copy(), r.q[-1].copy()

        def alone() -> Result:
            ctrl, rates = controller(), plant.rates
            for i, q, w in states:
                rates(q, w, ctrl(i * DT, q, w))
            return rec.q[check], rec.q[-1]

        return {OWN: through_simulate, OWN_FLOOR: alone}

    def trivial(self) -> dict[str, Runner]:
        """The trivial controller through ``simulate`` (the plant's step in the kernel, and the Python general loop),
        its calls + the plant's rates alone on the states of that run, and its calls alone."""
        try:
            from mmpc.sim.native_general import NativePlantStep
        except ImportError:  # a checkout before it (to bench against): the general loop is Python's
            NativePlantStep = None

        tk, check = self.tk, self.check
        settings = SimSettings(dt=DT, duration=self.steps * DT, integrator="semi_implicit_euler")

        def controller() -> TrivialPD:
            return TrivialPD(tk.q_goal, self.kp, self.kd)

        plant = ArmPlant(tk.robot)
        if loop_kind(plant, controller(), settings) != "general":
            raise RuntimeError("the trivial controller should run in the general loop")
        rec = simulate(plant, controller(), tk.q0, np.zeros(self.n), settings)
        states = list(zip(range(self.steps), list(rec.q[:-1]), list(rec.w[:-1]), strict=True))

        def through_simulate() -> Result:
            r = simulate(ArmPlant(tk.robot), controller(), tk.q0, np.zeros(self.n), settings)
            return r.q[check].copy(), r.q[-1].copy()

        def python_general() -> Result:
            if NativePlantStep is None:
                return through_simulate()
            create = NativePlantStep.create
            NativePlantStep.create = classmethod(lambda cls, plant, stages: None)  # type: ignore[method-assign,assignment]
            try:
                return through_simulate()
            finally:
                NativePlantStep.create = create  # type: ignore[method-assign]

        def alone() -> Result:
            ctrl, rates = controller(), plant.rates
            for i, q, w in states:
                rates(q, w, ctrl(i * DT, q, w))
            return rec.q[check], rec.q[-1]

        def calls() -> Result:
            ctrl = controller()
            for i, q, w in states:
                ctrl(i * DT, q, w)
            return rec.q[check], rec.q[-1]

        return {TRIVIAL: through_simulate, TRIVIAL_PY: python_general, TRIVIAL_FLOOR: alone, TRIVIAL_CALLS: calls}

    def floor(self, stages: int) -> Runner:
        """The Pinocchio calls of mmpc's run, on its recorded states, and nothing else (RK4: 3 more ``aba`` and
        ``integrate`` at the step's state; their cost does not depend on it)."""
        rec, model = self.rec, self.tk.robot.model
        d1, d2 = model.createData(), model.createData()
        rows = [list(np.array(x)) for x in (rec.q[:-1], rec.w[:-1], rec.a_cmd[:-1], DT * rec.w[1:])]
        segments = [list(zip(*(r[: self.check] for r in rows), strict=True))]
        segments.append(list(zip(*(r[self.check :] for r in rows), strict=True)))
        rnea, aba, integrate = pin.rnea, pin.aba, pin.integrate

        def euler() -> Result:
            out = []
            for segment in segments:  # two segments: the state at the check step, and at the end
                for q, v, a, dq in segment:
                    tau = rnea(model, d1, q, v, a)
                    aba(model, d2, q, v, tau)
                    q_next = integrate(model, q, dq)
                out.append(q_next)
            return out[0], out[1]

        def rk4() -> Result:
            out = []
            for segment in segments:
                for q, v, a, dq in segment:
                    tau = rnea(model, d1, q, v, a)
                    aba(model, d2, q, v, tau)
                    integrate(model, q, dq)
                    aba(model, d2, q, v, tau)
                    integrate(model, q, dq)
                    aba(model, d2, q, v, tau)
                    integrate(model, q, dq)
                    aba(model, d2, q, v, tau)
                    q_next = integrate(model, q, dq)
                out.append(q_next)
            return out[0], out[1]

        return euler if stages == 1 else rk4

    def floor_cpp(self, stages: int, shared: bool = False) -> Runner | None:
        """The floor of the native loop: ``rnea`` + ``stages`` ``aba`` per step in one C++ loop, on mmpc's states.

        ``shared``: the same work as the kernel's loop does it (mmpc/native/shared_pass.hpp: one forward sweep for
        ``rnea`` and the first ``aba``, none of ABA's unused outputs), bit for bit the same accelerations.
        """
        robot = native.NativeRobot.create(self.tk.robot.model)
        if robot is None:
            return None
        rec, check = self.rec, self.check
        q, v, a = (np.ascontiguousarray(x[:-1]) for x in (rec.q, rec.w, rec.a_cmd))
        out = np.empty_like(q)
        arrays = (q, v, a, out)

        def run() -> Result:  # holds `robot` and `arrays`: the handle and the buffers live as long as the runner
            ptrs = [native.ptr(x) for x in arrays]
            if shared:
                robot.lib.mmpc_floor_shared(robot.handle, self.steps, stages, *ptrs)
            else:
                robot.lib.mmpc_floor(robot.handle, robot.handle, self.steps, stages, *ptrs)
            return rec.q[check], rec.q[-1]

        return run

    def hand(self) -> Runner:
        """The obvious loop a user writes: numpy glue around rnea, aba, integrate."""
        model, kp, kd, goal, check = self.tk.robot.model, self.kp, self.kd, self.goal, self.check
        d1, d2 = model.createData(), model.createData()

        def run() -> Result:
            q, v, mid = self.q0.copy(), np.zeros(self.n), None
            for i in range(self.steps):
                if i == check:
                    mid = q
                tau = pin.rnea(model, d1, q, v, kp * (goal - q) - kd * v)
                v = v + DT * pin.aba(model, d2, q, v, tau)
                q = pin.integrate(model, q, DT * v)
            return mid, q

        return run

    # --- MuJoCo --------------------------------------------------------------------------------------
    def mujoco(self) -> dict[str, Runner]:
        import mujoco

        m = mujoco.MjModel.from_xml_path(str(self.tk.urdf))
        names = [m.joint(i).name for i in range(m.njnt)]
        if names != self.tk.robot.joint_names or m.nv != self.n:
            raise RuntimeError(f"MuJoCo joints {names} differ from Pinocchio's {self.tk.robot.joint_names}")
        if np.any(m.dof_damping) or np.any(m.dof_armature) or np.any(m.jnt_stiffness):
            raise RuntimeError("the MuJoCo model has joint damping, armature or stiffness")
        m.opt.timestep = DT
        m.opt.integrator = mujoco.mjtIntegrator.mjINT_EULER
        m.opt.gravity[:] = self.tk.robot.model.gravity.linear
        # no contacts, joint limits or passive forces (none in this model: skipping them is free work)
        for flag in ("CONTACT", "CONSTRAINT", "PASSIVE", "SPRING", "DAMPER", "ACTUATION", "SENSOR"):
            m.opt.disableflags |= int(getattr(mujoco.mjtDisableBit, f"mjDSBL_{flag}", 0))
        kp, kd, goal, check, n = self.kp, self.kd, self.goal, self.check, self.n

        def inverse_step() -> Result:
            d = mujoco.MjData(m)
            d.qpos[:] = self.q0
            qpos, qvel, qacc, q_inv, q_app = d.qpos, d.qvel, d.qacc, d.qfrc_inverse, d.qfrc_applied
            e, tmp, mid = np.empty(n), np.empty(n), None
            inverse, step = mujoco.mj_inverse, mujoco.mj_step
            for i in range(self.steps):
                if i == check:
                    mid = qpos.copy()
                np.subtract(goal, qpos, out=e)
                np.multiply(kp, e, out=qacc)
                np.multiply(kd, qvel, out=tmp)
                np.subtract(qacc, tmp, out=qacc)
                inverse(m, d)
                q_app[:] = q_inv
                step(m, d)
            return mid, qpos.copy()

        def split_step() -> Result:
            d = mujoco.MjData(m)
            d.qpos[:] = self.q0
            qpos, qvel, qacc, q_app = d.qpos, d.qvel, d.qacc, d.qfrc_applied
            e, tmp, mid = np.empty(n), np.empty(n), None
            step1, rne, step2 = mujoco.mj_step1, mujoco.mj_rne, mujoco.mj_step2
            for i in range(self.steps):
                if i == check:
                    mid = qpos.copy()
                step1(m, d)  # kinematics, M, bias at (q, v)
                np.subtract(goal, qpos, out=e)
                np.multiply(kp, e, out=qacc)
                np.multiply(kd, qvel, out=tmp)
                np.subtract(qacc, tmp, out=qacc)
                rne(m, d, 1, q_app)  # M a_cmd + bias, written where the plant reads its applied force
                step2(m, d)  # forward acceleration and the Euler step
            return mid, qpos.copy()

        return {"MuJoCo mj_inverse + mj_step": inverse_step, "MuJoCo mj_step1 + mj_rne + mj_step2": split_step}

    # --- Drake ---------------------------------------------------------------------------------------
    def drake_plant(self, time_step: float) -> object:
        from pydrake.multibody.parsing import Parser
        from pydrake.multibody.plant import MultibodyPlant

        plant = MultibodyPlant(time_step)
        Parser(plant).AddModels(str(self.tk.urdf))
        root = root_link(self.tk.urdf)
        if root != "world":  # Pinocchio's fixed base: the root link welded at the origin
            plant.WeldFrames(plant.world_frame(), plant.GetFrameByName(root))
        plant.Finalize()
        order = sorted(
            (plant.get_joint(j).position_start(), plant.get_joint(j).name())
            for j in plant.GetJointIndices()
            if plant.get_joint(j).num_positions()
        )
        if [name for _, name in order] != self.tk.robot.joint_names:
            raise RuntimeError(f"Drake joints {order} differ from Pinocchio's {self.tk.robot.joint_names}")
        return plant

    def drake(self) -> dict[str, Runner]:
        from pydrake.multibody.tree import MultibodyForces

        plant = self.drake_plant(0.0)
        ctx = plant.CreateDefaultContext()
        kp, kd, goal, check, n = self.kp, self.kd, self.goal, self.check, self.n

        def python_loop(forward: str) -> Runner:
            def run() -> Result:
                forces = MultibodyForces(plant)
                fixed = plant.get_applied_generalized_force_input_port().FixValue(ctx, np.zeros(n))
                value = fixed.GetMutableData()
                acc = plant.get_generalized_acceleration_output_port()
                x, mid = np.concatenate([self.q0, np.zeros(n)]), None
                q, v = x[:n], x[n:]
                for i in range(self.steps):
                    if i == check:
                        mid = q.copy()
                    plant.SetPositionsAndVelocities(ctx, x)
                    plant.CalcForceElementsContribution(ctx, forces)  # gravity
                    tau = plant.CalcInverseDynamics(ctx, kp * (goal - q) - kd * v, forces)
                    if forward == "solve":
                        rhs = tau - plant.CalcBiasTerm(ctx) + plant.CalcGravityGeneralizedForces(ctx)
                        a = np.linalg.solve(plant.CalcMassMatrix(ctx), rhs)
                    else:
                        value.get_mutable_value().SetFromVector(tau)
                        a = acc.Eval(ctx)
                    v += DT * a
                    q += DT * v
                return mid, q.copy()

            return run

        return {
            "Drake Python loop, CalcMassMatrix + solve": python_loop("solve"),
            "Drake Python loop, ABA port": python_loop("aba"),
            "Drake C++ diagram, discrete plant": self.drake_diagram(discrete=True),
            "Drake C++ diagram, semi-explicit Euler": self.drake_diagram(discrete=False),
        }

    def drake_diagram(self, discrete: bool) -> Runner:
        """Plant + InverseDynamics + a stateless PD (AffineSystem): the whole loop in C++."""
        from pydrake.systems.analysis import ResetIntegratorFromFlags, Simulator
        from pydrake.systems.controllers import InverseDynamics
        from pydrake.systems.framework import DiagramBuilder
        from pydrake.systems.primitives import AffineSystem

        n, kp, kd = self.n, self.kp, self.kd
        builder = DiagramBuilder()
        plant = builder.AddSystem(self.drake_plant(DT if discrete else 0.0))
        control_plant = self.drake_plant(0.0)
        idyn = builder.AddSystem(InverseDynamics(control_plant))
        gain = np.hstack([-np.diag(kp), -np.diag(kd)])  # a_cmd = kp (q_goal − q) − kd v
        law = AffineSystem(np.zeros((0, 0)), np.zeros((0, 2 * n)), np.zeros(0), np.zeros((n, 0)), gain, kp * self.goal)
        builder.AddSystem(law)
        builder.Connect(plant.get_state_output_port(), law.get_input_port())
        builder.Connect(plant.get_state_output_port(), idyn.get_input_port_estimated_state())
        builder.Connect(law.get_output_port(), idyn.get_input_port_desired_acceleration())
        builder.Connect(idyn.get_output_port_generalized_force(), plant.get_applied_generalized_force_input_port())
        diagram = builder.Build()
        keep = (control_plant, idyn, law)  # pydrake does not keep the control plant alive

        def run() -> Result:
            assert keep
            sim = Simulator(diagram)
            ctx = plant.GetMyMutableContextFromRoot(sim.get_mutable_context())
            plant.SetPositions(ctx, self.q0)
            plant.SetVelocities(ctx, np.zeros(n))
            if not discrete:
                ResetIntegratorFromFlags(sim, "semi_explicit_euler", DT).set_fixed_step_mode(True)
            sim.Initialize()
            sim.AdvanceTo(self.check * DT)
            mid = plant.GetPositions(ctx).copy()
            sim.AdvanceTo(self.steps * DT)
            return mid, plant.GetPositions(ctx).copy()

        return run

    # --- batch ---------------------------------------------------------------------------------------
    def batch(self, size: int) -> dict[str, Runner]:
        from mmpc.sim.batch import simulate_batch

        tk = self.tk
        kp, kd = np.tile(self.kp, (size, 1)), np.tile(self.kd, (size, 1))

        def run(exact_identity: bool) -> Runner:
            def go() -> Result:
                s = SimSettings(dt=DT, duration=self.steps * DT, integrator="semi_implicit_euler")
                res = simulate_batch(tk.robot, kp, kd, tk.q0, tk.q_goal, s, exact_identity=exact_identity)
                return self.batch_mid, res.q[0].copy()

            return go

        s_mid = SimSettings(dt=DT, duration=self.check * DT, integrator="semi_implicit_euler")
        self.batch_mid = simulate_batch(tk.robot, kp[:1], kd[:1], tk.q0, tk.q_goal, s_mid, exact_identity=False).q[0]

        pool = pin.ModelPool(tk.robot.model, 1)
        q = np.asfortranarray(np.tile(self.rec.q[self.check], (size, 1)).T)
        v = np.asfortranarray(np.tile(self.rec.w[self.check], (size, 1)).T)
        a = np.asfortranarray(np.tile(self.rec.a_cmd[self.check], (size, 1)).T)
        tau, acc = np.zeros_like(q), np.zeros_like(q)

        def floor() -> Result:
            for _ in range(self.steps):  # the batched calls on a mid-transient state (cost is value-independent)
                pin.rneaInParallel(1, pool, q, v, a, tau)
                pin.abaInParallel(1, pool, q, v, tau, acc)
            return self.batch_mid, self.rec.q[-1]

        return {"batch": run(False), "batch, exact identity (no ABA)": run(True), BATCH_FLOOR: floor}


def optional(label: str, build: Callable[[], dict[str, Runner]], notes: list[str]) -> dict[str, Runner]:
    try:
        return build()
    except ImportError as exc:
        notes.append(f"{label}: not available ({exc}); skipped (pip install -e '.[bench]')")
    except Exception as exc:  # an engine that cannot load this model is reported, not fatal
        notes.append(f"{label}: failed to set up ({type(exc).__name__}: {exc}); skipped")
    return {}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robot", default="ur5", choices=["ur5", "arm_6dof"])
    ap.add_argument("--reps", type=int, default=5, help="repetitions of every contender (best and median)")
    ap.add_argument("--duration", type=float, default=DURATION, help="simulated time [s]")
    ap.add_argument("--batch", type=int, default=100, help="candidates of the batched loop")
    ap.add_argument("--clock", default="cpu", choices=["cpu", "wall"], help="process CPU time or wall clock")
    ap.add_argument("--json", action="store_true", help="print one JSON object instead of the table")
    args = ap.parse_args(argv)
    warnings.filterwarnings("ignore", category=DeprecationWarning)

    tk, tmp = engine_task(args.robot)
    loop = Loop(tk, args.duration)
    notes: list[str] = [f"native kernel: {native.status()}"]
    runners: dict[str, Runner] = {
        MMPC: loop.reference,
        SUBCLASS: loop.mmpc("semi_implicit_euler", cls=Subclassed),
        "mmpc simulate, 1 sample in 100 recorded": loop.mmpc("semi_implicit_euler", record_every=100),
        "mmpc simulate (RK4)": loop.mmpc("rk4"),
    }
    cpp = {FLOOR_CPP: loop.floor_cpp(1), FLOOR_CPP_RK4: loop.floor_cpp(4), SHARED_CPP: loop.floor_cpp(1, True)}
    if cpp[FLOOR_CPP] is not None:
        runners |= {
            MMPC_PY: loop.mmpc("semi_implicit_euler", python=True),
            f"{MMPC_PY} (RK4)": loop.mmpc("rk4", python=True),
            **cpp,
        }
    else:
        notes.append(f"native kernel {native.status()}: mmpc runs its Python loop")
    runners |= {FLOOR: loop.floor(1), FLOOR_RK4: loop.floor(4), "hand-written loop (numpy glue)": loop.hand()}
    runners |= loop.own()
    runners |= loop.trivial()
    runners |= optional("MuJoCo", loop.mujoco, notes)
    runners |= optional("Drake", loop.drake, notes)
    batch = optional("batch (mmpc.sim.batch)", lambda: loop.batch(args.batch), notes)
    timing = interleaved(runners | batch, args.reps, args.clock)
    per_step = {name: t.best / loop.steps * 1e6 for name, t in timing.items()}
    median = {name: t.median / loop.steps * 1e6 for name, t in timing.items()}
    for name in batch:  # per robot-step
        per_step[name] /= args.batch
        median[name] /= args.batch
    report = summarize(timing, per_step, median, loop, notes, args, tk)
    tmp.cleanup()
    if args.json:
        print(json.dumps(report, indent=2))
    else:
        print_table(report)
    return 0


def floor_of(name: str, timing: dict[str, Timing]) -> str:
    """The floor a row is measured against: its integrator's, in C++ for the native loop (when it ran)."""
    if name.startswith("batch"):
        return BATCH_FLOOR
    if name.startswith("own"):
        return OWN_FLOOR
    if name.startswith("trivial"):
        return TRIVIAL_FLOOR
    rk4 = "RK4" in name
    python = name.startswith((MMPC_PY, "floor:", "floor RK4", "hand")) or FLOOR_CPP not in timing
    if python:
        return FLOOR_RK4 if rk4 else FLOOR
    return FLOOR_CPP_RK4 if rk4 else FLOOR_CPP


def best_of(per_step: dict[str, float], prefix: str) -> tuple[str | None, float | None]:
    names = [k for k in per_step if k.startswith(prefix)]
    if not names:
        return None, None
    name = min(names, key=per_step.__getitem__)
    return name, per_step[name]


def summarize(
    timing: dict[str, Timing],
    per_step: dict[str, float],
    median: dict[str, float],
    loop: Loop,
    notes: list[str],
    args: argparse.Namespace,
    tk: Task,
) -> dict:
    """The report: times per robot-step (best, median) and ratios paired by repetition (median)."""
    names = list(timing)
    ref_mid, ref_end = timing[MMPC].result  # type: ignore[misc]
    mj_name, mj = best_of(per_step, "MuJoCo")
    dr_name, dr = best_of(per_step, "Drake")
    batch = "batch" in timing

    def ratio(a: str, b: str | None) -> float | None:
        """time(a) / time(b) per robot-step, paired by repetition."""
        if b is None:
            return None
        scale = (args.batch if a.startswith("batch") else 1) / (args.batch if b.startswith("batch") else 1)
        return paired_ratio(timing[a], timing[b]) / scale

    rows = []
    for name in names:
        mid, end = timing[name].result  # type: ignore[misc]
        ref = floor_of(name, timing)
        inv_mj, inv_dr = ratio(name, mj_name), ratio(name, dr_name)
        rows.append(
            {
                "name": name,
                "us": per_step[name],
                "median_us": median[name],
                "x_floor": ratio(name, ref),
                "mujoco_speedup": None if inv_mj is None else 1.0 / inv_mj,
                "drake_speedup": None if inv_dr is None else 1.0 / inv_dr,
                "dev_mid": float(np.abs(np.asarray(mid) - ref_mid).max()),
                "dev_end": float(np.abs(np.asarray(end) - ref_end).max()),
            }
        )
    floor = per_step[FLOOR]
    if batch:
        cpp = per_step[BATCH_FLOOR]
        notes.append(
            f"the floor's {floor:.2f} us are about {cpp:.2f} us of Pinocchio C++ work (the batch floor's cost per "
            f"robot-step) and {floor - cpp:.2f} us of Python call overhead (3 calls, argument conversions)"
        )
    x_floor = ratio(MMPC, floor_of(MMPC, timing))
    x_mj, x_dr = ratio(mj_name, MMPC) if mj_name else None, ratio(dr_name, MMPC) if dr_name else None
    x_batch = ratio("batch", BATCH_FLOOR) if batch else None
    x_subclass = ratio(SUBCLASS, MMPC)
    overhead = [(a - b) / loop.steps * 1e6 for a, b in zip(timing[OWN].runs, timing[OWN_FLOOR].runs, strict=True)]
    notes.append(
        f"the general loop adds {statistics.median(overhead):.2f} us per step (median over repetitions) around the "
        f"own controller's {median[OWN_FLOOR]:.2f} us of controller calls and plant rates"
    )
    trivial = [
        (a - b) / loop.steps * 1e6 for a, b in zip(timing[TRIVIAL].runs, timing[TRIVIAL_FLOOR].runs, strict=True)
    ]
    trivial_py = [
        (a - b) / loop.steps * 1e6 for a, b in zip(timing[TRIVIAL_PY].runs, timing[TRIVIAL_FLOOR].runs, strict=True)
    ]
    x_trivial = ratio(TRIVIAL, MMPC)
    notes.append(
        f"the general loop adds {statistics.median(trivial):.2f} us per step (median over repetitions; "
        f"{statistics.median(trivial_py):.2f} us with the Python general loop) to the trivial controller's "
        f"{median[TRIVIAL_FLOOR]:.2f} us of calls and plant rates ({median[TRIVIAL_CALLS]:.2f} us of calls alone); "
        f"the trivial controller through simulate costs {x_trivial:.2f} x the fused loop"
    )
    targets = {
        f"mmpc <= 1.3 x floor ({floor_of(MMPC, timing)})": {"ratio": x_floor, "met": x_floor <= 1.3},
        "mmpc >= 1.8 x faster than MuJoCo": {"ratio": x_mj, "met": None if x_mj is None else x_mj >= 1.8},
        "mmpc >= 7 x faster than Drake": {"ratio": x_dr, "met": None if x_dr is None else x_dr >= 7.0},
        "batch <= 1.2 x batch floor": {"ratio": x_batch, "met": None if x_batch is None else x_batch <= 1.2},
        "ComputedTorque subclass <= 1.2 x built-in": {"ratio": x_subclass, "met": x_subclass <= 1.2},
        "general loop adds <= 2 us/step to a trivial controller": {
            "ratio": statistics.median(trivial),
            "met": statistics.median(trivial) <= 2.0,
        },
    }
    return {
        "robot": args.robot,
        "urdf": Path(tk.urdf).name,
        "nv": loop.n,
        "steps": loop.steps,
        "dt": DT,
        "reps": args.reps,
        "clock": args.clock,
        "batch_size": args.batch,
        "mmpc_us": per_step[MMPC],
        "mmpc_rk4_us": per_step["mmpc simulate (RK4)"],
        "floor_us": per_step[floor_of(MMPC, timing)],
        "floor_python_us": floor,
        "floor_rk4_us": per_step[FLOOR_RK4],
        "mmpc_python_us": per_step.get(MMPC_PY),
        "floor_cpp_us": per_step.get(FLOOR_CPP),
        "native": native.status(),
        "mujoco_us": mj,
        "mujoco_variant": mj_name,
        "drake_us": dr,
        "drake_variant": dr_name,
        "batch_us": per_step.get("batch"),
        "batch_floor_us": per_step.get(BATCH_FLOOR),
        "subclass_us": per_step[SUBCLASS],
        "own_us": per_step[OWN],
        "own_floor_us": per_step[OWN_FLOOR],
        "general_loop_overhead_us": statistics.median(overhead),
        "trivial_us": per_step[TRIVIAL],
        "trivial_python_us": per_step[TRIVIAL_PY],
        "trivial_floor_us": per_step[TRIVIAL_FLOOR],
        "trivial_calls_us": per_step[TRIVIAL_CALLS],
        "trivial_overhead_us": statistics.median(trivial),
        "trivial_python_overhead_us": statistics.median(trivial_py),
        "targets": targets,
        "rows": rows,
        "notes": notes,
        "machine": machine(),
    }


def print_table(r: dict) -> None:
    m = r["machine"]
    print(
        f"{r['robot']} (nv = {r['nv']}, {r['urdf']}), {r['steps']} steps of {r['dt'] * 1e3:g} ms, "
        f"best of {r['reps']} ({r['clock']} time); {m['nproc']} cores {m['cpu']}, load {m['loadavg']}"
    )
    print(f"versions {m['versions']}")
    head = f"{'contender':44s} {'us/step':>8s} {'median':>8s} {'/floor':>7s} {'MuJoCo/':>8s} {'Drake/':>7s}"
    print(head + f" {'dq(0.5s)':>9s} {'dq(end)':>9s}")
    print("-" * (len(head) + 20))

    def fmt(x: float | None, spec: str) -> str:
        return "-".rjust(int(spec.split(".")[0])) if x is None else format(x, spec)

    for row in r["rows"]:
        print(
            f"{row['name']:44s} {row['us']:8.2f} {row['median_us']:8.2f} {fmt(row['x_floor'], '7.2f')} "
            f"{fmt(row['mujoco_speedup'], '8.2f')} {fmt(row['drake_speedup'], '7.2f')} "
            f"{row['dev_mid']:9.1e} {row['dev_end']:9.1e}"
        )
    print("(ratios: median over repetitions of the ratio within each repetition; /floor: against the floor of the")
    print(" same integrator, batch rows against the batch floor; MuJoCo/, Drake/: the best variant's time over this")
    print(" row's; dq: max |q - q_mmpc| at 0.5 s and at the end)")
    print(f"MuJoCo = {r['mujoco_variant'] or 'not run'}; Drake = {r['drake_variant'] or 'not run'}")
    for note in r["notes"]:
        print("note:", note)
    for target, t in r["targets"].items():
        verdict = "n/a" if t["met"] is None else "met" if t["met"] else "NOT met"
        print(f"target {target}: {verdict}" + ("" if t["ratio"] is None else f" (ratio {t['ratio']:.2f})"))


if __name__ == "__main__":
    sys.exit(main())
