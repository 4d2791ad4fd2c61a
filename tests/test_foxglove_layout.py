"""The Foxglove layout docs/foxglove/pathrl.json (docs/mcap.md, "Open a run's log in Foxglove"): every topic and
message path it names exists in what pathrl.mcap.EpisodeLogger writes, with the field types its panels need."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest
import torch
from mcap.reader import make_reader

from pathrl.env import make_env
from pathrl.mcap import TERM_NAMES, EpisodeLogger
from pathrl.mcap.schema import EPISODE_SCHEMA, STAGES, STEP_SCHEMA, TOPICS

torch.set_num_threads(1)

LAYOUT = Path(__file__).resolve().parents[1] / "docs" / "foxglove" / "pathrl.json"
SCHEMAS = {TOPICS["step"]: STEP_SCHEMA, TOPICS["episode"]: EPISODE_SCHEMA}
# a message path as the layout writes them: /topic, optional {field==literal} filters, then .field.subfield
PATH_RE = re.compile(r"^(/[A-Za-z0-9_/]+)((?:\{[A-Za-z_][A-Za-z0-9_]*==[^{}]+\})*)\.([A-Za-z_][A-Za-z0-9_.]*)$")
FILTER_RE = re.compile(r"\{([A-Za-z_][A-Za-z0-9_]*)==([^{}]+)\}")


def layout() -> dict:
    return json.loads(LAYOUT.read_text())


def leaves(node) -> list[str]:
    """The panel ids of a Foxglove layout tree (a panel id, or {first, second, direction, splitPercentage})."""
    if isinstance(node, str):
        return [node]
    assert set(node) <= {"first", "second", "direction", "splitPercentage"}, node
    assert node["direction"] in ("row", "column")
    return leaves(node["first"]) + leaves(node["second"])


def parse(path: str) -> tuple[str, list[tuple[str, object]], list[str]]:
    """``/episode{stage=="eval"}.return`` -> ("/episode", [("stage", "eval")], ["return"])."""
    m = PATH_RE.match(path)
    assert m, f"not a message path of the form /topic{{field==value}}.field: {path!r}"
    filters = [(k, json.loads(v)) for k, v in FILTER_RE.findall(m.group(2))]  # "eval" -> str, true -> bool
    return m.group(1), filters, m.group(3).split(".")


def schema_type(schema: dict, fields: list[str]) -> str:
    node = schema
    for f in fields:
        assert f in node.get("properties", {}), f"{schema['title']} has no field {'.'.join(fields)}"
        node = node["properties"][f]
    return node["type"]


def value_at(message: dict, fields: list[str]):
    for f in fields:
        message = message[f]
    return message


def message_paths(cfg: dict) -> list[str]:
    return [p["value"] for p in cfg["paths"]]


@pytest.fixture(scope="module")
def log(tmp_path_factory):
    """A small log written by the real logger: training episodes with their steps, an evaluation, a grid."""
    env = make_env("single", "apf_delta", num_envs=8, seed=0, reward_terms=True, max_steps=60)
    path = tmp_path_factory.mktemp("foxglove")
    with torch.no_grad(), EpisodeLogger.from_env(path, env, train_every=1) as logger:
        for stage in ("train", "train", "eval", "grid"):
            logger.log_rollout(env.rollout(150, break_when_any_done=False), stage, {"frames": 0})
    with open(path / "episodes.mcap", "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        channels = {c.topic: summary.schemas[c.schema_id].name for c in summary.channels.values()}
        messages = {t: [] for t in channels}
        for _, channel, message in reader.iter_messages(log_time_order=False):
            messages[channel.topic].append(json.loads(message.data))
    return channels, messages


def test_layout_has_foxgloves_top_level_keys_and_every_panel_in_its_tree():
    lay = layout()
    assert {"configById", "globalVariables", "userNodes", "layout"} <= set(lay)
    assert lay["globalVariables"] == {} and lay["userNodes"] == {}
    ids = leaves(lay["layout"])
    assert sorted(ids) == sorted(lay["configById"]), "every panel of configById is placed once in the layout"
    assert {i.split("!")[0] for i in ids} == {"3D", "Plot", "StateTransitions"}


def test_the_3d_panel_draws_world_and_scene_in_the_frame_the_log_uses(log):
    channels, messages = log
    (cfg,) = [c for k, c in layout()["configById"].items() if k.startswith("3D!")]
    assert set(cfg["topics"]) == {TOPICS["world"], TOPICS["scene"]}
    assert all(t["visible"] for t in cfg["topics"].values())
    for topic in cfg["topics"]:
        assert channels[topic] == "foxglove.SceneUpdate"
        frames = {e["frame_id"] for m in messages[topic] for e in m["entities"]}
        assert frames == {cfg["followTf"]}, f"{topic}: entities in {frames}, the panel follows {cfg['followTf']}"
    kinds = {k for m in messages[TOPICS["world"]] for e in m["entities"] for k in e if e[k] and k.endswith("s")}
    assert {"cylinders", "lines", "spheres"} <= kinds  # the zones' discs, the rings and boxes, the goal


def test_every_message_path_exists_in_the_schemas_and_in_a_written_log(log):
    channels, messages = log
    seen = 0
    for key, cfg in layout()["configById"].items():
        kind = key.split("!")[0]
        if kind == "3D":
            continue
        for path in message_paths(cfg):
            topic, filters, fields = parse(path)
            assert topic in channels, f"{key}: {path}: the log has no topic {topic}"
            schema = SCHEMAS[topic]
            assert channels[topic] == schema["title"]
            for name, literal in filters:
                prop = schema["properties"][name]  # KeyError: a filter on a field the schema lacks
                if prop["type"] == "string":
                    assert isinstance(literal, str) and literal in prop.get("enum", [literal]), (path, literal)
                else:
                    assert prop["type"] == "boolean" and isinstance(literal, bool), (path, literal)
            wanted = ("number", "integer") if kind == "Plot" else ("string", "integer")
            assert schema_type(schema, fields) in wanted, f"{key}: {path} is not a {' or '.join(wanted)}"
            hits = [m for m in messages[topic] if all(m[k] == v for k, v in filters)]
            assert hits, f"{key}: {path}: no message of the log passes its filters"
            for m in hits:
                v = value_at(m, fields)
                if kind == "Plot":
                    assert isinstance(v, (int, float)) and not isinstance(v, bool), (path, v)
                else:
                    assert isinstance(v, (str, int)), (path, v)
            seen += 1
    assert seen >= 10


def test_the_plots_cover_every_reward_term_and_the_outcomes_every_stage():
    paths = [p for cfg in layout()["configById"].values() if "paths" in cfg for p in message_paths(cfg)]
    parsed = [parse(p) for p in paths]
    terms = {f[1] for t, filt, f in parsed if t == TOPICS["step"] and f[0] == "terms" and not filt}
    assert terms == set(TERM_NAMES)
    assert (TOPICS["step"], [], ["reward"]) in parsed
    assert (TOPICS["step"], [], ["outcome"]) in parsed
    stages = {filt[0][1] for t, filt, f in parsed if t == TOPICS["episode"] and f == ["outcome"]}
    assert stages == set(STAGES)


@pytest.mark.parametrize(
    "path, words",
    [
        ("/step.terms.attractive", None),
        ('/episode{stage=="eval"}.return', None),
        ("step.reward", "not a message path"),
        ("/step{done=true}.outcome", "not a message path"),
        ("/step{done==true}.outcome", None),
    ],
)
def test_the_path_parser_reads_foxgloves_syntax(path, words):
    if words is None:
        topic, _, fields = parse(path)
        assert topic in SCHEMAS and schema_type(SCHEMAS[topic], fields) in ("number", "integer")
    else:
        with pytest.raises(AssertionError, match=words):
            parse(path)
