"""Leg kinematics: Denavit–Hartenberg chains (seed 5.1–5.3) and inverse kinematics by
Newton–Raphson with the pseudo-inverse and a line search (5.4–5.15).

Everything here is a pure function of plain data (a `Chain` and numpy arrays of joint values),
vectorised over leading batch dimensions, so a gait can solve every leg of one shape at once.
Angles are radians, lengths metres. Nothing here knows about specs, gaits or drawing.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["Link", "Chain", "IKResult", "dh_transform", "euler_xyz", "joint_frames",
           "forward", "joint_positions", "pose_residual", "solve_ik"]


@dataclass(frozen=True)
class Link:
    """One DH segment: length `a`, twist `alpha`, offset `d` (the joint variable is θ)."""

    a: float
    alpha: float = 0.0
    d: float = 0.0


@dataclass(frozen=True)
class Chain:
    """A serial chain of revolute joints; `base` is the 4×4 pose of frame 0 in the world."""

    links: tuple[Link, ...]
    base: np.ndarray = field(default_factory=lambda: np.eye(4), compare=False)

    def __post_init__(self) -> None:
        if not self.links:
            raise ValueError("a chain needs at least one link")
        base = np.asarray(self.base, dtype=float)
        if base.shape != (4, 4):
            raise ValueError(f"base must be a 4x4 transform, not shape {base.shape}")
        object.__setattr__(self, "base", base)

    @property
    def dof(self) -> int:
        return len(self.links)

    @property
    def reach(self) -> float:
        """An upper bound of the distance from frame 0's origin to the end effector."""
        return float(sum(np.hypot(link.a, link.d) for link in self.links))


def dh_transform(theta: np.ndarray | float, a: float, alpha: float, d: float) -> np.ndarray:
    """The DH matrix of seed 5.1 for each joint value in `theta`: shape theta.shape + (4, 4)."""
    theta = np.asarray(theta, dtype=float)
    ct, st = np.cos(theta), np.sin(theta)
    ca, sa = np.cos(alpha), np.sin(alpha)
    out = np.zeros(theta.shape + (4, 4))
    out[..., 0, 0] = ct
    out[..., 0, 1] = -ca * st
    out[..., 0, 2] = sa * st
    out[..., 0, 3] = a * ct
    out[..., 1, 0] = st
    out[..., 1, 1] = ca * ct
    out[..., 1, 2] = -sa * ct
    out[..., 1, 3] = a * st
    out[..., 2, 1] = sa
    out[..., 2, 2] = ca
    out[..., 2, 3] = d
    out[..., 3, 3] = 1.0
    return out


def euler_xyz(rx: float, ry: float, rz: float) -> np.ndarray:
    """The rotation Rx(rx)·Ry(ry)·Rz(rz) about the moving axes (seed 4.9–4.10), as a 4×4 transform."""
    cx, sx, cy, sy, cz, sz = np.cos(rx), np.sin(rx), np.cos(ry), np.sin(ry), np.cos(rz), np.sin(rz)
    rot_x = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
    rot_y = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    rot_z = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
    out = np.eye(4)
    out[:3, :3] = rot_x @ rot_y @ rot_z
    return out


def joint_frames(chain: Chain, q: np.ndarray) -> np.ndarray:
    """The world pose of frames 0..n for joint values `q` (shape (..., n)): shape (..., n+1, 4, 4)."""
    q = np.asarray(q, dtype=float)
    if q.shape[-1] != chain.dof:
        raise ValueError(f"expected {chain.dof} joint values, got {q.shape[-1]}")
    batch = q.shape[:-1]
    frames = np.empty(batch + (chain.dof + 1, 4, 4))
    current = np.broadcast_to(chain.base, batch + (4, 4))
    frames[..., 0, :, :] = current
    for i, link in enumerate(chain.links):
        current = current @ dh_transform(q[..., i], link.a, link.alpha, link.d)
        frames[..., i + 1, :, :] = current
    return frames


def forward(chain: Chain, q: np.ndarray) -> np.ndarray:
    """The end effector's world pose (seed 5.3) for joint values `q`: shape (..., 4, 4)."""
    return joint_frames(chain, q)[..., -1, :, :]


