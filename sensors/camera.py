"""A camera that measures a body's pose: frames at a rate, noisy position, latency, lost
frames."""

from __future__ import annotations

import numpy as np

from .clock import samples_due

#: a frame whose delivery time is this close past the step's time is delivered at it
LATE = 1e-12


class Camera:
    """Frames captured at ``rate``: the position plus N(0, noise^2) per channel (three draws
    from the plant's generator, none without noise), the orientation exact; each frame is
    available ``latency`` after its capture, and the latest available one is held (the first
    frame is available at once). A frame captured while one of ``losses`` is active is lost
    (its noise still drawn)."""

    __slots__ = ("rate", "noise", "latency", "_losses", "_count", "_queue", "_frame")

    def __init__(self, rate: float, noise: float = 0.0, latency: float = 0.0, losses=()):
        self.rate, self.noise, self.latency = rate, noise, latency
        self._losses = tuple(losses)
        self.reset()

    def reset(self) -> None:
        """No frame captured yet."""
        self._count = 0  # frame k is captured at the first step at or after k / rate
        self._queue = []  # frames captured but not yet available: (available at, pose)
        self._frame = None

    def frame(self, t: float, pos: np.ndarray, quat: list, rng: np.random.Generator
              ) -> np.ndarray:
        """The frame available at step time t, (position, quaternion) as 7 values, given the
        body's true position (array) and orientation now."""
        n = samples_due(self._count, self.rate, t)
        if n != self._count:
            self._count = n
            noisy = pos + (rng.normal(0.0, self.noise, 3) if self.noise > 0 else 0.0)
            if not any(f.active(t) for f in self._losses):
                self._queue.append((t + self.latency, np.concatenate([noisy, quat])))
        queue = self._queue
        while queue and (self._frame is None or queue[0][0] <= t + LATE):
            self._frame = queue.pop(0)[1]
        return self._frame

    def state(self) -> dict:
        """Everything the next frames depend on (the arrays themselves: copy to keep)."""
        return {"count": self._count, "queue": self._queue, "frame": self._frame}

    def restore(self, state: dict) -> None:
        """Continue from a :meth:`state` (of a camera with the same parameters)."""
        self._count, self._queue, self._frame = state["count"], state["queue"], state["frame"]
