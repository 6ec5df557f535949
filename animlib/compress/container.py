"""The byte format of a compressed clip: header, checksum, track layout, ranges, rates, streams.

:func:`~animlib.compress.compress` returns a clip whose :meth:`~CompressedClip.to_bytes` is
this byte string; :func:`~animlib.compress.decompress` reads it back. Everything a decoder
needs is in the bytes, the tracks that never move included (the BVH bone offsets are
constant translations): no skeleton is needed to decode. The bytes also hold a 32-bit hash
of the skeleton's bind pose, so that a decoder given a skeleton can refuse a wrong one.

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

The body, in this order: the hierarchy (per joint ``j`` with parent ``p``, -1 for a root,
the Elias gamma code of :func:`zigzag` ``(j − p − 1)``: 1 bit for a joint that follows its
parent); 2 bits per track (rotation, translation, scale of every joint:
0 identity -- rotation (1, 0, 0, 0), translation 0, scale 1 --, 1 constant, 2 animated);
for each constant rotation the index of its largest component (2 bits; that component is
positive and rebuilt from the unit norm); for each animated track one bit per stored
component (rotations: x, y, z with ``w >= 0`` rebuilt from the norm) -- 1 animated,
0 constant; the rate index of the constant values (6 bits, :data:`STEPS`); the integer codes
of all constant values (the constant tracks' 3 stored components each, then the constant
components of the animated tracks) as :func:`zigzag` values, each an Elias gamma code of its
bit length and its bits below the leading one; per animated component and segment a rate
index (the first component's first one in 6 bits; every other component's first one as the
change from the previous component's, and the changes from segment to segment, Elias gamma
coded after :func:`zigzag`: the quantisation step
``2^(8 − i/2)``, :data:`STEPS`; a value is ``code · step``, so no range is stored) and a
value format (3 bits); then the
integer codes of each component and segment in its format: order 0, 1 or 2 prediction
residuals (heads as a 6-bit length and that many bits) at one fixed width or Golomb-Rice coded
(:mod:`animlib.compress.segments`).

*Cross prediction.* Motion-capture noise is shared by the components of a joint and by
neighbouring joints, so before its residuals are coded, a component and segment may subtract
``round(Σ q_i r_i / 2^8)``: the same-order residuals ``r_i`` of already decoded components in
up to three groups -- the earlier components of the same track, the rotation components of
the nearest ancestor that rotates, and those of the previous joint with that same ancestor
(the left leg for the right one) -- with integer weights ``q_i`` (least squares, Elias gamma
coded after :func:`zigzag`). One bit per non-empty group, after the heads, says whether it
predicts. On the three CMU takes at 24 fps this stores 14 % fewer bytes than the residuals
alone. The arithmetic is exact in int64, so every process decodes the same codes.

Every length read from the header is checked against the length of the data before anything
is allocated, and the checksum is checked before the body is parsed: truncated or damaged
bytes give a :class:`ValueError` that says what is wrong.
"""
from __future__ import annotations

import struct
import zlib

import numpy as np

from animlib.compress.bitio import BitReader, BitWriter
from animlib.compress.entropy import _gamma_bits, integrate_residuals, unzigzag, zigzag

__all__ = ["MAGIC", "VERSION", "MAX_SEGMENT", "HEADER_BYTES", "STEPS", "encode", "unpack",
           "repack", "bind_hash", "const_rate", "rebuild_largest"]

