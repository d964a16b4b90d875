"""The kinematics library: FK agrees with MuJoCo, IK reaches within 1 mm, limits hold."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from taspl_core.robot import (
    JOINT_LIMITS,
    NOMINAL_Q,
    SPEED_LIMITS,
    CartesianStepper,
    DlsIk,
    IiwaKinematics,
    Workspace,
)
from taspl_sim.models.scenes import CarBalanceGeometry, car_balance_xml
from taspl_sim.tasks.registry import make_task

KIN = IiwaKinematics()
IK = DlsIk(KIN)


def test_fk_and_jacobian_match_mujoco() -> None:
    model = mujoco.MjModel.from_xml_string(car_balance_xml(CarBalanceGeometry()))
    data = mujoco.MjData(model)
    site = model.site("ee").id
    rng = np.random.default_rng(0)
    jacp, jacr = np.zeros((3, model.nv)), np.zeros((3, model.nv))
    for _ in range(20):
        q = rng.uniform(-JOINT_LIMITS, JOINT_LIMITS)
        data.qpos[:7] = q
        mujoco.mj_forward(model, data)
        pose, J = KIN.jacobian(q)
        np.testing.assert_allclose(pose.position, data.site_xpos[site], atol=1e-12)
        np.testing.assert_allclose(pose.rotation, data.site_xmat[site].reshape(3, 3), atol=1e-12)
        mujoco.mj_jacSite(model, data, jacp, jacr, site)
        np.testing.assert_allclose(J, np.vstack([jacp[:, :7], jacr[:, :7]]), atol=1e-10)


def test_public_dimensions() -> None:
    """Straight up the flange is 0.340 + 0.400 + 0.400 + 0.126 m over the base (FACTS.md)."""
    assert KIN.fk(np.zeros(7)).position[2] == pytest.approx(1.266 + 0.06)
    assert np.rad2deg(JOINT_LIMITS[[0, 1, 6]]).tolist() == pytest.approx([170, 120, 175])
    assert np.rad2deg(SPEED_LIMITS[[0, 3, 6]]).tolist() == pytest.approx([98, 130, 180])


def test_ik_reaches_random_reachable_targets_within_1mm() -> None:
    """Targets made by FK of random joint angles (so reachable), position only."""
    rng = np.random.default_rng(1)
    for _ in range(60):
        target = KIN.fk(rng.uniform(-0.8, 0.8, 7) * JOINT_LIMITS).position
        res = IK.solve(target, NOMINAL_Q, axis=None)
        assert np.linalg.norm(KIN.fk(res.q).position - target) < 1e-3
        assert KIN.within_limits(res.q)


@pytest.mark.parametrize(
    "task,variant", [("car_balance", "pivot_moved"), ("object_pulling", "nominal")]
)
def test_ik_reaches_the_task_workspace_tool_down(task: str, variant: str) -> None:
    """Every point of a task's workspace is reachable with the tool pointing down."""
    ws = make_task(task, variant).workspace
    rng = np.random.default_rng(2)
    for _ in range(40):
        target = ws.clamp(rng.uniform(ws.lower, np.array(ws.upper) + 1e-12))
        res = IK.solve(target, NOMINAL_Q)
        pose = KIN.fk(res.q)
        assert np.linalg.norm(pose.position - target) < 1e-3, target
        assert pose.rotation[2, 2] < -0.99


def test_workspace_clamps_box_and_radius() -> None:
    ws = Workspace(lower=(0.3, -0.6, 0.15), upper=(0.85, 0.6, 0.15), max_radius=0.72)
    p = ws.clamp([1.5, 0.9, 0.4])
    assert ws.contains(p) and p[2] == 0.15 and np.hypot(p[0], p[1]) <= 0.72 + 1e-12
    assert ws.clamp([0.5, 0.1, 0.15]).tolist() == [0.5, 0.1, 0.15]


def test_stepper_clamps_targets_outside_the_workspace() -> None:
    task = make_task("car_balance")
    stepper = CartesianStepper(task.workspace, 0.05)
    stepper.reset(IK.solve(task.geometry.level_tool_position, NOMINAL_Q).q)
    for _ in range(40):
        res = stepper.step(np.array([0.05, 0.05, 0.05]))
    assert res.clamped
    assert res.target.tolist() == pytest.approx([0.5, 0.0, task.workspace.upper[2]])
    assert np.linalg.norm(KIN.fk(res.q).position - res.target) < 1e-3


def test_stepper_never_exceeds_joint_or_speed_limits() -> None:
    """Random large steps, far outside any workspace: every command within limits."""
    ws = Workspace(lower=(-2.0, -2.0, -1.0), upper=(2.0, 2.0, 2.0))
    stepper = CartesianStepper(ws, 0.05)
    stepper.reset(NOMINAL_Q)
    rng = np.random.default_rng(3)
    q_prev = stepper.q.copy()
    for _ in range(300):
        q = stepper.step(rng.uniform(-0.3, 0.3, 3)).q
        assert KIN.within_limits(q)
        assert np.all(np.abs(q - q_prev) <= SPEED_LIMITS * 0.05 + 1e-12)
        q_prev = q


def test_stepper_rejects_a_bad_delta() -> None:
    stepper = CartesianStepper(make_task("car_balance").workspace, 0.05)
    with pytest.raises(ValueError):
        stepper.step(np.array([0.0, np.nan, 0.0]))
    with pytest.raises(ValueError):
        stepper.step(np.array([0.0, 0.0]))


def test_an_iiwa14_is_commanded_within_its_own_limits() -> None:
    """The iiwa 14's A4 allows 75 deg/s where the iiwa 7's allows 130: a controller told
    robot_model iiwa14 never asks for more, even at full budget."""
    from taspl_core.robot import CartesianStepper, DlsIk
    from taspl_core.robot.cartesian import Workspace
    from taspl_core.robot.iiwa import MODELS, iiwa_model

    assert (
        MODELS["iiwa14"].speed_limits_deg[3] == 75.0
        and MODELS["iiwa7"].speed_limits_deg[3] == 130.0
    )
    i14 = IiwaKinematics(model="iiwa14")
    np.testing.assert_allclose(
        i14.fk(np.zeros(7)).position, [0, 0, 0.36 + 0.42 + 0.40 + 0.126 + 0.06]
    )
    period = 0.01
    space = Workspace(np.array([0.3, -0.3, 0.2]), np.array([0.8, 0.3, 0.8]))
    speeds = {}
    for model in ("iiwa7", "iiwa14"):
        kin = IiwaKinematics(model=model)
        stepper = CartesianStepper(space, period, ik=DlsIk(kin))
        stepper.reset(NOMINAL_Q)
        q0, fastest = stepper.q.copy(), np.zeros(7)
        for _ in range(30):  # 5 cm a step asks far more than any joint can do
            q1 = stepper.step(np.array([0.0, 0.0, -0.05])).q
            fastest = np.maximum(fastest, np.abs(q1 - q0) / period)
            q0 = q1
        assert np.all(fastest <= kin.speed_limits + 1e-9), np.degrees(fastest)
        speeds[model] = np.degrees(fastest)
    limits14 = np.array(MODELS["iiwa14"].speed_limits_deg)
    assert (speeds["iiwa14"] / limits14).max() > 0.99  # its own limits bound the motion
    assert np.any(speeds["iiwa7"] > limits14 + 1.0)  # the iiwa 7's would overdrive an iiwa 14
    with pytest.raises(ValueError, match="unknown robot_model 'iiwa9'; known: iiwa7, iiwa14"):
        iiwa_model("iiwa9")
