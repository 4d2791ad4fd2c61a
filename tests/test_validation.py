"""Bad input fails before any work, in one line that names the key and the bad value (SPEC section 9)."""

import re

import pytest

from pathrl.config import load_group
from pathrl.env import make_env
from pathrl.errors import ConfigError


def scenario(**changes):
    return dict(load_group("scenario", "single"), **changes)


def reward(**changes):
    return dict(load_group("reward", "apf_delta"), **changes)


def raises(key, value, build):
    """``build()`` raises a one-line ConfigError naming ``key`` and ``value``."""
    with pytest.raises(ConfigError, match=re.escape(key)) as info:
        build()
    message = str(info.value)
    assert "\n" not in message
    assert str(value) in message, message


@pytest.mark.parametrize("matrix", [[[57600, 100], [-100, 57600]], [[1, 2], [3, 4]]], ids=["skew", "asymmetric"])
def test_covariance_not_symmetric(matrix):
    raises("reward.S1", matrix[1][0], lambda: make_env("single", reward(S1=matrix)))


@pytest.mark.parametrize(
    "matrix", [[[1, 0], [0, -1]], [[1, 2], [2, 1]], [[0, 0], [0, 0]]], ids=["negative", "indefinite", "singular"]
)
def test_covariance_not_positive_definite(matrix):
    raises("reward.S2", "positive definite", lambda: make_env("single", reward(S2=matrix)))


def test_covariance_not_2x2():
    raises("reward.S1", "[1, 2]", lambda: make_env("single", reward(S1=[1, 2])))


@pytest.mark.parametrize("radius", [0, -5])
def test_radius_not_positive(radius):
    zones = [{"center": [0, 0], "radius": 240}, {"center": [300, 300], "radius": radius}]
    raises("scenario.zones[1].radius", float(radius), lambda: make_env(scenario(zones=zones), "apf_delta"))


def test_goal_inside_a_zone():
    raises("scenario.goal", [0.0, 100.0], lambda: make_env(scenario(goal=[0, 100]), "apf_delta"))


@pytest.mark.parametrize("start", [[0, 100], [760, 0]], ids=["inside_zone", "outside_world"])
def test_fixed_start_inside_a_zone_or_outside_the_world(start):
    raises("scenario.start", [float(v) for v in start], lambda: make_env(scenario(start=start), "apf_delta"))


def test_unknown_reward_name():
    raises("reward.name", "apf_magic", lambda: make_env("single", reward(name="apf_magic")))
    raises("reward", "apf_magic", lambda: make_env("single", "apf_magic"))


@pytest.mark.parametrize("key", ["w1", "w2", "w3", "step_penalty", "goal_bonus", "scale"])
@pytest.mark.parametrize("value", [float("nan"), float("inf"), "-inf"])
def test_non_finite_weight(key, value):
    raises(f"reward.{key}", str(float(value)), lambda: make_env("single", reward(**{key: value})))


@pytest.mark.parametrize("value", [0, -15, float("nan")])
def test_max_turn_not_positive(value):
    raises("env.max_turn_deg", value, lambda: make_env("single", "apf_delta", max_turn_deg=value))


@pytest.mark.parametrize("key,value", [("num_envs", 0), ("num_envs", 2.5), ("speed", -1), ("dt", 0), ("max_steps", 0)])
def test_other_env_keys(key, value):
    raises(f"env.{key}", value, lambda: make_env("single", "apf_delta", **{key: value}))


def test_unknown_reward_key():
    raises("reward.w4", "w4", lambda: make_env("single", reward(w4=1.0)))


def test_unknown_scenario():
    raises("scenario", "quadruple", lambda: make_env("quadruple", "apf_delta"))
