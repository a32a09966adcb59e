"""Build the exported C library with the system compiler and call it
through ctypes (tests of ``lutgen export``)."""

from __future__ import annotations

import ctypes
import math
import shutil
import subprocess
from pathlib import Path

import numpy as np

CC = shutil.which("cc") or shutil.which("gcc") or shutil.which("clang")
# every warning an error; C99 exactly; no fused multiply-adds, so that the
# C answers are Policy's bits
CFLAGS = ["-std=c99", "-O2", "-Wall", "-Wextra", "-Wpedantic", "-Werror", "-ffp-contract=off"]


class Plan(ctypes.Structure):
    _fields_ = [("T_s0", ctypes.c_double), ("T_s1", ctypes.c_double),
                ("p_x", ctypes.c_double), ("p_y", ctypes.c_double),
                ("source", ctypes.c_int), ("reason", ctypes.c_int)]


def compile_c(sources: list[Path], out: Path, *extra: str) -> str:
    """Compile with :data:`CFLAGS`; returns the compiler's stderr (empty when
    there was no warning), raises on failure."""
    assert CC is not None, "no C compiler (the README's set-up installs gcc)"
    r = subprocess.run([CC, *CFLAGS, *extra, *map(str, sources), "-o", str(out), "-lm"],
                       capture_output=True, text=True)
    if r.returncode != 0:
        raise RuntimeError(f"{CC} failed:\n{r.stderr}")
    return r.stderr


class CLib:
    """The library of an export folder, loaded through ctypes."""

    def __init__(self, folder: Path, build: Path, *extra: str) -> None:
        so = build / "libsteptiming.so"
        self.warnings = compile_c([folder / "steptiming.c"], so, "-shared", "-fPIC", *extra)
        lib = ctypes.CDLL(str(so))
        lib.st_open.restype = ctypes.c_void_p
        lib.st_open.argtypes = [ctypes.c_char_p]
        lib.st_error.restype = ctypes.c_char_p
        lib.st_state_dims.argtypes = [ctypes.c_void_p]
        lib.st_query.argtypes = [ctypes.c_void_p, ctypes.POINTER(ctypes.c_double),
                                 ctypes.c_double, ctypes.c_double, ctypes.c_int,
                                 ctypes.POINTER(Plan)]
        lib.st_query_cmd.argtypes = [ctypes.c_void_p, ctypes.POINTER(ctypes.c_double),
                                     ctypes.c_double, ctypes.c_double, ctypes.c_double,
                                     ctypes.c_int, ctypes.POINTER(Plan)]
        lib.st_query_mu.argtypes = [ctypes.c_void_p, ctypes.POINTER(ctypes.c_double),
                                    ctypes.c_double, ctypes.c_double, ctypes.c_double,
                                    ctypes.c_double, ctypes.c_int, ctypes.POINTER(Plan)]
        lib.st_close.argtypes = [ctypes.c_void_p]
        lib.st_table_hash.restype = ctypes.c_char_p
        lib.st_table_hash.argtypes = [ctypes.c_void_p]
        self.lib = lib

    def open(self, path: Path | str) -> int | None:
        return self.lib.st_open(str(path).encode())

    def error(self) -> str:
        return self.lib.st_error().decode()

    def query_many(self, table: int, states: np.ndarray, t_elapsed: np.ndarray,
                   v_d: np.ndarray, stance: np.ndarray,
                   v_y: np.ndarray | None = None,
                   mu: np.ndarray | None = None) -> dict[str, np.ndarray]:
        """``st_query`` of every row (t_elapsed < 0: none; v_d NaN: own);
        ``st_query_cmd`` with ``v_y`` (NaN: own); ``st_query_mu`` with ``mu``
        (NaN: none)."""
        n = states.shape[0]
        st = np.ascontiguousarray(states, dtype=np.float64)
        out = {k: np.empty(n) for k in ("T_s0", "T_s1", "p_x", "p_y")}
        src = np.empty(n, dtype=np.int64)
        rsn = np.empty(n, dtype=np.int64)
        plan = Plan()
        ref = ctypes.byref(plan)
        q = self.lib.st_query
        base = st.ctypes.data
        row = st.shape[1] * 8
        dptr = ctypes.POINTER(ctypes.c_double)
        for i in range(n):
            if mu is not None:
                rc = self.lib.st_query_mu(table, ctypes.cast(base + i * row, dptr),
                                          float(t_elapsed[i]), float(v_d[i]),
                                          math.nan if v_y is None else float(v_y[i]),
                                          float(mu[i]), int(stance[i]), ref)
            elif v_y is None:
                rc = q(table, ctypes.cast(base + i * row, dptr), float(t_elapsed[i]),
                       float(v_d[i]), int(stance[i]), ref)
            else:
                rc = self.lib.st_query_cmd(table, ctypes.cast(base + i * row, dptr),
                                           float(t_elapsed[i]), float(v_d[i]), float(v_y[i]),
                                           int(stance[i]), ref)
            assert rc == 0, self.error()
            out["T_s0"][i], out["T_s1"][i] = plan.T_s0, plan.T_s1
            out["p_x"][i], out["p_y"][i] = plan.p_x, plan.p_y
            src[i], rsn[i] = plan.source, plan.reason
        out["source"] = src
        out["reason"] = rsn
        return out
