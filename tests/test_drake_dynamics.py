"""mmpc's dynamics terms against Drake's, from the same URDF: an independent rigid-body implementation.

Drake's conventions: ``CalcMassMatrix`` = M, ``CalcBiasTerm`` = C(q, v) v (no gravity),
``CalcGravityGeneralizedForces`` = τ_g = −G. Skipped when pydrake is not installed (``pip install -e '.[bench]'``).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

from mmpc import load_robot

plant_module = pytest.importorskip("pydrake.multibody.plant")
parsing = pytest.importorskip("pydrake.multibody.parsing")

ROBOTS = ["ur5", "panda"]
SAMPLES = 8
ATOL = 1e-9


def bare_urdf(src: str, dst: Path) -> Path:
    """The URDF without visuals, collisions (meshes behind package:// URIs), transmissions and mimic tags
    (Pinocchio, as mmpc loads it, treats a mimic joint as an independent one)."""
    tree = ET.parse(src)
    for parent in list(tree.getroot().iter()):
        for child in list(parent):
            if child.tag in ("visual", "collision", "transmission", "gazebo", "mimic"):
                parent.remove(child)
    tree.write(dst)
    return dst


def root_link(urdf: Path) -> str:
    root = ET.parse(urdf).getroot()
    children = {j.find("child").get("link") for j in root.iter("joint")}
    return next(link.get("name") for link in root.iter("link") if link.get("name") not in children)


@pytest.fixture(scope="module", params=ROBOTS)
def pair(request, tmp_path_factory):
    """(mmpc robot, Drake plant, its context, perm) with q_drake[perm] = q_mmpc."""
    robot = load_robot(request.param, load_visuals=False)
    urdf = bare_urdf(robot.source.urdf_path, tmp_path_factory.mktemp("drake") / f"{request.param}.urdf")
    plant = plant_module.MultibodyPlant(0.0)
    parsing.Parser(plant).AddModels(str(urdf))
    root = root_link(urdf)
    if root != "world":  # mmpc's fixed base: the root link at the world origin
        plant.WeldFrames(plant.world_frame(), plant.GetFrameByName(root))
    plant.Finalize()
    assert plant.num_positions() == robot.nq == plant.num_velocities() == robot.nv
    start = {plant.get_joint(j).name(): plant.get_joint(j).position_start() for j in plant.GetJointIndices()}
    perm = np.array([start[name] for name in robot.joint_names])
    assert sorted(perm) == list(range(robot.nv))
    return robot, plant, plant.CreateDefaultContext(), perm


def states(robot, seed: int):
    rng = np.random.default_rng(seed)
    for _ in range(SAMPLES):
        yield robot.random_configuration(rng), rng.uniform(-2.0, 2.0, robot.nv)


def drake_terms(plant, ctx, perm, q, v):
    """M, C v, G from Drake, in mmpc's joint order."""
    q_d, v_d = np.empty_like(q), np.empty_like(v)
    q_d[perm], v_d[perm] = q, v
    plant.SetPositions(ctx, q_d)
    plant.SetVelocities(ctx, v_d)
    M = plant.CalcMassMatrix(ctx)[np.ix_(perm, perm)]
    return M, plant.CalcBiasTerm(ctx)[perm], -plant.CalcGravityGeneralizedForces(ctx)[perm]


def test_mass_matrix_equals_drakes(pair):
    robot, plant, ctx, perm = pair
    for q, v in states(robot, 1):
        M, _, _ = drake_terms(plant, ctx, perm, q, v)
        np.testing.assert_allclose(robot.mass_matrix(q), M, rtol=0, atol=ATOL)


def test_coriolis_times_v_equals_drakes_bias_term(pair):
    robot, plant, ctx, perm = pair
    for q, v in states(robot, 2):
        _, cv, _ = drake_terms(plant, ctx, perm, q, v)
        np.testing.assert_allclose(robot.coriolis_matrix(q, v) @ v, cv, rtol=0, atol=ATOL)
        np.testing.assert_allclose(robot.nonlinear_effects(q, v) - robot.gravity(q), cv, rtol=0, atol=ATOL)


def test_gravity_equals_minus_drakes_gravity_forces(pair):
    robot, plant, ctx, perm = pair
    for q, v in states(robot, 3):
        _, _, g = drake_terms(plant, ctx, perm, q, v)
        np.testing.assert_allclose(robot.gravity(q), g, rtol=0, atol=ATOL)


def test_inverse_dynamics_equals_drakes(pair):
    """RNEA, the computed torque of the controllers, against Drake's inverse dynamics plus gravity (no applied
    forces: Drake's force elements would also add the URDF's joint damping, which mmpc's model has not)."""
    multibody_tree = pytest.importorskip("pydrake.multibody.tree")
    robot, plant, ctx, perm = pair
    no_forces = multibody_tree.MultibodyForces(plant)
    rng = np.random.default_rng(4)
    for q, v in states(robot, 5):
        a = rng.uniform(-3.0, 3.0, robot.nv)
        _, _, g = drake_terms(plant, ctx, perm, q, v)  # also sets the state
        a_d = np.empty_like(a)
        a_d[perm] = a
        tau = plant.CalcInverseDynamics(ctx, a_d, no_forces)[perm] + g
        np.testing.assert_allclose(robot.inverse_dynamics(q, v, a), tau, rtol=0, atol=ATOL)
