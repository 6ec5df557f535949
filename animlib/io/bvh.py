"""Biovision Hierarchy (BVH) motion-capture files: :func:`load` and :func:`save`.

A BVH file has a ``HIERARCHY`` part — nested ``ROOT`` / ``JOINT`` blocks, each
with an ``OFFSET`` from its parent and a ``CHANNELS`` list, and ``End Site``
leaves — followed by a ``MOTION`` part: ``Frames: N``, ``Frame Time: dt`` and
``N`` lines of channel values (positions in the file's length unit, rotations
in degrees).

Conventions used here
---------------------
- A joint's local transform is ``T(offset + position) · R`` where ``position``
  collects its ``Xposition/Yposition/Zposition`` channels (zero when absent).
- Rotation channels compose **in the order they are listed**, as intrinsic
  rotations: ``CHANNELS 3 Zrotation Xrotation Yrotation`` is
  ``R = Rz · Rx · Ry`` (acting on column vectors). Any order and any subset of
  the three axes is accepted, as is a joint with no channels.
- End sites are not joints of the returned skeleton; their offsets are kept in
  :attr:`animlib.motion.Motion.end_sites` (written back by :func:`save`, and shown by
  ``world_positions(end_sites=True)``).
- Memory is bounded by the file's real size: the declared frame count is checked
  against the data, never used to allocate.

Errors in the file raise :class:`ValueError` with the file name and the line
number: a truncated hierarchy, an unknown keyword or channel, a non-number, a
data line with the wrong channel count, a frame count that disagrees with the
data.
"""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from animlib import quaternion as quat
from animlib._atomic import write_text
from animlib._validate import as_float_array
from animlib.motion import Motion
from animlib.skeleton import Pose, Skeleton

__all__ = ["load", "loads", "save", "dumps", "from_channels", "channel_data",
           "default_channels", "BVHError"]

_POS = {"Xposition": 0, "Yposition": 1, "Zposition": 2}
_ROT = {"Xrotation": 0, "Yrotation": 1, "Zrotation": 2}


class BVHError(ValueError):
    """A malformed BVH file (a :class:`ValueError` carrying the line number)."""

    def __init__(self, source: str, line: int | None, message: str):
        where = f"{source}, line {line}" if line is not None else source
        super().__init__(f"{where}: {message}")
        self.line = line


def from_channels(skeleton: Skeleton, channels, data, frame_time: float, *, end_sites=None,
                  name: str = "") -> Motion:
    """A :class:`~animlib.motion.Motion` from BVH channel values (the file's numbers).

    Parameters
    ----------
    skeleton : Skeleton
        ``J`` joints; the bind translations are the joints' offsets.
    channels : sequence of tuple of str, length J
        Each joint's channel names (``Xposition`` … ``Zrotation``), in order.
    data : array_like, shape (F, C)
        Channel values per frame (length unit, degrees), ``C`` the total
        number of channels.
    frame_time : float
        Seconds per frame.
    end_sites : dict of int to array_like (3,), optional
        End-site offsets keyed by their parent joint.
    name : str, keyword-only

    Returns
    -------
    Motion
        With the channel layout kept in ``channels`` (for :func:`save`).

    See Also
    --------
    channel_data : the inverse, channel values of a motion.
    """
    data = as_float_array(data, "data")
    channels = tuple(tuple(c) for c in channels)
    n = sum(len(c) for c in channels)
    if data.ndim != 2 or data.shape[1] != n:
        raise ValueError(f"data: expected shape (F, {n}) for the channels, got {data.shape}")
    if len(channels) != skeleton.n_joints:
        raise ValueError(f"channels: expected {skeleton.n_joints} joint entries, "
                         f"got {len(channels)}")
    pose = _channels_to_pose(skeleton, channels, data)
    return Motion(skeleton, pose, frame_time, dict(end_sites or {}), name, channels)


def default_channels(n_joints: int) -> tuple:
    """The channel layout :func:`save` writes when a motion has none.

    Parameters
    ----------
    n_joints : int

    Returns
    -------
    tuple of tuple of str, length ``n_joints``
        ``Xposition Yposition Zposition Zrotation Xrotation Yrotation`` for
        the root, ``Zrotation Xrotation Yrotation`` for every other joint.

    See Also
    --------
    channel_data, save
    """
    rot = ("Zrotation", "Xrotation", "Yrotation")
    return (tuple(_POS) + rot,) + (rot,) * (int(n_joints) - 1)


