"""Export a table for embedded controllers: a C99 library and its data file.

``export_table`` writes ``steptiming.h`` and ``steptiming.c`` (the policy's
rules and the sequential solvers in C, shipped with this package) and
``table.bin``, the table in the little-endian format below, which
``st_open`` validates.

``table.bin``, version 7 (every number little-endian; every section starts
at a multiple of 8 bytes)::

    offset  size  field
    0       8     magic 89 53 54 4C 0D 0A 1A 0A ("\\x89STL\\r\\n\\x1a\\n")
    8       4     u32 format version (7)
    12      4     u32 CRC-32 (zlib's) of bytes 16 to the end
    16      8     u64 file size in bytes
    24      4     u32 state dims: 2 (x, xdot) or 4 (x, xdot, y, ydot)
    28      4     u32 has a t_elapsed axis (0 or 1)
    32      4     u32 has a v_d axis (0 or 1)
    36      4     u32 has the face t_elapsed = T_min (0 or 1)
    40      4     u32 fields: 3 (T_s0, T_s1, p) or 4 (T_s0, T_s1, p_x, p_y)
    44      4     u32 parameters: 15 (LipParams) or 29 (LipParams3D)
    48      48    u64[6] axis sizes: state axes, then t_elapsed, then v_d; 0 unused
    96      8     f64 elapsed tolerance of the grid [s]
    104     64    table_hash, ASCII hex
    168     4     u32 has a touchdown table (0 or 1; 3-D tables on x, xdot, y, ydot)
    172     4     u32 size of the v_y axis (3-D tables), after v_d's; 0 without one
    176     16    u64[2] touchdown axis sizes (xdot_1, ydot_1); 0 without one
    192     8     u64 size of the mu axis, the last; 0 without one
    200           f64[parameters]  LipParams(3D).as_array()
                  f64 z_c [m], the CoM height (a query's mu: a cone of radius mu z_c)
                  f64 mu, the table's own friction (inf: no cone of its own)
                  f64[sum of sizes] the coordinates of every axis, in order
                  f64[points * fields] values, C order, fields last
                  u8[cells] flags (lutgen.Flag bits), zero-padded to 8 bytes
                  with the face: f64[face points * fields] values of the last
                  t_elapsed node, u8[face cells] its flags, zero-padded
                  with a touchdown table: f64[cells] elapsed_from (inf: none),
                  f64[n_x] and f64[n_y] its axes, f64[n_x * n_y * 3] its
                  T_s1, p_x, p_y (C order, fields last), u8[its cells] its
                  flags, zero-padded

Version 1 was the same without the bytes 168 to 191 and the touchdown
sections; versions 2 and 3 had 24 parameters for 3-D tables (not y_L, w_d,
v_y) and no v_y axis; version 4 had 14 and 28 (no cone radius, CONE);
version 5 had no z_c; version 6 had no mu axis nor mu of its own (a
192-byte header).
"""

from __future__ import annotations

import os
import struct
import tempfile
import zlib
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np

from .._errors import StoreError, TableError
from ..table._axes import CONE_COMMAND
from ..table._schema import ELAPSED_TOL
from ..table._store import load_table
from ._constants import c_block, h_block, with_block

__all__ = ["FORMAT_VERSION", "MAGIC", "ExportSummary", "c_sources", "export_table", "table_bytes"]

MAGIC = b"\x89STL\r\n\x1a\n"
#: The ``table.bin`` version written (``ST_FORMAT_VERSION`` in steptiming.h).
FORMAT_VERSION = 7
HEADER_SIZE = 200
_SOURCES = ("steptiming.h", "steptiming.c")


@dataclass(frozen=True)
class ExportSummary:
    """What :func:`export_table` wrote.

    Attributes
    ----------
    files : tuple of Path
        ``steptiming.h``, ``steptiming.c``, ``table.bin``.
    size : int
        Bytes of ``table.bin``.
    crc32 : int
        Its checksum.
    state_dims : int
        2 or 4.
    axes : tuple of str
        The table's axes.
    """

    files: tuple[Path, ...]
    size: int
    crc32: int
    state_dims: int
    axes: tuple[str, ...]

    def line(self) -> str:
        """A one-line report for the command line."""
        return (f"exported a {self.state_dims // 2 + 1}-D table over ({', '.join(self.axes)}): "
                f"{self.files[-1]} ({self.size / 1e6:.1f} MB, crc32 {self.crc32:08x}), "
                f"{self.files[0].name}, {self.files[1].name}")


def _pad(b: bytes) -> bytes:
    return b + bytes(-len(b) % 8)


