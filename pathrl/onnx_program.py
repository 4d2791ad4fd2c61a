"""An ``ExportedProgram``'s ONNX file written directly, for the programs of pathrl's actors (``policy.onnx``).

:func:`program_onnx_bytes` translates the ATen graph of a ``torch.export`` program node by node into an ONNX
``ModelProto`` (opset 20), encoded here in the protobuf wire format: no ``onnx``, ``onnxscript`` or
``torch.onnx`` import. It knows the operators of :class:`~pathrl.agents.PolicyNet`'s graphs (every
``agent.features``): slices, elementwise arithmetic, ``cos``/``sin``/``sqrt``/``exp``/``tanh``/``relu``,
``cat``, ``linear``. Nodes whose inputs are all constants (the buffers' ``select``) are evaluated here and stored
as initializers, as ``torch.onnx``'s constant folding does. A graph with any other operator, keyword or dtype
gives None, and :mod:`pathrl.export` falls back to ``torch.onnx.export`` (e.g. the any-map policy's sort).

The model is what ``torch.onnx.export(program, dynamo=True)`` writes for these graphs, node for node (``Gemm``
with ``transB=1``, ``Slice`` with int64 initializers, the weights inside the file): input ``obs``
``[N, W]`` float32 with a symbolic batch dimension, output ``action`` ``[N, 1]``. Its cost is milliseconds,
where ``torch.onnx`` takes seconds of one core to import onnxscript and build its registry of torchlib
functions (docs/results.md, "The fixed cost of a command"); ``tests/test_export_direct.py`` compares the two
files' actions in onnxruntime with the program's.
"""

from __future__ import annotations

import struct

import numpy as np
import torch

__all__ = ["program_onnx_bytes"]

OPSET = 20
IR_VERSION = 10
_FLOAT, _INT64 = 1, 7  # TensorProto.DataType
_ATTR_FLOAT, _ATTR_INT = 1, 2  # AttributeProto.AttributeType


# ----------------------------------------------------------------------------- the protobuf wire format
def _varint(n: int) -> bytes:
    n &= (1 << 64) - 1  # a negative int64: its two's complement, ten bytes
    out = bytearray()
    while True:
        low, n = n & 0x7F, n >> 7
        if n:
            out.append(low | 0x80)
        else:
            out.append(low)
            return bytes(out)


def _int(field: int, value: int) -> bytes:
    return _varint(field << 3) + _varint(value)


def _bytes(field: int, value: bytes | str) -> bytes:
    data = value.encode() if isinstance(value, str) else value
    return _varint(field << 3 | 2) + _varint(len(data)) + data


def _float(field: int, value: float) -> bytes:
    return _varint(field << 3 | 5) + struct.pack("<f", value)


def _tensor(name: str, t: torch.Tensor) -> bytes:
    """TensorProto: dims (1), data_type (2), name (8), raw_data (9, little-endian)."""
    kind = {torch.float32: _FLOAT, torch.int64: _INT64}.get(t.dtype)
    if kind is None:
        raise _Unsupported(f"a {t.dtype} tensor")
    dims = b"".join(_int(1, d) for d in t.shape)
    raw = np.ascontiguousarray(t.detach().cpu().numpy(), dtype="<f4" if kind == _FLOAT else "<i8").tobytes()
    return dims + _int(2, kind) + _bytes(8, name) + _bytes(9, raw)


def _value_info(name: str, shape) -> bytes:
    """ValueInfoProto of a float32 tensor: name (1), type (2: TypeProto.tensor_type (1): elem_type (1), shape (2))."""
    dims = b"".join(_bytes(1, _bytes(2, d) if isinstance(d, str) else _int(1, d)) for d in shape)
    return _bytes(1, name) + _bytes(2, _bytes(1, _int(1, _FLOAT) + _bytes(2, dims)))


def _node(op: str, inputs, outputs, name: str, **attrs) -> bytes:
    """NodeProto: input (1), output (2), name (3), op_type (4), attribute (5: name (1), f (2), i (3), type (20))."""
    out = b"".join(_bytes(1, i) for i in inputs) + b"".join(_bytes(2, o) for o in outputs)
    out += _bytes(3, name) + _bytes(4, op)
    for key, value in attrs.items():
        if isinstance(value, float):
            body = _bytes(1, key) + _float(2, value) + _int(20, _ATTR_FLOAT)
        else:
            body = _bytes(1, key) + _int(3, int(value)) + _int(20, _ATTR_INT)
        out += _bytes(5, body)
    return out


