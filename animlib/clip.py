"""Keyframed animation clips (the lecture's "Animace pomocí klíčování" and "Animační klipy").

A clip is a set of *tracks*. A :class:`Track` holds keys (times and values) of
one quantity and an interpolation rule; many joints may share one track (their
values are stacked along an axis), so sampling a dense motion-capture clip is
one vectorised call per channel kind, not a loop over joints.

A :class:`Clip` binds rotation, translation and scale tracks to joints of a
skeleton and carries **metachannels**: named scalar or vector tracks that
animate anything else — a colour, a material parameter, a footstep flag.

Interpolation rules
-------------------
``"step"``
    hold the value of the last key (constant between keys).
``"linear"``
    straight-line interpolation; for rotations it means ``"slerp"`` (as in glTF).
``"slerp"``, ``"nlerp"``
    rotations only: spherical or normalised linear interpolation, shortest
    path (q ≡ −q) unless ``shortest=False``.
``"cubic"``
    a smooth C¹ curve through the keys: cubic Hermite segments whose tangents are
    the central differences ``(p[i+1] − p[i−1]) / (t[i+1] − t[i−1])`` — a
    Catmull-Rom spline in time (one-sided at the ends, wrapped for a cyclic
    track). Rotations are interpolated on the sign-aligned components and
    normalised, as glTF's CUBICSPLINE does.
``"hermite"``
    cubic Hermite segments with tangents given per key (``in_tangents`` and
    ``out_tangents``, derivatives with respect to time), e.g. from glTF.

Times are in seconds; quaternions are ``(w, x, y, z)``.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from animlib import quaternion as quat
from animlib._validate import as_float_array, check_unit
from animlib.curves import hermite_basis
from animlib.skeleton import Pose, Skeleton

__all__ = ["Track", "JointChannel", "Clip", "INTERPOLATIONS"]

INTERPOLATIONS = ("step", "linear", "slerp", "nlerp", "cubic", "hermite")
TARGETS = ("rotation", "translation", "scale")


class Track:
    """Keys of one quantity (possibly stacked for many targets) and their interpolation.

    Parameters
    ----------
    times : array_like, shape (K,)
        Key times in seconds, strictly increasing.
    values : array_like, shape (K, ..., D)
        Key values; the middle axes (e.g. joints) are sampled together.
    interpolation : str
        One of :data:`INTERPOLATIONS` (see the module docstring).
    rotation : bool, optional
        The values are unit quaternions ``(w, x, y, z)`` (``D == 4``). Default:
        true when ``interpolation`` is ``"slerp"`` or ``"nlerp"``.
    shortest : bool
        Rotations take the shortest path between keys (default).
    cyclic : bool
        For ``"cubic"``: the track is periodic (its last key repeats its first),
        so end tangents wrap around.
    in_tangents, out_tangents : array_like, shape like ``values``
        For ``"hermite"``: the derivative arriving at and leaving each key.

    Raises
    ------
    ValueError
        On unsorted or repeated times, mismatched shapes, an unknown
        interpolation, non-unit rotation keys, or non-finite data.
    """

    def __init__(self, times, values, interpolation: str = "linear", *, rotation=None,
                 shortest: bool = True, cyclic: bool = False, in_tangents=None,
                 out_tangents=None):
        t = as_float_array(times, "times")
        if t.ndim != 1 or len(t) == 0:
            raise ValueError(f"times: expected shape (K,) with K >= 1, got {t.shape}")
        dt = np.diff(t)
        if np.any(dt <= 0):
            k = int(np.flatnonzero(dt <= 0)[0]) + 1
            raise ValueError(f"times: must be strictly increasing; key [{k}] is {t[k]!r} "
                             f"after {t[k - 1]!r}")
        v = as_float_array(values, "values")
        if v.ndim < 2 or v.shape[0] != len(t):
            raise ValueError(f"values: expected shape ({len(t)}, ..., D) to match times, "
                             f"got {v.shape}")
        if interpolation not in INTERPOLATIONS:
            raise ValueError(f"interpolation: {interpolation!r} is not one of {INTERPOLATIONS}")
        if rotation is None:
            rotation = interpolation in ("slerp", "nlerp")
        if rotation:
            if v.shape[-1] != 4:
                raise ValueError(f"values: rotation keys need shape (K, ..., 4), got {v.shape}")
            check_unit(v, "values")
            if interpolation == "linear":
                interpolation = "slerp"
        elif interpolation in ("slerp", "nlerp"):
            raise ValueError(f"interpolation: {interpolation!r} needs rotation keys")
        self.times = t
        self.rotation = bool(rotation)
        self.shortest = bool(shortest)
        self.cyclic = bool(cyclic)
        self.interpolation = interpolation
        if self.rotation and interpolation in ("cubic", "hermite") and shortest:
            v = quat.align_signs(v, axis=0)
        self.values = v
        self.in_tangents = self.out_tangents = None
        if interpolation == "hermite":
            if in_tangents is None or out_tangents is None:
                raise ValueError("in_tangents/out_tangents: required for 'hermite' interpolation")
            a = as_float_array(in_tangents, "in_tangents")
            b = as_float_array(out_tangents, "out_tangents")
            for name, arr in (("in_tangents", a), ("out_tangents", b)):
                if arr.shape != v.shape:
                    raise ValueError(f"{name}: expected shape {v.shape} like values, "
                                     f"got {arr.shape}")
            self.in_tangents, self.out_tangents = a, b
        elif interpolation == "cubic":
            self.in_tangents = self.out_tangents = self._catmull_rom_tangents()

    # -- properties --------------------------------------------------------------
    @property
    def n_keys(self) -> int:
        return len(self.times)

    @property
    def start(self) -> float:
        return float(self.times[0])

    @property
    def end(self) -> float:
        return float(self.times[-1])

    @property
    def item_shape(self) -> tuple:
        """Shape of one sample: ``values.shape[1:]``."""
        return self.values.shape[1:]

    def __repr__(self) -> str:
        kind = "rotation" if self.rotation else "value"
        return (f"Track({self.n_keys} keys {self.start:g}..{self.end:g} s, {kind} "
                f"{self.item_shape}, {self.interpolation})")

    # -- tangents ------------------------------------------------------------------
    def _catmull_rom_tangents(self) -> np.ndarray:
        t, p = self.times, self.values
        K = len(t)
        m = np.zeros_like(p)
        if K < 2:
            return m
        if self.cyclic and K >= 3:
            period = t[-1] - t[0]
            # neighbours across the seam: key K-2 precedes key 0, key 1 follows key K-1
            tp = np.concatenate([[t[-2] - period], t[:-1]])
            tn = np.concatenate([t[1:], [t[1] + period]])
            pp = np.concatenate([p[-2:-1], p[:-1]])
            pn = np.concatenate([p[1:], p[1:2]])
            shape = (K,) + (1,) * (p.ndim - 1)
            return (pn - pp) / (tn - tp).reshape(shape)
        shape = (-1,) + (1,) * (p.ndim - 1)
        m[1:-1] = (p[2:] - p[:-2]) / (t[2:] - t[:-2]).reshape(shape)
        m[0] = (p[1] - p[0]) / (t[1] - t[0])
        m[-1] = (p[-1] - p[-2]) / (t[-1] - t[-2])
        return m

    # -- sampling ------------------------------------------------------------------
    def sample(self, t, *, loop: bool = False) -> np.ndarray:
        """Values at times ``t``.

        Parameters
        ----------
        t : array_like, shape (...)
            Times in seconds. Outside ``[start, end]`` the end keys are held, or
            with ``loop`` the time wraps around the period ``end - start``.
        loop : bool

        Returns
        -------
        ndarray, shape (*t.shape, *item_shape)

        See Also
        --------
        Clip.sample : every channel of a clip.
        """
        t = as_float_array(t, "t")
        times, v = self.times, self.values
        K = len(times)
        if loop and K > 1:
            t = times[0] + np.mod(t - times[0], times[-1] - times[0])
        if K == 1:
            return np.broadcast_to(v[0], t.shape + v.shape[1:]).copy()
        if self.interpolation == "step":
            i = np.clip(np.searchsorted(times, t, side="right") - 1, 0, K - 1)
            return v[i]
        i = np.clip(np.searchsorted(times, t, side="right") - 1, 0, K - 2)
        h = times[i + 1] - times[i]
        u = np.clip((t - times[i]) / h, 0.0, 1.0)
        extra = (1,) * (v.ndim - 1)
        p0, p1 = v[i], v[i + 1]
        if self.interpolation in ("cubic", "hermite"):
            f = hermite_basis(u)
            f = f.reshape(u.shape + extra[:-1] + (1, 4)) if extra else f
            hh = h.reshape(u.shape + extra)
            out = (f[..., 0] * p0 + f[..., 1] * p1
                   + f[..., 2] * self.out_tangents[i] * hh
                   + f[..., 3] * self.in_tangents[i + 1] * hh)
            if self.rotation:
                out = out / np.linalg.norm(out, axis=-1, keepdims=True)
            return out
        uu = np.broadcast_to(u.reshape(u.shape + extra[:-1]), p0.shape[:-1])
        if self.interpolation == "linear":
            return p0 + uu[..., None] * (p1 - p0)
        if self.interpolation == "slerp":
            return quat.slerp(p0, p1, uu, shortest=self.shortest)
        return quat.nlerp(p0, p1, uu, shortest=self.shortest)

    def __call__(self, t, *, loop: bool = False) -> np.ndarray:
        return self.sample(t, loop=loop)


@dataclass(frozen=True)
class JointChannel:
    """A track bound to joints: ``target`` of joints ``joints``.

    ``track.values`` has shape ``(K, len(joints), 3 or 4)``.
    """

    target: str
    joints: np.ndarray
    track: Track


class Clip:
    """An animation clip: joint channels plus named metachannels.

    Parameters
    ----------
    joint_names : sequence of str
        Names of the joints the clip drives, in the skeleton's order (``J``).
    channels : list of JointChannel or tuples ``(target, joints, track)``
        ``target`` is ``"rotation"``, ``"translation"`` or ``"scale"``; ``joints``
        are indices (or names) into ``joint_names``; the track's values have shape
        ``(K, len(joints), D)``. A joint and target may appear in one channel only.
    meta : dict of str to Track, optional
        Metachannels (any shape of value): a colour, a material parameter, …
    duration : float, optional
        Length in seconds; default the last key time of any track.
    loop : bool
        Sampling wraps time modulo ``duration``.
    name : str

    Notes
    -----
    Clips start at time 0. The *normalised time* (phase) of a time ``t`` is
    ``t / duration``; clips made for blending align their events (foot contacts)
    at equal phase. :meth:`times` refuses more than :attr:`MAX_SAMPLES` samples (10⁷:
    an hour at 2 kHz), :meth:`to_dense` more than that many frames × joints, instead
    of exhausting memory.
    """

    #: Most samples :meth:`times` returns (a clear error instead of gigabytes).
    MAX_SAMPLES = 10_000_000

    def __init__(self, joint_names, channels=(), meta=None, *, duration=None,
                 loop: bool = False, name: str = ""):
        self.joint_names = tuple(joint_names)
        self.n_joints = len(self.joint_names)
        index = {n: j for j, n in enumerate(self.joint_names)}
        if len(index) != self.n_joints:
            raise ValueError("joint_names: names must be unique")
        chans = []
        used = {t: np.zeros(self.n_joints, dtype=bool) for t in TARGETS}
        for c, ch in enumerate(channels):
            target, joints, track = (ch.target, ch.joints, ch.track) if isinstance(
                ch, JointChannel) else ch
            if target not in TARGETS:
                raise ValueError(f"channels[{c}]: target {target!r} is not one of {TARGETS}")
            if not isinstance(track, Track):
                raise ValueError(f"channels[{c}]: expected a Track, got {type(track).__name__}")
            joints = np.atleast_1d(np.asarray([index.get(j, j) if isinstance(j, str) else j
                                               for j in np.atleast_1d(joints)]))
            if joints.dtype.kind not in "iu":
                raise ValueError(f"channels[{c}]: unknown joint in {joints.tolist()}")
            if np.any((joints < 0) | (joints >= self.n_joints)):
                raise ValueError(f"channels[{c}]: joint index out of range in {joints.tolist()}")
            d = 4 if target == "rotation" else 3
            if track.values.shape[1:] != (len(joints), d):
                raise ValueError(f"channels[{c}]: track values {track.values.shape} do not match "
                                 f"(K, {len(joints)}, {d}) for {target}")
            if target == "rotation" and not track.rotation:
                raise ValueError(f"channels[{c}]: a rotation channel needs a rotation track")
            if np.any(used[target][joints]):
                j = int(joints[used[target][joints]][0])
                raise ValueError(f"channels[{c}]: {target} of joint {self.joint_names[j]!r} "
                                 "is animated twice")
            used[target][joints] = True
            chans.append(JointChannel(target, joints.astype(np.int64), track))
        self.channels = tuple(chans)
        self.meta = dict(meta or {})
        for k, tr in self.meta.items():
            if not isinstance(tr, Track):
                raise ValueError(f"meta[{k!r}]: expected a Track, got {type(tr).__name__}")
        ends = [ch.track.end for ch in self.channels] + [tr.end for tr in self.meta.values()]
        if duration is None:
            duration = max(ends) if ends else 0.0
        duration = float(duration)
        if not np.isfinite(duration) or duration < 0:
            raise ValueError(f"duration: expected a finite value >= 0, got {duration!r}")
        if loop and duration <= 0:
            raise ValueError("duration: a looping clip needs a positive duration")
        self.duration = duration
        self.loop = bool(loop)
        self.name = str(name)

    def __repr__(self) -> str:
        return (f"Clip({self.name!r}, {self.n_joints} joints, {len(self.channels)} channels, "
                f"meta {sorted(self.meta)}, {self.duration:g} s{', loop' if self.loop else ''})")

    def animated(self, target: str) -> np.ndarray:
        """Indices of the joints whose ``target`` is animated.

        Parameters
        ----------
        target : {"scale", "rotation", "translation"}

        Returns
        -------
        ndarray of int, shape (A,)
            Sorted joint indices.
        """
        m = np.zeros(self.n_joints, dtype=bool)
        for ch in self.channels:
            if ch.target == target:
                m[ch.joints] = True
        return np.flatnonzero(m)

    def _time(self, t) -> np.ndarray:
        t = as_float_array(t, "t")
        if self.loop:
            t = np.mod(t, self.duration)
        return t

    def sample(self, t, base=None) -> Pose:
        """The pose at times ``t``.

        Parameters
        ----------
        t : array_like, shape (...)
            Times in seconds (wrapped modulo ``duration`` for a looping clip,
            otherwise each track holds its end keys).
        base : Pose or Skeleton, optional
            Values for joints and targets the clip does not animate: a single
            pose of ``J`` joints or a skeleton (its bind pose). Default identity.

        Returns
        -------
        Pose
            Frame shape ``t.shape``.

        See Also
        --------
        sample_phase, to_dense, sample_meta
        """
        t = self._time(t)
        if base is None:
            base = Pose.identity(self.n_joints)
        elif isinstance(base, Skeleton):
            base = base.bind
        if not isinstance(base, Pose) or base.n_joints != self.n_joints or base.shape != ():
            raise ValueError("base: expected a Skeleton or a single Pose of "
                             f"{self.n_joints} joints")
        out = {
            "scale": np.array(np.broadcast_to(base.scale, t.shape + base.scale.shape)),
            "rotation": np.array(np.broadcast_to(base.rotation, t.shape + base.rotation.shape)),
            "translation": np.array(np.broadcast_to(base.translation,
                                                    t.shape + base.translation.shape)),
        }
        for ch in self.channels:
            out[ch.target][..., ch.joints, :] = ch.track.sample(t)
        return Pose(out["scale"], out["rotation"], out["translation"])

    def sample_phase(self, phase, base=None) -> Pose:
        """The pose at normalised time ``phase`` (0 … 1 is the whole clip).

        Parameters
        ----------
        phase : array_like, shape (...)
            Normalised time; ``phase · duration`` seconds.
        base : Pose or Skeleton, optional
            As :meth:`sample`.

        Returns
        -------
        Pose
            Frame shape ``phase.shape``.

        See Also
        --------
        sample
        """
        return self.sample(as_float_array(phase, "phase") * self.duration, base)

    def sample_meta(self, name: str, t) -> np.ndarray:
        """Values of metachannel ``name`` at times ``t``: shape ``(*t.shape, *item_shape)``.

        Parameters
        ----------
        name : str
            A metachannel of :attr:`meta`.
        t : array_like, shape (...)
            Seconds (wrapped for a looping clip).

        Returns
        -------
        ndarray, shape (*t.shape, *item_shape)

        See Also
        --------
        sample
        """
        if name not in self.meta:
            raise ValueError(f"name: no metachannel {name!r}; the clip has {sorted(self.meta)}")
        return self.meta[name].sample(self._time(t))

    def times(self, fps: float) -> np.ndarray:
        """Sample times ``0, 1/fps, …`` covering the clip (``duration`` included
        unless the clip loops, where it equals time 0).

        Parameters
        ----------
        fps : float
            Positive frame rate; at most :attr:`MAX_SAMPLES` samples
            (``duration · fps + 1``), more is a ``ValueError``.

        Returns
        -------
        ndarray, shape (F,)
            Seconds.

        See Also
        --------
        to_dense
        """
        fps = float(fps)
        if not np.isfinite(fps) or fps <= 0:
            raise ValueError(f"fps: expected a positive frame rate, got {fps!r}")
        n = np.floor(self.duration * fps + 1e-9)
        if not n < self.MAX_SAMPLES:
            raise ValueError(f"fps: {fps!r} frames per second over {self.duration!r} s is "
                             f"{n + 1:.4g} samples, more than Clip.MAX_SAMPLES = "
                             f"{self.MAX_SAMPLES} (lower the frame rate)")
        n = int(n)
        t = np.arange(n + 1) / fps
        if self.loop and n > 0 and np.isclose(t[-1], self.duration):
            t = t[:-1]
        return t

    def to_dense(self, fps: float, base=None) -> tuple[np.ndarray, Pose]:
        """Sample the clip at a fixed frame rate: ``(times (F,), Pose (F, J))``.

        Parameters
        ----------
        fps : float
            As :meth:`times`; frames × joints is at most :attr:`MAX_SAMPLES`.
        base : Pose or Skeleton, optional
            As :meth:`sample`.

        Returns
        -------
        times : ndarray, shape (F,)
        pose : Pose, frame shape (F,)

        See Also
        --------
        from_dense : the inverse (one key per frame).
        """
        t = self.times(fps)
        if len(t) * max(len(self.joint_names), 1) > self.MAX_SAMPLES:
            raise ValueError(f"fps: {len(t)} frames × {len(self.joint_names)} joints is more "
                             f"than Clip.MAX_SAMPLES = {self.MAX_SAMPLES} joint samples "
                             "(lower the frame rate)")
        return t, self.sample(t, base)

    @classmethod
    def from_dense(cls, joint_names, times, pose: Pose, *, interpolation: str = "linear",
                   rotation_interpolation: str | None = None, targets=TARGETS, meta=None,
                   loop: bool = False, name: str = "", duration=None) -> "Clip":
        """A clip with one key per frame for every joint.

        Parameters
        ----------
        joint_names : sequence of str (J)
        times : array_like, shape (F,)
            Frame times (seconds), strictly increasing.
        pose : Pose, frame shape (F,)
        interpolation : str
            For translation and scale (``"step"``, ``"linear"``, ``"cubic"``).
        rotation_interpolation : str, optional
            Default ``"slerp"`` (or ``"step"`` / ``"cubic"`` matching ``interpolation``).
        targets : sequence of str
            Which of rotation / translation / scale to keep.
        loop : bool
            If true the last frame should equal the first (a closed cycle) and
            ``duration`` defaults to the last time.

        Returns
        -------
        Clip

        See Also
        --------
        to_dense, animlib.motion.Motion.clip
        """
        if not isinstance(pose, Pose) or len(pose.shape) != 1:
            raise ValueError("pose: expected a Pose with one frame axis (F, J)")
        J = len(tuple(joint_names))
        if pose.n_joints != J:
            raise ValueError(f"pose: {pose.n_joints} joints but {J} joint names")
        if rotation_interpolation is None:
            rotation_interpolation = {"linear": "slerp"}.get(interpolation, interpolation)
        allj = np.arange(J)
        chans = []
        for target in targets:
            if target not in TARGETS:
                raise ValueError(f"targets: {target!r} is not one of {TARGETS}")
            vals = getattr(pose, target)
            if target == "rotation":
                tr = Track(times, quat.align_signs(vals, axis=0), rotation_interpolation,
                           rotation=True, cyclic=loop)
            else:
                tr = Track(times, vals, interpolation, cyclic=loop)
            chans.append(JointChannel(target, allj, tr))
        return cls(joint_names, chans, meta, loop=loop, name=name, duration=duration)