def channel_data(motion: Motion, channels=None) -> np.ndarray:
    """The BVH channel values of a motion's poses (what :func:`save` writes).

    Parameters
    ----------
    motion : Motion
    channels : sequence of tuple of str, optional
        Per joint; default ``motion.channels``, else :func:`default_channels`.
        Joint translations not covered by position channels must equal the
        skeleton's bind offsets; every scale must be one.

    Returns
    -------
    ndarray, shape (F, C)
        Positions (length unit) and Euler angles (degrees, unwrapped along
        time) in the order of the channels.

    Raises
    ------
    ValueError
        If the poses cannot be stored in these channels (a scale, a
        translation without a position channel, a rotation without three
        rotation channels).

    See Also
    --------
    from_channels
    """
    if not isinstance(motion, Motion):
        raise ValueError(f"motion: expected a Motion, got {type(motion).__name__}")
    skeleton, pose = motion.skeleton, motion.pose
    J = skeleton.n_joints
    if channels is None:
        channels = motion.channels if motion.channels is not None else default_channels(J)
    channels = tuple(tuple(c) for c in channels)
    if len(channels) != J:
        raise ValueError(f"channels: expected {J} joint entries, got {len(channels)}")
    if not np.allclose(pose.scale, 1.0, atol=1e-9):
        raise ValueError("pose: BVH cannot store scale; every scale must be 1")
    offset = skeleton.bind.translation
    cols = []
    q = quat.align_signs(pose.rotation, axis=0)
    for j, chans in enumerate(channels):
        rot_axes = "".join("xyz"[_ROT[c]] for c in chans if c in _ROT)
        pos = pose.translation[:, j] - offset[j]
        has_pos = [c for c in chans if c in _POS]
        missing = [a for a in range(3) if "XYZ"[a] + "position" not in has_pos]
        if missing and not np.allclose(pos[:, missing], 0.0, atol=1e-9):
            raise ValueError(f"pose: joint {skeleton.names[j]!r} is translated away from its "
                             "offset but has no position channel for it")
        eul = np.zeros((pose.shape[0], 3))
        if len(rot_axes) == 3:
            eul = quat.to_euler(q[:, j], order=rot_axes)
            eul = _unwrap_degrees(np.degrees(eul))
        elif rot_axes:
            raise ValueError(f"channels: joint {skeleton.names[j]!r} needs three rotation "
                             "channels to store an arbitrary rotation")
        elif not np.allclose(np.abs(q[:, j, 0]), 1.0, atol=1e-9):
            raise ValueError(f"pose: joint {skeleton.names[j]!r} rotates but has no "
                             "rotation channels")
        r = 0
        for c in chans:
            if c in _POS:
                cols.append(pos[:, _POS[c]])
            elif c in _ROT:
                cols.append(eul[:, r])
                r += 1
            else:
                raise ValueError(f"channels: unknown channel {c!r} for joint "
                                 f"{skeleton.names[j]!r}")
    data = np.stack(cols, axis=1) if cols else np.zeros((pose.shape[0], 0))
    return data


def _unwrap_degrees(a: np.ndarray) -> np.ndarray:
    """Remove 360° jumps along the time axis (keeps curves continuous)."""
    return np.degrees(np.unwrap(np.radians(a), axis=0))


# --------------------------------------------------------------------------- channels → pose

