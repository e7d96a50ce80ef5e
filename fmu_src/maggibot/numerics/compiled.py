"""The compiled batched sweep core: N closed-loop tracking runs in C, called through ctypes.

The C sources are the generated robot model (``maggi_model.c``, :mod:`maggibot.symbolic.codegen_c`),
the generated tracking law (``maggi_control.h``, :mod:`maggibot.symbolic.codegen_batched`) and the
glue ``maggi_batch.c`` (RK4 in equal sub-steps with the torques held, the figures of
:func:`maggibot.numerics.batched.track`).  The shared library is built once per machine with the
system C compiler and cached under the user cache folder (``$MAGGIBOT_CACHE`` or
``$XDG_CACHE_HOME/maggibot`` or ``~/.cache/maggibot``), keyed by a hash of the sources, the
compiler and the flags; :func:`available` says whether it can be used, and the sweep falls back to
the numpy solver where it cannot (no compiler).  Nothing here imports sympy.
"""

from __future__ import annotations

import ctypes
import hashlib
import math
import os
import shutil
import subprocess
import sys
import tempfile
from functools import cache, lru_cache
from pathlib import Path
from typing import Any

import numpy as np

from ..core.control_law import DEFAULT_TORQUE_LIMIT, ControlError, Gains, Reference
from ..core.errors import MaggibotError
from ..core.params import REAL_NAMES, Params
from .batched import FIGURES, MAX_SUBSTEP, substeps

# Where the C files are: the one place that knows it (the build, the cache key and the drift
# test of codegen_batched all use these).
# native_src is a link to fmu_src/native in the checkout, the copied folder in a wheel
NATIVE_DIR = (Path(__file__).resolve().parent.parent / "native_src").resolve()
#: The generated robot model (maggibot.symbolic.codegen_c: maggi_model.c, maggi_model.h).
MODEL_DIR = NATIVE_DIR / "generated"
#: The glue, then the generated model.
SOURCES = (NATIVE_DIR / "maggi_batch.c", MODEL_DIR / "maggi_model.c")
#: The generated model's header, then the law and lanes of maggibot.symbolic.codegen_batched.
HEADERS = (MODEL_DIR / "maggi_model.h", NATIVE_DIR / "maggi_control.h", NATIVE_DIR / "maggi_lanes.h")
INCLUDE_DIRS = tuple(dict.fromkeys((NATIVE_DIR, MODEL_DIR)))
CFLAGS = ("-std=c99", "-Wall", "-Wextra", "-O3", "-fno-math-errno", "-fPIC", "-shared")
#: Tried first: the library is built for this machine's CPU (1.4x faster with AVX2); the cache
#: key holds the CPU's identity, so a cache folder shared between machines stays safe.
NATIVE_FLAGS = ("-march=native",)
#: Order of the per-robot parameter row (maggi_params' real fields, then rolling_model).
PARAM_ORDER = REAL_NAMES
#: Columns of the parameter row: PARAM_ORDER, then rolling_model (0 paper, 1 smooth).
NCOL = len(PARAM_ORDER) + 1
#: Controller-model parameters and gains in the order of maggi_control_setup (codegen_batched).
MODEL_ORDER = PARAM_ORDER
GAIN_ORDER = ("k_x", "k_y", "k_b", "k_p", "k_i")
ABI = 2


class CompiledCoreError(MaggibotError, RuntimeError):
    """The compiled core cannot be built or loaded (the message says why)."""


def cache_dir() -> Path:
    """The user cache folder of maggibot."""
    env = os.environ.get("MAGGIBOT_CACHE")
    if env:
        return Path(env)
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "maggibot"


def _compiler() -> str | None:
    for name in (os.environ.get("CC"), "cc", "gcc", "clang"):
        if name and shutil.which(name):
            return name
    return None


def _cpu() -> str:
    """What identifies this CPU for code built with -march=native."""
    import platform

    try:
        with open("/proc/cpuinfo") as fh:
            lines = [ln for ln in fh if ln.startswith(("model name", "flags", "Features"))]
        return platform.machine() + "".join(sorted(set(lines)))
    except OSError:
        return platform.machine() + platform.processor()


def _key(cc: str) -> str:
    h = hashlib.sha256()
    for path in (*SOURCES, *HEADERS):
        h.update(path.name.encode() + b"\0" + path.read_bytes())
    h.update(" ".join((cc, *CFLAGS, *NATIVE_FLAGS, sys.platform, _cpu())).encode())
    return h.hexdigest()[:16]


def build(force: bool = False) -> Path:
    """The cached shared library, compiled first if needed (atomic: a concurrent build by
    another process or worker is harmless)."""
    cc = _compiler()
    if cc is None:
        raise CompiledCoreError("no C compiler found (install gcc or set CC)")
    folder = cache_dir()
    lib = folder / f"maggi_batch-{_key(cc)}.so"
    if lib.exists() and not force:
        return lib
    try:
        folder.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=".maggi_batch-", suffix=".so", dir=folder)
        os.close(fd)
    except OSError as exc:
        raise CompiledCoreError(f"cache folder {folder}: {exc.strerror}") from None
    try:
        for flags in ((*CFLAGS, *NATIVE_FLAGS), CFLAGS):  # a compiler without -march=native: plain
            cmd = [
                cc,
                *flags,
                *(f"-I{d}" for d in INCLUDE_DIRS),
                *(str(s) for s in SOURCES),
                "-o",
                tmp,
                "-lm",
            ]
            proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
            if proc.returncode == 0:
                break
        else:
            raise CompiledCoreError(f"{' '.join(cmd)} failed:\n{proc.stderr.strip()}")
        os.replace(tmp, lib)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return lib