# ----------------------------------------------------------------------------- the graph
_UNARY = {
    "aten.neg.default": "Neg",
    "aten.cos.default": "Cos",
    "aten.sin.default": "Sin",
    "aten.sqrt.default": "Sqrt",
    "aten.exp.default": "Exp",
    "aten.tanh.default": "Tanh",
    "aten.relu.default": "Relu",
}
_BINARY = {"aten.mul.Tensor": "Mul", "aten.add.Tensor": "Add", "aten.sub.Tensor": "Sub", "aten.div.Tensor": "Div"}
_OTHER = ("aten.slice.Tensor", "aten.select.int", "aten.cat.default", "aten.linear.default", "aten.unsqueeze.default")


class _Unsupported(Exception):
    """The graph has an operator, argument or dtype this translation does not write."""


class _Graph:
    def __init__(self) -> None:
        self.nodes: list[bytes] = []
        self.initializers: list[bytes] = []
        self.const_names: dict[int, str] = {}
        self.kept: list[torch.Tensor] = []  # each constant kept alive: its id stays its own
        self.count = 0

    def fresh(self, stem: str) -> str:
        self.count += 1
        return f"{stem}_{self.count}"

    def const(self, t: torch.Tensor, name: str | None = None) -> str:
        """An initializer holding ``t`` (one per constant object)."""
        key = id(t)
        if key not in self.const_names:
            self.const_names[key] = name or self.fresh("val")
            self.initializers.append(_tensor(self.const_names[key], t))
            self.kept.append(t)
        return self.const_names[key]

    def ints(self, *values: int) -> str:
        return self.const(torch.tensor(values, dtype=torch.int64))

    def add(self, op: str, inputs, output: str, **attrs) -> str:
        self.nodes.append(_node(op, inputs, [output], output, **attrs))
        return output


def _meta(node):
    val = node.meta.get("val")
    if not isinstance(val, torch.Tensor) or val.dtype != torch.float32:
        raise _Unsupported(f"{node.name}: not a float32 tensor")
    return val


def program_onnx_bytes(program, input_name: str = "obs", output_name: str = "action") -> bytes | None:
    """The ONNX ``ModelProto`` of ``program`` (a ``torch.export.ExportedProgram`` of one float32 input and
    one float32 output) as bytes; None where its graph uses anything else than the operators listed above."""
    try:
        return _translate(program, input_name, output_name)
    except _Unsupported:
        return None
    except Exception:  # noqa: BLE001 (anything unforeseen in a graph: torch.onnx, the reference, writes it)
        return None


