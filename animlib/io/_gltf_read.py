"""Checked reading of glTF buffers, buffer views and accessors (used by :mod:`animlib.io.gltf`).

Every error is a :class:`ValueError` that names its JSON path (``accessors[3].count``,
``bufferViews[2].byteStride``, ``meshes[0].primitives[0].attributes.NORMAL``), and
every allocation is bounded before it is made:

- an accessor backed by a buffer view reads at most the bytes of that view (its
  ``count × stride`` is checked against the view, the view against its buffer, the
  buffer against the bytes really present);
- an accessor without a buffer view (zeros, possibly with sparse values) may hold at
  most :data:`MAX_UNBACKED_BYTES` bytes: its data is not in the file, so the file
  cannot bound it.
"""
from __future__ import annotations

import base64
import math
from pathlib import Path

import numpy as np

from animlib import quaternion as quat
from animlib.skeleton import _sqt_to_matrix_impl

COMPONENT = {5120: np.int8, 5121: np.uint8, 5122: np.int16, 5123: np.uint16,
             5125: np.uint32, 5126: np.float32}
NCOMP = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT2": 4, "MAT3": 9, "MAT4": 16}

#: Largest accessor (bytes as stored) without a buffer view: 64 MiB of zeros.
MAX_UNBACKED_BYTES = 1 << 26

FLOAT = (5126,)
UINT = (5121, 5123, 5125)
FLOAT_OR_NORMALIZED = (5126, 5120, 5121, 5122, 5123)


def err(msg: str) -> ValueError:
    return ValueError(msg)


def as_int(value, where: str, *, default=None, lo: int = 0, hi: int | None = None) -> int:
    """``value`` as an int in ``lo..hi`` (``default`` when it is missing)."""
    if value is None and default is not None:
        return default
    ok = isinstance(value, (int, np.integer)) and not isinstance(value, bool)
    if isinstance(value, float) and math.isfinite(value) and value.is_integer():
        value, ok = int(value), True
    if not ok:
        raise err(f"{where}: expected an integer, got {value!r}")
    value = int(value)
    if value < lo or (hi is not None and value > hi):
        rng = f">= {lo}" if hi is None else f"in {lo}..{hi}"
        raise err(f"{where}: {value} is not {rng}")
    return value


def index(value, n: int, where: str, what: str) -> int:
    """A valid index into a top-level array of ``n`` items (``what``, e.g. ``"meshes"``)."""
    i = as_int(value, where, lo=-(1 << 62))
    if not 0 <= i < n:
        raise err(f"{where}: {what}[{i}] does not exist (the file has {n} {what})")
    return i


def load_buffers(g, folder: Path, blob: bytes | None) -> list:
    out = []
    root = folder.resolve()
    for i, b in enumerate(g.buffers or []):
        n = as_int(b.byteLength, f"buffers[{i}].byteLength", default=0)
        if b.uri is None:
            if blob is None:
                raise err(f"buffers[{i}]: has no uri and the file has no binary chunk")
            data = blob
        elif not isinstance(b.uri, str):
            raise err(f"buffers[{i}].uri: expected a string, got {b.uri!r}")
        elif b.uri.startswith("data:"):
            try:
                data = base64.b64decode(b.uri.split(",", 1)[1], validate=True)
            except (IndexError, ValueError) as exc:
                raise err(f"buffers[{i}].uri: bad data URI ({exc})") from None
        else:
            from urllib.parse import unquote

            rel = unquote(b.uri)
            try:
                target = (folder / rel).resolve()
            except (OSError, ValueError) as exc:
                raise err(f"buffers[{i}].uri: {b.uri!r} is not a usable path ({exc})") from None
            if Path(rel).is_absolute() or not target.is_relative_to(root):
                raise err(f"buffers[{i}]: uri {b.uri!r} leaves the model's folder {folder}")
            if not target.is_file():
                raise err(f"buffers[{i}]: file {b.uri!r} not found in {folder}")
            if target.stat().st_size < n:
                raise err(f"buffers[{i}]: byteLength is {n} but only "
                          f"{target.stat().st_size} bytes are there (in {b.uri!r})")
            data = target.read_bytes()
        if len(data) < n:
            raise err(f"buffers[{i}]: byteLength is {n} but only {len(data)} bytes are there")
        out.append(memoryview(data)[:n])
    return out


def read_view(g, buffers, view_index, byte_offset, count, dt, nc, what) -> np.ndarray:
    """``count`` elements of ``nc`` components from a buffer view, bounds-checked."""
    views = g.bufferViews or []
    vi = index(view_index, len(views), f"{what}.bufferView", "bufferViews")
    v = views[vi]
    at = f"bufferViews[{vi}]"
    bi = index(v.buffer, len(buffers), f"{at}.buffer", "buffers")
    buf = buffers[bi]
    v_off = as_int(v.byteOffset, f"{at}.byteOffset", default=0)
    v_len = as_int(v.byteLength, f"{at}.byteLength")
    if v_off + v_len > len(buf):
        raise err(f"{at}: bytes {v_off}..{v_off + v_len} run past buffer {bi} "
                  f"({len(buf)} bytes)")
    elem = nc * dt.itemsize
    stride = elem if v.byteStride is None else as_int(v.byteStride, f"{at}.byteStride",
                                                       lo=1, hi=252)
    if stride < elem or stride % dt.itemsize:
        raise err(f"{at}.byteStride: {stride} cannot hold {what}'s elements of {elem} bytes "
                  f"(need >= {elem} and a multiple of {dt.itemsize})")
    off = as_int(byte_offset, f"{what}.byteOffset", default=0)
    need = off + (stride * (count - 1) + elem if count else 0)
    if need > v_len:
        raise err(f"{what}: {count} elements of {elem} bytes (stride {stride}) "
                  f"from offset {off} need {need} bytes but bufferViews[{vi}] has {v_len}")
    start = v_off + off
    if count == 0:
        return np.zeros((0, nc), dtype=dt)
    if stride == elem:
        return np.frombuffer(buf, dtype=dt, count=count * nc, offset=start).reshape(count, nc)
    # interleaved: take each element's bytes out of its stride
    rows = np.frombuffer(buf, dtype=np.uint8, count=need - off, offset=start)
    rows = np.concatenate([rows, np.zeros(count * stride - len(rows), np.uint8)])
    return rows.reshape(count, stride)[:, :elem].copy().view(dt).reshape(count, nc)