def _channels_to_pose(skeleton: Skeleton, channels, data: np.ndarray) -> Pose:
    """Vectorised over frames and joints: gather the channel columns into SQT."""
    F = data.shape[0]
    J = skeleton.n_joints
    # position columns (F, J, 3) and up to three rotation slots per joint
    pos_col = -np.ones((J, 3), dtype=np.int64)
    rot_col = -np.ones((J, 3), dtype=np.int64)
    rot_axis = np.zeros((J, 3), dtype=np.int64)
    c = 0
    for j, chans in enumerate(channels):  # over joints of the header, not frames
        r = 0
        for name in chans:
            if name in _POS:
                pos_col[j, _POS[name]] = c
            else:
                if r >= 3:
                    raise ValueError(f"channels: joint {skeleton.names[j]!r} has more than "
                                     "three rotation channels")
                rot_col[j, r] = c
                rot_axis[j, r] = _ROT[name]
                r += 1
            c += 1
    padded = np.concatenate([data, np.zeros((F, 1))], axis=1)  # column -1 reads 0
    pos = padded[:, pos_col]                                     # (F, J, 3)
    ang = np.radians(padded[:, rot_col])                         # (F, J, 3); missing -> 0
    # one elementary rotation per slot, about the slot's coordinate axis
    q = quat.from_axis_angle(np.eye(3)[rot_axis], ang)           # (F, J, 3, 4)
    rot = quat.mul(quat.mul(q[..., 0, :], q[..., 1, :]), q[..., 2, :])
    trans = skeleton.bind.translation + pos
    return Pose(np.ones((F, J, 3)), rot, trans)


# --------------------------------------------------------------------------- parser

def _tokens(lines, first_line: int):
    """(token, line number) pairs of the header lines."""
    out = []
    for k, line in enumerate(lines):
        for tok in line.replace("{", " { ").replace("}", " } ").split():
            out.append((tok, first_line + k))
    return out


def _parse_float(tok, line, source, what):
    try:
        v = float(tok)
    except ValueError:
        raise BVHError(source, line, f"{what}: {tok!r} is not a number") from None
    if not np.isfinite(v):
        raise BVHError(source, line, f"{what}: non-finite value {tok!r}")
    return v


def _parse_hierarchy(toks, source):
    names, parents, offsets, channels, end_sites = [], [], [], [], {}
    pos = 0
    n = len(toks)

    def take(expect=None):
        nonlocal pos
        if pos >= n:
            last = toks[-1][1] if toks else 1
            want = f" (expected {expect!r})" if expect else ""
            raise BVHError(source, last, f"file ends inside the HIERARCHY{want}")
        tok, line = toks[pos]
        pos += 1
        if expect is not None and tok != expect:
            raise BVHError(source, line, f"expected {expect!r}, found {tok!r}")
        return tok, line

    def offset():
        _, line = take("OFFSET")
        return [_parse_float(take()[0], line, source, "OFFSET") for _ in range(3)]

    stack = []  # parent indices of open blocks (-2 marks an End Site)
    tok, line = take()
    if tok != "HIERARCHY":
        raise BVHError(source, line, f"expected 'HIERARCHY' at the start, found {tok!r}")
    tok, line = take()
    if tok != "ROOT":
        raise BVHError(source, line, f"expected 'ROOT', found {tok!r}")
    while True:
        # here tok is ROOT / JOINT / End, at `line`
        if tok in ("ROOT", "JOINT"):
            name, nline = take()
            if name in ("{", "}"):
                raise BVHError(source, nline, f"{tok} without a name")
            if name in names:
                raise BVHError(source, nline, f"duplicate joint name {name!r}")
            take("{")
            parent = stack[-1] if stack else -1
            j = len(names)
            names.append(name)
            parents.append(parent)
            offsets.append(offset())
            chans = ()
            if pos < n and toks[pos][0] == "CHANNELS":
                _, cline = take()
                cnt_tok, _ = take()
                try:
                    cnt = int(cnt_tok)
                except ValueError:
                    raise BVHError(source, cline, f"CHANNELS: {cnt_tok!r} is not a count") from None
                if not 0 <= cnt <= 6:
                    raise BVHError(source, cline, f"CHANNELS: count {cnt} is not in 0..6")
                lst = []
                for _ in range(cnt):
                    c, l2 = take()
                    if c not in _POS and c not in _ROT:
                        raise BVHError(source, l2, f"CHANNELS: unknown channel {c!r} "
                                       f"(joint {name!r} declares {cnt} channels)")
                    if c in lst:
                        raise BVHError(source, l2, f"CHANNELS: channel {c!r} repeated")
                    lst.append(c)
                chans = tuple(lst)
            channels.append(chans)
            stack.append(j)
        elif tok == "End":
            _, l2 = take("Site")
            take("{")
            if not stack:
                raise BVHError(source, l2, "End Site outside a joint")
            end_sites[stack[-1]] = np.array(offset())
            take("}")
        elif tok == "}":
            if not stack:
                raise BVHError(source, line, "unbalanced '}'")
            stack.pop()
            if not stack:
                break
        else:
            raise BVHError(source, line, f"unexpected {tok!r} in the HIERARCHY")
        tok, line = take()
        if tok == "ROOT":
            raise BVHError(source, line, "a second ROOT is not supported")
    if pos != n:
        tok, line = toks[pos]
        raise BVHError(source, line, f"unexpected {tok!r} after the root's closing brace")
    return names, parents, np.array(offsets, dtype=float).reshape(-1, 3), channels, end_sites


