"""What a person sees in the MuJoCo viewer to judge whether to correct: o_des as a marker, the
last correction as an arrow, the puck's reference path, the learner's status line as text.

The sim node's `Viewer` runs in this process (as the sim holds it) on a private Xvfb screen
with software OpenGL; the learner's three topics come over DDS from the test's graph node.
The window is captured with `viewer_overlay` off and on, and the two are compared where the
marker, the arrow, the path and the text project and everywhere else. With
TASPL_SCREENSHOTS=<folder> the captures with the overlay go there as viewer_car.png and
viewer_puck.png (docs/images, shown in docs/teleop.md); otherwise to tmp_path.

Skipped without Xvfb on a developer's machine; never in CI (`CI=true`), where it fails.
"""

from __future__ import annotations

import itertools
import os
import shutil
import subprocess
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import mujoco
import numpy as np
import pytest
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node

from taspl_core.method.readout import status_text
from taspl_msgs.msg import Correction, LearnerStatus, TaskState
from taspl_sim import viewer_overlay as vo
from taspl_sim.nodes.viewer import APPLIED_TOPIC, DESIRED_TOPIC, STATUS_TOPIC, Viewer
from taspl_sim.tasks.registry import make_task
from taspl_sim.tasks.world import TaskWorld
from tests.rosgraph import RosGraph

pytestmark = [
    pytest.mark.graph,
    pytest.mark.skipif(
        not shutil.which("Xvfb") and not os.environ.get("CI"),
        reason="a virtual screen needs Xvfb: apt-get install xvfb",
    ),
]

SCREEN = (1920, 1080)
"""The viewer opens at 2/3 of the screen: 1280 x 720, a laptop's window."""
STATUS = LearnerStatus(
    mode="teach",
    episode=3,
    step=412,
    episode_return=-57.0,
    feedback_rate=0.31,
    episode_step=57,
    episode_corrections=18,
)


