"""``mmpc identify REC``: batch least-squares identification of the payload (the last body's inertial parameters,
or ``--bodies``) from a recorded excitation run (:mod:`mmpc.identify`; docs/beyond.md).

The recording keeps the plant's true q; the identification reads it through an encoder: N(0, ``--noise-std``)
added to every sample (default: the run's ``sim.noise_std``; independent draws seeded by ``--noise-seed``). The
model is the recording's robot as the controller knew it (its URDF, without the [plant]'s payload).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math

import numpy as np

from mmpc.app.jsonio import jsonable
from mmpc.errors import MmpcError, ParameterError, RecordingError
from mmpc.identify import Identification, identify_bodies
from mmpc.robot import Robot, load_robot
from mmpc.sim.recording import Recording, load
from mmpc.viz.render import check_matches

__all__ = ["identification_json", "run_identify"]


def _robot(rec: Recording, where: str) -> Robot:
    meta = rec.metadata.get("robot")
    if not meta or "source" not in meta:
        raise RecordingError(f"{where}: the recording does not say which robot it was made with")
    if meta.get("composition") or meta.get("root_joint"):
        raise RecordingError(f"{where}: mmpc identify needs a fixed-base arm's recording (this robot has a base)")
    try:
        robot = load_robot(
            meta["source"],
            None,
            meta.get("ee_frame"),
            load_visuals=False,
            package_dirs=meta.get("package_dirs", ()),
        )
        for lock in meta.get("locked", ()):  # joints locked for the run ([robot] lock_joints), as mmpc render
            robot = robot.locked(list(lock["joints"]), np.asarray(lock["q"], dtype=float))
    except MmpcError as exc:
        raise RecordingError(f"{where}: cannot load its robot ({exc})") from None
    check_matches(rec, robot, where)  # another robot's recording (nq, name): refused as mmpc render does
    return robot


def _bodies(robot: Robot, names: str | None, where: str) -> list[int] | None:
    if names is None:
        return None
    ids = []
    if len(set(names.split(","))) != len(names.split(",")):
        raise ParameterError(f"--bodies {names}: each joint once")
    for name in names.split(","):
        if not robot.model.existJointName(name):
            known = ", ".join(str(robot.model.names[j]) for j in range(1, robot.model.njoints))
            raise ParameterError(f"--bodies: joint '{name}' does not exist in {where}'s robot (joints: {known})")
        ids.append(int(robot.model.getJointId(name)))
    return ids


def identification_json(result: Identification, noise_std: float) -> dict[str, object]:
    """The one JSON object of ``mmpc identify --json``."""
    out = dataclasses.asdict(result)
    out["added_mass"] = list(result.added_mass)
    out["noise_std"] = noise_std
    return dict(jsonable(out))


def run_identify(args: argparse.Namespace) -> int:
    """``mmpc identify REC [--bodies J1,J2] [--noise-std S] [--noise-seed N] [--window W] [--json]``."""
    where = str(args.recording)
    rec = load(args.recording)
    robot = _robot(rec, where)
    settings = rec.metadata.get("settings", {})
    noise = float(settings.get("noise_std", 0.0) if args.noise_std is None else args.noise_std)
    if not (math.isfinite(noise) and noise >= 0):
        raise ParameterError(f"--noise-std = {noise!r} must be >= 0 [rad]")
    if args.noise_seed < 0:
        raise ParameterError(f"--noise-seed = {args.noise_seed} must be an integer >= 0")
    q = rec.q
    if noise > 0:
        q = q + np.random.default_rng(args.noise_seed).normal(0.0, noise, q.shape)
    bodies = _bodies(robot, args.bodies, where)
    try:
        result = identify_bodies(robot, rec.t, q, rec.tau, bodies, args.window)
    except ParameterError as exc:
        raise ParameterError(f"{where}: {exc}") from None  # the recording named, as every error of this command
    if args.json:
        print(json.dumps(identification_json(result, noise), allow_nan=False))
        return 0
    print(f"recording   {where} ({len(rec)} samples, {rec.duration:g} s), robot {robot.name}")
    print(f"encoder     noise {noise:g} rad (seed {args.noise_seed}); Savitzky-Golay window {args.window:g} s")
    rms = result.residual_rms
    print(f"equations   {result.equations}, condition {result.condition:.3g}, residual rms {rms:.3g} N m")
    rows = zip(result.bodies, result.parameters, result.model_mass, result.added_mass, result.consistent, strict=True)
    for name, p, m0, dm, ok in rows:
        print(f"body        {name}: mass {p[0]:.4g} kg (model {m0:.4g} kg, added {dm:.4g} kg)")
        inertia = ", ".join(f"{x:.4g}" for x in p[4:])
        print(f"            m c = [{p[1]:.4g}, {p[2]:.4g}, {p[3]:.4g}] kg m; I = [{inertia}] kg m2")
        if not ok:
            print(
                "            not physically consistent (pseudo-inertia not >= 0): some parameters poorly excited or "
                "not at all by this motion; read the mass, not the inertia"
            )
    return 0