def joint_positions(chain: Chain, q: np.ndarray) -> np.ndarray:
    """The world position of each joint origin and of the end effector: shape (..., n+1, 3)."""
    return joint_frames(chain, q)[..., :3, 3]


def pose_residual(target: np.ndarray, current: np.ndarray) -> np.ndarray:
    """The residual r(q) of seed 5.7 between pose `target` T_f and pose `current` T_k: shape (..., 6).

    r1..r3 are the position error in the current end-effector frame, r4..r6 the orientation error;
    r = 0 exactly when the poses coincide."""
    n_k, o_k, a_k, p_k = (current[..., :3, j] for j in range(4))
    n_f, o_f, a_f, p_f = (target[..., :3, j] for j in range(4))
    dp = p_f - p_k

    def dot(u: np.ndarray, v: np.ndarray) -> np.ndarray:
        return np.einsum("...i,...i->...", u, v)

    return np.stack([
        dot(n_k, dp), dot(o_k, dp), dot(a_k, dp),
        (dot(a_k, o_f) - dot(a_f, o_k)) / 2,
        (dot(n_k, a_f) - dot(n_f, a_k)) / 2,
        (dot(o_k, n_f) - dot(o_f, n_k)) / 2,
    ], axis=-1)


@dataclass
class IKResult:
    """The outcome of `solve_ik` for a batch of targets (scalars when one target was given).

    `converged` is False for a target that cannot be reached (the solver then stops at the
    closest pose it found); `residual` is ‖r‖ at the returned `q`."""

    q: np.ndarray
    converged: np.ndarray
    iterations: int
    residual: np.ndarray

    @property
    def max_residual(self) -> float:
        return float(np.max(self.residual))


def _position_residual_and_jacobian(chain: Chain, q: np.ndarray, target: np.ndarray):
    frames = joint_frames(chain, q)
    origins = frames[..., :3, 3]
    end = origins[..., -1, :]
    axes = frames[..., :-1, :3, 2]
    # ∂p/∂θ_i = z_{i-1} × (p_end − o_{i-1}) for a revolute joint; r = p_f − p, so J = −that.
    jac = -np.cross(axes, end[..., None, :] - origins[..., :-1, :])  # (..., n, 3)
    return target - end, np.swapaxes(jac, -1, -2)


def _pose_residual_fn(chain: Chain, target: np.ndarray):
    def residual(q: np.ndarray) -> np.ndarray:
        return pose_residual(target, forward(chain, q))
    return residual


def _pose_residual_and_jacobian(chain: Chain, q: np.ndarray, target: np.ndarray, h: float = 1e-6):
    residual = _pose_residual_fn(chain, target)
    n = chain.dof
    # Central differences of the seed's residual; every perturbed pose in one batched FK call.
    eye = np.eye(n) * h
    shifted = np.concatenate([q[..., None, :] + eye, q[..., None, :] - eye], axis=-2)
    r_shift = pose_residual(target[..., None, :, :], forward(chain, shifted))
    jac = (r_shift[..., :n, :] - r_shift[..., n:, :]) / (2 * h)  # (..., n, 6)
    return residual(q), np.swapaxes(jac, -1, -2)


_DAMPING = (0.0, 1e-6, 1e-4, 1e-2)  # relative to the largest singular value of J
STALL = 1e-6  # the least relative decrease of G that a line-search step must make


def _step_direction(jac: np.ndarray, r: np.ndarray, damping: float) -> np.ndarray:
    """−J⁺ r (damping 0), or the damped least-squares step −Jᵀ(JJᵀ + μ²I)⁻¹ r, μ = damping·σ_max."""
    if damping == 0.0:
        return -np.einsum("bij,bj->bi", np.linalg.pinv(jac, rcond=1e-10), r)
    sigma = np.linalg.norm(jac, ord=2, axis=(1, 2))
    mu2 = (damping * sigma) ** 2
    jjt = np.einsum("bij,bkj->bik", jac, jac) + mu2[:, None, None] * np.eye(jac.shape[1])
    return -np.einsum("bji,bj->bi", jac, np.linalg.solve(jjt, r[..., None])[..., 0])


