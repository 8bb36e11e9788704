"""The standing robot's weighing: the static inverse, the window, and what empties it.

The weighing of the simulated robot (Case I 0 kg, Case III 2 kg, from MuJoCo's motor torques) is
asserted by the harness's outcome tests (``a1_jump_bringup/test/test_robust_loop.py``).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from a1_robot.joint_order import LEG_PAIR, NUM_MOTORS
from a1_robot.planar_model import PlanarModel
from a1_robot.static_stance import static_stance
from joint_pd_bridge.payload_estimate import (
    PayloadWeigher,
    PayloadWeighingSettings,
    pair_torques_nm,
    standing_mass_kg,
)

SETTINGS = PayloadWeighingSettings(window_s=0.3, max_rate=0.05, publish_period_s=0.1,
                                   bare_offset_kg=0.0)
TICK_S = 0.001


@pytest.fixture(scope="module")
def model() -> PlanarModel:
    return PlanarModel()


@pytest.fixture(scope="module")
def stance(robot, model):
    """The planar stance q (7,) and the SDK motor torques (12,) that hold the nominal robot."""
    joints = robot.stance_joint_angles_sdk()
    torques = static_stance(joints, robot.variant).joint_torques_nm_sdk
    q = np.zeros(PlanarModel.NQ)
    q[3:] = [joints[1], joints[2], joints[7], joints[8]]  # FR's and RR's thigh and calf
    q[1] = -model.foot_positions(q)[:, 1].mean()  # the feet on z = 0
    return q, torques


def torques_carrying(model: PlanarModel, q: np.ndarray, mass_kg: float) -> np.ndarray:
    """Pair torques (4,) of a stance at ``q`` whose feet carry ``mass_kg``, split 45 / 55."""
    gravity = model.gravity(q)
    jacobians = model.foot_jacobians(q)
    weight = mass_kg * model.params.gravity_m_s2
    pairs = np.zeros(4)
    for pair, share in enumerate((0.45, 0.55)):
        joints = slice(3 + 2 * pair, 5 + 2 * pair)
        force = np.array([0.02 * weight * (1 - 2 * pair), share * weight])
        pairs[2 * pair:2 * pair + 2] = gravity[joints] - jacobians[pair][:, joints].T @ force
    return pairs


def test_pair_torques_sum_each_pairs_two_motors(stance):
    tau = np.arange(NUM_MOTORS, dtype=float)
    front = [leg for leg, pair in enumerate(LEG_PAIR) if pair == 0]
    rear = [leg for leg, pair in enumerate(LEG_PAIR) if pair == 1]
    expected = [sum(tau[3 * leg + joint] for leg in legs)
                for legs in (front, rear) for joint in (1, 2)]
    assert pair_torques_nm(np.concatenate((tau, np.full(8, 99.0)))).tolist() == expected


def test_the_nominal_stances_own_torques_weigh_the_nominal_robot(model, stance):
    q, torques = stance
    assert standing_mass_kg(model, q, pair_torques_nm(torques)) == pytest.approx(
        model.total_mass_kg, abs=0.02)


@pytest.mark.parametrize("mass_kg", [10.0, 12.0, 14.5])
def test_the_mass_the_feet_carry_is_read_back_from_the_joint_torques(model, stance, mass_kg):
    q, _ = stance
    assert standing_mass_kg(model, q, torques_carrying(model, q, mass_kg)) == pytest.approx(
        mass_kg, rel=1e-9)


def sdk_torques(pairs: np.ndarray) -> np.ndarray:
    """Motor torques (12,) whose pair sums are ``pairs``: each pair's motors share equally."""
    tau = np.zeros(NUM_MOTORS)
    for leg, pair in enumerate(LEG_PAIR):
        tau[3 * leg + 1], tau[3 * leg + 2] = pairs[2 * pair] / 2, pairs[2 * pair + 1] / 2
    return tau


def feed(weigher: PayloadWeigher, q, tau, start_s: float, seconds: float, **changes):
    """Feed a still stance for ``seconds``; returns the (time, estimate) of each one given."""
    given = []
    v = changes.get("v", np.zeros(PlanarModel.NQ))
    for k in range(round(seconds / TICK_S)):
        now = start_s + k * TICK_S
        estimate = weigher.add(now, q, v, tau, changes.get("feet_down", True))
        if estimate is not None:
            given.append((now, estimate))
    return given


def test_the_first_estimate_comes_once_the_window_is_full_then_every_period(model, stance):
    q, _ = stance
    weigher = PayloadWeigher(model, SETTINGS)
    tau = sdk_torques(torques_carrying(model, q, model.total_mass_kg + 1.7))
    given = feed(weigher, q, tau, 2.0, 0.6)
    times = [now for now, _ in given]
    assert times == pytest.approx([2.3, 2.4, 2.5])
    for now, estimate in given:
        assert estimate.stamp_s == now
        assert estimate.payload_kg == pytest.approx(1.7, abs=1e-9)
        assert estimate.window_s == pytest.approx(SETTINGS.window_s)


