"""The actor and one path's flight in C (``backend=c``): :mod:`pathrl.scalar`'s rules, compiled on first use.

``plan.c`` beside this file holds :meth:`pathrl.scalar.NumpyPolicy.decide` (the features and the MLP, float32)
and :func:`pathrl.scalar.fly_one` (a port of :mod:`pathrl.dynamics`: the vehicle's step and the outcome rules,
double), with libm alone. The first use compiles it with the system's C compiler (``$CC``, else ``cc``:
``-O3 -std=c99 -shared -fPIC``, portable code for the machine's architecture, no ``-march``) into a shared
library kept in the cache directory (``$PATHRL_NATIVE_DIR``, else ``$XDG_CACHE_HOME/pathrl/native``, else
``~/.cache/pathrl/native``), named by a hash of the source, the compiler and the flags, and loads it with
:mod:`ctypes`; later processes reuse it.
Several processes compiling at once are safe (each writes its own file and renames it into place).

:class:`NativePolicy` is built from a :class:`~pathrl.scalar.NumpyPolicy` (the weights of a run's
``policy.pt2``): ``decide(x, y, phi, t)`` and ``fly(world, x, y, phi, ...)``, the same signatures and
returns as ``NumpyPolicy.decide`` and ``fly_one``. A machine without a C compiler gets a one-line
:class:`~pathrl.errors.ConfigError` that names ``backend=numpy``, the same rules without C.
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import platform
import shutil
import subprocess
import tempfile
from pathlib import Path

import numpy as np

from pathrl.errors import ConfigError

__all__ = ["NativePolicy", "library", "cache_dir", "SOURCE", "FLAGS"]

SOURCE = Path(__file__).with_name("plan.c")
FLAGS = ("-O3", "-std=c99", "-shared", "-fPIC")
_LIB: ctypes.CDLL | None = None
_c_double, _c_int, _c_void_p = ctypes.c_double, ctypes.c_int, ctypes.c_void_p
_double_p = ctypes.POINTER(ctypes.c_double)


def cache_dir() -> Path:
    """Where the compiled library is kept: ``$PATHRL_NATIVE_DIR``, ``$XDG_CACHE_HOME/pathrl/native`` or
    ``~/.cache/pathrl/native``."""
    if os.environ.get("PATHRL_NATIVE_DIR"):
        return Path(os.environ["PATHRL_NATIVE_DIR"])
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "pathrl" / "native"


def _compile(compiler: str, out: Path) -> None:
    out.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{out.stem}.", suffix=".so", dir=out.parent)
    os.close(fd)
    try:
        proc = subprocess.run(
            [compiler, *FLAGS, "-o", tmp, str(SOURCE), "-lm"], capture_output=True, text=True, timeout=120
        )
        if proc.returncode != 0:
            first = (proc.stderr.strip().splitlines() or [f"exit {proc.returncode}"])[0][:200]
            raise ConfigError(f"backend c: {compiler} could not compile {SOURCE} ({first}); use backend=numpy")
        os.replace(tmp, out)  # atomic: a process loading it sees the whole file or none
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def library() -> ctypes.CDLL:
    """``plan.c`` compiled (once per source, compiler and flags) and loaded, its functions typed."""
    global _LIB
    if _LIB is not None:
        return _LIB
    name = os.environ.get("CC") or "cc"
    compiler = shutil.which(name)
    if compiler is None:
        raise ConfigError(f"backend c needs a C compiler ({name!r}, or $CC): none found; use backend=numpy")
    digest = hashlib.sha256(SOURCE.read_bytes())
    digest.update("\0".join((compiler, *FLAGS, platform.machine())).encode())
    so = cache_dir() / f"pathrl_plan_{digest.hexdigest()[:16]}.so"
    if not so.is_file():
        try:
            _compile(compiler, so)
        except OSError as err:
            raise ConfigError(f"backend c: cannot write {so} ({err.strerror or err}); set PATHRL_NATIVE_DIR") from None
    lib = ctypes.CDLL(str(so))
    d3 = [_c_double] * 3
    # pathrl_net_new(n_layers, sizes, params, inv_length, time_scale, inv_edge, near_scale, max_out, n_points, points)
    lib.pathrl_net_new.restype = _c_void_p
    net_args = [_c_int, ctypes.POINTER(_c_int), ctypes.POINTER(ctypes.c_float), *d3, _c_double, _c_double]
    lib.pathrl_net_new.argtypes = [*net_args, _c_int, _double_p]
    lib.pathrl_net_free.restype = None
    lib.pathrl_net_free.argtypes = [_c_void_p]
    lib.pathrl_decide.restype = _c_double
    lib.pathrl_decide.argtypes = [_c_void_p, *d3, _c_double]
    # pathrl_fly(net, n_zones, zones, gx, gy, r_goal, world, x, y, phi, step, max_turn, max_steps, points, steps)
    lib.pathrl_fly.restype = _c_int
    fly_args = [_c_void_p, _c_int, _double_p, *d3, _double_p, *d3, _c_double, _c_double, _c_int]
    lib.pathrl_fly.argtypes = [*fly_args, _double_p, ctypes.POINTER(_c_int)]
    _LIB = lib
    return lib


class NativePolicy:
    """A :class:`~pathrl.scalar.NumpyPolicy`'s actor in C: ``decide`` and ``fly`` as ``NumpyPolicy.decide``
    and :func:`pathrl.scalar.fly_one` compute them (the forward to float32 rounding, the flight the same
    double operations).

    Args:
        policy: the actor (its weights, features and bound are copied into C).

    Raises:
        ConfigError: no C compiler, or the compiler failed (the message names ``backend=numpy``).
    """

    def __init__(self, policy) -> None:
        lib = library()
        self.policy = policy
        sizes = [policy.n_in] + [w.shape[0] for w, _ in policy.weights]
        params = np.concatenate(
            [np.concatenate((np.ascontiguousarray(w.T).ravel(), b.ravel())) for w, b in policy.weights]
        ).astype(np.float32)
        points = np.array(policy.points, np.float64).reshape(-1)
        c_sizes = (_c_int * len(sizes))(*sizes)
        self._net = lib.pathrl_net_new(
            len(policy.weights),
            c_sizes,
            params.ctypes.data_as(ctypes.POINTER(ctypes.c_float)),
            policy.inv_length,
            policy.time_scale,
            policy.inv_edge,
            policy.near_scale,
            policy.max_turn,
            len(policy.points),
            points.ctypes.data_as(_double_p) if points.size else None,
        )
        if not self._net:
            raise MemoryError("pathrl_net_new")
        self._lib = lib
        self._decide = lib.pathrl_decide
        self._world_arrays: tuple | None = None  # the last world's zones and box as C arrays
        self._points = np.empty((0, 2))
        self._steps = _c_int(0)

    @classmethod
    def from_file(cls, path: str | os.PathLike) -> NativePolicy:
        """The actor of an exported ``policy.pt2`` (:meth:`pathrl.scalar.NumpyPolicy.from_file`, its errors)."""
        from pathrl.scalar import NumpyPolicy

        return cls(NumpyPolicy.from_file(path))

    def __del__(self) -> None:
        net, lib = getattr(self, "_net", None), getattr(self, "_lib", None)
        if net and lib is not None:
            lib.pathrl_net_free(net)
            self._net = None

    @property
    def max_turn(self) -> float:
        return self.policy.max_turn

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        """Batched raw observations ``[N, 4]`` -> ``[N, 1]``: the numpy actor's (:meth:`NumpyPolicy.__call__`)."""
        return self.policy(obs)

    def decide(self, x: float, y: float, phi: float, t: float) -> float:
        """The heading change (rad) for one observation ``(x, y, phi, t)``, computed in C."""
        return self._decide(self._net, x, y, phi, t)

    def _world(self, world) -> tuple:
        held = self._world_arrays
        if held is None or held[0] is not world:
            zones = np.array(world.zones, np.float64).reshape(-1)
            box = np.array((world.x0, world.x1, world.y0, world.y1), np.float64)
            held = (world, zones, box, zones.ctypes.data_as(_double_p), box.ctypes.data_as(_double_p))
            self._world_arrays = held
        return held

    def fly(
        self, world, x: float, y: float, phi: float, *, step: float, max_turn: float, max_steps: int
    ) -> tuple[int, int, np.ndarray]:
        """:func:`pathrl.scalar.fly_one` in C: ``(outcome code, steps, points [steps + 1, 2])`` (float64)."""
        _, zones, _, zones_p, box_p = self._world(world)
        if self._points.shape[0] < max_steps + 1:
            self._points = np.empty((max_steps + 1, 2))
            self._points_p = self._points.ctypes.data_as(_double_p)
        gx, gy = world.goal
        code = self._lib.pathrl_fly(
            self._net,
            zones.size // 3,
            zones_p,
            gx,
            gy,
            world.goal_radius,
            box_p,
            x,
            y,
            phi,
            step,
            max_turn,
            max_steps,
            self._points_p,
            ctypes.byref(self._steps),
        )
        k = self._steps.value
        return code, k, self._points[: k + 1].copy()
