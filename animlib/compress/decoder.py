"""The decoder of the byte format: poses sampled from a clip's bytes.

:func:`decompress` checks and parses the bytes (:mod:`animlib.compress.container`) into what
the decoder keeps: the integer codes of the animated components (int32, ``C × F``: about a
quarter of the raw clip's memory for the CMU takes, whose 31 joints have 74 animated
components), the step of every component and segment, and one template pose holding the
identity and constant tracks (the bone offsets among them: no skeleton is needed). A pose at any
time is then dequantised from the codes of the two frames around it (``code · step``,
the ``w`` of a rotation rebuilt from the unit norm), blended linearly (rotations: normalised
linear blend on the shorter arc), all in array operations over every component at once.

Nothing is taken from the encoder: the same bytes decode the same way in any process.
"""
from __future__ import annotations

import numpy as np

from animlib._validate import as_float_array
from animlib.compress.container import STEPS as _STEPS, bind_hash, rebuild_largest, unpack
from animlib.skeleton import Pose, Skeleton

__all__ = ["decompress"]

_SLOT = {"scale": 0, "rotation": 3, "translation": 7}      # offsets in a (J, 10) row
_TARGETS = ("rotation", "translation", "scale")


class _Decoder:
    """What a runtime holds of a clip after :func:`decompress` (see the module docstring)."""

    def __init__(self, p: dict, skeleton: Skeleton | None):
        J, F = p["n_joints"], p["n_frames"]
        self.J, self.F, self.segment = J, F, p["segment"]
        kinds = p["kinds"]
        if skeleton is not None:
            if not isinstance(skeleton, Skeleton) or skeleton.n_joints != J:
                raise ValueError(f"skeleton: expected the clip's Skeleton of {J} joints")
            if bind_hash(skeleton) != p["skeleton_hash"]:
                raise ValueError("skeleton: its bind pose differs from the one the clip was "
                                 "compressed with (hash mismatch)")
        base = np.zeros((J, 10))
        base[:, :3] = 1.0                                       # identity tracks
        base[:, 3] = 1.0
        step = _STEPS[p["const_rate"]] if p["const_rate"] < len(_STEPS) else np.nan
        if not np.isfinite(step):
            raise ValueError(f"data: rate {p['const_rate']} of the constants: corrupt")
        for ti, t in enumerate(_TARGETS):
            j, v = np.flatnonzero(kinds[ti] == 1), p["const_codes"][t] * step
            if t == "rotation":
                if (np.abs(v) > 1).any():
                    raise ValueError("data: a constant rotation is not a quaternion: corrupt")
                v = rebuild_largest(v, p["const_index"])
            base[j, _SLOT[t]:_SLOT[t] + v.shape[-1]] = v
            aj, f = np.flatnonzero(kinds[ti] == 2), p["flags"][t]
            cv = p["comp_codes"][t] * step
            first = 4 if t == "rotation" else _SLOT[t]
            for i, jj in enumerate(aj):
                base[jj, first:first + 3][~f[i]] = cv[i][~f[i]]
        self.base = base.ravel()
        comps = p["comps"]
        self.slot = np.array([j * 10 + _SLOT[t] + k for t, j, k in comps], int)
        self.rot_joints = np.array(sorted({j for t, j, _ in comps if t == "rotation"}), int)
        codes = p["codes"]
        small = codes.size == 0 or np.abs(codes).max() < 2**31
        self.codes = codes.astype(np.int32) if small else codes    # (C, F)
        self.step = _STEPS[p["rates"]]                            # (C, S)

    def frames(self, f: np.ndarray) -> np.ndarray:
        """Decoded rows ``(T, J, 10)`` (scale, rotation, translation) at integer frames."""
        T = len(f)
        out = np.broadcast_to(self.base, (T, self.base.size)).copy()
        if len(self.slot):
            out[:, self.slot] = (self.codes[:, f] * self.step[:, f // self.segment]).T
        out = out.reshape(T, self.J, 10)
        if len(self.rot_joints):
            xyz = out[:, self.rot_joints, 4:7]
            w = np.sqrt(np.maximum(1.0 - (xyz * xyz).sum(-1), 0.0))
            q = np.concatenate([w[..., None], xyz], axis=-1)
            out[:, self.rot_joints, 3:7] = q / np.linalg.norm(q, axis=-1, keepdims=True)
        return out

    def sample(self, t, fps: float) -> Pose:
        t = as_float_array(t, "t")
        f = np.clip(t.ravel() * fps, 0.0, self.F - 1)
        f0 = np.minimum(np.floor(f).astype(int), self.F - 2)
        u = (f - f0)[:, None, None]
        a, b = self.frames(f0), self.frames(f0 + 1)
        qa, qb = a[..., 3:7], b[..., 3:7]
        qb = np.where((qa * qb).sum(-1, keepdims=True) < 0, -qb, qb)
        out = a + u * (b - a)
        q = qa + u * (qb - qa)
        out[..., 3:7] = q / np.linalg.norm(q, axis=-1, keepdims=True)
        out = out.reshape(t.shape + (self.J, 10))
        return Pose(out[..., :3], out[..., 3:7], out[..., 7:])


def decompress(data, skeleton: Skeleton | None = None):
    """Read a compressed clip from its bytes (:meth:`CompressedClip.to_bytes`).

    Parameters
    ----------
    data : bytes, bytearray or memoryview
        The byte string of :func:`~animlib.compress.compress` (the format of
        :mod:`animlib.compress.container`).
    skeleton : Skeleton, optional
        Not needed to decode (the bytes hold every track, the bone offsets too); when
        given, it is checked against the clip's joint count and the hash of the bind pose
        in the bytes (a clip compressed for another skeleton is refused).

    Returns
    -------
    CompressedClip
        Decoding from these bytes alone: :meth:`~CompressedClip.sample` and
        :meth:`~CompressedClip.decompress` give local poses; :meth:`~CompressedClip.to_bytes`
        gives ``data`` back. ``errors`` is None (nothing to compare with).

    Raises
    ------
    ValueError
        On bytes that are not a clip, truncated or corrupt (the message says which part),
        or a skeleton other than the one the clip was compressed with.

    See Also
    --------
    compress
    """
    from animlib.compress.compressed import CompressedClip

    p = unpack(data)
    dec = _Decoder(p, skeleton)
    raw = bytes(data)
    return CompressedClip(p["n_frames"], p["n_joints"], p["fps"], {}, {}, name=p["name"],
                          method="segments", components=list(p["comps"]),
                          bit_rates=p["rates"].copy(), data=raw, decoder=dec)
