"""Bounded replay buffers: D (demonstrations / corrections) and E (experience)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np


class RingBuffer:
    """Fixed-capacity FIFO of equally shaped rows, one array per field.

    Once full, the oldest row is overwritten, so memory stays bounded however
    long a teaching session lasts.
    """

    def __init__(
        self, capacity: int, shapes: Sequence[tuple[int, ...]], dtypes: Sequence[type] | None = None
    ):
        if capacity < 1:
            raise ValueError("capacity must be >= 1")
        dtypes = dtypes or [np.float64] * len(shapes)
        self.capacity = capacity
        self.fields = [
            np.zeros((capacity, *shape), dtype=dt) for shape, dt in zip(shapes, dtypes, strict=True)
        ]
        self._next = 0
        self._size = 0

    def __len__(self) -> int:
        return self._size

    def add(self, *row: np.ndarray | float | int) -> None:
        if len(row) != len(self.fields):
            raise ValueError(f"expected {len(self.fields)} fields, got {len(row)}")
        for arr, value in zip(self.fields, row, strict=True):
            arr[self._next] = value
        self._next = (self._next + 1) % self.capacity
        self._size = min(self._size + 1, self.capacity)

    def sample(self, batch: int, rng: np.random.Generator) -> tuple[np.ndarray, ...]:
        """`batch` rows drawn uniformly with replacement."""
        if self._size == 0:
            raise ValueError("cannot sample from an empty buffer")
        idx = rng.integers(0, self._size, size=batch)
        return tuple(arr[idx] for arr in self.fields)

    def all(self) -> tuple[np.ndarray, ...]:
        return tuple(arr[: self._size] for arr in self.fields)


def demo_buffer(obs_dim: int, capacity: int) -> RingBuffer:
    """D of a task-space policy: pairs (o_t, o_hat_{t+1})."""
    return RingBuffer(capacity, [(obs_dim,), (obs_dim,)])


def action_buffer(state_dim: int, capacity: int) -> RingBuffer:
    """D of a state-action policy: pairs (s_t, a_t)."""
    return RingBuffer(capacity, [(state_dim,), ()], [np.float64, np.int64])


def experience_buffer(state_dim: int, capacity: int, action_dim: int = 0) -> RingBuffer:
    """E: transitions (s_t, a_t, s_{t+1}) for the FDM; a_t an index, or (`action_dim` > 0)
    a continuous action of that many values."""
    action = ((action_dim,), np.float64) if action_dim else ((), np.int64)
    return RingBuffer(
        capacity, [(state_dim,), action[0], (state_dim,)], [np.float64, action[1], np.float64]
    )
