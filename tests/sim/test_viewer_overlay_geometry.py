"""taspl_sim.viewer_overlay without a window: where the marks go, which arrows a correction
gives, when it fades, what the text says, the camera; and one offscreen frame (skipped where
no offscreen OpenGL loads). The viewer window itself: tests/graph/test_viewer_overlay.py."""

from __future__ import annotations

import math
import os

import mujoco
import numpy as np
import pytest

from taspl_sim import viewer_overlay as vo
from tests.sim.conftest import world


@pytest.mark.parametrize(("task", "body"), [("car_balance", "car"), ("object_pulling", "puck")])
def test_the_task_maps_its_observation_to_its_object(task: str, body: str) -> None:
    w = world(task)
    s = w.reset(np.random.default_rng(1))
    if task == "car_balance":  # a tilted track: the point follows it
        w.task.set_state(w.model, w.data, np.array([0.2, 0.0, 0.05, 0.0]))
        mujoco.mj_forward(w.model, w.data)
        s = w.state()
    o = s[list(w.task.spec.observed)]
    np.testing.assert_allclose(w.task.overlay_point(w.data, o), w.data.body(body).xpos, atol=1e-9)


def test_car_arrows_one_per_dim_along_the_track_puck_one_diagonal() -> None:
    car = world("car_balance")
    car.reset(np.random.default_rng(0))
    overlay = vo.Overlay(car.task)
    overlay.set_desired([0.0, 0.0], ["x", "xdot"], ["m", "m/s"])
    overlay.set_correction([1, -1], now=0.0)
    (slot0, name0, d0), (slot1, name1, d1) = overlay.arrows(car.data)
    axis = car.data.body("track").xmat.reshape(3, 3)[:, 0]
    assert (slot0, name0, slot1, name1) == (0, "x", 1, "xdot")
    np.testing.assert_allclose(d0, axis, atol=1e-9)
    np.testing.assert_allclose(d1, -axis, atol=1e-9)
    overlay.set_correction([0, 1], now=0.0)
    assert [(slot, name) for slot, name, _ in overlay.arrows(car.data)] == [(1, "xdot")]

    puck = world("object_pulling")
    puck.reset(np.random.default_rng(0))
    overlay = vo.Overlay(puck.task)
    overlay.set_correction([1, 1], now=0.0)
    ((slot, name, d),) = overlay.arrows(puck.data)
    assert (slot, name) == (0, "")
    np.testing.assert_allclose(d, [math.sqrt(0.5), math.sqrt(0.5), 0.0])
    overlay.set_correction([0, 0], now=0.0)
    assert overlay.arrows(puck.data) == []


def test_the_correction_fades_and_the_text_says_what_is_drawn() -> None:
    w = world("car_balance")
    s = w.reset(np.random.default_rng(0))
    overlay = vo.Overlay(w.task, correction_s=1.0)
    assert overlay.text(w.model, w.data, now=0.0) == ("", "")
    overlay.status = "episode 1  teach  step 3"
    overlay.set_desired([-0.047, 0.08], ["x", "xdot"], ["m", "m/s"])
    overlay.set_correction([1, 0], now=10.0)
    labels, values = overlay.text(w.model, w.data, now=10.2)
    assert labels.splitlines() == ["learner", "o_des", "o now", "correction"]
    assert values.splitlines()[:2] == ["episode 1  teach  step 3", "x -0.047 m   xdot +0.080 m/s"]
    assert values.splitlines()[2].startswith(f"x {s[0]:+.3f} m")
    assert values.splitlines()[3] == "x: more"

    def drawn(now: float) -> list[tuple[int, float]]:
        scn = mujoco.MjvScene(w.model, 100)
        overlay.add_markers(scn, w.model, w.data, now)
        return [(int(g.type), float(g.rgba[3])) for g in scn.geoms[: scn.ngeom]]

    arrow = int(mujoco.mjtGeom.mjGEOM_ARROW)
    assert [a for t, a in drawn(10.2) if t == arrow] == [pytest.approx(1.0)]
    assert [a for t, a in drawn(10.75) if t == arrow] == [pytest.approx(0.5)]
    assert [a for t, a in drawn(11.0) if t == arrow] == []  # gone after correction_s
    assert "correction" not in overlay.text(w.model, w.data, now=11.0)[0]
    assert sum(t == int(mujoco.mjtGeom.mjGEOM_SPHERE) for t, _ in drawn(11.0)) == 2  # o_des stays


def test_the_path_lies_on_the_table_and_a_full_scene_takes_no_more() -> None:
    puck = world("object_pulling")
    puck.reset(np.random.default_rng(0))
    overlay = vo.Overlay(puck.task)
    scn = mujoco.MjvScene(puck.model, 1000)
    overlay.add_path(scn)
    assert scn.ngeom == len(puck.task.reference.points[:: vo.PATH_STEP])
    assert all(abs(g.pos[2] - 0.003) < 1e-9 for g in scn.geoms[: scn.ngeom])
    car = world("car_balance")
    scn = mujoco.MjvScene(car.model, 1000)
    vo.Overlay(car.task).add_path(scn)
    assert scn.ngeom == 0  # no reference path

    small = mujoco.MjvScene(puck.model, 5)
    overlay.set_desired([0.5, -0.2])
    overlay.set_correction([1, 0], now=0.0)
    overlay.add_path(small)
    overlay.add_markers(small, puck.model, puck.data, now=0.0)
    assert small.ngeom == small.maxgeom == 5


@pytest.mark.parametrize(
    ("task", "variant"),
    [("car_balance", "nominal"), ("car_balance", "push"), ("object_pulling", "nominal")],
)
def test_the_camera_puts_more_of_the_first_dim_to_the_right(task: str, variant: str) -> None:
    """As the keys have it: the right arrow is "more" of dim 0, on the screen too."""
    w = world(task, variant)
    w.reset(np.random.default_rng(0))
    view = vo.view(w.task, w.data)
    az = math.radians(view.azimuth)
    screen_right = np.array([math.sin(az), -math.cos(az)])
    more = w.task.overlay_axes(w.data)[0][:2]
    assert screen_right @ more / np.linalg.norm(more) > 0.99


def test_an_offscreen_frame_shows_the_marker_where_o_des_is() -> None:
    w = world("object_pulling")
    s = w.reset(np.random.default_rng(0))
    try:
        renderer = mujoco.Renderer(w.model, 240, 320)
    except Exception as exc:  # no offscreen OpenGL here (MUJOCO_GL); CI has Mesa: a failure
        if os.environ.get("CI"):
            raise
        pytest.skip(f"no offscreen OpenGL ({exc}): apt-get install libgl1-mesa-dri, or MUJOCO_GL")
    view = vo.view(w.task, w.data)
    cam = mujoco.MjvCamera()
    cam.lookat[:], cam.distance = view.lookat, view.distance
    cam.azimuth, cam.elevation = view.azimuth, view.elevation
    overlay = vo.Overlay(w.task)
    overlay.set_desired(s[:2] + w.task.expert_difference(s))
    with renderer:
        renderer.update_scene(w.data, cam)
        plain = renderer.render().astype(int)
        renderer.update_scene(w.data, cam)
        overlay.add_markers(renderer.scene, w.model, w.data, now=0.0)
        marked = renderer.render().astype(int)
    r, g, b = (marked - plain).clip(0).reshape(-1, 3).T
    assert ((r > 40) & (b > 40) & (g < 20)).sum() > 30  # magenta appeared
