"""The rigid body in rotation of the seed's section 3.2, about its centre of mass.

With the body frame's origin at the centre of mass (P_c = 0), 3.8 becomes Euler's equations,
N = I·ω' + ω × (I·ω), in body axes. The orientation R (body to world) follows R' = R·[ω]×; it is
kept as Euler parameters ε (4.11, vector part first) whose derivative is ½·ε ⊗ (ω, 0), so it stays
a rotation. Both are integrated by classical Runge–Kutta (the seed suggests it in 6.8); a step is
refused when halving it moves the result by more than a relative 1e-6. Pure: numpy only.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .integration import StepTooLarge

__all__ = ["RigidBody", "box_inertia", "rotation_matrix", "euler_parameters", "TOLERANCE", "FASTEST_SPIN"]

TOLERANCE = 1e-6  # relative change of ω and ε over a run when the step is halved
FASTEST_SPIN = 1e12  # rad/s: a body spinning faster has blown up (the step, or the torque on it)


def box_inertia(mass: float, size) -> np.ndarray:
    """The inertia tensor about the centre of a uniform box of sides (a, b, c) along x, y, z."""
    a, b, c = (float(s) for s in size)
    return mass / 12.0 * np.diag([b * b + c * c, a * a + c * c, a * a + b * b])


def rotation_matrix(eps: np.ndarray) -> np.ndarray:
    """R from Euler parameters (ε1, ε2, ε3, ε4), 4.12 with its signs corrected; (..., 4) → (..., 3, 3)."""
    e1, e2, e3, e4 = (eps[..., i] for i in range(4))
    return np.stack([
        np.stack([1 - 2 * (e2 * e2 + e3 * e3), 2 * (e1 * e2 - e3 * e4), 2 * (e1 * e3 + e2 * e4)], -1),
        np.stack([2 * (e1 * e2 + e3 * e4), 1 - 2 * (e1 * e1 + e3 * e3), 2 * (e2 * e3 - e1 * e4)], -1),
        np.stack([2 * (e1 * e3 - e2 * e4), 2 * (e2 * e3 + e1 * e4), 1 - 2 * (e1 * e1 + e2 * e2)], -1),
    ], -2)


@dataclass(frozen=True)
class RigidBody:
    """A rigid body's inertia tensor about its centre of mass, in body axes (kg·m²)."""

    inertia: np.ndarray

    def _run(self, omega0, eps0, torque, step: float, count: int):
        """Runge–Kutta on ω' = I⁻¹·(N − ω × I·ω) and ε' = ½·ε ⊗ (ω, 0), ε renormalised each step."""
        # Plain floats: for 3-vectors numpy's per-call overhead is most of the time.
        inv = np.linalg.inv(self.inertia).tolist()
        inertia = self.inertia.tolist()
        tx, ty, tz = (float(v) for v in torque)

        def f(s):
            x, y, z, e1, e2, e3, e4 = s
            lx = inertia[0][0] * x + inertia[0][1] * y + inertia[0][2] * z
            ly = inertia[1][0] * x + inertia[1][1] * y + inertia[1][2] * z
            lz = inertia[2][0] * x + inertia[2][1] * y + inertia[2][2] * z
            rx, ry, rz = tx - (y * lz - z * ly), ty - (z * lx - x * lz), tz - (x * ly - y * lx)
            return (inv[0][0] * rx + inv[0][1] * ry + inv[0][2] * rz,
                    inv[1][0] * rx + inv[1][1] * ry + inv[1][2] * rz,
                    inv[2][0] * rx + inv[2][1] * ry + inv[2][2] * rz,
                    0.5 * (e4 * x - e3 * y + e2 * z), 0.5 * (e3 * x + e4 * y - e1 * z),
                    0.5 * (-e2 * x + e1 * y + e4 * z), 0.5 * (-e1 * x - e2 * y - e3 * z))

        state = tuple(float(v) for v in omega0) + tuple(float(v) for v in eps0)
        out = np.empty((count + 1, 7))
        out[0] = state
        h, half = step, step / 2
        for i in range(1, count + 1):
            k1 = f(state)
            k2 = f(tuple(a + half * b for a, b in zip(state, k1)))
            k3 = f(tuple(a + half * b for a, b in zip(state, k2)))
            k4 = f(tuple(a + h * b for a, b in zip(state, k3)))
            state = tuple(a + h / 6 * (b + 2 * c + 2 * d + e) for a, b, c, d, e in zip(state, k1, k2, k3, k4))
            norm = math.sqrt(sum(v * v for v in state[3:]))
            state = state[:3] + tuple(v / norm for v in state[3:])
            if not all(math.isfinite(v) and abs(v) < FASTEST_SPIN for v in state[:3]):
                raise StepTooLarge(f"the rotation blew up after {i} steps of {step:g} s", step, step / 10)
            out[i] = state
        return out[:, :3], out[:, 3:]

    def integrate(self, omega0, eps0, torque, step: float, count: int):
        """ω and ε at 0, step, …, count·step under a constant body-axis torque (N·m): arrays
        (count + 1, 3) and (count + 1, 4). Raises StepTooLarge when the step is not to be trusted."""
        omegas, epss = self._run(omega0, eps0, torque, step, count)
        if count:
            half_w, half_e = self._run(omega0, eps0, torque, step / 2, 2 * count)
            scale = max(float(np.abs(half_w).max()), 1e-12)
            error = max(float(np.abs(half_w[::2] - omegas).max()) / scale,
                        float(np.abs(half_e[::2] - epss).max()))
            if error > TOLERANCE:
                # Runge–Kutta's error goes as step⁴: aim at a tenth of the tolerance.
                suggested = step * (0.1 * TOLERANCE / error) ** 0.25
                raise StepTooLarge(f"the step {step:g} s is too coarse for this rotation: halving it "
                                   f"changes the result by {error:.2g} (relative), more than "
                                   f"{TOLERANCE:g}", step, float(f"{suggested:.2g}"))
        return omegas, epss

    def energy(self, omega: np.ndarray) -> np.ndarray:
        """½·ωᵀ·I·ω for each row of ω (J)."""
        return 0.5 * np.einsum("...i,ij,...j->...", omega, self.inertia, omega)

    def world_momentum(self, omega: np.ndarray, eps: np.ndarray) -> np.ndarray:
        """The angular momentum R·I·ω in world axes (constant without torque)."""
        return np.einsum("...ij,...j->...i", rotation_matrix(eps), omega @ self.inertia.T)


def euler_parameters(axis, angle: float) -> np.ndarray:
    """Euler parameters of a rotation by `angle` (radians) about `axis` (4.11)."""
    axis = np.asarray(axis, float)
    axis = axis / np.linalg.norm(axis)
    return np.concatenate([axis * math.sin(angle / 2), [math.cos(angle / 2)]])