def _translate(program, input_name: str, output_name: str) -> bytes:
    from torch.export.graph_signature import InputKind, OutputKind

    sig = program.graph_signature
    tensors = {**program.state_dict, **program.constants}
    g = _Graph()
    env: dict = {}  # fx node -> a constant tensor or the name of an ONNX value
    user_inputs = []
    for spec in sig.input_specs:
        if spec.kind == InputKind.USER_INPUT:
            user_inputs.append(spec.arg.name)
        elif spec.kind in (InputKind.PARAMETER, InputKind.BUFFER, InputKind.CONSTANT_TENSOR):
            if spec.target not in tensors:
                raise _Unsupported(f"{spec.target}: not in the program")
            env[spec.arg.name] = ("const", tensors[spec.target], spec.target)
        else:
            raise _Unsupported(str(spec.kind))
    outputs = [s for s in sig.output_specs if s.kind == OutputKind.USER_OUTPUT]
    if len(user_inputs) != 1 or len(outputs) != 1 or len(sig.output_specs) != 1:
        raise _Unsupported("not one input and one output")
    out_name = outputs[0].arg.name
    graph = program.graph_module.graph
    shapes = {}

    def dims(val) -> list:
        return [d if isinstance(d, int) else str(d) for d in val.shape]

    def operand(arg, like: torch.Tensor):
        """An argument: a graph value, or a Python number as a 0-d tensor of ``like``'s dtype."""
        if isinstance(arg, torch.fx.Node):
            return env[arg.name]
        if isinstance(arg, (int, float)) and not isinstance(arg, bool):
            return ("const", torch.tensor(arg, dtype=like.dtype), None)
        raise _Unsupported(f"argument {arg!r}")

    def name_of(value) -> str:
        if value[0] == "const":
            tensor, target = value[1], value[2]
            if tensor.dtype != torch.float32:  # the graph's values are float32: ONNX's operators want one type
                raise _Unsupported(f"a {tensor.dtype} constant")
            return g.const(tensor, target)
        return value[1]

    for node in graph.nodes:
        if node.op == "placeholder":
            if node.name in user_inputs:
                val = _meta(node)
                if val.dim() != 2:
                    raise _Unsupported("the input is not [N, W]")
                shapes["in"] = dims(val)
                env[node.name] = ("value", input_name)
            elif node.name not in env:
                raise _Unsupported(f"placeholder {node.name}")
            continue
        if node.op == "output":
            break
        if node.op != "call_function":
            raise _Unsupported(node.op)
        target = str(node.target)
        if target not in _UNARY and target not in _BINARY and target not in _OTHER:
            raise _Unsupported(target)
        val = _meta(node)
        result = output_name if node.name == out_name else node.name
        args, kwargs = node.args, dict(node.kwargs)
        if kwargs and target not in ("aten.add.Tensor", "aten.sub.Tensor"):
            raise _Unsupported(f"{target} with {kwargs}")
        if kwargs and (set(kwargs) != {"alpha"} or kwargs["alpha"] != 1):
            raise _Unsupported(f"{target} with {kwargs}")
        flat = [a for a in _flatten(args) if isinstance(a, torch.fx.Node)]
        if all(env[a.name][0] == "const" for a in flat) and node.name != out_name:
            # constants only (a buffer's select): evaluated here, as torch.onnx folds them
            values = torch.fx.node.map_arg(args, lambda n: env[n.name][1])
            folded = node.target(*values, **kwargs)
            if not isinstance(folded, torch.Tensor) or folded.dtype != torch.float32:
                raise _Unsupported(f"{target}: folded to {type(folded)}")
            env[node.name] = ("const", folded, None)
            continue
        if target in _UNARY:
            (x,) = args
            g.add(_UNARY[target], [name_of(env[x.name])], result)
        elif target in _BINARY:
            a, b = args
            g.add(_BINARY[target], [name_of(operand(a, val)), name_of(operand(b, val))], result)
        elif target == "aten.slice.Tensor":
            x, dim, start, end, step = (list(args) + [0, None, None, 1][len(args) - 1 :])[:5]
            if not all(isinstance(v, int) for v in (dim, step)) or step < 1:
                raise _Unsupported(f"slice {args}")
            start = 0 if start is None else start
            end = 2**63 - 1 if end is None else end
            if not (isinstance(start, int) and isinstance(end, int)):
                raise _Unsupported(f"slice {args}")
            g.add("Slice", [name_of(env[x.name]), g.ints(start), g.ints(end), g.ints(dim), g.ints(step)], result)
        elif target == "aten.select.int":
            x, dim, index = args
            if not (isinstance(dim, int) and isinstance(index, int)):
                raise _Unsupported(f"select {args}")
            idx = g.const(torch.tensor(index, dtype=torch.int64))
            g.add("Gather", [name_of(env[x.name]), idx], result, axis=dim)
        elif target == "aten.cat.default":
            parts, dim = (args[0], args[1] if len(args) > 1 else 0)
            if not isinstance(dim, int):
                raise _Unsupported(f"cat {args}")
            g.add("Concat", [name_of(operand(p, val)) for p in parts], result, axis=dim)
        elif target == "aten.linear.default":
            x, w = args[0], args[1]
            b = args[2] if len(args) > 2 else None
            if _meta(x).dim() != 2 or env[w.name][0] != "const":
                raise _Unsupported("linear of a batch that is not [N, K]")
            inputs = [name_of(env[x.name]), name_of(env[w.name])]
            if b is not None:
                inputs.append(name_of(env[b.name]))
            g.add("Gemm", inputs, result, alpha=1.0, beta=1.0, transA=0, transB=1)
        elif target == "aten.unsqueeze.default":
            x, dim = args
            g.add("Unsqueeze", [name_of(env[x.name]), g.ints(dim)], result)
        env[node.name] = ("value", result)
        if node.name == out_name:
            if val.dim() != 2:
                raise _Unsupported("the output is not [N, 1]")
            shapes["out"] = dims(val)
    if "in" not in shapes or "out" not in shapes:
        raise _Unsupported("no input or output")
    body = b"".join(_bytes(1, n) for n in g.nodes) + _bytes(2, "main_graph")
    body += b"".join(_bytes(5, t) for t in g.initializers)
    body += _bytes(11, _value_info(input_name, shapes["in"])) + _bytes(12, _value_info(output_name, shapes["out"]))
    opset = _bytes(1, "") + _int(2, OPSET)
    return _int(1, IR_VERSION) + _bytes(2, "pathrl") + _bytes(3, torch.__version__) + _bytes(7, body) + _bytes(8, opset)


def _flatten(args):
    for a in args:
        if isinstance(a, (list, tuple)):
            yield from _flatten(a)
        else:
            yield a
