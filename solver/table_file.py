"""Reading a table file that may be hostile: bounded, typed, one-line errors.

A table file is an ``.npz`` archive (a zip of ``.npy`` members) holding a JSON header and a few
numeric arrays (format in :mod:`solver.table`). Whatever the file holds, :func:`read_table_file`
either returns the parsed header and arrays or raises a :class:`TableFileError` whose message is
one line naming the file and what is wrong, with the underlying exception kept as ``__cause__``
(as mcap's and rosbags' readers do). It never blocks, never reads without a bound and never
lets a claim in the file decide how much memory is allocated:

- the path is checked with ``stat`` before it is opened: FIFOs, devices (``/dev/zero``),
  sockets and directories are refused; it is then opened non-blocking and checked again on the
  open descriptor (a FIFO swapped in between cannot block);
- the file size, each member's declared size, their total and (for compressed members) the
  compression ratio are bounded before anything is decompressed; a member is read to at most
  its declared size + 1 byte;
- every ``.npy`` header is parsed on its own and its shape x item size must equal the bytes
  the member holds (a header claiming 10^12 poles is refused without allocating); object
  (pickled) arrays are refused;
- the JSON header's nesting depth is measured by a linear scan before ``json.loads`` (no
  RecursionError); NaN/Infinity literals are refused; the header is then checked field by
  field against the schema below (types, lengths, ranges), the error naming the field.

The physical checks that need the built table (stable poles, finite FRF on the band) are
:func:`check_usable`, called by :func:`solver.table.load`.
"""

from __future__ import annotations

import io
import json
import math
import os
import stat
import zipfile
import zlib
from dataclasses import dataclass

import numpy as np

__all__ = [
    "DEFAULT_LIMITS",
    "FORMAT",
    "MAX_FRF_MAGNITUDE",
    "VERSION",
    "TableFileError",
    "TableLimitError",
    "TableLimits",
    "TableSchemaError",
    "TableStabilityError",
    "check_header",
    "check_table_path",
    "check_usable",
    "read_table_file",
]

FORMAT = "ride-comfort-table"
VERSION = 1
#: largest |H| accepted on the table's band: its square (the PSD) stays far from overflow
MAX_FRF_MAGNITUDE = 1e100


class TableFileError(ValueError):
    """The file is not a usable table; the message is one line, the cause is kept."""


class TableLimitError(TableFileError):
    """The file (or a member, or an array it claims) exceeds a size bound of `TableLimits`."""


class TableSchemaError(TableFileError):
    """A header field has the wrong type, length or range (the message names the field)."""


class TableStabilityError(TableFileError):
    """Unstable poles (Re >= 0) or an FRF that is not finite on the table's band."""


@dataclass(frozen=True)
class TableLimits:
    """Bounds applied before reading (bytes unless said otherwise).

    The bundled full-vehicle table is 55 kB (header 25 kB); a 2000-pole, 100-output table is
    about 13 MB, so the defaults leave two orders of magnitude.
    """

    max_file_bytes: int = 1 << 30
    max_member_bytes: int = 1 << 30
    max_total_bytes: int = 2 << 30
    max_header_bytes: int = 16 << 20  # the header member (UTF-32 text, 4 bytes per character)
    max_members: int = 16
    max_ratio: float = 100.0  # uncompressed / compressed, for compressed members > 1 MiB
    max_json_depth: int = 32
    max_poles: int = 20_000
    max_grid: int = 1_000_000
    max_outputs: int = 4096
    max_inputs: int = 64


DEFAULT_LIMITS = TableLimits()

#: arrays each table type holds (besides ``header``)
ARRAYS = {"pole_residue": ("poles", "residues", "direct", "input_positions_m"),
          "tabulated": ("f_hz", "H", "input_positions_m")}
_NDIM = {"poles": 1, "residues": 3, "direct": 3, "f_hz": 1, "H": 3, "input_positions_m": 2}
_AXES = ("x", "y", "z")


def _one_line(text: object, limit: int = 300) -> str:
    s = " ".join(str(text).split())
    return s if len(s) <= limit else s[: limit - 3] + "..."


def _fail(cls: type[TableFileError], path: object, what: str,
          cause: BaseException | None = None) -> TableFileError:
    msg = f"{path}: {what}"
    if cause is not None:
        msg += f" ({type(cause).__name__}: {cause})"
    return cls(_one_line(msg))


