"""Issue 14 §5: the BVH and glTF loaders on mutated versions of the shipped files.

Each example mutates a shipped file (truncation, byte flips, a changed count or
offset in the text / JSON, huge and negative numbers) and loads it in a forked child
under a memory limit (``RLIMIT_AS``: what it inherited plus 768 MiB) and a time limit
(10 s). The only acceptable outcomes are a ``ValueError`` or a load that passes the
sanity checks below. Examples are derandomized (a fixed seed) so CI is reproducible:
220 in all (80 BVH, 80 RiggedSimple, 60 Fox).
"""
from __future__ import annotations

import json
import re
import shutil
import struct
import tempfile
from pathlib import Path

import numpy as np
from _limited import run_limited
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from animlib import data
from animlib.io import bvh, gltf

BVH = data.path("bvh/02_03.bvh").read_bytes()
RIGGED = data.path("gltf/RiggedSimple/RiggedSimple.gltf")
RIGGED_JSON = json.loads(RIGGED.read_text())
RIGGED_BIN = RIGGED.with_name("RiggedSimple0.bin").read_bytes()
FOX = data.path("gltf/Fox/Fox.glb").read_bytes()

TIMEOUT = 10.0


def _fuzz_settings(n):
    return settings(max_examples=n, derandomize=True, deadline=None, database=None,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])


# ---------------------------------------------------------------- mutations

_HOSTILE_NUMBERS = ["-1", "0", "1", "-2147483648", "4294967295", "4294967296",
                    "9223372036854775807", "1e308", "-1e308", "1e999", "nan", "3.5",
                    "100000000", "-0"]
_HOSTILE_VALUES = [-1, 0, 1, 2, 3, 7, 255, 65535, 2 ** 31 - 1, 2 ** 32, 2 ** 53, 10 ** 9,
                   -(2 ** 31), 1.5, 1e308, -1e308, "x", None, [], {}]


def _mutate_bytes(draw, b: bytes) -> bytes:
    """Truncate, flip some bytes, or both."""
    b = bytearray(b)
    kind = draw(st.sampled_from(["truncate", "flip", "both"]))
    if kind in ("flip", "both"):
        for _ in range(draw(st.integers(1, 8))):
            i = draw(st.integers(0, len(b) - 1))
            b[i] ^= draw(st.integers(1, 255))
    if kind in ("truncate", "both"):
        b = b[:draw(st.integers(0, len(b) - 1))]
    return bytes(b)


_NUMBER = re.compile(rb"-?\d+(?:\.\d+)?(?:[eE][-+]?\d+)?")


def _mutate_numbers(draw, text: bytes) -> bytes:
    """Replace 1–3 numbers of the text by hostile ones or by n ± 1, n × 1000, −n."""
    spans = [m.span() for m in _NUMBER.finditer(text)]
    out = text
    for _ in range(draw(st.integers(1, 3))):
        # bias towards the first part of the file: the header / counts
        lo, hi = spans[draw(st.integers(0, min(len(spans) - 1, 400)))]
        tok = out[lo:hi].decode()
        try:
            n = float(tok)
        except ValueError:
            n = 0.0
        choices = _HOSTILE_NUMBERS + [repr(n + 1), repr(n - 1), repr(n * 1000), repr(-n)]
        if n.is_integer():
            choices += [str(int(n) + 1), str(int(n) - 1), str(int(n) * 1000), str(-int(n))]
        new = draw(st.sampled_from(choices)).encode()
        out = out[:lo] + new + out[hi:]
        spans = [m.span() for m in _NUMBER.finditer(out)]
    return out


def _leaves(obj, path=()):
    if isinstance(obj, dict):
        for k, v in obj.items():
            yield from _leaves(v, path + (k,))
    elif isinstance(obj, list) and not (obj and all(isinstance(x, float) for x in obj)):
        for i, v in enumerate(obj):
            yield from _leaves(v, path + (i,))
    else:
        yield path, obj


def _mutate_json(draw, g: dict) -> dict:
    """Set 1–3 leaves (counts, offsets, indices, strides, …) to hostile values."""
    g = json.loads(json.dumps(g))
    for _ in range(draw(st.integers(1, 3))):
        leaves = [p for p, v in _leaves(g) if p and p[0] not in ("asset", "materials")]
        path = draw(st.sampled_from(leaves))
        cur = g
        for k in path[:-1]:
            cur = cur[k]
        old = cur[path[-1]]
        vals = list(_HOSTILE_VALUES)
        if isinstance(old, int) and not isinstance(old, bool):
            vals += [old + 1, old - 1, old * 1000, -old, old + 4, old * 2 ** 20]
        cur[path[-1]] = draw(st.sampled_from(vals))
    return g


def _glb_parts(b: bytes):
    n_json = struct.unpack_from("<I", b, 12)[0]
    js = b[20:20 + n_json]
    rest = b[20 + n_json:]
    return js, rest


