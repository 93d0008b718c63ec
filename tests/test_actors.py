"""The actors' local controls against their oracles: the pendulum's closed form (2.2) and the
seed's sample frame, the damper's recurrence 3.6 against the closed-form step response, and the
rotating body against conserved energy and angular momentum (kinematics-notes lists the numbers)."""
import math

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from esm.actors.damper import MAX_NUMERICAL_DECAY, Damper
from esm.actors.integration import StepTooLarge
from esm.actors.pendulum import Pendulum
from esm.actors.rotation import RigidBody, box_inertia, euler_parameters, rotation_matrix

SEED = Pendulum(length=3.0, radius=1.0, gravity=9.81, amplitude=math.radians(20), phase=0.0,
                pivot=(0.0, 5.0, 0.0))


def test_pendulum_matches_pendulos_sample_frame():
    # FRAME.H of the seed: l = 3, fi = (0, 5, 0), e = (1.368, 1.241, 0), ff = (1.026, 2.181, 0).
    top, end, centre = SEED.points(0.0)
    assert np.allclose(top[0], (0, 5, 0))
    assert np.allclose(end[0], (1.026, 2.181, 0), atol=5e-4)
    assert np.allclose(centre[0], (1.368, 1.241, 0), atol=5e-4)
    assert SEED.omega == pytest.approx(math.sqrt(9.81 / 4.0))  # L = l + R (the notes' choice)


def test_pendulum_lengths_and_energy_hold_in_every_frame():
    t = np.linspace(0, 20, 2001)
    top, end, centre = SEED.points(t)
    assert np.allclose(np.linalg.norm(end - top, axis=1), 3.0)
    assert np.allclose(np.linalg.norm(centre - top, axis=1), 4.0)
    energy = SEED.energy(t)
    assert np.ptp(energy) < 1e-12 and energy[0] == pytest.approx(0.5 * math.radians(20) ** 2)
    # θ'' = −ω²·θ, the linearised 2.1, by central differences.
    h = 1e-4
    second = (SEED.angle(t + h) - 2 * SEED.angle(t) + SEED.angle(t - h)) / h ** 2
    assert np.allclose(second, -SEED.omega ** 2 * SEED.angle(t), atol=1e-5)


@settings(max_examples=60, deadline=None)
@given(amplitude=st.floats(0.01, 1.5), phase=st.floats(-7, 7), after=st.floats(0, 50),
       where=st.sampled_from(["right", "left", "amplitude", "bottom"]))
# An extreme inside the grid's first step (found from a fresh clone): the grid starts at `after`.
@example(amplitude=1.0, phase=-1e-5, after=0.0, where="right")
def test_next_time_is_the_first_later_instant_at_the_place(amplitude, phase, after, where):
    p = Pendulum(1.0, 0.1, 9.81, amplitude, phase)
    t = p.next_time(after, where)
    assert after < t <= after + p.period + 1e-9
    theta = float(p.angle(t))
    expected = {"right": [amplitude], "left": [-amplitude], "amplitude": [amplitude, -amplitude],
                "bottom": [0.0]}[where]
    assert min(abs(theta - e) for e in expected) < 1e-7
    # Nothing earlier: on a fine grid, the first sign change of θ' (an extreme) or θ (the bottom)
    # after `after` at the right place is within a grid step of t.
    grid = after + np.linspace(0, p.period * 1.01, 40001)
    signal = p.angle(grid) if where == "bottom" else p.angular_velocity(grid)
    changes = np.flatnonzero(np.sign(signal[1:]) != np.sign(signal[:-1]))
    if signal[0] == 0:  # at the place at `after` itself: t is strictly later, so not that instant
        changes = changes[changes > 0]
    wanted = [i for i in changes if where in ("bottom", "amplitude")
              or (where == "right") == (p.angle(grid[i]) > 0)]
    assert abs(grid[wanted[0]] - t) <= 2 * (grid[1] - grid[0])
    assert Pendulum(1.0, 0.1, 9.81, 0.0, phase).next_time(after, where) is None


DAMPER = Damper(mass=1.0, stiffness=10.0, damping=0.5)


def test_damper_recurrence_matches_the_notes_numbers():
    # x(5) from rest under F = 1: closed form 0.12873; 3.6 gives 0.12243 (Δt = 0.01), 0.12803 (0.001).
    assert DAMPER.step_response(1.0, 5.0) == pytest.approx(0.12873, abs=5e-6)
    assert DAMPER.integrate(0.0, 0.0, 1.0, 0.01, 500)[-1] == pytest.approx(0.12243, abs=5e-6)
    assert DAMPER.integrate(0.0, 0.0, 1.0, 0.001, 5000)[-1] == pytest.approx(0.12803, abs=5e-6)


def test_damper_is_first_order_and_settles_exactly_at_f_over_k():
    t = np.arange(5001) * 0.001
    exact = DAMPER.step_response(1.0, t)
    coarse = np.abs(DAMPER.integrate(0, 0, 1.0, 0.001, 5000) - exact).max()
    fine = np.abs(DAMPER.integrate(0, 0, 1.0, 0.0001, 50000)[::10] - exact).max()
    assert 8 < coarse / fine < 12  # error ∝ Δt
    long = DAMPER.integrate(0.0, 0.0, 1.0, 0.05, 20000)
    assert long[-1] == pytest.approx(0.1, abs=1e-12)  # 3.6's fixed point is F/k for any Δt