@pytest.fixture(scope="module")
def display() -> Iterator[str]:
    """A private X display on Xvfb, for this module's viewers (GLFW, once initialised in this
    process, stays on its display: it is terminated here, before the display goes)."""
    number = next(n for n in range(140, 200) if not Path(f"/tmp/.X{n}-lock").exists())
    server = subprocess.Popen(
        ["Xvfb", f":{number}", "-screen", "0", f"{SCREEN[0]}x{SCREEN[1]}x24", "-nolisten", "tcp"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    saved = {k: os.environ.get(k) for k in ("DISPLAY", "LIBGL_ALWAYS_SOFTWARE")}
    try:
        deadline = time.monotonic() + 20
        while not Path(f"/tmp/.X11-unix/X{number}").exists():
            assert server.poll() is None and time.monotonic() < deadline, "Xvfb did not start"
            time.sleep(0.1)
        os.environ.update(DISPLAY=f":{number}", LIBGL_ALWAYS_SOFTWARE="1")
        yield f":{number}"
    finally:
        import glfw

        glfw.terminate()
        for key, value in saved.items():
            if value is None:
                os.environ.pop(key, None)
            else:
                os.environ[key] = value
        server.terminate()
        server.wait(10)


class Window:
    """One Viewer on a sim-like node, spun by the test, and captures of its window."""

    def __init__(self, graph: RosGraph, display: str, world: TaskWorld, overlay: bool) -> None:
        self.display, self.world = display, world
        self.right = np.array([1.0, 0.0, 0.0])
        """The camera's right in the world, as `project` last found it."""
        self.node = Node(f"sim_{int(overlay)}", context=graph.context)
        self.executor = SingleThreadedExecutor(context=graph.context)
        self.executor.add_node(self.node)
        # A long fade: the arrow must still show when a slow software GL frame is captured.
        self.viewer = Viewer(self.node, overlay=overlay, correction_s=600.0)
        self.viewer.open(world)
        assert self.viewer.window is not None, "the viewer did not open"

    def spin_until(self, done: Callable[[], bool], timeout: float, what: str) -> None:
        deadline = time.monotonic() + timeout
        while not done():
            assert time.monotonic() < deadline, f"no {what} within {timeout} s"
            self.executor.spin_once(timeout_sec=0.05)

    def capture(self, timeout: float = 30.0) -> np.ndarray:
        """The window (at the screen's top left: no window manager) once three frames 0.25 s
        apart agree and show the scene (the "LOADING..." frames are black)."""
        from PIL import ImageGrab

        vp = self.viewer.window.viewport
        shots: list[np.ndarray] = []
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            self.viewer.sync()
            pause = time.monotonic() + 0.25
            while time.monotonic() < pause:
                self.executor.spin_once(timeout_sec=0.05)
            shot = ImageGrab.grab(bbox=(0, 0, vp.width, vp.height), xdisplay=self.display)
            shots = [*shots[-2:], np.asarray(shot.convert("RGB")).astype(int)]
            settled = len(shots) == 3 and all(np.array_equal(s, shots[0]) for s in shots)
            if settled and shots[0].mean() > 5.0:
                return shots[0]
        raise AssertionError(f"the viewer's frames did not settle within {timeout} s")

    def project(self, points: np.ndarray) -> np.ndarray:
        """(N, 3) world points -> (N, 2) pixel (column, row) in a capture, as mjr_render
        projects them with the window's camera (the frustum's width from the aspect)."""
        model, data, win = self.world.model, self.world.data, self.viewer.window
        scn = mujoco.MjvScene(model, 2000)
        mujoco.mjv_updateScene(model, data, win.opt, None, win.cam, mujoco.mjtCatBit.mjCAT_ALL, scn)
        cam = mujoco.mjv_averageCamera(scn.camera[0], scn.camera[1])  # the stereo eyes
        pos, fwd, up = (np.asarray(v, dtype=float) for v in (cam.pos, cam.forward, cam.up))
        self.right = right = np.cross(fwd, up)
        vp = win.viewport
        half_h = 0.5 * (cam.frustum_top - cam.frustum_bottom)
        half_w = cam.frustum_width or half_h * vp.width / vp.height
        rel = np.atleast_2d(points) - pos
        depth = rel @ fwd
        x = cam.frustum_near * (rel @ right) / depth
        y = cam.frustum_near * (rel @ up) / depth
        col = (x - (cam.frustum_center - half_w)) / (2 * half_w) * vp.width
        row_up = (y - cam.frustum_bottom) / (cam.frustum_top - cam.frustum_bottom) * vp.height
        return np.column_stack([col, vp.height - row_up])

    def close(self) -> None:
        self.viewer.close()  # and waits for its threads
        self.executor.remove_node(self.node)
        self.executor.shutdown()
        self.node.destroy_node()


def disk(shape: tuple[int, int], centre: np.ndarray, radius: float) -> np.ndarray:
    rows, cols = np.ogrid[: shape[0], : shape[1]]
    return (cols - centre[0]) ** 2 + (rows - centre[1]) ** 2 <= radius**2


def band(shape: tuple[int, int], a: np.ndarray, b: np.ndarray, half_width: float) -> np.ndarray:
    """Pixels within `half_width` of the segment a-b (pixel coordinates)."""
    out = np.zeros(shape, dtype=bool)
    lo = np.maximum(np.floor(np.minimum(a, b) - half_width), 0).astype(int)
    hi = np.minimum(np.ceil(np.maximum(a, b) + half_width) + 1, shape[::-1]).astype(int)
    if np.any(hi <= lo):
        return out
    rows, cols = np.mgrid[lo[1] : hi[1], lo[0] : hi[0]]
    p = np.stack([cols, rows], axis=-1).astype(float)
    ab = b - a
    t = np.clip(((p - a) @ ab) / max(float(ab @ ab), 1e-9), 0.0, 1.0)
    near = np.linalg.norm(p - (a + t[..., None] * ab), axis=-1) <= half_width
    out[lo[1] : hi[1], lo[0] : hi[0]] = near
    return out


def box(shape: tuple[int, int], rows: tuple[float, float], cols: tuple[float, float]) -> np.ndarray:
    out = np.zeros(shape, dtype=bool)
    r0, r1 = (int(np.clip(v, 0, shape[0])) for v in rows)
    c0, c1 = (int(np.clip(v, 0, shape[1])) for v in cols)
    out[r0:r1, c0:c1] = True
    return out


def mean_rgb(img: np.ndarray, where: np.ndarray) -> tuple[float, float, float]:
    r, g, b = img[where].mean(axis=0)
    return float(r), float(g), float(b)


def scene_for(task: str) -> tuple[TaskWorld, np.ndarray, np.ndarray]:
    """The world at a start, o_des where pi_o would want the object, a correction towards it."""
    world = TaskWorld(make_task(task))
    s = world.reset(np.random.default_rng(3))
    if task == "car_balance":  # towards the centre, as the oracle would ask
        towards = -np.sign(s[0])
        o_des = np.array([s[0] + 0.12 * towards, 0.08 * towards])
        h = np.array([towards, towards])
    else:  # the expert's look-ahead point on the reference path
        o_des = s[:2] + world.task.expert_difference(s)
        h = world.task.expert_direction(s).astype(float)
    return world, o_des, h


def screenshot_path(tmp_path: Path, name: str) -> Path:
    folder = Path(os.environ.get("TASPL_SCREENSHOTS") or tmp_path)
    folder.mkdir(parents=True, exist_ok=True)
    return folder / name


def save_png(img: np.ndarray, path: Path, width: int = 800) -> None:
    from PIL import Image

    im = Image.fromarray(img.astype(np.uint8))
    im = im.resize((width, round(im.height * width / im.width)), Image.Resampling.LANCZOS)
    im.save(path, optimize=True)


@pytest.mark.parametrize("task", ["car_balance", "object_pulling"])
def test_the_viewer_shows_o_des_the_correction_the_path_and_the_status(
    graph: RosGraph, display: str, task: str, tmp_path: Path
) -> None:
    world, o_des, h = scene_for(task)
    names = [world.task.spec.state_names[i] for i in world.task.spec.observed]
    units = [world.task.spec.state_units[i] for i in world.task.spec.observed]

    plain = Window(graph, display, world, overlay=False)
    try:
        off = plain.capture()
    finally:
        plain.close()

    shown = Window(graph, display, world, overlay=True)
    try:
        publishers = {
            DESIRED_TOPIC: graph.publisher(TaskState, DESIRED_TOPIC),
            STATUS_TOPIC: graph.publisher(LearnerStatus, STATUS_TOPIC),
            APPLIED_TOPIC: graph.publisher(Correction, APPLIED_TOPIC),
        }
        for pub in publishers.values():
            graph.wait_for_subscribers(pub)
        desired = TaskState(s=o_des.tolist(), names=names, units=units, observed=[0, 1])
        publishers[DESIRED_TOPIC].publish(desired)
        publishers[STATUS_TOPIC].publish(STATUS)
        publishers[APPLIED_TOPIC].publish(Correction(h=h.astype(int).tolist(), source="oracle"))
        overlay = shown.viewer.overlay
        shown.spin_until(
            lambda: overlay.o_des is not None and overlay.status and overlay.h is not None,
            20.0,
            "o_des, status and correction at the viewer",
        )
        viewer = shown.viewer
        shown.spin_until(  # the window's text is set on its own thread: wait for the hand-over
            lambda: any(viewer.texts) and viewer.texts_shown == viewer.texts, 20.0, "the text"
        )
        on = shown.capture()
        assert overlay.status == status_text(STATUS)  # the teachers' line, one formatter
        assert shown.viewer.texts[1].splitlines()[0] == status_text(STATUS)
        marker = world.task.overlay_point(world.data, o_des)
        up = np.array([0.0, 0.0, 1.0])
        head = marker + vo.PIN_HEIGHT * up
        obs = world.state()[list(world.task.spec.observed)]
        start = world.task.overlay_point(world.data, obs) + vo.ARROW_LIFT * up
        arrows = [
            (start + slot * vo.ARROW_STACK * up, d) for slot, _, d in overlay.arrows(world.data)
        ]
        px_head, px_marker = shown.project(np.array([head, marker]))
        px_radius = np.linalg.norm(
            shown.project(head + vo.MARKER_RADIUS * shown.right)[0] - px_head
        )
        px_arrows = [shown.project(np.array([a, a + vo.ARROW_LENGTH * d])) for a, d in arrows]
        reference = getattr(world.task, "reference", None)
        px_path = (
            None
            if reference is None
            else shown.project(np.column_stack([reference.points, np.zeros(len(reference.points))]))
        )
        for _ in range(3):  # under load a frame can settle before the overlay's frame lands
            head_changed = np.abs(on - off).max(axis=-1) > 8
            if head_changed[disk(head_changed.shape, px_head, 0.7 * px_radius)].mean() > 0.9:
                break
            on = shown.capture()
    finally:
        shown.close()

    name = {"car_balance": "viewer_car.png", "object_pulling": "viewer_puck.png"}[task]
    save_png(on, screenshot_path(tmp_path, name))
    changed = np.abs(on - off).max(axis=-1) > 8
    shape = changed.shape

    # The marker's head: where it projects, new pixels, magenta where no magenta was.
    head_disk = disk(shape, px_head, 0.7 * px_radius)
    assert changed[head_disk].mean() > 0.9, changed[head_disk].mean()
    r, g, b = mean_rgb(on, head_disk)
    assert r - g > 60 and b - g > 60, (r, g, b)
    r, g, b = mean_rgb(off, head_disk)
    assert not (r - g > 60 and b - g > 60), "magenta there without the marker"

    # The correction's arrows: orange along the start of their shafts (MuJoCo 4 draws an
    # arrow to half its connector's length, others to all of it).
    for a, z in px_arrows:
        shaft = band(shape, a + 0.1 * (z - a), a + 0.3 * (z - a), 2.0)
        assert changed[shaft].mean() > 0.8, changed[shaft].mean()
        r, g, b = mean_rgb(on, shaft)
        assert r > 150 and r > g > b and r - b > 100, (r, g, b)

    # The text, top left: new bright pixels (white letters on a dark box).
    height, width = shape
    text = box(shape, (0, 0.16 * height), (0, 0.5 * width))
    bright = (on.min(axis=-1) > 200) & ~(off.min(axis=-1) > 200)
    assert changed[text].sum() > 1000 and bright[text].sum() > 300

    # The reference path: white on the table, away from the marker.
    expected = text | disk(shape, px_head, px_radius + 12) | disk(shape, px_marker, px_radius)
    expected |= band(shape, px_marker, px_head, 8.0)
    above = px_head[1] - 1.5 * px_radius
    expected |= box(shape, (above - 25, above + 15), (px_head[0] - 10, px_head[0] + 90))  # "o_des"
    for a, z in px_arrows:
        expected |= band(shape, a, z, 16.0) | box(
            shape, (a[1] - 30, a[1] + 5), (a[0] - 5, a[0] + 60)
        )
    if px_path is not None:
        for a, z in itertools.pairwise(px_path):
            expected |= band(shape, a, z, 8.0)
        clear = np.linalg.norm(px_path - px_marker, axis=1) > px_radius + 15
        cols, rows = px_path[clear].round().astype(int).T
        on_path = changed[rows, cols] & (on[rows, cols].min(axis=-1) > 150)
        assert on_path.mean() > 0.6, on_path.mean()

    # And nothing else changed.
    stray = changed & ~expected
    assert stray.mean() < 0.001, (
        f"{stray.sum()} pixels changed elsewhere, e.g. {np.argwhere(stray)[:5]}"
    )