@cache
def _library() -> Any:
    lib = ctypes.CDLL(str(build()))
    if (lib.maggi_batch_abi(), lib.maggi_batch_nfig(), lib.maggi_batch_npar()) != (ABI, len(FIGURES), NCOL):
        raise CompiledCoreError("the cached compiled core does not match this maggibot (rebuild)")
    dp = ctypes.POINTER(ctypes.c_double)
    lib.maggi_batch_track.argtypes = [
        ctypes.c_long, dp, dp, dp, dp, ctypes.c_double, ctypes.c_double, dp, ctypes.c_long, ctypes.c_long, dp,
        ctypes.POINTER(ctypes.c_long),
    ]  # fmt: skip
    lib.maggi_batch_track.restype = ctypes.c_int
    return lib


@cache
def available() -> bool:
    """True if the compiled core can be built (or is cached) and loaded here."""
    try:
        _library()
    except (CompiledCoreError, OSError):
        return False
    return True


def unavailable_reason() -> str | None:
    """Why :func:`available` is False (None if it is True)."""
    try:
        _library()
    except (CompiledCoreError, OSError) as exc:
        return str(exc)
    return None


@lru_cache(maxsize=16)
def _reference_table(ref: Reference, model: Params, Ts: float) -> np.ndarray:
    """Per sample k = 0..n: xr, yr, cos/sin(beta_r), vA_r, beta_dot_r and the feed-forward
    torques of the controller's model, computed exactly as TrackingController.step does."""
    n = round(ref.duration / Ts)
    rows = np.empty((n + 1, 8))
    for k in range(n + 1):
        t = k * Ts
        xr, yr, br, vr, wr = ref.at(t)
        ff = ref.feed_forward(model, t)
        rows[k] = (xr, yr, math.cos(br), math.sin(br), vr, wr, ff[0], ff[1])
    return rows


def param_rows(params: list[Params]) -> np.ndarray:
    """The (N, NCOL) parameter block of the C core."""
    out = np.empty((len(params), NCOL))
    for i, p in enumerate(params):
        out[i, :-1] = [getattr(p, n) for n in PARAM_ORDER]
        out[i, -1] = 1.0 if p.rolling_model == "smooth" else 0.0
    return out


def track(
    params: list[Params] | np.ndarray,
    model_params: Params,
    ref: Reference,
    gains: Gains | None = None,
    Ts: float = 0.01,
    x0: np.ndarray | None = None,
    max_substep: float = MAX_SUBSTEP,
    torque_limit: float = DEFAULT_TORQUE_LIMIT,
) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """Closed loop for N robots, as :func:`maggibot.numerics.batched.track` (figures only), in C.
    ``params``: Params or the (N, NCOL) block of :func:`param_rows`; ``x0``: (N, 7) or None;
    ``torque_limit`` [N.m]: as :class:`~maggibot.core.control_law.TrackingController`'s.
    Returns (figures {name: (N,)}, status (N,): 0 ok, k + 1 = the state was not finite after
    step k (the run's figures are NaN))."""
    g = gains or Gains()
    if isinstance(torque_limit, bool) or not (isinstance(torque_limit, int | float) and torque_limit > 0):
        raise ControlError(f"torque limit M_max={torque_limit!r} N.m: must be > 0")
    P = np.ascontiguousarray(params if isinstance(params, np.ndarray) else param_rows(params), dtype=float)
    N = P.shape[0]
    if P.ndim != 2 or P.shape[1] != NCOL:
        raise ValueError(f"params: need shape (N, {NCOL}), got {P.shape}")
    X = np.zeros((7, N)) if x0 is None else np.ascontiguousarray(np.asarray(x0, dtype=float).T)
    table = _reference_table(ref, model_params, float(Ts))
    n = table.shape[0] - 1
    mp = np.array([float(getattr(model_params, k)) for k in MODEL_ORDER])
    gv = np.array([float(getattr(g, k)) for k in GAIN_ORDER])
    fig = np.empty((len(FIGURES), N))
    status = np.zeros(N, dtype=np.int64 if ctypes.sizeof(ctypes.c_long) == 8 else np.int32)
    dp = ctypes.POINTER(ctypes.c_double)
    n_sub = substeps(Ts, max_substep)
    for model in np.unique(P[:, -1]):  # the core runs one rolling model at a time
        idx = np.flatnonzero(P[:, -1] == model)
        whole = idx.size == N
        Pm = P if whole else np.ascontiguousarray(P[idx])
        Xm = X if whole else np.ascontiguousarray(X[:, idx])
        fm = fig if whole else np.empty((len(FIGURES), idx.size))
        sm = status if whole else np.zeros(idx.size, dtype=status.dtype)
        rc = _library().maggi_batch_track(
            idx.size, Pm.ctypes.data_as(dp), Xm.ctypes.data_as(dp), mp.ctypes.data_as(dp),
            gv.ctypes.data_as(dp), float(torque_limit), float(Ts), table.ctypes.data_as(dp), n, n_sub,
            fm.ctypes.data_as(dp), sm.ctypes.data_as(ctypes.POINTER(ctypes.c_long)),
        )  # fmt: skip
        if rc != 0:
            raise CompiledCoreError(f"maggi_batch_track returned {rc}")
        if not whole:
            fig[:, idx], status[idx] = fm, sm
    return dict(zip(FIGURES, fig, strict=True)), status