def _token_counts(buf: bytes) -> tuple[np.ndarray, int]:
    """Number of whitespace-separated tokens on each line of ``buf`` (vectorised)."""
    b = np.frombuffer(buf, dtype=np.uint8)
    nl = b == 10
    n_lines = int(nl.sum()) + (0 if len(b) == 0 or b[-1] == 10 else 1)
    if len(b) == 0:
        return np.zeros(0, dtype=np.int64), 0
    ws = nl | (b == 32) | (b == 9) | (b == 13)
    start = np.flatnonzero(~ws[1:] & ws[:-1]) + 1      # a token starts after whitespace
    if not ws[0]:
        start = np.concatenate([[0], start])
    line_of = np.searchsorted(np.flatnonzero(nl), start)  # newlines before each token
    return np.bincount(line_of, minlength=n_lines), n_lines


def loads(text: str | bytes, *, source: str = "<string>", length_scale: float = 1.0) -> Motion:
    """Parse BVH text (see :func:`load`).

    Parameters
    ----------
    text : str or bytes
        The file's contents.
    source : str, keyword-only
        Name used in error messages (and, but for ``"<string>"``, the take's name).
    length_scale : float, keyword-only
        As :func:`load`.

    Returns
    -------
    animlib.motion.Motion

    See Also
    --------
    load, dumps
    """
    raw = text.encode() if isinstance(text, str) else bytes(text)
    lines_end = raw.find(b"MOTION")
    # find the MOTION keyword on its own line
    header_text = None
    while lines_end >= 0:
        before = raw[:lines_end]
        line_start = before.rfind(b"\n") + 1
        if raw[line_start:lines_end].strip() == b"":
            header_text = before
            break
        lines_end = raw.find(b"MOTION", lines_end + 6)
    if header_text is None:
        # report a broken hierarchy first, then the missing MOTION section
        text_all = raw.decode("utf-8", "replace")
        _parse_hierarchy(_tokens(text_all.split("\n"), 1), source)
        n = raw.count(b"\n") + 1
        raise BVHError(source, n, "no MOTION section (file truncated?)")
    try:
        header = header_text.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise BVHError(source, None, f"not a text file ({exc})") from None
    hlines = header.split("\n")
    toks = _tokens(hlines, 1)
    names, parents, offsets, channels, end_sites = _parse_hierarchy(toks, source)
    motion_line = len(hlines)
    rest = raw[lines_end + len(b"MOTION"):]
    # the next two non-blank lines: "Frames: N" and "Frame Time: dt"; line k of
    # `rest` is file line motion_line + k (k = 0 is the rest of the MOTION line)
    meta = {}
    cursor, k = 0, 0
    for key in ("Frames:", "Frame Time:"):
        while True:
            if cursor > len(rest):
                raise BVHError(source, motion_line + k - 1, f"file ends before {key!r}")
            nxt = rest.find(b"\n", cursor)
            end = len(rest) if nxt < 0 else nxt
            line = rest[cursor:end].decode("utf-8", "replace").strip()
            cursor, k = end + 1, k + 1
            if line:
                break
        line_no = motion_line + k - 1
        if not line.startswith(key):
            raise BVHError(source, line_no, f"expected {key!r}, found {line[:40]!r}")
        meta[key] = (line[len(key):].strip(), line_no)
    try:
        n_declared = int(meta["Frames:"][0])
    except ValueError:
        raise BVHError(source, meta["Frames:"][1],
                       f"Frames: {meta['Frames:'][0]!r} is not an integer") from None
    if n_declared < 0:
        raise BVHError(source, meta["Frames:"][1], f"Frames: negative count {n_declared}")
    frame_time = _parse_float(meta["Frame Time:"][0], meta["Frame Time:"][1], source, "Frame Time")
    if frame_time <= 0:
        raise BVHError(source, meta["Frame Time:"][1], f"Frame Time: {frame_time} is not positive")
    first_data_line = line_no + 1
    body = rest[cursor:] if cursor <= len(rest) else b""
    C = sum(len(c) for c in channels)
    counts, n_lines = _token_counts(body)
    nonempty = np.flatnonzero(counts > 0)
    wrong = nonempty[counts[nonempty] != C]
    if len(wrong):
        k = int(wrong[0])
        last = k == nonempty[-1]
        hint = " (truncated file?)" if last and counts[k] < C else ""
        raise BVHError(source, first_data_line + k,
                       f"frame has {int(counts[k])} values, expected {C} (one per channel){hint}")
    n_found = len(nonempty)
    if n_found != n_declared:
        where = first_data_line + (int(nonempty[-1]) if n_found else 0)
        raise BVHError(source, meta["Frames:"][1] if n_found > n_declared else where,
                       f"Frames: {n_declared} declared but the file has {n_found} data lines"
                       + (" (truncated file?)" if n_found < n_declared else ""))
    values = _parse_numbers(body, n_found * C)
    if values is None:  # slow path only to name the offending line
        _raise_bad_number(body, first_data_line, source)
    data = values.reshape(n_found, C)
    if not np.all(np.isfinite(data)):
        f = int(np.flatnonzero(~np.all(np.isfinite(data), axis=1))[0])
        raise BVHError(source, first_data_line + int(nonempty[f]), "non-finite channel value")
    if length_scale != 1.0:
        offsets = offsets * length_scale
        end_sites = {k: v * length_scale for k, v in end_sites.items()}
        pos_mask = np.array([c in _POS for chans in channels for c in chans], dtype=bool)
        data[:, pos_mask] *= length_scale
    bind = Pose(np.ones((len(names), 3)), quat.identity((len(names),)), offsets)
    try:
        sk = Skeleton(names, parents, bind)
    except ValueError as exc:
        raise BVHError(source, None, str(exc)) from None
    name = Path(source).stem if source != "<string>" else ""
    return from_channels(sk, channels, data, frame_time, end_sites=end_sites, name=name)


