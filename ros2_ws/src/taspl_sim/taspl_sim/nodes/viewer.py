"""The sim's MuJoCo viewer window: opened where a display exists, its keys forwarded."""

from __future__ import annotations

import os
from typing import Any

from rclpy.node import Node
from std_msgs.msg import Int32

VIEWER_KEY_TOPIC = "/taspl/viewer_key"
"""Keys pressed in the window go here (GLFW codes), for the keyboard teacher."""


class Viewer:
    """A passive viewer of `model`/`data`; does nothing (after one warning) headless."""

    def __init__(self, node: Node) -> None:
        self.node = node
        self.window: Any = None
        self._keys = node.create_publisher(Int32, VIEWER_KEY_TOPIC, 10)

    def open(self, model: Any, data: Any) -> None:
        """Show `model`/`data` (closing a window already open: a variant switch)."""
        self.close()
        if not os.environ.get("DISPLAY") and not os.environ.get("WAYLAND_DISPLAY"):
            self.node.get_logger().warn(
                "viewer requested but there is no display; running headless"
            )
            return
        import mujoco.viewer

        self.window = mujoco.viewer.launch_passive(
            model, data, key_callback=lambda key: self._keys.publish(Int32(data=int(key)))
        )

    def sync(self) -> None:
        if self.window is not None and self.window.is_running():
            self.window.sync()

    def close(self) -> None:
        if self.window is not None:
            self.window.close()
            self.window = None