def _line_search(q: np.ndarray, idx: np.ndarray, delta: np.ndarray, g: np.ndarray, target: np.ndarray,
                 residual_of, max_halvings: int) -> np.ndarray:
    """Move each q[idx] by the largest λ·delta (λ = 1, ½, ¼, …) that lowers G; which moved."""
    lam = np.ones(len(idx))
    improved = np.zeros(len(idx), dtype=bool)
    for _ in range(max_halvings):
        todo = ~improved
        trial = q[idx[todo]] + lam[todo, None] * delta[todo]
        r_trial = residual_of(trial, target[idx[todo]])
        g_trial = np.einsum("...i,...i->...", r_trial, r_trial)
        # A step must lower G by a part in a million to count: on a target out of reach, G creeps
        # towards its minimum by ever smaller steps that would otherwise run every iteration.
        better = g_trial < g[idx[todo]] * (1.0 - STALL)
        q[idx[todo][better]] = trial[better]
        improved[np.flatnonzero(todo)[better]] = True
        if improved.all():
            break
        lam[~improved] *= 0.5
    return improved


def solve_ik(chain: Chain, target: np.ndarray, q0: np.ndarray, *, orientation: bool = False,
             tol: float = 1e-11, max_iter: int = 60, max_halvings: int = 30) -> IKResult:
    """Joint values that put the end effector at `target`, by modified Newton–Raphson (5.13–5.15).

    `target` is a world position (..., 3) when `orientation` is False (the foot's orientation is
    free), else a world pose (..., 4, 4). `q0` (..., n) is the starting guess — pass the previous
    frame's solution to follow a trajectory (Fig. 5.4). Each step is δ = −J⁺ r with an SVD
    pseudo-inverse, scaled by the largest λ in 1, ½, ¼, … that lowers G = Σ r²; where it lowers
    nothing (a near-singular pose, such as a leg stretched straight), damped least-squares steps
    are tried; a target whose G cannot be lowered any further is reported as not converged."""
    target = np.asarray(target, dtype=float)
    q = np.array(q0, dtype=float, copy=True)
    single = q.ndim == 1
    if single:
        q, target = q[None], target[None]
    batch = q.shape[:-1]
    q = q.reshape(-1, chain.dof)
    target = target.reshape((q.shape[0],) + target.shape[len(batch):])
    step = _pose_residual_and_jacobian if orientation else _position_residual_and_jacobian

    def residual_of(qs: np.ndarray, tgt: np.ndarray) -> np.ndarray:
        if orientation:
            return pose_residual(tgt, forward(chain, qs))
        return tgt - forward(chain, qs)[..., :3, 3]

    r, jac = step(chain, q, target)
    g = np.einsum("...i,...i->...", r, r)
    active = np.sqrt(g) > tol
    iterations = 0
    while active.any() and iterations < max_iter:
        iterations += 1
        idx = np.flatnonzero(active)
        improved = np.zeros(len(idx), dtype=bool)
        # The Newton step first; where it lowers nothing (near a singular pose, where J⁺ blows up
        # a tiny singular value into a huge step), damped least-squares steps, ever more damped.
        for damping in _DAMPING:
            todo = np.flatnonzero(~improved)
            if not len(todo):
                break
            delta = _step_direction(jac[idx[todo]], r[idx[todo]], damping)
            improved[todo] = _line_search(q, idx[todo], delta, g, target, residual_of, max_halvings)
        # A target whose G no line-search step lowers is as close as this start point gets.
        active[idx[~improved]] = False
        moved = idx[improved]
        if len(moved):
            r_new, jac_new = step(chain, q[moved], target[moved])
            r[moved], jac[moved] = r_new, jac_new
            g[moved] = np.einsum("...i,...i->...", r_new, r_new)
            active[moved] = np.sqrt(g[moved]) > tol
    residual = np.sqrt(g)
    converged = residual <= max(tol * 100, 1e-9)
    q = q.reshape(batch + (chain.dof,))
    residual = residual.reshape(batch)
    converged = converged.reshape(batch)
    if single:
        return IKResult(q[0], converged[0], iterations, residual[0])
    return IKResult(q, converged, iterations, residual)