def _parse_numbers(body: bytes, expected: int):
    try:
        vals = np.array(body.split(), dtype=np.float64)
    except ValueError:
        return None
    return vals if vals.size == expected else None


def _raise_bad_number(body: bytes, first_line: int, source: str):
    for k, line in enumerate(body.split(b"\n")):
        for tok in line.split():
            try:
                float(tok)
            except ValueError:
                raise BVHError(source, first_line + k,
                               f"{tok.decode('utf-8', 'replace')!r} is not a number") from None
    raise BVHError(source, None, "could not parse the frame data")


def load(path, *, length_scale: float = 1.0) -> Motion:
    """Read a BVH file.

    Parameters
    ----------
    path : str or path-like
        The ``.bvh`` file.
    length_scale : float
        Multiplies offsets and position channels (e.g. ``0.056444`` for CMU's
        units to metres).

    Returns
    -------
    animlib.motion.Motion
        With ``.skeleton``, ``.pose`` (frames ``(F,)``), ``.frame_time``,
        ``.channels`` (the file's layout), ``.end_sites``, ``.clip`` and
        ``.world_positions()`` of shape ``(F, J, 3)``.

    Raises
    ------
    ValueError (BVHError)
        For a malformed file, with the line number.

    See Also
    --------
    loads, save, animlib.data.cmu
    """
    p = Path(os.fspath(path))
    if not p.is_file():
        raise ValueError(f"path: no such file {str(p)!r}")
    return loads(p.read_bytes(), source=str(p), length_scale=length_scale)