def test_damper_amplitude_decay_matches_the_closed_form_envelope():
    # Peaks of the free motion decay as e^(−ζ·ω_n·t), one damped period apart.
    t = np.arange(20001) * 0.0005
    x = DAMPER.integrate(0.2, 0.0, 0.0, 0.0005, 20000)
    peaks = [i for i in range(1, len(x) - 1) if x[i - 1] < x[i] >= x[i + 1]]
    ratio = x[peaks[1]] / x[peaks[0]]
    wn, z = DAMPER.natural_frequency, DAMPER.damping_ratio
    period = 2 * math.pi / (wn * math.sqrt(1 - z * z))
    assert t[peaks[1]] - t[peaks[0]] == pytest.approx(period, rel=2e-3)
    assert ratio == pytest.approx(math.exp(-z * wn * period), rel=1e-2)


@pytest.mark.parametrize("b", [2 * math.sqrt(10.0), 12.0])  # critically damped, overdamped
def test_damper_closed_forms_without_oscillation(b):
    d = Damper(1.0, 10.0, b)
    t = np.arange(40001) * 0.0001
    assert np.abs(d.integrate(0, 0, 2.0, 0.0001, 40000) - d.step_response(2.0, t)).max() < 1e-4


def test_damper_without_damping_loses_the_predicted_share_per_period():
    d = Damper(1.0, 10.0, 0.0)
    step = 0.004
    periods = 2 * math.pi / d.natural_frequency
    count = int(round(periods / step))
    x = d.integrate(1.0, 0.0, 0.0, step, 40 * count)
    energy = 0.5 * d.stiffness * x[:-1] ** 2 + 0.5 * d.mass * (np.diff(x) / step) ** 2
    measured = 1 - math.sqrt(energy[-count:].max() / energy[:count].max()) ** (1 / 39)
    assert measured == pytest.approx(d.numerical_decay(step), rel=0.05)


def test_damper_too_coarse_a_step_is_refused_with_a_step_that_works():
    with pytest.raises(StepTooLarge) as info:
        DAMPER.check_step(0.01)
    assert "smaller" not in str(info.value) and "9.5%" in str(info.value)
    suggested = info.value.suggested
    assert suggested < 0.01
    DAMPER.check_step(suggested)
    assert DAMPER.numerical_decay(suggested) <= MAX_NUMERICAL_DECAY


BODY = RigidBody(np.diag([2.0, 2.0, 5.0]))


def test_symmetric_body_precesses_at_the_notes_rate():
    omega, eps = BODY.integrate([0.3, 0.0, 1.0], [0, 0, 0, 1], [0, 0, 0], 0.01, 1000)
    assert np.allclose(omega[-1], (-0.2279, 0.1951, 1.0), atol=1e-4)
    rate = (5.0 - 2.0) * 1.0 / 2.0
    t = np.arange(1001) * 0.01
    assert np.allclose(omega[:, 0], 0.3 * np.cos(rate * t), atol=1e-9)


def test_free_rotation_conserves_energy_and_world_angular_momentum():
    body = RigidBody(box_inertia(3.0, (1.0, 0.6, 0.3)))
    eps0 = euler_parameters([1, 2, 3], 0.7)
    omega, eps = body.integrate([0.2, 3.0, 0.1], eps0, [0, 0, 0], 0.002, 5000)  # near the unstable axis
    energy = body.energy(omega)
    momentum = body.world_momentum(omega, eps)
    assert np.ptp(energy) / energy[0] < 1e-9
    assert np.abs(momentum - momentum[0]).max() / np.linalg.norm(momentum[0]) < 1e-8
    rotations = rotation_matrix(eps)
    assert np.allclose(rotations @ np.transpose(rotations, (0, 2, 1)), np.eye(3), atol=1e-12)


def test_constant_torque_about_a_principal_axis_spins_up_linearly():
    omega, _ = BODY.integrate([0, 0, 0], [0, 0, 0, 1], [0, 0, 2.5], 0.01, 100)
    assert omega[-1] == pytest.approx([0, 0, 0.5])


def test_rotation_too_coarse_a_step_is_refused_with_one_that_works():
    body = RigidBody(box_inertia(1.0, (1.0, 0.6, 0.3)))
    with pytest.raises(StepTooLarge) as info:
        body.integrate([0.5, 8.0, 0.2], [0, 0, 0, 1], [0, 0, 0], 0.2, 20)
    assert "too coarse" in str(info.value) or "blew up" in str(info.value)
    step = info.value.suggested
    assert step < 0.2
    body.integrate([0.5, 8.0, 0.2], [0, 0, 0, 1], [0, 0, 0], step, int(4.0 / step))


def test_box_inertia_and_euler_parameters():
    assert np.allclose(box_inertia(12.0, (1, 2, 3)), np.diag([13, 10, 5]))
    assert np.allclose(rotation_matrix(euler_parameters([0, 0, 1], math.pi / 2)), [[0, -1, 0], [1, 0, 0], [0, 0, 1]])
