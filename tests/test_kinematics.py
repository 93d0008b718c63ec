"""DH forward kinematics against hand-computed poses; Newton–Raphson IK round trips."""
import math

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from esm.motion.kinematics import (
    Chain,
    Link,
    dh_transform,
    euler_xyz,
    forward,
    joint_positions,
    pose_residual,
    solve_ik,
)

PLANAR = Chain((Link(0.4), Link(0.3)))  # the seed's Fig. 5.3 leg: alpha = d = 0


def test_dh_matrix_is_the_seed_formula():
    theta, a, alpha, d = 0.3, 0.5, 0.7, 0.2
    ct, st_, ca, sa = math.cos(theta), math.sin(theta), math.cos(alpha), math.sin(alpha)
    expected = np.array([[ct, -ca * st_, sa * st_, a * ct],
                         [st_, ca * ct, -sa * ct, a * st_],
                         [0, sa, ca, d],
                         [0, 0, 0, 1]])
    assert np.allclose(dh_transform(theta, a, alpha, d), expected)


def test_planar_leg_straight_and_bent():
    assert np.allclose(forward(PLANAR, [0.0, 0.0])[:3, 3], [0.7, 0.0, 0.0])
    # Hip at 90°, knee at −90°: up 0.4, then along +x 0.3.
    assert np.allclose(forward(PLANAR, [math.pi / 2, -math.pi / 2])[:3, 3], [0.3, 0.4, 0.0])
    # Hip 30°, knee 0: straight along 30°.
    c, s = math.cos(math.pi / 6), math.sin(math.pi / 6)
    assert np.allclose(forward(PLANAR, [math.pi / 6, 0.0])[:3, 3], [0.7 * c, 0.7 * s, 0.0])


def test_joint_positions_include_the_base_and_every_joint():
    pts = joint_positions(PLANAR, [math.pi / 2, -math.pi / 2])
    assert np.allclose(pts, [[0, 0, 0], [0, 0.4, 0], [0.3, 0.4, 0]])


def test_twist_and_offset_of_a_spatial_chain():
    # Joint 1 about z with a = 0.1, alpha = 90°, d = 0.05: joint 2 turns about −y of frame 0.
    chain = Chain((Link(0.1, math.pi / 2, 0.05), Link(0.2)))
    # θ1 = 0, θ2 = 90°: the second segment points along frame 1's y, which is frame 0's z.
    assert np.allclose(forward(chain, [0.0, math.pi / 2])[:3, 3], [0.1, 0.0, 0.05 + 0.2])
    # θ1 = 90° turns the whole leg about z: the coxa now points along y.
    assert np.allclose(forward(chain, [math.pi / 2, 0.0])[:3, 3], [0.0, 0.3, 0.05])


def test_base_transform_and_euler_angles():
    base = euler_xyz(0.0, 0.0, -math.pi / 2)  # hanging down: frame 0's x is world −y
    base[:3, 3] = [1.0, 2.0, 0.0]
    leg = Chain(PLANAR.links, base)
    assert np.allclose(forward(leg, [0.0, 0.0])[:3, 3], [1.0, 2.0 - 0.7, 0.0])
    rot = euler_xyz(0.3, -0.2, 0.9)[:3, :3]
    assert np.allclose(rot @ rot.T, np.eye(3)) and np.isclose(np.linalg.det(rot), 1.0)


def test_forward_is_vectorised_over_batches():
    q = np.random.default_rng(0).uniform(-2, 2, (5, 7, 2))
    batched = forward(PLANAR, q)
    assert batched.shape == (5, 7, 4, 4)
    assert np.allclose(batched[3, 4], forward(PLANAR, q[3, 4]))


def test_pose_residual_is_zero_at_the_target_only():
    pose = forward(PLANAR, [0.4, -0.8])
    assert np.allclose(pose_residual(pose, pose), 0.0)
    other = forward(PLANAR, [0.5, -0.8])
    assert np.linalg.norm(pose_residual(pose, other)) > 1e-3


def test_ik_reaches_a_reachable_position_to_1e_9():
    result = solve_ik(PLANAR, [0.3, 0.2, 0.0], [0.5, -0.5])
    assert result.converged and result.residual <= 1e-9
    assert np.allclose(forward(PLANAR, result.q)[:3, 3], [0.3, 0.2, 0.0], atol=1e-9)


def test_ik_reports_an_unreachable_target_instead_of_raising():
    result = solve_ik(PLANAR, [1.0, 0.0, 0.0], [0.3, -0.3])
    assert not result.converged
    # It stops at the closest pose: the leg stretched towards the target.
    assert result.residual == pytest.approx(1.0 - 0.7, abs=1e-2)


def test_ik_stops_on_an_unreachable_target_once_it_stops_improving():
    # Before, G crept towards its minimum by tiny steps for all 60 iterations (the simulator's
    # figure lagged a second per click); now it stops once no step lowers G by 1e-6 of itself.
    result = solve_ik(PLANAR, [0.0, 1.2, 0.0], [1.0, 0.5])  # 0.5 beyond the stretched leg
    assert result.iterations < 45 and result.residual == pytest.approx(0.5, abs=1e-3)


def test_ik_batch_mixes_reachable_and_unreachable():
    targets = np.array([[0.3, 0.2, 0.0], [2.0, 0.0, 0.0], [0.0, 0.5, 0.0]])
    result = solve_ik(PLANAR, targets, np.tile([0.5, -0.5], (3, 1)))
    assert list(result.converged) == [True, False, True]
    assert result.residual[0] <= 1e-9 and result.residual[2] <= 1e-9


def test_ik_warm_start_follows_the_same_knee():
    # From a knee-bent-backwards start, the solution keeps the knee that way (Fig. 5.4).
    result = solve_ik(PLANAR, [0.3, 0.2, 0.0], [0.9, -1.0])
    assert result.q[1] < 0
    result = solve_ik(PLANAR, [0.3, 0.2, 0.0], [-0.2, 1.0])
    assert result.q[1] > 0


SPATIAL = Chain((Link(0.05, math.pi / 2), Link(0.2), Link(0.25, 0.0, 0.02)))
angles = st.lists(st.floats(-1.4, 1.4), min_size=3, max_size=3)


@settings(max_examples=60, deadline=None)
@given(angles, st.lists(st.floats(-0.15, 0.15), min_size=3, max_size=3))
# The leg stretched straight (a singular pose): the plain Newton step is huge there, the damped
# least-squares fallback converges.
@example([0.0, 0.0, 1e-9], [-0.0625, 0.0, 0.0])
def test_ik_round_trip_position_only(q, nudge):
    q = np.array(q)
    target = forward(SPATIAL, q)[:3, 3]
    result = solve_ik(SPATIAL, target, q + np.array(nudge))
    assert result.converged, result
    assert result.residual <= 1e-9
    assert np.allclose(forward(SPATIAL, result.q)[:3, 3], target, atol=1e-9)


@settings(max_examples=40, deadline=None)
@given(angles, st.lists(st.floats(-0.1, 0.1), min_size=3, max_size=3))
def test_ik_round_trip_full_pose(q, nudge):
    q = np.array(q)
    pose = forward(SPATIAL, q)
    result = solve_ik(SPATIAL, pose, q + np.array(nudge), orientation=True)
    assert result.converged and result.residual <= 1e-9
    assert np.allclose(forward(SPATIAL, result.q), pose, atol=1e-8)


def test_malformed_input_raises_value_error():
    with pytest.raises(ValueError):
        Chain(())
    with pytest.raises(ValueError):
        forward(PLANAR, [0.0, 0.0, 0.0])