def accessor(g, buffers, idx, where: str, types=None, components=None) -> np.ndarray:
    """Read the accessor ``idx`` that ``where`` refers to, as float64 or integers
    ``(count, ncomp)``; ``types`` / ``components`` restrict its type and componentType.

    Sparse accessors are applied on top of their base (the buffer view, or zeros).
    """
    accs = g.accessors or []
    index_ = index(idx, len(accs), where, "accessors")
    a = accs[index_]
    at = f"accessors[{index_}]"
    if a.componentType not in COMPONENT:
        raise err(f"{at}.componentType: unknown componentType {a.componentType!r}")
    if a.type not in NCOMP:
        raise err(f"{at}.type: unknown type {a.type!r}")
    if types is not None and a.type not in types:
        raise err(f"{where}: {at} is {a.type}, expected {' or '.join(types)}")
    if components is not None and a.componentType not in components:
        raise err(f"{where}: {at} has componentType {a.componentType}, expected one of "
                  f"{list(components)}")
    if components is not None and a.componentType != 5126 and 5126 in components \
            and not a.normalized:
        raise err(f"{where}: {at} stores integers that are not normalized")
    dt = np.dtype(COMPONENT[a.componentType]).newbyteorder("<")
    nc = NCOMP[a.type]
    count = as_int(a.count, f"{at}.count")
    sp = getattr(a, "sparse", None)
    if a.bufferView is None:
        if count * nc * dt.itemsize > MAX_UNBACKED_BYTES:
            raise err(f"{at}.count: {count} elements of {nc * dt.itemsize} bytes without a "
                      f"bufferView exceed the limit of {MAX_UNBACKED_BYTES} bytes "
                      "(MAX_UNBACKED_BYTES)")
        arr = np.zeros((count, nc), dtype=dt)
    else:
        arr = read_view(g, buffers, a.bufferView, a.byteOffset, count, dt, nc, at)
    if sp is not None:
        n = as_int(sp.count, f"{at}.sparse.count", lo=1)   # bounded by its views below
        if sp.indices is None or sp.values is None:
            raise err(f"{at}.sparse: needs indices and values")
        it = COMPONENT.get(sp.indices.componentType)
        if it is None or np.dtype(it).kind != "u":
            raise err(f"{at}.sparse.indices.componentType: {sp.indices.componentType!r} is "
                      "not an unsigned integer type")
        idx_ = read_view(g, buffers, sp.indices.bufferView, sp.indices.byteOffset, n,
                         np.dtype(it).newbyteorder("<"), 1,
                         f"{at}.sparse.indices")[:, 0].astype(np.int64)
        val = read_view(g, buffers, sp.values.bufferView, sp.values.byteOffset, n, dt, nc,
                        f"{at}.sparse.values")
        if n and idx_.max() >= count:
            raise err(f"{at}.sparse.indices: index {int(idx_.max())} past count {count}")
        arr = arr.copy()
        arr[idx_] = val
    if a.normalized and dt.kind in "iu":
        info = np.iinfo(dt)
        arr = np.maximum(arr.astype(np.float64) / info.max, -1.0)
    elif dt.kind == "f":
        arr = arr.astype(np.float64)
    if arr.dtype.kind == "f" and not np.all(np.isfinite(arr)):
        raise err(f"{at}: contains non-finite values")
    return arr


def _numbers(value, n: int, where: str, default) -> np.ndarray:
    if value is None:
        return np.asarray(default, dtype=np.float64)
    try:
        a = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise err(f"{where}: expected {n} numbers, got {value!r}") from None
    if a.shape != (n,) or not np.all(np.isfinite(a)):
        raise err(f"{where}: expected {n} finite numbers, got {value!r}")
    return a


def node_matrix(n, k: int) -> np.ndarray:
    """The rest transform of node ``k`` (TRS or matrix), checked."""
    at = f"nodes[{k}]"
    if n.matrix is not None:
        return _numbers(n.matrix, 16, f"{at}.matrix", None).reshape(4, 4).T
    s = _numbers(n.scale, 3, f"{at}.scale", [1, 1, 1])
    r = _numbers(n.rotation, 4, f"{at}.rotation", [0, 0, 0, 1])
    t = _numbers(n.translation, 3, f"{at}.translation", [0, 0, 0])
    if not np.any(r):
        raise err(f"{at}.rotation: the zero quaternion is not a rotation")
    return _sqt_to_matrix_impl(s, quat.normalize(quat.from_xyzw(r)), t)