def _check_writable_name(name, j: int) -> None:
    """BVH separates tokens by white space and blocks by braces: such names cannot be written."""
    if not isinstance(name, str) or not name or any(c.isspace() or c in "{}" for c in name) \
            or not name.isprintable():
        raise ValueError(f"skeleton.names[{j}] = {name!r}: a BVH joint name must be one word "
                         "without spaces, tabs or braces (rename the joint, e.g. with '_')")


def dumps(motion: Motion, *, precision: int = 6) -> str:
    """BVH text of ``motion`` (see :func:`save`).

    Parameters
    ----------
    motion : animlib.motion.Motion
    precision : int, keyword-only
        Decimals of the channel values.

    Returns
    -------
    str
        The BVH text.

    See Also
    --------
    save, loads
    """
    if not isinstance(motion, Motion):
        raise ValueError(f"motion: expected a Motion, got {type(motion).__name__}")
    sk = motion.skeleton
    channels = motion.channels if motion.channels is not None else default_channels(sk.n_joints)
    values = channel_data(motion, channels)
    fmt = f"{{:.{int(precision)}f}}"
    out = ["HIERARCHY"]
    children = [[] for _ in range(sk.n_joints)]
    for j in range(1, sk.n_joints):
        children[sk.parents[j]].append(j)

    def num(v):
        s = fmt.format(v)
        return "0" if float(s) == 0 else s.rstrip("0").rstrip(".") if "." in s else s

    for j, name in enumerate(sk.names):
        _check_writable_name(name, j)
    order = []  # the file lists joints depth-first
    # An explicit stack, not recursion: chains of any depth (load reads 10 000 joints and more).
    stack = [(0, 0, False)]
    while stack:
        j, depth, closing = stack.pop()
        ind = "\t" * depth
        if closing:
            if j in motion.end_sites:
                out.append(f"{ind}\tEnd Site")
                out.append(f"{ind}\t{{")
                out.append(f"{ind}\t\tOFFSET " + " ".join(num(v) for v in motion.end_sites[j]))
                out.append(f"{ind}\t}}")
            out.append(f"{ind}}}")
            continue
        order.append(j)
        out.append(f"{ind}{'ROOT' if j == 0 else 'JOINT'} {sk.names[j]}")
        out.append(f"{ind}{{")
        off = sk.bind.translation[j]
        out.append(f"{ind}\tOFFSET " + " ".join(num(v) for v in off))
        ch = channels[j]
        out.append(f"{ind}\tCHANNELS {len(ch)}" + "".join(" " + c for c in ch))
        stack.append((j, depth, True))
        stack.extend((k, depth + 1, False) for k in reversed(children[j]))
    out.append("MOTION")
    out.append(f"Frames: {motion.n_frames}")
    out.append(f"Frame Time: {motion.frame_time:.7g}")
    if values.size:
        start = np.cumsum([0] + [len(c) for c in channels])
        cols = np.concatenate([np.arange(start[j], start[j + 1]) for j in order]).astype(int)
        data = values[:, cols]
        body = np.char.mod(f"%.{int(precision)}f", np.round(data, int(precision)) + 0.0)
        out.extend(" ".join(row) for row in body.tolist())
    else:
        out.extend("" for _ in range(motion.n_frames))
    return "\n".join(out) + "\n"


def save(motion: Motion, path, *, precision: int = 6) -> None:
    """Write ``motion`` as a BVH file, channel values with ``precision`` decimals.

    The channel values are :func:`channel_data` (the motion's channel layout, or
    :func:`default_channels`). Loading the file again gives the same skeleton,
    channels and end sites, and poses equal to the file's precision (the channel
    values to within ``0.5 · 10**-precision`` away from gimbal lock). The file is replaced
    atomically (a temporary file in the same folder, flushed, then renamed over it): if
    writing fails part-way, an existing file is left as it was. Joint names must be one
    word without spaces or braces (a ``ValueError`` names the joint otherwise). BVH lists
    joints depth-first: a
    skeleton stored in another topological order is written (and read back) in
    depth-first order, with the data columns permuted to match — the joint names
    identify the joints.

    Parameters
    ----------
    motion : animlib.motion.Motion
    path : str or path-like
    precision : int, keyword-only
        Decimals of the channel values.

    Returns
    -------
    None

    See Also
    --------
    dumps, load, channel_data
    """
    write_text(path, dumps(motion, precision=precision))