def _glb_build(js: bytes, rest: bytes) -> bytes:
    js = js + b" " * (-len(js) % 4)
    body = struct.pack("<II", len(js), 0x4E4F534A) + js + rest
    return struct.pack("<III", 0x46546C67, 2, 12 + len(body)) + body


# ---------------------------------------------------------------- the checks (in the child)

def _finite(*arrays):
    return all(np.all(np.isfinite(np.asarray(a, dtype=float))) for a in arrays)


def _load_bvh(raw: bytes):
    try:
        m = bvh.loads(raw, source="fuzz.bvh")
    except ValueError as exc:
        return ("ValueError", str(exc)[:300])
    p = m.pose
    ok = (p.rotation.shape[-2] == m.skeleton.n_joints and _finite(p.rotation, p.translation)
          and np.allclose(np.linalg.norm(p.rotation, axis=-1), 1.0) and m.frame_time > 0)
    return ("loaded", bool(ok))


def _load_gltf(path: str):
    try:
        m = gltf.load(path)
    except ValueError as exc:
        return ("ValueError", str(exc)[:300])
    me = m.mesh
    ok = (_finite(me.vertices, me.normals, me.weights, m.inverse_bind)
          and np.allclose(me.weights.sum(-1), 1.0)
          and (me.faces.size == 0 or (me.faces.min() >= 0 and me.faces.max() < len(me.vertices)))
          and np.all(me.joints < len(m.joints)) and np.all(me.joints >= 0)
          and all(-1 <= p < i for i, p in enumerate(m.skeleton.parents)))
    for name, clip in m.clips.items():
        pose = m.sample(name, np.array([0.0, clip.duration / 2, clip.duration]))
        ok = ok and _finite(pose.rotation, pose.translation, pose.scale)
    return ("loaded", bool(ok))


def _check(out):
    assert out[0] == "ok", f"the loader did not end with a ValueError or a load: {out}"
    kind, detail = out[1]
    assert kind == "ValueError" or (kind == "loaded" and detail is True), out


# ---------------------------------------------------------------- the tests

@st.composite
def bvh_inputs(draw):
    if draw(st.booleans()):
        return _mutate_numbers(draw, BVH)
    return _mutate_bytes(draw, BVH)


@_fuzz_settings(80)
@given(raw=bvh_inputs())
def test_fuzz_bvh(raw):
    _check(run_limited(_load_bvh, raw, timeout=TIMEOUT))


@st.composite
def rigged_inputs(draw):
    kind = draw(st.sampled_from(["json", "json", "text", "text-bytes", "bin"]))
    text, binary = json.dumps(RIGGED_JSON, indent=1).encode(), RIGGED_BIN
    if kind == "json":
        text = json.dumps(_mutate_json(draw, RIGGED_JSON), indent=1).encode()
    elif kind == "text":
        text = _mutate_numbers(draw, text)
    elif kind == "text-bytes":
        text = _mutate_bytes(draw, text)
    else:
        binary = _mutate_bytes(draw, binary)
    return text, binary


def _in_tmp(files: dict, fn):
    d = Path(tempfile.mkdtemp(prefix="animlib-fuzz-"))
    try:
        for name, content in files.items():
            (d / name).write_bytes(content)
        return fn(d)
    finally:
        shutil.rmtree(d, ignore_errors=True)


@_fuzz_settings(80)
@given(inp=rigged_inputs())
def test_fuzz_gltf_rigged_simple(inp):
    text, binary = inp
    _in_tmp({"m.gltf": text, "RiggedSimple0.bin": binary},
            lambda d: _check(run_limited(_load_gltf, str(d / "m.gltf"), timeout=TIMEOUT)))


@st.composite
def fox_inputs(draw):
    js, rest = _glb_parts(FOX)
    kind = draw(st.sampled_from(["json", "json", "bytes"]))
    if kind == "bytes":
        return _mutate_bytes(draw, FOX)
    g = json.loads(js)
    return _glb_build(json.dumps(_mutate_json(draw, g)).encode(), rest)


@_fuzz_settings(60)
@given(raw=fox_inputs())
def test_fuzz_gltf_fox(raw):
    _in_tmp({"m.glb": raw},
            lambda d: _check(run_limited(_load_gltf, str(d / "m.glb"), timeout=TIMEOUT)))


def test_fuzz_inputs_unmutated_load():
    """The harness itself: the shipped files load and pass the sanity checks."""
    _check(run_limited(_load_bvh, BVH))
    _check(run_limited(_load_gltf, str(RIGGED)))
    _check(run_limited(_load_gltf, str(data.path("gltf/Fox/Fox.glb"))))
    _check(run_limited(_load_gltf, str(_glb_round_trip_path())))


def _glb_round_trip_path():
    js, rest = _glb_parts(FOX)
    d = Path(tempfile.mkdtemp(prefix="animlib-fuzz-"))
    p = d / "fox.glb"
    p.write_bytes(_glb_build(js, rest))
    return p
