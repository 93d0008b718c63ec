"""What an actor looks like, frame by frame, as plain 3-D data that both renderers draw: the stick
figure (projected to a side view) and POV-Ray (shaded). World axes: x right, y up, z towards the
viewer, metres. Pure: numpy only."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Part", "POLYLINE", "BALL", "BOX", "STYLES"]

POLYLINE, BALL, BOX = "polyline", "ball", "box"
# A part's look: its colour on the stick figure and its texture in POV-Ray.
STYLES = ("metal", "glass", "body", "spring", "frame")


@dataclass(frozen=True)
class Part:
    """One moving (or fixed) piece of an actor.

    `points` is (frames, n, 3): a polyline's n points; a ball's centre (n = 1); a box's centre
    followed by its three half-edge vectors (n = 4). `radius` is a polyline's thickness or a
    ball's radius (metres). `name` says whose part it is, `ACTOR_PART`: any text, since an actor's
    name is any string (POV-Ray gets an identifier of its own for each part)."""

    name: str
    shape: str
    style: str
    radius: float
    points: np.ndarray

    def corners(self, frame: int) -> np.ndarray:
        """A box's 8 corners at `frame` (8, 3), in the order of `BOX_EDGES`."""
        centre, a, b, c = self.points[frame]
        signs = np.array([[i, j, k] for i in (-1, 1) for j in (-1, 1) for k in (-1, 1)], dtype=float)
        return centre + signs @ np.stack([a, b, c])


# The 12 edges of a box as pairs of corner indices (corner index = 4·i + 2·j + k, bits ±a, ±b, ±c).
BOX_EDGES = [(0, 1), (2, 3), (4, 5), (6, 7), (0, 2), (1, 3), (4, 6), (5, 7), (0, 4), (1, 5), (2, 6), (3, 7)]
