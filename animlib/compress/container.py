"""The byte format of a compressed clip: header, checksum, track layout, ranges, rates, streams.

:func:`~animlib.compress.compress` returns a clip whose :meth:`~CompressedClip.to_bytes` is
this byte string; :func:`~animlib.compress.decompress` reads it back. Everything a decoder
needs is in the bytes, except the values of *default* tracks, which equal the skeleton's
bind pose (BVH bone offsets, unit scales): as in ACL, the runtime that plays the clip supplies
its skeleton, and the bytes hold a 32-bit hash of that bind pose to refuse a wrong skeleton.

Layout (little endian)
----------------------
=======  =======  ==============================================================
offset   bytes    field
=======  =======  ==============================================================
0        4        magic ``b"ALCZ"``
4        1        format version (:data:`VERSION`)
5        1        flags (0; reserved)
6        2        joints ``J`` (uint16)
8        4        frames ``F`` (uint32)
12       8        frames per second (float64)
20       2        frames per segment (uint16, 2 .. :data:`MAX_SEGMENT`)
22       2        length of the name in bytes (uint16)
24       4        hash of the skeleton's bind pose (uint32, CRC-32)
28       4        length of the body in bytes (uint32)
32       4        CRC-32 of everything else (header bytes 0..31, name, body)
36       n        the clip's name (UTF-8)
36 + n   ...      the body: one bit stream (:mod:`animlib.compress.bitio`)
=======  =======  ==============================================================

The body, in this order: 2 bits per track (rotation, translation, scale of every joint:
0 default, 1 constant, 2 animated); the constant tracks as float32; for each animated track
one bit per stored component (rotations: x, y, z with ``w >= 0`` rebuilt from the norm) --
1 animated, 0 constant (a float32 follows); per animated component and segment a rate
index (5 bits: the quantisation step ``2^(8 − i)``, :data:`~animlib.compress.SEGMENT_STEPS`;
a value is ``code · step``, so no range is stored) and a value format (3 bits); then the
integer codes of each component and segment in its format: order 0, 1 or 2 prediction
residuals (heads as a 6-bit length and that many bits) at one fixed width or Golomb-Rice coded
(:mod:`animlib.compress.segments`).

Every length read from the header is checked against the length of the data before anything
is allocated, and the checksum is checked before the body is parsed: truncated or damaged
bytes give a :class:`ValueError` that says what is wrong.
"""
from __future__ import annotations

import struct
import zlib

import numpy as np

from animlib.compress.bitio import BitReader, BitWriter
from animlib.compress.entropy import integrate_residuals, unzigzag, zigzag

__all__ = ["MAGIC", "VERSION", "MAX_SEGMENT", "HEADER_BYTES", "encode", "unpack", "repack"]

