"""pathrl.onnx_program: policy.onnx written straight from policy.pt2's program, against the program and torch.onnx.

The file must be a valid ONNX model (onnx's checker with shape inference), run in onnxruntime with the program's
actions for every kind of actor's features, and be what torch.onnx writes for the same program: the same
operators and the same actions. A graph with an operator the translation does not know gives None, and
pathrl.export then writes the file with torch.onnx.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from pathrl.agents import PolicyNet
from pathrl.onnx_program import program_onnx_bytes

ort = pytest.importorskip("onnxruntime")
onnx = pytest.importorskip("onnx")

GOAL, ZONES = (-200.0, -400.0), [[0.0, 0.0, 150.0], [300.0, -100.0, 80.0]]


def _program(net: torch.nn.Module):
    """What RunDir.stage_policy exports: the net in eval mode, a dynamic batch dimension."""
    net = net.eval()
    batch = torch.export.Dim("batch", min=1)
    return torch.export.export(net, (torch.zeros(2, 4),), dynamic_shapes={"obs": {0: batch}})


def _obs(n: int, seed: int) -> torch.Tensor:
    g = torch.Generator().manual_seed(seed)
    u = torch.rand(n, 4, generator=g)
    return torch.stack((u[:, 0] * 1500 - 750, u[:, 1] * 1500 - 750, (u[:, 2] * 2 - 1) * math.pi, u[:, 3] * 300), -1)


def _session(data: bytes):
    return ort.InferenceSession(data, providers=["CPUExecutionProvider"])


@pytest.mark.parametrize(
    "kwargs",
    [
        {"features": "absolute", "hidden": (64, 48)},
        {"features": "relative", "hidden": (128, 128), "goal": GOAL, "zones": ZONES},
        {"features": "relative", "hidden": (32,), "goal": GOAL, "zones": ZONES[:1], "near_scale": 50.0},
    ],
)
def test_the_file_runs_the_programs_actions(kwargs):
    torch.manual_seed(3)
    net = PolicyNet(500.0, 300, math.radians(15), **kwargs)
    program = _program(net)
    data = program_onnx_bytes(program)
    assert data is not None
    model = onnx.load_from_string(data)
    onnx.checker.check_model(model, full_check=True)  # the structure and the shapes' inference
    session = _session(data)
    (inp,), (out,) = session.get_inputs(), session.get_outputs()
    assert (inp.name, inp.shape[1], inp.type) == ("obs", 4, "tensor(float)")
    assert (out.name, out.shape[1], out.type) == ("action", 1, "tensor(float)")
    assert isinstance(inp.shape[0], str) and inp.shape[0] == out.shape[0]  # a symbolic batch dimension
    for n, seed in ((1, 0), (7, 1), (4096, 2)):
        obs = _obs(n, seed)
        got = session.run(["action"], {"obs": obs.numpy()})[0]
        with torch.no_grad():
            want = program.module()(obs).numpy()
        assert got.shape == (n, 1) and got.dtype == np.float32
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-5)
        assert np.abs(got).max() <= math.radians(15) + 1e-7


@pytest.mark.filterwarnings("ignore:.*LeafSpec.*:FutureWarning")  # torch's own, inside its exporter
def test_the_same_model_as_torch_onnx(tmp_path):
    # the default actor's features (relative, with nearness): torch.onnx's nodes, one for one, and its actions
    torch.manual_seed(4)
    net = PolicyNet(500.0, 300, math.radians(15), goal=GOAL, zones=ZONES, near_scale=50.0)
    program = _program(net)
    torch.onnx.export(program, (torch.zeros(2, 4),), str(tmp_path / "t.onnx"), input_names=["obs"],
                      output_names=["action"], dynamo=True, external_data=False, verbose=False)  # fmt: skip
    theirs = onnx.load(str(tmp_path / "t.onnx"))
    ours = onnx.load_from_string(program_onnx_bytes(program))
    assert [n.op_type for n in ours.graph.node] == [n.op_type for n in theirs.graph.node]
    assert ours.opset_import[0].version == theirs.opset_import[0].version
    obs = _obs(2000, 5).numpy()
    a = _session(ours.SerializeToString()).run(["action"], {"obs": obs})[0]
    b = _session(theirs.SerializeToString()).run(["action"], {"obs": obs})[0]
    np.testing.assert_allclose(a, b, rtol=0, atol=1e-7)


class _Float64Buffer(torch.nn.Module):
    def __init__(self):
        super().__init__()
        self.register_buffer("k", torch.tensor(0.5, dtype=torch.float64))

    def forward(self, obs):
        return obs[:, :1] * self.k  # float32 out, from a float64 constant ONNX's Mul would refuse


def test_a_constant_of_another_dtype_is_left_to_torch_onnx():
    program = _program(_Float64Buffer())
    assert program.module()(torch.ones(3, 4)).dtype == torch.float32
    assert program_onnx_bytes(program) is None


class _Clamped(torch.nn.Module):
    def forward(self, obs):
        return torch.clamp(obs[:, :1], -0.2, 0.2)


def test_an_unknown_operator_falls_back_to_torch_onnx(tmp_path):
    from pathrl.export import export_program_onnx, load_onnx

    program = _program(_Clamped())
    assert program_onnx_bytes(program) is None
    torch.export.save(program, str(tmp_path / "policy.pt2"))
    out = export_program_onnx(tmp_path / "policy.pt2", tmp_path / "policy.onnx")  # through torch.onnx
    obs = _obs(50, 6)
    got = load_onnx(out).run(["action"], {"obs": obs.numpy()})[0]
    np.testing.assert_array_equal(got, obs[:, :1].clamp(-0.2, 0.2).numpy())