# -- the file itself --------------------------------------------------------------------------
def _kind(mode: int) -> str:
    for test, name in ((stat.S_ISDIR, "a directory"), (stat.S_ISFIFO, "a FIFO"),
                       (stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device"),
                       (stat.S_ISSOCK, "a socket")):
        if test(mode):
            return name
    return "not a regular file"


def check_table_path(path: str | os.PathLike, limits: TableLimits | None = None) -> None:
    """Check, by ``stat`` alone (nothing is opened or read), that `path` can be a table file:
    it exists, is a regular file and is not larger than ``limits.max_file_bytes``.

    Raises
    ------
    TableFileError
        (or `TableLimitError`) with a one-line message naming the file and what is wrong.
    """
    path = os.fspath(path)
    limits = limits or DEFAULT_LIMITS
    try:
        st = os.stat(path)
    except OSError as exc:
        raise _fail(TableFileError, path, "cannot read the table file", exc) from exc
    if not stat.S_ISREG(st.st_mode):
        raise _fail(TableFileError, path, f"is {_kind(st.st_mode)}, not a regular file; a table "
                                          f"is an .npz file")
    if st.st_size > limits.max_file_bytes:
        raise _fail(TableLimitError, path, f"file is {st.st_size} bytes, more than the "
                                           f"{limits.max_file_bytes} a table may have")


def _read_regular(path: str, limits: TableLimits) -> bytes:
    check_table_path(path, limits)
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
    except OSError as exc:
        raise _fail(TableFileError, path, "cannot open the table file", exc) from exc
    with os.fdopen(fd, "rb") as fh:
        if not stat.S_ISREG(os.fstat(fh.fileno()).st_mode):  # swapped since the stat
            raise _fail(TableFileError, path, "is not a regular file")
        raw = fh.read(limits.max_file_bytes + 1)
    if len(raw) > limits.max_file_bytes:
        raise _fail(TableLimitError, path, f"file grew beyond {limits.max_file_bytes} bytes "
                                           f"while read")
    return raw


def _members(path: str, raw: bytes, limits: TableLimits) -> dict[str, bytes]:
    """The zip members' bytes, every size bounded before decompression."""
    try:
        zf = zipfile.ZipFile(io.BytesIO(raw))
    except (zipfile.BadZipFile, zipfile.LargeZipFile, EOFError, OSError, ValueError) as exc:
        raise _fail(TableFileError, path, "not an npz archive (truncated or corrupt?)",
                    exc) from exc
    with zf:
        infos = zf.infolist()
        if len(infos) > limits.max_members:
            raise _fail(TableLimitError, path, f"{len(infos)} archive members, at most "
                                               f"{limits.max_members} expected")
        names = [i.filename for i in infos]
        if len(set(names)) != len(names):
            raise _fail(TableFileError, path, "archive has duplicate member names")
        total = 0
        for info in infos:
            size, packed = info.file_size, max(info.compress_size, 1)
            cap = limits.max_header_bytes if info.filename == "header.npy" else \
                limits.max_member_bytes
            if size > cap:
                raise _fail(TableLimitError, path, f"member {info.filename!r} declares {size} "
                                                   f"bytes, more than {cap}")
            if (info.compress_type != zipfile.ZIP_STORED and size > (1 << 20)
                    and size / packed > limits.max_ratio):
                raise _fail(TableLimitError, path, f"member {info.filename!r} expands "
                                                   f"{size / packed:.0f}x (at most "
                                                   f"{limits.max_ratio:g}x): a zip bomb?")
            total += size
        if total > limits.max_total_bytes:
            raise _fail(TableLimitError, path, f"members total {total} bytes, more than "
                                               f"{limits.max_total_bytes}")
        out = {}
        for info in infos:
            try:
                with zf.open(info) as member:
                    data = member.read(info.file_size + 1)
            except (zipfile.BadZipFile, zlib.error, EOFError, OSError, RuntimeError,
                    NotImplementedError, ValueError) as exc:
                raise _fail(TableFileError, path, f"member {info.filename!r} unreadable "
                                                  f"(truncated or corrupt?)", exc) from exc
            if len(data) != info.file_size:
                raise _fail(TableFileError, path, f"member {info.filename!r} holds {len(data)} "
                                                  f"bytes, declares {info.file_size} "
                                                  f"(truncated or corrupt?)")
            out[info.filename] = data
    return out


def _npy(path: str, name: str, data: bytes) -> np.ndarray:
    """One ``.npy`` member: header parsed alone, its claim checked against the bytes held."""
    fp = io.BytesIO(data)
    try:
        version = np.lib.format.read_magic(fp)
        if version == (1, 0):
            shape, fortran, dtype = np.lib.format.read_array_header_1_0(fp)
        elif version in ((2, 0), (3, 0)):
            shape, fortran, dtype = np.lib.format.read_array_header_2_0(fp)
        else:
            raise ValueError(f"npy version {version}")
    except (ValueError, EOFError, SyntaxError, TypeError) as exc:
        raise _fail(TableFileError, path, f"array {name!r}: not a readable .npy member "
                                          f"(truncated or corrupt?)", exc) from exc
    if dtype.hasobject:
        raise _fail(TableFileError, path, f"array {name!r} is an object (pickled) array, "
                                          f"which is never loaded")
    n = math.prod(shape)
    need = n * dtype.itemsize
    have = len(data) - fp.tell()
    if need != have:
        raise _fail(TableLimitError if need > have else TableFileError, path,
                    f"array {name!r} claims shape {list(shape)} ({need} bytes) but the member "
                    f"holds {have} bytes")
    try:
        arr = np.frombuffer(data, dtype=dtype, count=n, offset=fp.tell())
    except (ValueError, TypeError) as exc:
        raise _fail(TableFileError, path, f"array {name!r} unreadable", exc) from exc
    return arr.reshape(shape, order="F" if fortran else "C").copy()


# -- the JSON header --------------------------------------------------------------------------
def _json_depth(text: str) -> int:
    """Deepest nesting of arrays/objects, strings skipped (one pass, no recursion)."""
    depth = deepest = 0
    in_str = escape = False
    for ch in text:
        if in_str:
            if escape:
                escape = False
            elif ch == "\\":
                escape = True
            elif ch == '"':
                in_str = False
        elif ch == '"':
            in_str = True
        elif ch in "[{":
            depth += 1
            deepest = max(deepest, depth)
        elif ch in "]}":
            depth -= 1
    return deepest


def _no_constant(name: str) -> float:
    raise ValueError(f"non-finite number {name} in the header")


def _parse_header(path: str, arr: np.ndarray, limits: TableLimits) -> dict:
    if arr.shape != () or arr.dtype.kind not in "US":
        raise _fail(TableSchemaError, path, f"array 'header' must be one string, got "
                                            f"{arr.dtype} of shape {list(arr.shape)}")
    text = arr[()]
    text = text.decode("utf-8", "replace") if isinstance(text, bytes) else str(text)
    if text.count("[") + text.count("{") > limits.max_json_depth:
        depth = _json_depth(text)
        if depth > limits.max_json_depth:
            raise _fail(TableSchemaError, path, f"header JSON nested {depth} deep (at most "
                                                f"{limits.max_json_depth})")
    try:
        header = json.loads(text, parse_constant=_no_constant)
    except (ValueError, RecursionError) as exc:
        raise _fail(TableSchemaError, path, "header is not valid JSON", exc) from exc
    if not isinstance(header, dict):
        raise _fail(TableSchemaError, path, f"header format is None, expected "
                                            f"{FORMAT!r} (header is a "
                                            f"{type(header).__name__}, not an object)")
    return header


def _show(value: object) -> str:
    return f"{type(value).__name__} {_one_line(repr(value), 60)}"


def _is_int(v: object) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _is_num(v: object) -> bool:
    return (isinstance(v, (int, float)) and not isinstance(v, bool)
            and math.isfinite(float(v)))


def _expect(path: str, ok: bool, field: str, what: str, got: object) -> None:
    if not ok:
        raise _fail(TableSchemaError, path, f"header field {field!r}: expected {what}, got "
                                            f"{_show(got)}")


def _check_output(path: str, k: int, o: object) -> None:
    f = f"outputs[{k}]"
    _expect(path, isinstance(o, dict), f, "an object", o)
    for key in ("name", "quantity", "unit", "location"):
        if key in o:
            _expect(path, isinstance(o[key], str) and o[key] != "", f"{f}.{key}",
                    "a non-empty string", o[key])
    if "axis" in o:
        _expect(path, o["axis"] is None or o["axis"] in _AXES, f"{f}.axis",
                "null or one of x, y, z", o["axis"])
    if "weighting" in o:
        _expect(path, o["weighting"] is None or isinstance(o["weighting"], str),
                f"{f}.weighting", "null or a weighting name", o["weighting"])
    if "factor" in o:
        _expect(path, _is_num(o["factor"]) and o["factor"] >= 0, f"{f}.factor",
                "a finite number >= 0", o["factor"])


def _check_shapes(path: str, kind: str, shapes: dict, limits: TableLimits) -> None:
    cap = {"poles": limits.max_poles, "f_hz": limits.max_grid}
    for key in ARRAYS[kind][:-1]:
        f = f"shapes.{key}"
        s = shapes.get(key)
        _expect(path, isinstance(s, list) and len(s) == _NDIM[key]
                and all(_is_int(d) and d >= 0 for d in s), f,
                f"a list of {_NDIM[key]} non-negative integers", s)
    first = shapes["poles"][0] if kind == "pole_residue" else shapes["f_hz"][0]
    lead = "poles" if kind == "pole_residue" else "f_hz"
    if first > cap[lead]:
        raise _fail(TableLimitError, path, f"header field 'shapes.{lead}': {first} "
                                           f"{'poles' if lead == 'poles' else 'grid points'}, "
                                           f"at most {cap[lead]}")
    n_out, n_in = shapes["residues" if kind == "pole_residue" else "H"][1:]
    if n_out > limits.max_outputs or n_in > limits.max_inputs:
        raise _fail(TableLimitError, path, f"header field 'shapes': {n_out} outputs x {n_in} "
                                           f"inputs, at most {limits.max_outputs} x "
                                           f"{limits.max_inputs}")


def check_header(path: str, header: dict, limits: TableLimits = DEFAULT_LIMITS) -> str:
    """Check the header against the schema; returns the table type. One line per failure."""
    fmt = header.get("format")
    if fmt != FORMAT:
        raise _fail(TableSchemaError, path, f"header format is {_one_line(repr(fmt), 60)}, "
                                            f"expected {FORMAT!r}")
    if header.get("version") != VERSION or not _is_int(header.get("version")):
        raise _fail(TableSchemaError, path, f"unsupported table version "
                                            f"{_one_line(repr(header.get('version')), 60)} "
                                            f"(this software reads version {VERSION})")
    for key in ("type", "inputs", "outputs", "provenance", "shapes"):
        if key not in header:
            raise _fail(TableSchemaError, path, f"header is missing key {key!r}")
    kind = header["type"]
    _expect(path, isinstance(kind, str) and kind in ARRAYS, "type",
            "'pole_residue' or 'tabulated'", kind)
    inputs = header["inputs"]
    _expect(path, isinstance(inputs, list) and 1 <= len(inputs) <= limits.max_inputs
            and all(isinstance(i, str) for i in inputs), "inputs",
            f"a list of 1..{limits.max_inputs} strings", inputs)
    outputs = header["outputs"]
    _expect(path, isinstance(outputs, list) and 1 <= len(outputs) <= limits.max_outputs,
            "outputs", f"a list of 1..{limits.max_outputs} objects", outputs)
    for k, o in enumerate(outputs):
        _check_output(path, k, o)
    _expect(path, isinstance(header["provenance"], dict), "provenance", "an object",
            header["provenance"])
    _expect(path, isinstance(header["shapes"], dict), "shapes", "an object", header["shapes"])
    _check_shapes(path, kind, header["shapes"], limits)
    band = header.get("band_hz")
    _expect(path, band is None or (isinstance(band, list) and len(band) == 2
                                   and all(_is_num(b) for b in band) and 0 <= band[0] < band[1]),
            "band_hz", "null or [lo, hi] with 0 <= lo < hi, Hz", band)
    modes = header.get("modes", [])
    _expect(path, isinstance(modes, list) and all(isinstance(m, dict) for m in modes), "modes",
            "a list of objects", modes)
    fit_poles = header.get("fit_poles")
    _expect(path, fit_poles is None or (_is_int(fit_poles) and 2 <= fit_poles <= 1000),
            "fit_poles", "null or an integer 2..1000", fit_poles)
    fit_tol = header.get("fit_tol", 1e-6)
    _expect(path, _is_num(fit_tol) and 0 < fit_tol < 1, "fit_tol", "a number in (0, 1)",
            fit_tol)
    return kind


def read_table_file(path: str | os.PathLike,
                    limits: TableLimits = DEFAULT_LIMITS) -> tuple[dict, dict[str, np.ndarray]]:
    """The checked header and the arrays of a table file.

    Returns
    -------
    header : dict
        The JSON header, checked by :func:`check_header`.
    arrays : dict
        ``name -> ndarray`` for the arrays of the header's table type, each of the shape the
        header states.

    Raises
    ------
    TableFileError
        (or a subclass) with a one-line message; the cause, if any, is ``__cause__``.
    """
    path = os.fspath(path)
    members = _members(path, _read_regular(path, limits), limits)
    if "header.npy" not in members:
        raise _fail(TableFileError, path, "missing 'header' array; not a ride-comfort table")
    header = _parse_header(path, _npy(path, "header", members["header.npy"]), limits)
    kind = check_header(path, header, limits)
    extra = sorted(set(members) - {"header.npy"} - {f"{k}.npy" for k in ARRAYS[kind]})
    if extra:
        raise _fail(TableFileError, path, f"unexpected archive members {extra}")
    arrays = {}
    for key in ARRAYS[kind]:
        if f"{key}.npy" not in members:
            raise _fail(TableFileError, path, f"missing array {key!r}")
        arr = _npy(path, key, members[f"{key}.npy"])
        if arr.dtype.kind not in "fc" or arr.dtype.itemsize > 16:
            raise _fail(TableSchemaError, path, f"array {key!r} has dtype {arr.dtype}, "
                                                f"expected float or complex")
        want = header["shapes"].get(key)
        if key != "input_positions_m" and list(arr.shape) != want:
            raise _fail(TableFileError, path, f"array {key!r} has shape {list(arr.shape)}, "
                                              f"header says {want}")
        arrays[key] = arr
    return header, arrays


# -- what the built table must satisfy --------------------------------------------------------
def check_usable(path: str, poles: np.ndarray | None, frf, f_hz: np.ndarray,
                 coefficients: tuple[np.ndarray, ...]) -> None:
    """Refuse a table the estimator cannot run on.

    Parameters
    ----------
    path : str
        For the message.
    poles : ndarray or None
        The system's poles (rad/s); every one must have Re < 0 (None: tabulated table).
    frf : callable
        ``frf(f_hz) -> (F, n_out, n_in)``.
    f_hz : ndarray
        The band the table is meant for, Hz (where the FRF is checked).
    coefficients : tuple of ndarray
        Residues, direct terms or tabulated H: each |value| at most `MAX_FRF_MAGNITUDE`.
    """
    if poles is not None:
        bad = poles[~(poles.real < 0)]
        if bad.size:
            raise _fail(TableStabilityError, path,
                        f"{bad.size} unstable pole(s) (Re >= 0), e.g. {bad[0]:.6g} rad/s: its "
                        f"response grows without bound (evolutionary form)")
    for c in coefficients:
        with np.errstate(over="ignore", invalid="ignore"):
            big = float(np.max(np.abs(c), initial=0.0))
        if not big <= MAX_FRF_MAGNITUDE:
            raise _fail(TableStabilityError, path,
                        f"coefficient of magnitude {big:.3g} (at most {MAX_FRF_MAGNITUDE:g}): its "
                        f"square overflows the PSD")
    with np.errstate(all="ignore"):
        h = frf(f_hz)
        top = float(np.max(np.abs(h), initial=0.0))
    if not (np.all(np.isfinite(h)) and top <= MAX_FRF_MAGNITUDE):
        raise _fail(TableStabilityError, path,
                    f"FRF not finite (or |H| > {MAX_FRF_MAGNITUDE:g}) on the table's band "
                    f"{f_hz.min():g}-{f_hz.max():g} Hz (max |H| {top:.3g})")