MAGIC = b"ALCZ"
#: version of the byte format written by this library
VERSION = 1
#: largest number of frames per segment the format holds
MAX_SEGMENT = 1024
_HEAD = struct.Struct("<4sBBHIdHHII")
#: bytes before the name: the fixed header and its checksum
HEADER_BYTES = _HEAD.size + 4
_TARGETS = ("rotation", "translation", "scale")
_DIM = {"rotation": 4, "translation": 3, "scale": 3}
_RATE_BITS, _MODE_BITS, _WIDTH_BITS = 6, 3, 5
#: quantisation step per rate index ``i`` = 0..63: ``2^(8 − i/2)`` in the component's unit
#: (256 … 2^-23.5, half-bit apart); codes are ``round(value / step)`` and a value is
#: ``code · step``, so no range is stored.
STEPS = np.ldexp(np.where(np.arange(64) % 2, np.sqrt(0.5), 1.0), 8 - np.arange(64) // 2)
_MAX_CODE = 1 << 40
#: value formats: (prediction order, Rice coded)
_FORMATS = {0: (0, False), 1: (0, True), 2: (1, False), 3: (1, True), 4: (2, False),
            5: (2, True)}
#: decoded codes per stored bit a valid stream can hold (rate 0: 5 bits per segment)
_CODES_PER_BIT = 256


def bind_hash(skeleton) -> int:
    """CRC-32 of a skeleton's parents and bind pose (float32), identifying it in the bytes."""
    b = skeleton.bind
    rot = np.where(b.rotation[..., :1] < 0, -b.rotation, b.rotation)
    parts = [np.asarray(skeleton.parents, np.int32).tobytes()]
    parts += [np.asarray(x, np.float32).tobytes() for x in (b.scale, rot, b.translation)]
    return zlib.crc32(b"".join(parts)) & 0xFFFFFFFF


# --------------------------------------------------------------------------- writing

def _residuals(x: np.ndarray, order: int, prev) -> tuple[np.ndarray, np.ndarray]:
    """Heads and body of the codes ``x (L,)`` predicted with ``order``: the heads are the
    first ``order`` residuals when there is no previous segment; otherwise the prediction
    continues from ``prev`` (the previous frames' values in this segment's step) and every
    code is a body residual."""
    if prev is None:
        r = x.astype(np.int64).copy()
        for i in range(order):
            r[i + 1:] = np.diff(r[i:])
        return r[:order], r[order:]
    seq = np.concatenate([np.asarray(prev, np.int64)[len(prev) - order:], x])
    for i in range(order):
        seq[i + 1:] = np.diff(seq[i:])
    return seq[:0], seq[order:]


def _write_payload(w: BitWriter, x: np.ndarray, fmt: int, prev) -> None:
    """The codes ``x (L,)`` of one component and segment in value format ``fmt``."""
    order, rice = _FORMATS[fmt]
    head, body = _residuals(x, order, prev)
    w.write_sized(zigzag(head))
    if rice:
        med = int(np.round(np.median(body))) if len(body) else 0
        z = zigzag(body - med)
        k = int(np.argmin([((z >> kk) + 1 + kk).sum() for kk in range(21)]))
        w.write(k, _WIDTH_BITS)
        w.write_gamma(zigzag([med]))
        q = z >> k
        unary = np.ones(int((q + 1).sum()), bool)
        unary[np.cumsum(q + 1) - 1] = False
        w.write_bits(unary)
        w.write(z & ((1 << k) - 1), k)
    else:
        lo = int(body.min()) if len(body) else 0
        width = int(np.ceil(np.log2(body.max() - lo + 1.0))) if len(body) else 0
        w.write(width, _WIDTH_BITS)
        w.write_sized(zigzag([lo]))
        w.write(body - lo, width)


def _best_format(x: np.ndarray, prev) -> int:
    """The value format that stores ``x`` in the fewest bits (the first of equals)."""
    sizes = []
    for fmt, (order, _) in _FORMATS.items():
        if prev is None and len(x) <= order:
            sizes.append(np.inf)
            continue
        t = BitWriter()
        _write_payload(t, x, fmt, prev)
        sizes.append(t.nbits)
    return int(np.argmin(sizes))


def _carried(codes_prev: np.ndarray, step_prev: float, step: float) -> np.ndarray:
    """The last two codes of the previous segment in this segment's step (rounded)."""
    return np.round(codes_prev[-2:] * step_prev / step).astype(np.int64)


def encode(*, n_frames, n_joints, fps, segment, name, skeleton_hash, kinds, constants,
           flags, comp_constants, rates, codes) -> bytes:
    """Write a clip's byte string (see the module docstring for the layout).

    Parameters
    ----------
    kinds : ndarray of int, shape (3, J)
        Per target (rotation, translation, scale) and joint: 0 default, 1 constant, 2 animated.
    constants : dict of str to ndarray (c, D)
        Values of the constant tracks, in joint order.
    flags : dict of str to ndarray of bool (a, 3)
        Per animated track: which stored components are animated.
    comp_constants : dict of str to ndarray (a, 3)
        Values of the constant components of the animated tracks (others ignored).
    rates : ndarray of int, shape (C, S)
        Rate index (:data:`STEPS`) of every component and segment.
    codes : ndarray of int, shape (C, F)
        The integer codes: a value is ``code · STEPS[rate of its segment]``.

    The value format of every component and segment is the smallest of the six.

    Returns
    -------
    bytes
        Header, checksum, name and body.
    """
    w = BitWriter()
    w.write(np.asarray(kinds).ravel(), 2)
    for t in _TARGETS:
        if t in constants and len(constants[t]):
            w.write(np.asarray(constants[t], np.float32).view(np.uint32).ravel(), 32)
    for t in _TARGETS:
        if t not in flags:
            continue
        for f, cv in zip(flags[t], comp_constants[t], strict=True):
            w.write(f.astype(int), 1)
            if (~f).any():
                w.write(np.asarray(cv[~f], np.float32).view(np.uint32), 32)
    C, F = len(codes), n_frames
    starts = np.arange(0, F, segment)
    ends = np.append(starts[1:], F)
    S = len(starts)
    formats = np.zeros((C, S), int)
    prevs = {}
    for c in range(C):
        for s, (a, e) in enumerate(zip(starts, ends, strict=True)):
            prev = None if s == 0 else _carried(codes[c, a - 2:a], STEPS[rates[c, s - 1]],
                                                STEPS[rates[c, s]])
            prevs[c, s] = prev
            formats[c, s] = _best_format(codes[c, a:e], prev)
    for c in range(C):
        w.write(rates[c, 0], _RATE_BITS)
        w.write_gamma(zigzag(np.diff(rates[c])))
    w.write(formats.ravel(), _MODE_BITS)
    for c in range(C):
        for s, (a, e) in enumerate(zip(starts, ends, strict=True)):
            _write_payload(w, codes[c, a:e], int(formats[c, s]), prevs[c, s])
    body = w.to_bytes()
    nm = name.encode("utf-8")[:65535]
    head = _HEAD.pack(MAGIC, VERSION, 0, int(n_joints), int(n_frames),
                      float(fps), int(segment), len(nm), int(skeleton_hash), len(body))
    crc = zlib.crc32(body, zlib.crc32(nm, zlib.crc32(head))) & 0xFFFFFFFF
    return head + struct.pack("<I", crc) + nm + body


# --------------------------------------------------------------------------- reading

def _read_payload(r: BitReader, L: int, fmt: int, prev, what: str) -> np.ndarray:
    if fmt not in _FORMATS:
        raise ValueError(f"data: unknown value format {fmt} in {what}")
    order, rice = _FORMATS[fmt]
    if prev is None and L <= order:
        raise ValueError(f"data: value format {fmt} impossible for {L} frames in {what}")
    head = unzigzag(r.read_sized(order if prev is None else 0, what))
    n = L - len(head)
    if rice:
        k = int(r.read(1, _WIDTH_BITS, what)[0])
        if k > 30:
            raise ValueError(f"data: Rice parameter {k} out of range in {what}")
        med = int(unzigzag(r.read_gamma(1, what))[0])
        body = unzigzag(r.read_rice(n, k, what)) + med
    else:
        width = int(r.read(1, _WIDTH_BITS, what)[0])
        lo = int(unzigzag(r.read_sized(1, what))[0])
        body = r.read(n, width, what).astype(np.int64) + lo
    if prev is None:
        x = integrate_residuals(np.concatenate([head, body]), order)
    else:
        pre = np.asarray(prev, np.int64)[len(prev) - order:].copy()
        for i in range(order):
            pre[i + 1:] = np.diff(pre[i:])
        x = integrate_residuals(np.concatenate([pre, body]), order)[order:]
    if len(x) and np.abs(x).max() > _MAX_CODE:
        raise ValueError(f"data: decoded codes beyond ±2^40 in {what}: corrupt")
    return x


def unpack(data) -> dict:
    """Check and parse a clip's byte string.

    Parameters
    ----------
    data : bytes, bytearray or memoryview
        The byte string of :func:`encode`.

    Returns
    -------
    dict
        ``n_frames, n_joints, fps, segment, name, skeleton_hash, kinds (3, J)``; per target
        ``constants`` (values of the constant tracks in joint order), ``flags`` (a, 3) and
        ``comp_constants`` (a, 3) of the animated tracks; ``comps`` (list of (target,
        joint, component)), ``rates, formats`` (C, S),
        ``codes`` (C, F) int64.

    Raises
    ------
    ValueError
        Naming the problem: not bytes, too short, wrong magic or version, lengths that
        disagree with the data, a checksum mismatch, or a body that does not parse.
    """
    if isinstance(data, memoryview):
        data = data.tobytes()
    if not isinstance(data, (bytes, bytearray)):
        raise ValueError(f"data: expected bytes, got {type(data).__name__}")
    data = bytes(data)
    if len(data) < HEADER_BYTES:
        raise ValueError(f"data: {len(data)} bytes, shorter than the {HEADER_BYTES}-byte header")
    (magic, version, flag, J, F, fps, segment, name_len, skh, body_len) = _HEAD.unpack_from(data)
    if magic != MAGIC:
        raise ValueError(f"data: not an animlib compressed clip (magic {magic!r}, "
                         f"expected {MAGIC!r})")
    if version != VERSION:
        raise ValueError(f"data: format version {version}, this library reads {VERSION}")
    expected = HEADER_BYTES + name_len + body_len
    if expected != len(data):
        raise ValueError(f"data: the header declares {expected} bytes (name {name_len}, body "
                         f"{body_len}) but there are {len(data)}: truncated or corrupt")
    (crc,) = struct.unpack_from("<I", data, _HEAD.size)
    if zlib.crc32(data[HEADER_BYTES:], zlib.crc32(data[:_HEAD.size])) & 0xFFFFFFFF != crc:
        raise ValueError("data: checksum mismatch (CRC-32): the bytes are corrupt")
    if flag != 0 or not np.isfinite(fps) or fps <= 0 or not 2 <= segment <= MAX_SEGMENT \
            or F < 2 or J < 1:
        raise ValueError(f"data: corrupt header (joints {J}, frames {F}, fps {fps}, "
                         f"segment {segment}, flags {flag})")
    try:
        name = data[HEADER_BYTES:HEADER_BYTES + name_len].decode("utf-8")
    except UnicodeDecodeError as e:
        raise ValueError("data: the clip's name is not UTF-8") from e
    r = BitReader(data[HEADER_BYTES + name_len:])
    r._need(6 * J, "the track kinds")
    kinds = r.read(3 * J, 2, "the track kinds").astype(int).reshape(3, J)
    if kinds.max() > 2:
        raise ValueError("data: corrupt track kind (3)")
    constants, flags, comp_constants, comps = {}, {}, {}, []
    for ti, t in enumerate(_TARGETS):
        cj = np.flatnonzero(kinds[ti] == 1)
        raw = r.read(len(cj) * _DIM[t], 32, f"the constant {t} tracks")
        constants[t] = (raw.astype(np.uint32).view(np.float32).astype(float)
                        .reshape(len(cj), _DIM[t]))
        if not np.isfinite(constants[t]).all():
            raise ValueError(f"data: a constant {t} track is not finite: corrupt")
    for ti, t in enumerate(_TARGETS):
        aj = np.flatnonzero(kinds[ti] == 2)
        f_all = np.zeros((len(aj), 3), bool)
        cv_all = np.zeros((len(aj), 3))
        for i, j in enumerate(aj):
            f = r.read(3, 1, f"the component flags of {t} {j}").astype(bool)
            cv = r.read(int((~f).sum()), 32, f"the constant components of {t} {j}")
            cv_all[i, ~f] = cv.astype(np.uint32).view(np.float32)
            if not np.isfinite(cv_all[i]).all():
                raise ValueError(f"data: a constant component of {t} {j} is not finite: corrupt")
            f_all[i] = f
            comps += [(t, int(j), int(k) + (1 if t == "rotation" else 0))
                      for k in np.flatnonzero(f)]
        flags[t] = f_all
        comp_constants[t] = cv_all
    C = len(comps)
    S = -(-F // segment)
    r._need(C * (_RATE_BITS + (S - 1) + S * _MODE_BITS), "the rates")
    if C * F > _CODES_PER_BIT * r.n:
        raise ValueError(f"data: {F} frames of {C} components cannot be held in "
                         f"{r.n} bits: corrupt header")
    rates = np.zeros((C, S), int)
    for c in range(C):
        first = int(r.read(1, _RATE_BITS, "the rates")[0])
        rates[c] = first + np.concatenate([[0], np.cumsum(unzigzag(r.read_gamma(S - 1,
                                                                                 "the rates")))])
        if rates[c].min() < 0 or rates[c].max() >= len(STEPS):
            raise ValueError(f"data: a rate of component {c} outside 0..{len(STEPS) - 1}")
    formats = r.read(C * S, _MODE_BITS, "the value formats").astype(int).reshape(C, S)
    codes = np.zeros((C, F), np.int64)
    starts = np.arange(0, F, segment)
    ends = np.append(starts[1:], F)
    for c in range(C):
        for s, (a, e) in enumerate(zip(starts, ends, strict=True)):
            prev = None if s == 0 else _carried(codes[c, a - 2:a], STEPS[rates[c, s - 1]],
                                                STEPS[rates[c, s]])
            codes[c, a:e] = _read_payload(r, e - a, int(formats[c, s]), prev,
                                          f"the values of component {c}, segment {s}")
    if r.left() >= 8:
        raise ValueError(f"data: {r.left()} bits left after the last stream: corrupt")
    return dict(n_frames=F, n_joints=J, fps=fps, segment=segment, name=name,
                skeleton_hash=skh, kinds=kinds, constants=constants, flags=flags,
                comp_constants=comp_constants, comps=comps, rates=rates, formats=formats,
                codes=codes)


def repack(parsed: dict) -> bytes:
    """The byte string of a parsed clip (:func:`unpack`): ``repack(unpack(b)) == b``.

    Parameters
    ----------
    parsed : dict
        As returned by :func:`unpack`.

    Returns
    -------
    bytes
    """
    keys = ("n_frames", "n_joints", "fps", "segment", "name", "skeleton_hash", "kinds",
            "constants", "flags", "comp_constants", "rates", "codes")
    return encode(**{k: parsed[k] for k in keys})
