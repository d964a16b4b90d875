"""Bodies' pose samples -> frames, as real mocap streams deliver them, without ROS.

vrpn_mocap stamps each body with its own `now()` unless `use_vrpn_timestamps`
is set, so the bodies of one mocap frame arrive with stamps a fraction of a
millisecond apart, each stream on its own (best effort, now and then out of
order). A frame is therefore built around each sample of the first tracked
body (the reference): every other body contributes its sample nearest in
stamp within `tolerance_ns`. A reference sample whose partners cannot come
any more (the other stream is already past it, or it is older than
`max_wait_ns` behind the reference stream) without one is an incomplete
frame: dropped and counted. In lockstep every body carries the same stamp,
so frames form at once and exactly as before.
"""

from __future__ import annotations

import bisect
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any


@dataclass
class _Stream:
    stamps: list[int] = field(default_factory=list)
    payloads: list[Any] = field(default_factory=list)

    def insert(self, stamp: int, payload: Any) -> None:
        i = bisect.bisect_right(self.stamps, stamp)
        self.stamps.insert(i, stamp)
        self.payloads.insert(i, payload)

    def drop_before(self, stamp: int) -> None:
        i = bisect.bisect_left(self.stamps, stamp)
        del self.stamps[:i], self.payloads[:i]

    def nearest(self, stamp: int, tolerance: int) -> int | None:
        """Index of the sample nearest `stamp` within `tolerance`, if any."""
        i = bisect.bisect_left(self.stamps, stamp)
        near = [j for j in (i - 1, i) if 0 <= j < len(self.stamps)]
        near = [j for j in near if abs(self.stamps[j] - stamp) <= tolerance]
        return min(near, key=lambda j: abs(self.stamps[j] - stamp), default=None)


class FrameAssembler:
    """`add(body, stamp_ns, payload)` -> the frames it completes, as (stamp_ns, {body:
    payload}), in stamp order; `dropped` counts incomplete frames, `late` samples older
    than the last frame."""

    def __init__(
        self, bodies: Sequence[str], tolerance_ns: int, max_wait_ns: int, max_pending: int = 1000
    ) -> None:
        self.bodies = tuple(bodies)
        self.tolerance = max(0, tolerance_ns)
        self.max_wait = max_wait_ns
        self.max_pending = max_pending
        self._streams = {b: _Stream() for b in self.bodies}
        self._last: int | None = None
        self.frames = 0
        self.dropped = 0
        self.late = 0

    def add(self, body: str, stamp_ns: int, payload: Any) -> list[tuple[int, dict[str, Any]]]:
        if body not in self._streams:
            return []
        if self._last is not None and stamp_ns <= self._last:
            self.late += 1
            return []
        stream = self._streams[body]
        stream.insert(stamp_ns, payload)
        if body != self.bodies[0]:  # bounded while the reference body is away
            stream.drop_before(stream.stamps[-1] - self.max_wait)
        return self._assemble()

    def _assemble(self) -> list[tuple[int, dict[str, Any]]]:
        ref = self._streams[self.bodies[0]]
        out = []
        while ref.stamps:
            t = ref.stamps[0]
            stale = ref.stamps[-1] - t > self.max_wait or len(ref.stamps) > self.max_pending
            frame = {self.bodies[0]: ref.payloads[0]}
            for body in self.bodies[1:]:
                stream = self._streams[body]
                j = stream.nearest(t, self.tolerance)
                # Decided once the partner's stream reached t (streams are nearly in order).
                reached = bool(stream.stamps) and stream.stamps[-1] >= t
                if not (reached or stale):
                    return out  # a partner may still come: wait for it
                if j is None:
                    frame = {}
                    break
                frame[body] = stream.payloads[j]
            del ref.stamps[0], ref.payloads[0]
            for stream in self._streams.values():
                stream.drop_before(t - self.tolerance)
            if not frame:
                self.dropped += 1
                continue
            self._last = t
            self.frames += 1
            out.append((t, frame))
        return out
