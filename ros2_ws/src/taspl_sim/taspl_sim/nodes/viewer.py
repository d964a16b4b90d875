"""The sim's MuJoCo viewer window: opened where a display exists, its keys forwarded, and what
a person needs to judge whether to correct drawn in it (taspl_sim.viewer_overlay): o_des from
/taspl/desired, the last correction from /taspl/correction_applied, the status line from
/taspl/status."""

from __future__ import annotations

import os
import threading
import time
from typing import Any

import mujoco
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from std_msgs.msg import Int32

from taspl_core.method.readout import status_text
from taspl_core.nodes import qos
from taspl_msgs.msg import Correction, LearnerStatus, TaskState
from taspl_sim.viewer_overlay import CORRECTION_S, Overlay, view

VIEWER_KEY_TOPIC = "/taspl/viewer_key"
"""Keys pressed in the window go here (GLFW codes), for the keyboard teacher."""
DESIRED_TOPIC = "/taspl/desired"
STATUS_TOPIC = "/taspl/status"
APPLIED_TOPIC = "/taspl/correction_applied"
REDRAW_S = 1.0 / 30.0
"""The overlay is redrawn at most this often (wall s): a lockstep sim syncs far faster."""
IDLE_SYNC_S = 0.1
"""With no sync for this long (a lockstep world waiting), the viewer syncs on its own, so the
status (paused, say) and a correction's fade still show."""
FONT = mujoco.mjtFontScale.mjFONTSCALE_150


class Viewer:
    """A passive viewer of a TaskWorld; does nothing (after one warning) headless."""

    def __init__(
        self, node: Node, overlay: bool = True, correction_s: float = CORRECTION_S
    ) -> None:
        self.node = node
        self.window: Any = None
        self.overlay: Overlay | None = None
        self._want_overlay, self._correction_s = overlay, correction_s
        self._keys = node.create_publisher(Int32, VIEWER_KEY_TOPIC, 10)
        self._world: Any = None
        self._static = 0
        self._drawn = self._synced = -1.0
        self.texts: tuple[str, str] = ("", "")
        """The overlay's text for the window: (labels, values)."""
        self.texts_shown: tuple[str, str] = ("", "")
        """The text the window has taken (set_texts returned), from the text thread."""
        self._threads: set[threading.Thread] = set()
        self._text_due: tuple[str, str] | None = None
        self._text_ready = threading.Condition()

    def open(self, world: Any) -> None:
        """Show `world` (a TaskWorld), closing a window already open: a variant switch."""
        self.close()
        if not os.environ.get("DISPLAY") and not os.environ.get("WAYLAND_DISPLAY"):
            self.node.get_logger().warn(
                "viewer requested but there is no display; running headless"
            )
            return
        import mujoco.viewer

        self._world = world
        before = set(threading.enumerate())
        self.window = mujoco.viewer.launch_passive(
            world.model,
            world.data,
            key_callback=lambda key: self._keys.publish(Int32(data=int(key))),
            show_left_ui=False,  # Tab and Shift+Tab show the panels; they hide the scene
            show_right_ui=False,
        )
        self._threads = set(threading.enumerate()) - before
        camera = view(world.task, world.data)
        with self.window.lock():
            cam = self.window.cam
            cam.lookat[:], cam.distance = camera.lookat, camera.distance
            cam.azimuth, cam.elevation = camera.azimuth, camera.elevation
        if self._want_overlay:
            self._open_overlay(world)

    def _open_overlay(self, world: Any) -> None:
        if self.overlay is None:
            self.overlay = Overlay(world.task, self._correction_s)
            self.node.create_subscription(TaskState, DESIRED_TOPIC, self._on_desired, qos.RELIABLE)
            self.node.create_subscription(
                LearnerStatus, STATUS_TOPIC, self._on_status, qos.RELIABLE
            )
            self.node.create_subscription(Correction, APPLIED_TOPIC, self._on_applied, qos.RELIABLE)
            steady = Clock(clock_type=ClockType.STEADY_TIME)
            self.node.create_timer(IDLE_SYNC_S, self._on_idle, clock=steady)
        self.overlay.task = world.task
        scn = self.window.user_scn
        scn.ngeom = 0
        self.overlay.add_path(scn)
        self._static = scn.ngeom
        self._drawn, self.texts = -1.0, ("", "")
        texts = threading.Thread(target=self._text_loop, args=(self.window,), daemon=True)
        texts.start()
        self._threads.add(texts)

    def _on_desired(self, msg: TaskState) -> None:
        if self.overlay is not None:
            self.overlay.set_desired(msg.s, msg.names, msg.units)

    def _on_status(self, msg: LearnerStatus) -> None:
        if self.overlay is not None:
            self.overlay.status = status_text(msg)

    def _on_applied(self, msg: Correction) -> None:
        if self.overlay is not None:
            self.overlay.set_correction(list(msg.h), time.monotonic())

    def _on_idle(self) -> None:
        if time.monotonic() - self._synced >= IDLE_SYNC_S:
            self.sync()

    def sync(self) -> None:
        if self.window is None or not self.window.is_running():
            return
        now = time.monotonic()
        if self.overlay is not None and now - self._drawn >= REDRAW_S:
            self._draw(now)
        self.window.sync()
        self._synced = now

    def _draw(self, now: float) -> None:
        """The markers into the window's user scene (after the static path), and the text."""
        model, data = self._world.model, self._world.data
        scn = self.window.user_scn
        scn.ngeom = self._static
        self.overlay.add_markers(scn, model, data, now)
        texts = self.overlay.text(model, data, now)
        if texts != self.texts:
            self.texts = texts
            with self._text_ready:
                self._text_due = texts
                self._text_ready.notify()
        self._drawn = now

    def _text_loop(self, window: Any) -> None:
        """The newest text into `window`, until it closes. Its own thread: set_texts waits for
        the window to draw a frame (0.4 s in software GL), which the sim must never wait for."""

        def due() -> bool:
            return self._text_due is not None or not self._open(window)

        while True:
            with self._text_ready:
                self._text_ready.wait_for(due, timeout=1.0)  # a window closed by hand, too
                if not self._open(window):
                    return
                texts, self._text_due = self._text_due, None
            if texts is None:
                continue
            if any(texts):
                window.set_texts((FONT, mujoco.mjtGridPos.mjGRID_TOPLEFT, *texts))
            else:
                window.clear_texts()
            self.texts_shown = texts

    def _open(self, window: Any) -> bool:
        return window is self.window and window.is_running()

    def close(self) -> None:
        """Close the window and wait for its threads, so none draws into a closed window."""
        if self.window is not None:
            with self._text_ready:
                window, self.window, self._text_due = self.window, None, None
                self._text_ready.notify_all()
            window.close()
            for thread in self._threads:
                thread.join(5.0)
