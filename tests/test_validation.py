"""Bad input fails before any work, in one line that names the key and the bad value (SPEC section 9,
docs/errors.md): the core objects' own checks, and the schema of every key (pathrl.validation)."""

import re
from pathlib import Path

import pytest

from pathrl.config import CONF_DIR, compose, load_group
from pathrl.env import make_env
from pathrl.errors import ConfigError
from pathrl.validation import SCHEMA, TOOL_GROUPS, schema_table, validate_cfg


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
    raises("reward.w9", "w9", lambda: make_env("single", reward(w9=1.0)))


def test_unknown_scenario():
    raises("scenario", "quadruple", lambda: make_env("quadruple", "apf_delta"))


# ----------------------------------------------------------------------------- the schema of the composed config
def _flat(node, prefix=""):
    """Dotted keys of a plain config, down to the schema's granularity (lists and zones are one key)."""
    for k, v in node.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict) and key.count(".") < 1:
            yield from _flat(v, key + ".")
        else:
            yield key


COMPOSITIONS = [
    [],
    ["debug=smoke"],
    ["agent=td3"],
    ["reward=apf_static", "env.smart_heading=false"],
    ["scenario=triple", "reward=apf_multi"],
    ["scenario=random", "scenario.n_zones=5", "scenario.layout_seed=3"],
    *[[f"experiment={p.stem}"] for p in sorted((CONF_DIR / "experiment").glob("*.yaml"))],
]


@pytest.mark.parametrize("overrides", COMPOSITIONS, ids=lambda o: ",".join(o) or "default")
def test_every_shipped_config_passes_validation(overrides):
    validate_cfg(compose(overrides))


def test_the_schema_lists_every_key_of_the_shipped_configs_and_no_other():
    from omegaconf import OmegaConf

    seen = set()
    for overrides in COMPOSITIONS:
        keys = set(_flat(OmegaConf.to_container(compose(overrides), resolve=True)))
        assert keys <= set(SCHEMA), f"keys without a rule in pathrl.validation.SCHEMA: {sorted(keys - set(SCHEMA))}"
        seen |= keys
    assert seen == set(SCHEMA), f"rules for keys no shipped config has: {sorted(set(SCHEMA) - seen)}"


def test_docs_errors_holds_the_schema_table():
    text = (Path(__file__).resolve().parents[1] / "docs" / "errors.md").read_text()
    assert schema_table() in text, "docs/errors.md: paste pathrl.validation.schema_table() into the table section"


@pytest.mark.parametrize(
    "override, words",
    [
        ("env.num_envs=0", "env.num_envs must be a positive int, got 0"),
        ("seed=abc", "seed must be an integer >= 0 (below 2**63), got 'abc'"),
        ("training.max_minutes=-1", "training.max_minutes must be a number > 0 or null, got -1"),
        ("evaluation.grid=1", "evaluation.grid must be an integer >= 2, got 1"),
        ("logging.mcap_train_every=0", "logging.mcap_train_every must be an integer >= 1, got 0"),
        ("training.buffer_size=100", "training.buffer_size (100) must be >= agent.batch_size (128)"),
        ("reward.S1=[[1e-300,0],[0,1e-300]]", "reward.S1 is degenerate"),
        ("reward.w1=inf", "reward.w1 must be finite, got inf"),
        ("env.smart_heading=no_way", "env.smart_heading must be true or false, got 'no_way'"),
        ("+training.foo=1", "training.foo is not a key of the training group"),
        ("agent=ddpg agent.name=td3", "agent.policy_noise_deg is missing (agent.name=td3 needs it"),
        ("evaluation.keep_best=start", "evaluation.keep_best=start needs a fixed start"),
    ],
)
def test_a_bad_value_is_one_line_naming_the_key(override, words):
    with pytest.raises(ConfigError) as info:
        validate_cfg(compose(override.split()))
    assert words in str(info.value) and "\n" not in str(info.value), str(info.value)


def test_a_saved_config_of_an_older_version_may_lack_keys_but_not_hold_bad_ones():
    from omegaconf import OmegaConf, open_dict

    cfg = compose(["debug=smoke"])
    with open_dict(cfg):
        del cfg.logging["onnx"]  # a run of a pathrl before logging.onnx
    with pytest.raises(ConfigError, match=r"^logging\.onnx is missing$"):
        validate_cfg(cfg)
    validate_cfg(cfg, saved=True)
    validate_cfg(OmegaConf.to_container(cfg), groups=TOOL_GROUPS, saved=True)
    cfg.evaluation.grid = 1
    with pytest.raises(ConfigError, match="evaluation.grid must be an integer >= 2, got 1"):
        validate_cfg(cfg, groups=TOOL_GROUPS, saved=True)