@pytest.mark.parametrize("change", [
    {"v": np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.06, 0.0])},
    {"v": np.full(PlanarModel.NQ, np.nan)},
    {"v": np.array([0.0, 0.0, 0.0, np.nan, 0.0, 0.0, 0.0])},
    {"feet_down": False},
])
def test_a_sample_that_moves_or_is_not_on_its_feet_empties_the_window(model, stance, change):
    q, _ = stance
    weigher = PayloadWeigher(model, SETTINGS)
    tau = sdk_torques(torques_carrying(model, q, model.total_mass_kg))
    assert not feed(weigher, q, tau, 0.0, 0.25)
    assert not feed(weigher, q, tau, 0.25, 0.001, **change)
    # a full window again from the next still sample: 0.3 s later, not 0.05
    given = feed(weigher, q, tau, 0.251, 0.35)
    assert given[0][0] == pytest.approx(0.551)


def test_a_non_finite_torque_empties_the_window_and_is_never_weighed(model, stance):
    q, _ = stance
    weigher = PayloadWeigher(model, SETTINGS)
    tau = sdk_torques(torques_carrying(model, q, model.total_mass_kg))
    feed(weigher, q, tau, 0.0, 0.25)
    bad = tau.copy()
    bad[4] = np.nan
    assert weigher.add(0.25, q, np.zeros(7), bad, True) is None
    given = feed(weigher, q, tau, 0.251, 0.35)
    assert all(np.isfinite(estimate.payload_kg) for _, estimate in given)
    assert given[0][0] == pytest.approx(0.551)


def test_the_bare_robots_offset_is_subtracted_from_every_weighing(model, stance):
    q, _ = stance
    offset = dataclasses.replace(SETTINGS, bare_offset_kg=0.4)
    tau = sdk_torques(torques_carrying(model, q, model.total_mass_kg + 1.7))
    given = feed(PayloadWeigher(model, offset), q, tau, 0.0, 0.35)
    assert [estimate.payload_kg for _, estimate in given] == pytest.approx([1.3])


def test_each_weighing_is_that_of_its_windows_mean_also_after_the_window_emptied(
        model, stance):
    """Samples that differ at every tick: the running sums must hold exactly the window's."""
    q_stance, _ = stance
    rng = np.random.default_rng(3)
    weigher = PayloadWeigher(model, SETTINGS)
    fed, given = [], []
    for k in range(1000):
        now = k * TICK_S
        q = q_stance + np.concatenate((np.zeros(3), rng.uniform(-1e-3, 1e-3, 4)))
        pairs = torques_carrying(model, q, model.total_mass_kg + rng.uniform(0.0, 3.0))
        feet_down = k != 450  # a foot up at 0.45 s empties the window
        estimate = weigher.add(now, q, np.zeros(PlanarModel.NQ), sdk_torques(pairs), feet_down)
        if feet_down:
            fed.append((now, q, pairs))
        if estimate is not None:
            given.append(estimate)
    assert [e.stamp_s for e in given] == pytest.approx([0.3, 0.4, 0.751, 0.851, 0.951])
    for estimate in given:
        window = [(q, pairs) for now, q, pairs in fed
                  if estimate.stamp_s - estimate.window_s - 1e-9 <= now <= estimate.stamp_s
                  and not (now < 0.45 < estimate.stamp_s)]
        expected = standing_mass_kg(model, np.mean([q for q, _ in window], axis=0),
                                    np.mean([pairs for _, pairs in window], axis=0))
        assert estimate.payload_kg == pytest.approx(expected - model.total_mass_kg, abs=1e-9)


def test_a_sample_stamped_before_the_last_one_empties_the_window(model, stance):
    q, _ = stance
    weigher = PayloadWeigher(model, SETTINGS)
    tau = sdk_torques(torques_carrying(model, q, model.total_mass_kg))
    assert not feed(weigher, q, tau, 0.0, 0.25)
    assert weigher.add(0.2, q, np.zeros(PlanarModel.NQ), tau, True) is None
    given = feed(weigher, q, tau, 0.201, 0.35)  # full again 0.3 s after the refused sample
    assert given[0][0] == pytest.approx(0.501)


def singular(*args):
    raise np.linalg.LinAlgError("Singular matrix")


@pytest.mark.parametrize("weighing", [singular, lambda *args: float("nan")])
def test_a_weighing_that_cannot_be_solved_empties_the_window_and_does_not_raise(
        model, stance, monkeypatch, weighing):
    import joint_pd_bridge.payload_estimate as payload_estimate

    q, _ = stance
    weigher = PayloadWeigher(model, SETTINGS)
    tau = sdk_torques(torques_carrying(model, q, model.total_mass_kg))
    monkeypatch.setattr(payload_estimate, "standing_mass_kg", weighing)
    assert not feed(weigher, q, tau, 0.0, 0.301)  # the weighing due at 0.3 fails
    monkeypatch.undo()
    assert not feed(weigher, q, tau, 0.301, 0.299)  # emptied at 0.3: full again 0.3 s later
    assert feed(weigher, q, tau, 0.6, 0.01)[0][0] == pytest.approx(0.601)