MAGIC = b"ALCZ"
#: version of the byte format written by this library
VERSION = 2
#: largest number of frames per segment the format holds
MAX_SEGMENT = 1024
_HEAD = struct.Struct("<4sBBHIdHHII")
#: bytes before the name: the fixed header and its checksum
HEADER_BYTES = _HEAD.size + 4
_TARGETS = ("rotation", "translation", "scale")
_RATE_BITS, _MODE_BITS, _WIDTH_BITS = 6, 3, 5
#: quantisation step per rate index ``i`` = 0..63: ``2^(8 − i/2)`` in the component's unit
#: (256 … 2^-23.5, half-bit apart); codes are ``round(value / step)`` and a value is
#: ``code · step``, so no range is stored.
STEPS = np.ldexp(np.where(np.arange(64) % 2, np.sqrt(0.5), 1.0), 8 - np.arange(64) // 2)
_MAX_CODE = 1 << 40
#: value formats: (prediction order, Rice coded)
_FORMATS = {0: (0, False), 1: (0, True), 2: (1, False), 3: (1, True), 4: (2, False),
            5: (2, True)}
#: the constant values' quantisation step is the largest of :data:`STEPS` at most
#: ``tolerance · CONST_FRACTION`` (:func:`const_rate`)
CONST_FRACTION = 2.0 ** -6
#: cross prediction from related components: weights in units of 2^-8, at most 2^14
_COEF_FRAC, _COEF_MAX = 8, 1 << 14
#: decoded codes per stored bit a valid stream can hold (rate 0: 5 bits per segment)
_CODES_PER_BIT = 256


def bind_hash(skeleton) -> int:
    """CRC-32 of a skeleton's parents and bind pose (float32), identifying it in the bytes.

    Parameters
    ----------
    skeleton : Skeleton
        Its ``parents`` and ``bind`` pose (rotations sign-normalised to ``w >= 0``) are hashed.

    Returns
    -------
    int
        The unsigned 32-bit CRC.
    """
    b = skeleton.bind
    rot = np.where(b.rotation[..., :1] < 0, -b.rotation, b.rotation)
    parts = [np.asarray(skeleton.parents, np.int32).tobytes()]
    parts += [np.asarray(x, np.float32).tobytes() for x in (b.scale, rot, b.translation)]
    return zlib.crc32(b"".join(parts)) & 0xFFFFFFFF


def const_rate(tolerance: float) -> int:
    """Rate index (:data:`STEPS`) of the constant values for a shell-error ``tolerance``.

    Parameters
    ----------
    tolerance : float
        The shell-error bound (model units); constants are rounded to a step no larger than
        ``tolerance * CONST_FRACTION``.

    Returns
    -------
    int
        An index into :data:`STEPS`, clipped to its range.
    """
    i = int(np.ceil(2 * (8 - np.log2(tolerance * CONST_FRACTION)) - 1e-9))
    return int(np.clip(i, 0, len(STEPS) - 1))


def rebuild_largest(rest: np.ndarray, index: np.ndarray) -> np.ndarray:
    """Unit quaternions from their three smaller components and the index of the largest.

    Parameters
    ----------
    rest : array_like, shape (n, 3)
        The three smaller components, in their order in ``(w, x, y, z)``.
    index : array_like of int, shape (n,)
        Where the largest component goes (0–3); it is taken positive and rebuilt from the unit
        norm (``sqrt(max(1 - |rest|², 0))``).

    Returns
    -------
    ndarray, shape (n, 4)
        Unit quaternions ``(w, x, y, z)``.
    """
    rest = np.asarray(rest, float).reshape(-1, 3)
    big = np.sqrt(np.maximum(1.0 - (rest * rest).sum(-1), 0.0))
    q = np.zeros((len(rest), 4))
    cols = np.arange(4)[None] != np.asarray(index, int)[:, None]
    q[cols] = rest.ravel()
    q[~cols] = big
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def _write_values(w: BitWriter, codes) -> None:
    """Signed integers as :func:`zigzag` values, each an Elias gamma code of its bit length
    then its bits below the leading one (0 costs 1 bit, ``z`` about ``2 log2 log2 z +
    log2 z``)."""
    z = zigzag(np.asarray(codes, np.int64).ravel())
    n = np.frexp(z.astype(float))[1].astype(np.int64)       # bit length (exact below 2^53)
    w.write_gamma(n)
    low = np.maximum(n - 1, 0)
    w.write(z & ((np.int64(1) << low) - 1), low)


def _read_values(r: BitReader, n: int, what: str) -> np.ndarray:
    lengths = r.read_gamma(n, what, limit=6)
    if len(lengths) and lengths.max() > 41:
        raise ValueError(f"data: a constant code beyond 2^41 in {what}: corrupt")
    low = r.read_var(np.maximum(lengths - 1, 0), what).astype(np.int64)
    z = np.where(lengths > 0, (np.int64(1) << np.maximum(lengths - 1, 0)) | low, 0)
    return unzigzag(z)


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


def _cross(sibs, order: int, n: int, use):
    """The residuals ``(m, n)`` of the chosen groups of related components (``sibs``: per
    group a list of their codes in the segment and their ``prev``; ``use``: a flag per
    group) predicted with ``order``, or None if none is chosen."""
    rows = [_residuals(x, order, p)[1] for g, u in zip(sibs, use, strict=True) if u
            for x, p in g]
    return np.stack(rows) if rows and n else None


def _cross_prediction(q: np.ndarray, R: np.ndarray) -> np.ndarray:
    """``round(Σ q_i R_i / 2^6)`` in exact integer arithmetic (encoder and decoder agree)."""
    return (np.asarray(q, np.int64) @ R + (1 << (_COEF_FRAC - 1))) >> _COEF_FRAC


def _cross_coefficients(body: np.ndarray, R: np.ndarray) -> np.ndarray:
    """Least-squares weights of the siblings' residuals predicting ``body``, in 1/64."""
    beta = np.linalg.lstsq(R.T.astype(float), body.astype(float), rcond=None)[0]
    return np.clip(np.round(beta * (1 << _COEF_FRAC)), -_COEF_MAX, _COEF_MAX).astype(np.int64)


def _write_payload(w: BitWriter, x: np.ndarray, fmt: int, prev, sibs=(), cross=0) -> None:
    """The codes ``x (L,)`` of one component and segment in value format ``fmt``; less the
    prediction from the residuals of the related components: ``sibs`` holds their groups
    (:func:`_siblings`), bit ``g`` of ``cross`` says whether group ``g`` predicts
    (:func:`_cross`)."""
    order, rice = _FORMATS[fmt]
    head, body = _residuals(x, order, prev)
    w.write_sized(zigzag(head))
    if len(body):
        use = [bool(cross >> g & 1) for g in range(len(sibs))]
        w.write([int(u) for u, g in zip(use, sibs, strict=True) if g], 1)
        R = _cross(sibs, order, len(body), use)
        if R is not None:
            q = _cross_coefficients(body, R)
            w.write_gamma(zigzag(q))
            body = body - _cross_prediction(q, R)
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


def _bit_length(z) -> np.ndarray:
    return np.frexp(np.asarray(z, float))[1]


def _best_format(x: np.ndarray, prev, sibs=()) -> tuple[int, int]:
    """The value format, and which related groups predict (:func:`_write_payload`), that
    store ``x`` in the fewest bits (the first of equals; sizes counted, not written)."""
    best = (np.inf, 0, 0)
    crosses = [c for c in range(1 << len(sibs))
               if all(g or not c >> i & 1 for i, g in enumerate(sibs))]
    for fmt, (order, rice) in _FORMATS.items():
        if prev is None and len(x) <= order or rice:
            continue
        head, body0 = _residuals(x, order, prev)
        fixed = (6 + _bit_length(zigzag(head))).sum() + _WIDTH_BITS
        n = len(body0)
        rows = np.stack([_residuals(y, order, p)[1] for g in sibs for y, p in g]) \
            if n and any(sibs) else None
        for cross in crosses if n else (0,):
            body, bits = body0, fixed + (sum(1 for g in sibs if g) if n else 0)
            use = [bool(cross >> g & 1) for g in range(len(sibs))]
            pick = [u for u, g in zip(use, sibs, strict=True) for _ in g]
            if any(pick):
                R = rows[np.asarray(pick, bool)]
                q = _cross_coefficients(body, R)
                bits += _gamma_bits(zigzag(q)).sum()
                body = body - _cross_prediction(q, R)
            lo = int(body.min()) if n else 0
            width = _bit_length(body.max() - lo) if n else 0
            size = bits + 6 + _bit_length(zigzag(lo)) + n * width
            best = min(best, (size, fmt, cross))
            med = int(np.round(np.median(body))) if n else 0
            z = zigzag(body - med)
            rice_bits = min(((z >> kk) + 1 + kk).sum() for kk in range(21))
            size = bits + _gamma_bits(zigzag(med)) + rice_bits
            best = min(best, (size, fmt + 1, cross))
    return best[1], best[2]


def _siblings(comps, parents) -> list[tuple[list[int], list[int]]]:
    """Per component, the components that may predict it: the earlier ones of the same
    track (same target and joint), and the rotation components of its joint's parent."""
    rotating = {j for t, j, _ in comps if t == "rotation"}

    def anc(j):
        p = int(parents[j])
        for _ in range(len(parents)):              # the nearest ancestor that rotates
            if p < 0 or p in rotating:
                break
            p = int(parents[p])
        return p
    out = []
    for c, (t, j, _) in enumerate(comps):
        p = anc(j)
        cousins = [k for k in sorted(rotating) if k < j and anc(k) == p]
        q = cousins[-1] if cousins and t == "rotation" else -1
        out.append(([i for i in range(c) if comps[i][:2] == (t, j)],
                    [i for i in range(c) if p >= 0 and comps[i][:2] == ("rotation", p)],
                    [i for i in range(c) if q >= 0 and comps[i][:2] == ("rotation", q)]))
    return out


def _groups(codes, prevs, groups, a, e, s):
    return [[(codes[i, a:e], prevs[i, s]) for i in g] for g in groups]


def _components(kinds, flags) -> list[tuple[str, int, int]]:
    """The animated components ``(target, joint, component)`` in stream order."""
    out = []
    for ti, t in enumerate(_TARGETS):
        aj = np.flatnonzero(np.asarray(kinds)[ti] == 2)
        out += [(t, int(j), int(k) + (1 if t == "rotation" else 0))
                for j, f in zip(aj, np.asarray(flags[t], bool).reshape(-1, 3), strict=True)
                for k in np.flatnonzero(f)]
    return out


def _carried(codes_prev: np.ndarray, step_prev: float, step: float) -> np.ndarray:
    """The last two codes of the previous segment in this segment's step (rounded)."""
    return np.round(codes_prev[-2:] * step_prev / step).astype(np.int64)


def encode(*, n_frames, n_joints, fps, segment, name, skeleton_hash, parents, kinds, const_rate,
           const_index, const_codes, flags, comp_codes, rates, codes) -> bytes:
    """Write a clip's byte string (see the module docstring for the layout).

    Parameters
    ----------
    parents : array_like of int, shape (J,)
        The hierarchy: each joint's parent, -1 for a root.
    kinds : ndarray of int, shape (3, J)
        Per target (rotation, translation, scale) and joint: 0 identity, 1 constant,
        2 animated.
    const_rate : int
        Rate index (:data:`STEPS`) of all constant values: a value is ``code · step``.
    const_index : ndarray of int, shape (c,)
        Per constant rotation (joint order): the index 0..3 of its largest component.
    const_codes : dict of str to ndarray of int (c, 3)
        Codes of the constant tracks in joint order (rotations: the three components other
        than the largest, in order).
    flags : dict of str to ndarray of bool (a, 3)
        Per animated track: which stored components are animated.
    comp_codes : dict of str to ndarray of int (a, 3)
        Codes of the constant components of the animated tracks (others ignored).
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
    parents = np.asarray(parents, np.int64)
    w.write_gamma(zigzag(np.arange(n_joints) - parents - 1))
    w.write(np.asarray(kinds).ravel(), 2)
    w.write(np.asarray(const_index, int).ravel(), 2)
    values = [np.asarray(const_codes[t], np.int64).reshape(-1) for t in _TARGETS]
    for t in _TARGETS:
        f = np.asarray(flags[t], bool).reshape(-1, 3)
        w.write(f.astype(int).ravel(), 1)
        values.append(np.asarray(comp_codes[t], np.int64).reshape(-1, 3)[~f])
    w.write(int(const_rate), _RATE_BITS)
    _write_values(w, np.concatenate(values))
    C, F = len(codes), n_frames
    starts = np.arange(0, F, segment)
    ends = np.append(starts[1:], F)
    S = len(starts)
    formats = np.zeros((C, S), int)
    cross = np.zeros((C, S), int)
    sib = _siblings(_components(kinds, flags), parents)
    prevs = {}
    for c in range(C):
        for s, (a, e) in enumerate(zip(starts, ends, strict=True)):
            prev = None if s == 0 else _carried(codes[c, a - 2:a], STEPS[rates[c, s - 1]],
                                                STEPS[rates[c, s]])
            prevs[c, s] = prev
            formats[c, s], cross[c, s] = _best_format(
                codes[c, a:e], prev, _groups(codes, prevs, sib[c], a, e, s))
    for c in range(C):
        if c == 0:
            w.write(rates[c, 0], _RATE_BITS)
        else:
            w.write_gamma(zigzag([rates[c, 0] - rates[c - 1, 0]]))
        w.write_gamma(zigzag(np.diff(rates[c])))
    w.write(formats.ravel(), _MODE_BITS)
    for c in range(C):
        for s, (a, e) in enumerate(zip(starts, ends, strict=True)):
            _write_payload(w, codes[c, a:e], int(formats[c, s]), prevs[c, s],
                           _groups(codes, prevs, sib[c], a, e, s), int(cross[c, s]))
    body = w.to_bytes()
    nm = name.encode("utf-8")[:65535]
    head = _HEAD.pack(MAGIC, VERSION, 0, int(n_joints), int(n_frames),
                      float(fps), int(segment), len(nm), int(skeleton_hash), len(body))
    crc = zlib.crc32(body, zlib.crc32(nm, zlib.crc32(head))) & 0xFFFFFFFF
    return head + struct.pack("<I", crc) + nm + body


# --------------------------------------------------------------------------- reading

def _read_payload(r: BitReader, L: int, fmt: int, prev, what: str, sibs=()) -> np.ndarray:
    if fmt not in _FORMATS:
        raise ValueError(f"data: unknown value format {fmt} in {what}")
    order, rice = _FORMATS[fmt]
    if prev is None and L <= order:
        raise ValueError(f"data: value format {fmt} impossible for {L} frames in {what}")
    head = unzigzag(r.read_sized(order if prev is None else 0, what))
    n = L - len(head)
    pred = 0
    use = [bool(r.read(1, 1, what)[0]) if g and n else False for g in sibs]
    R = _cross(sibs, order, n, use)
    if R is not None:
        q = unzigzag(r.read_gamma(len(R), what, limit=16))
        if np.abs(q).max() > _COEF_MAX:
            raise ValueError(f"data: a cross-prediction weight beyond ±2^14 in {what}")
        pred = _cross_prediction(q, R)
    if rice:
        k = int(r.read(1, _WIDTH_BITS, what)[0])
        if k > 30:
            raise ValueError(f"data: Rice parameter {k} out of range in {what}")
        med = int(unzigzag(r.read_gamma(1, what))[0])
        body = unzigzag(r.read_rice(n, k, what)) + med + pred
    else:
        width = int(r.read(1, _WIDTH_BITS, what)[0])
        lo = int(unzigzag(r.read_sized(1, what))[0])
        body = r.read(n, width, what).astype(np.int64) + lo + pred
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
        ``n_frames, n_joints, fps, segment, name, skeleton_hash, parents (J,), kinds (3, J)``,
        ``const_rate``, ``const_index`` (c,) of the constant rotations; per target
        ``const_codes`` (c, 3) of the constant tracks in joint order, ``flags`` (a, 3) and
        ``comp_codes`` (a, 3) of the animated tracks; ``comps`` (list of (target,
        joint, component)), ``rates, formats`` (C, S), ``codes`` (C, F) int64.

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
    r._need(J, "the hierarchy")
    parents = np.arange(J) - 1 - unzigzag(r.read_gamma(J, "the hierarchy", limit=17))
    bad = (parents < -1) | (parents >= J) | (parents == np.arange(J))
    if bad.any():
        raise ValueError(f"data: joint {int(np.flatnonzero(bad)[0])} has parent "
                         f"{int(parents[bad][0])}: corrupt hierarchy")
    r._need(6 * J, "the track kinds")
    kinds = r.read(3 * J, 2, "the track kinds").astype(int).reshape(3, J)
    if kinds.max() > 2:
        raise ValueError("data: corrupt track kind (3)")
    n_const = (kinds == 1).sum(axis=1)
    const_index = r.read(int(n_const[0]), 2, "the constant rotations").astype(int)
    flags = {}
    for ti, t in enumerate(_TARGETS):
        n = int((kinds[ti] == 2).sum())
        flags[t] = r.read(3 * n, 1, f"the component flags of {t}").astype(bool).reshape(n, 3)
    comps = _components(kinds, flags)
    c_rate = int(r.read(1, _RATE_BITS, "the rate of the constants")[0])
    n_comp = [int((~flags[t]).sum()) for t in _TARGETS]
    n_values = 3 * int(n_const.sum()) + sum(n_comp)
    r._need(n_values, "the constant values")
    values = _read_values(r, n_values, "the constant values")
    if len(values) and np.abs(values).max() > _MAX_CODE:
        raise ValueError("data: a constant code beyond ±2^40: corrupt")
    const_codes, comp_codes, at = {}, {}, 0
    for ti, t in enumerate(_TARGETS):
        const_codes[t] = values[at:at + 3 * n_const[ti]].reshape(-1, 3)
        at += 3 * n_const[ti]
    for t, n in zip(_TARGETS, n_comp, strict=True):
        comp_codes[t] = np.zeros(flags[t].shape, np.int64)
        comp_codes[t][~flags[t]] = values[at:at + n]
        at += n
    C = len(comps)
    S = -(-F // segment)
    r._need(C * (1 + (S - 1) + S * _MODE_BITS), "the rates")
    if C * F > _CODES_PER_BIT * r.n:
        raise ValueError(f"data: {F} frames of {C} components cannot be held in "
                         f"{r.n} bits: corrupt header")
    rates = np.zeros((C, S), int)
    for c in range(C):
        first = int(r.read(1, _RATE_BITS, "the rates")[0]) if c == 0 else \
            rates[c - 1, 0] + int(unzigzag(r.read_gamma(1, "the rates", limit=7))[0])
        rates[c] = first + np.concatenate([[0], np.cumsum(unzigzag(r.read_gamma(S - 1,
                                                                                 "the rates")))])
        if rates[c].min() < 0 or rates[c].max() >= len(STEPS):
            raise ValueError(f"data: a rate of component {c} outside 0..{len(STEPS) - 1}")
    formats = r.read(C * S, _MODE_BITS, "the value formats").astype(int).reshape(C, S)
    codes = np.zeros((C, F), np.int64)
    starts = np.arange(0, F, segment)
    ends = np.append(starts[1:], F)
    sib = _siblings(comps, parents)
    prevs = {}
    for c in range(C):
        for s, (a, e) in enumerate(zip(starts, ends, strict=True)):
            prev = None if s == 0 else _carried(codes[c, a - 2:a], STEPS[rates[c, s - 1]],
                                                STEPS[rates[c, s]])
            prevs[c, s] = prev
            codes[c, a:e] = _read_payload(r, e - a, int(formats[c, s]), prev,
                                          f"the values of component {c}, segment {s}",
                                          _groups(codes, prevs, sib[c], a, e, s))
    if r.left() >= 8:
        raise ValueError(f"data: {r.left()} bits left after the last stream: corrupt")
    return dict(n_frames=F, n_joints=J, fps=fps, segment=segment, name=name,
                skeleton_hash=skh, parents=parents, kinds=kinds, const_rate=c_rate,
                const_index=const_index, const_codes=const_codes, flags=flags,
                comp_codes=comp_codes, comps=comps, rates=rates, formats=formats, codes=codes)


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
    keys = ("n_frames", "n_joints", "fps", "segment", "name", "skeleton_hash", "parents",
            "kinds",
            "const_rate", "const_index", "const_codes", "flags", "comp_codes", "rates",
            "codes")
    return encode(**{k: parsed[k] for k in keys})
