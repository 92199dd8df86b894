"""The C core (``core.c``) compiled with the system's C compiler and called through ctypes, with
the numba kernel's arguments (``solvers._kernel.run_steps``): the bridge that ties the two by
tests, and the first piece of the co-simulation FMU (issue 21)."""

from __future__ import annotations

import atexit
import ctypes
import shutil
import subprocess
import tempfile
from functools import cache
from importlib import resources
from pathlib import Path

import numpy as np

SOURCES = ("core.c", "core.h")
# numba's kernel runs with reassociation and without signed zeros or traps (solvers/_kernel.py's
# FASTMATH), which lets sums vectorise; the core is built the same way, keeping NaN and inf checks
OPTIMISE = ("-O3", "-fno-math-errno", "-fassociative-math", "-fno-signed-zeros", "-fno-trapping-math",
            "-freciprocal-math")
CFLAGS = ("-std=c99", *OPTIMISE, "-Wall", "-Wextra", "-pedantic", "-fPIC", "-shared")

_D = ctypes.POINTER(ctypes.c_double)
_I = ctypes.POINTER(ctypes.c_int64)
_U = ctypes.POINTER(ctypes.c_uint8)


class Call(ctypes.Structure):
    _fields_ = [(name, ctypes.c_double) for name in ("dt", "alpha", "beta", "gamma", "a0", "a1", "weight")] + [
        ("n_dofs", ctypes.c_int64), ("m", ctypes.c_int64), ("band_width", ctypes.c_int64),
        *((name, _D) for name in ("phi", "inv_s", "omega2", "cmod", "band")),
        ("d", ctypes.c_int64), *((name, _D) for name in ("inv_sp", "tq", "tv", "ta")),
        ("n_r", ctypes.c_int64), ("n_fix", ctypes.c_int64),
        *((name, _I) for name in ("collector", "rdofs", "mode_lo", "mode_hi")),
        *((name, _D) for name in ("stiffness", "rweights", "surface", "rself", "panto_load", "panto_response",
                                  "structure_shapes", "structure_h", "structure_cross")),
    ]


class State(ctypes.Structure):
    _fields_ = [*((name, _D) for name in ("eta", "deta", "ddeta", "fprev", "q", "dq", "ddq", "qload_prev")),
                ("active", _U), ("solves", _I)]


class Out(ctypes.Structure):
    _fields_ = [("gap", _D), ("collector", _D)]


class Work(ctypes.Structure):
    _fields_ = [(name, _D) for name in ("upred", "vpred", "free_", "shapes", "qpred", "qvpred", "qfree", "h", "d0",
                                         "mult", "gap", "kappa", "force", "lcp")]


def compile_core(folder: Path) -> Path:
    """Compile the core's sources into ``folder``/libpantosim_core.so with gcc; returns the path."""
    for name in SOURCES:
        (folder / name).write_bytes(resources.files(__package__).joinpath(name).read_bytes())
    library = folder / "libpantosim_core.so"
    subprocess.run(["gcc", *CFLAGS, "-o", str(library), str(folder / "core.c"), "-lm"], check=True,
                   capture_output=True, text=True)
    return library


@cache
def _library() -> ctypes.CDLL:
    folder = Path(tempfile.mkdtemp(prefix="pantosim-core-"))
    atexit.register(shutil.rmtree, folder, ignore_errors=True)
    library = ctypes.CDLL(str(compile_core(folder)))
    library.pc_run_steps.restype = ctypes.c_int64
    library.pc_run_steps.argtypes = [ctypes.POINTER(Call), ctypes.POINTER(State), ctypes.POINTER(Out),
                                     ctypes.POINTER(Work), ctypes.c_int64, ctypes.c_int]
    return library


def _pointer(array: np.ndarray, kind, dtype, keep: list, *, written: bool = False):
    """A pointer to ``array``'s data, which must be C-ordered of ``dtype`` (those written in
    place cannot be copied); a copy made here is kept in ``keep`` until the call returns."""
    if array.dtype != dtype or not array.flags.c_contiguous:
        if written:
            raise ValueError(f"an array written in place must be C-contiguous {np.dtype(dtype)}")
        array = np.ascontiguousarray(array, dtype=dtype)
    keep.append(array)
    return array.ctypes.data_as(kind)


def run_steps(coef, modes, chain, rows, loads, structure, state, out) -> int:
    """The numba kernel's step loop in C, on its own arguments (a subset: no moving forces, no
    probes, no support sampling). Writes ``state`` and ``out`` in place; returns −1, or the step
    at which the run diverged."""
    if loads.dofs.shape[1]:
        raise ValueError("the C core does not step moving forces")
    n, n_r = out.gap.shape
    m, d = len(modes.inv_s), len(state.q)
    f64, i64 = np.float64, np.int64
    keep: list = []  # the arrays behind the pointers, alive until the call returns

    def at(array, kind, dtype, written=False):
        return _pointer(array, kind, dtype, keep, written=written)

    call = Call(coef.dt, coef.alpha, coef.beta, coef.gamma, coef.a0, coef.a1, coef.weight,
                modes.phi.shape[0], m, modes.band.shape[1],
                *(at(a, _D, f64) for a in (modes.phi, modes.inv_s, modes.omega2, modes.cmod, modes.band)),
                d, *(at(a, _D, f64) for a in chain),
                n_r, structure.shapes.shape[0],
                *(at(a, _I, i64) for a in (rows.collector, rows.dofs, rows.mode_lo, rows.mode_hi)),
                *(at(a, _D, f64) for a in (rows.stiffness, rows.weights, rows.surface, rows.self_residual,
                                                 loads.pantograph, loads.pantograph_response, structure.shapes,
                                                 structure.h, structure.cross)))
    kernel_state = State(*(at(a, _D, f64, written=True) for a in (state.eta, state.deta, state.ddeta,
                                                                        state.fprev, state.q, state.dq, state.ddq,
                                                                        state.qload_prev)),
                         at(state.active.view(np.uint8), _U, np.uint8, written=True),
                         at(state.solves, _I, i64, written=True))
    outputs = Out(at(out.gap, _D, f64, written=True), at(out.collector, _D, f64, written=True))
    scratch = [np.zeros(m), np.zeros(m), np.zeros(m), np.zeros((max(n_r, 1), m)), np.zeros(d), np.zeros(d),
               np.zeros(d), np.zeros((n_r, n_r)), *(np.zeros(n_r) for _ in range(5)), np.zeros((n_r, n_r + 1))]
    work = Work(*(at(a, _D, f64, written=True) for a in scratch))
    return int(_library().pc_run_steps(ctypes.byref(call), ctypes.byref(kernel_state), ctypes.byref(outputs),
                                       ctypes.byref(work), n, 0))