def table_bytes(path: str | Path) -> tuple[bytes, int, tuple[str, ...]]:
    """The ``table.bin`` of a complete table: ``(bytes, state_dims, axes)``.

    Raises
    ------
    TableError
        Missing, incomplete, unknown-schema or damaged table.
    """
    t = load_table(path)
    names, params, dims = t.axis_names, t.params, t.walker.state_dims
    has_t, has_v, has_vy = "t_elapsed" in names, "v_d" in names, "v_y" in names
    has_mu = CONE_COMMAND in names
    known = (*t.walker.state_axes, "t_elapsed", "v_d", "v_y", CONE_COMMAND)
    unknown = [n for n in names if n not in known]
    if unknown:
        # the C library's lookup() maps a query onto these axes alone
        raise TableError(f"{path}: the C library answers tables over the state axes, "
                         f"t_elapsed, v_d, v_y and mu; this one has {', '.join(unknown)} as well "
                         "(teach steptiming.c's lookup() and st_query() the axis to export it)")
    if t.touchdown is not None and (has_v or has_vy):
        # one touchdown table per command node: the C library's at_bound() reads one
        raise TableError(f"{path}: the table has a touchdown table per command node; the C "
                         "library answers a touchdown table of a table without command axes "
                         "(build it without [touchdown] to export it, or teach "
                         "steptiming.c's at_bound() the command axes)")
    if names != (*t.walker.state_axes, *(("t_elapsed",) if has_t else ()),
                 *(("v_d",) if has_v else ()), *(("v_y",) if has_vy else ()),
                 *((CONE_COMMAND,) if has_mu else ())):
        raise TableError(f"{path}: axes {names} are not in the order a table has")
    values = t.values.astype("<f8", copy=False)
    axes = [a.astype("<f8", copy=False) for a in t.axes]
    has_face = t.has_face
    prm = params.as_array().astype("<f8")
    # z_c and mu after them: a query's mu is a cone of radius mu z_c, and
    # mu is the table's own (not in the layout, whose kernels take the radius)
    body = [prm.tobytes(), np.array([params.z_c, params.mu], "<f8").tobytes(),
            *(a.tobytes() for a in axes), values.tobytes(),
            _pad(t.flag.tobytes())]
    if t.face_flag is not None and has_face:
        body += [np.ascontiguousarray(np.take(values, -1, axis=dims)).tobytes(),
                 _pad(t.face_flag.tobytes())]
    td_sizes = [0, 0]
    if t.touchdown is not None and t.elapsed_from is not None:
        td = t.touchdown
        td_sizes = [td.axes[0].size, td.axes[1].size]
        body += [t.elapsed_from.astype("<f8").tobytes(),
                 *(a.astype("<f8").tobytes() for a in td.axes),
                 np.ascontiguousarray(td.values[..., :3], dtype="<f8").tobytes(),
                 _pad(td.flag.astype(np.uint8).tobytes())]
    payload = b"".join(body)
    # v_y's size and mu's have slots of their own (the header's six are the
    # others')
    mu_size = axes[-1].size if has_mu else 0
    rest_axes = axes[:len(axes) - int(has_mu)]
    vy_size = rest_axes[-1].size if has_vy else 0
    sizes = [a.size for a in rest_axes[:len(rest_axes) - int(has_vy)]]
    sizes += [0] * (6 - len(sizes))
    table_hash = str(t.attrs.get("table_hash", "")).encode("ascii")[:64]
    rest = (struct.pack("<Q5I I 6Q d", HEADER_SIZE + len(payload), dims, int(has_t),
                        int(has_v), int(has_face), len(t.fields), prm.size, *sizes,
                        ELAPSED_TOL if has_t else 0.0)
            + table_hash.ljust(64, b"\0")
            + struct.pack("<II3Q", int(td_sizes[0] > 0), vy_size, *td_sizes, mu_size)
            + payload)
    crc = zlib.crc32(rest)
    data = MAGIC + struct.pack("<II", FORMAT_VERSION, crc) + rest
    assert len(data) == HEADER_SIZE + len(payload)
    return data, dims, names


def export_table(path: str | Path, out: str | Path) -> ExportSummary:
    """Write ``steptiming.h``, ``steptiming.c`` and ``table.bin`` for a table.

    Parameters
    ----------
    path : path
        A complete table (``lutgen generate``), 2-D or 3-D, over the state
        axes and any of ``t_elapsed``, ``v_d``, ``v_y`` and ``mu``, with a
        friction cone of its own or without (a query's ``mu``:
        ``st_query_mu``).
    out : path
        The folder to write to (created if missing). Each file is written
        to a temporary name and renamed, so a crash leaves the old file or
        the new one, never half of one.

    Returns
    -------
    ExportSummary

    Raises
    ------
    TableError
        Missing, incomplete, unknown-schema or damaged table, one with
        another axis or a touchdown table per command node: nothing
        written.
    StoreError
        ``out`` exists and is not a folder, or cannot be written.
    """
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise StoreError(f"--out {out} exists and is not a folder")
    data, dims, names = table_bytes(path)  # before anything is written
    try:
        out.mkdir(parents=True, exist_ok=True)
        files = []
        for name in (*_SOURCES, "table.bin"):
            blob = data if name == "table.bin" else source_text(name).encode()
            fd, tmp = tempfile.mkstemp(dir=out, prefix=f".{name}.")
            try:
                with os.fdopen(fd, "wb") as f:
                    f.write(blob)
                    f.flush()
                    os.fsync(f.fileno())
                os.replace(tmp, out / name)
            except BaseException:
                Path(tmp).unlink(missing_ok=True)
                raise
            files.append(out / name)
    except OSError as exc:
        raise StoreError(f"cannot write to {out}: {exc.strerror or exc}") from None
    return ExportSummary(files=tuple(files), size=len(data), crc32=zlib.crc32(data[16:]),
                         state_dims=dims, axes=names)


def source_text(name: str) -> str:
    """The installed C source ``name`` (``steptiming.h`` or ``.c``) with its
    block of constants written from lutgen's definitions
    (:mod:`lutgen.export._constants`)."""
    text = (resources.files("lutgen.export") / "c" / name).read_text()
    block = (h_block(FORMAT_VERSION) if name.endswith(".h") else c_block(HEADER_SIZE))
    return with_block(text, block)


def c_sources() -> tuple[Path, Path]:
    """The installed ``steptiming.h`` and ``steptiming.c`` (for building in place)."""
    src = resources.files("lutgen.export") / "c"
    h, c = (Path(str(src / n)) for n in _SOURCES)
    if not (h.is_file() and c.is_file()):
        raise StoreError("lutgen's C sources are not installed (lutgen/export/c)")
    return h, c

