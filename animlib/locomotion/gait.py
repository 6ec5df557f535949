"""The gait's small pure functions: stance weight, pelvis offset, phase rate.

These are the reference answers of the capstone's exercises; the controller
(:mod:`animlib.locomotion.controller`) calls them every frame, vectorised over the legs
and the crowd. Each takes plain arrays, broadcasts over leading axes and raises a
``ValueError`` naming the argument on bad input.
"""
from __future__ import annotations

import numpy as np

from animlib._validate import as_float_array

__all__ = ["stance_weight", "pelvis_offset", "phase_rate", "HEIGHT_BAND", "SPEED_BAND"]

#: Default foot-height band of :func:`stance_weight` (model units above the foot's lowest
#: point): planted below 2, swinging above 6 (the Fox's toes lift ~11 units in its walk).
HEIGHT_BAND = (2.0, 6.0)
#: Default foot-speed band of :func:`stance_weight` (model units per second, relative to
#: the ground): planted below 60, swinging above 160. The Fox walks at about 95 units/s
#: and runs at about 200; its in-place clips let planted feet slip by tens of units/s,
#: while a swinging foot moves at 200-500 units/s.
SPEED_BAND = (60.0, 160.0)


def _band(band, name):
    b = as_float_array(band, name)
    if b.shape != (2,) or not b[0] < b[1]:
        raise ValueError(f"{name}: expected (low, high) with low < high, got {band!r}")
    return float(b[0]), float(b[1])


def _fade_out(x, lo, hi):
    """1 below ``lo``, 0 above ``hi``, smoothstep in between."""
    u = np.clip((x - lo) / (hi - lo), 0.0, 1.0)
    return 1.0 - u * u * (3.0 - 2.0 * u)


def stance_weight(foot_height, foot_speed, height_band=HEIGHT_BAND,
                  speed_band=SPEED_BAND) -> np.ndarray:
    """The foot-IK weight of a foot: 1 when planted (stance), 0 when swinging, smooth between.

    ``w = (1 − S((h − h₀) / (h₁ − h₀))) · (1 − S((s − s₀) / (s₁ − s₀)))`` with
    ``S(u) = 3u² − 2u³`` on ``u`` clipped to ``[0, 1]`` (the smoothstep): a foot is
    planted when it is both low and (nearly) still on the ground.

    Parameters
    ----------
    foot_height : array_like, shape (...)
        Height of the foot above its lowest point in the clip (model units); values
        below 0 count as on the ground.
    foot_speed : array_like, shape (...)
        Speed of the foot relative to the ground (units/s, ``>= 0``): for a clip
        animated in place, the foot's velocity in the clip plus the character's.
    height_band : (float, float)
        ``(h₀, h₁)``: fully planted below ``h₀``, fully swinging above ``h₁``.
    speed_band : (float, float)
        ``(s₀, s₁)``: the same for the speed.

    Returns
    -------
    ndarray, shape (...)
        Broadcast shape of the two inputs, values in ``[0, 1]``.

    Raises
    ------
    ValueError
        On non-finite input, a negative speed, or a band whose low end is not below
        its high end.

    Examples
    --------
    >>> float(stance_weight(0.0, 0.0)), float(stance_weight(10.0, 0.0))
    (1.0, 0.0)
    """
    h = as_float_array(foot_height, "foot_height")
    s = as_float_array(foot_speed, "foot_speed")
    if np.any(s < 0):
        i = np.argwhere(s < 0)[0] if s.ndim else ()
        raise ValueError(f"foot_speed: a speed is >= 0, got {float(s[tuple(i)])!r} at "
                         f"{list(i)}")
    h0, h1 = _band(height_band, "height_band")
    s0, s1 = _band(speed_band, "speed_band")
    return _fade_out(h, h0, h1) * _fade_out(s, s0, s1)


def _leg_drop(d, r):
    """Drop of each leg: ``d = hip − target`` (..., L, 3) with +y up, reach ``r`` (..., L)."""
    a = d[..., 1]                                  # how far the hip is above the target
    q = d[..., 0] ** 2 + d[..., 2] ** 2            # horizontal distance squared
    room = r * r - q
    # reachable after a drop δ when (a − δ)² + q ≤ r²: δ = a − √(r² − q); a target
    # horizontally out of reach is closest with the hip level with it (δ = a)
    drop = np.where(room >= 0, a - np.sqrt(np.maximum(room, 0.0)), a)
    return np.maximum(drop, 0.0)


def pelvis_offset(hips, targets, leg_lengths, weights=None) -> np.ndarray:
    """How far to lower the pelvis so that every planted leg can reach its target.

    A leg from hip ``h`` with reach ``r`` reaches target ``t`` after the pelvis drops by
    ``δ`` (along −y) when ``|h − δ·ŷ − t| ≤ r``; with ``a = (h − t)·ŷ`` (height of the
    hip above the target) and ``q`` the squared horizontal distance, its smallest drop
    is ``δᵢ = max(0, a − √(r² − q))``, and ``δᵢ = max(0, a)`` (hip level with the target,
    the closest it gets) when ``q > r²``. The pelvis drops by the largest weighted drop
    ``max(0, maxᵢ wᵢ δᵢ)``: 0 when every leg reaches already.

    Parameters
    ----------
    hips : array_like, shape (..., L, 3)
        World positions of the legs' hip (upper) joints, +y up.
    targets : array_like, shape (..., L, 3)
        Where each leg's end joint should go (the foot on the ground).
    leg_lengths : array_like, shape (..., L)
        Each leg's reach, the sum of its two bone lengths (``> 0``).
    weights : array_like, shape (..., L), optional
        How planted each leg is (1: planted, 0: swinging, ignored); default all 1.

    Returns
    -------
    ndarray, shape (...)
        The drop (model units, ``>= 0``); a float for one character.

    Raises
    ------
    ValueError
        On shapes that do not fit, non-finite values, a non-positive leg length or a
        weight outside ``[0, 1]``.

    Examples
    --------
    >>> pelvis_offset([[0, 10, 0]], [[0, 0, 0]], [10.0])          # reaches exactly
    0.0
    >>> pelvis_offset([[0, 10, 0]], [[6, -2, 0]], [10.0])         # needs 12 − 8 = 4
    4.0
    """
    h = as_float_array(hips, "hips", trailing=(3,), min_ndim=2)
    t = as_float_array(targets, "targets", trailing=(3,), min_ndim=2)
    r = as_float_array(leg_lengths, "leg_lengths", min_ndim=1)
    try:
        lead = np.broadcast_shapes(h.shape[:-1], t.shape[:-1], r.shape)
    except ValueError:
        raise ValueError(f"hips, targets, leg_lengths: shapes {h.shape}, {t.shape}, {r.shape} "
                         "do not broadcast (expected (..., L, 3), (..., L, 3), (..., L))") from None
    if np.any(r <= 0):
        raise ValueError(f"leg_lengths: expected lengths > 0, got {r.tolist()}")
    drop = _leg_drop(h - t, r)
    if weights is not None:
        w = as_float_array(weights, "weights")
        if np.any((w < 0) | (w > 1)):
            raise ValueError(f"weights: expected values in [0, 1], got {np.ravel(w).tolist()}")
        try:
            drop = drop * np.broadcast_to(w, lead)
        except ValueError:
            raise ValueError(f"weights: shape {w.shape} does not fit the legs {lead}") from None
    out = np.maximum(drop.max(axis=-1), 0.0)
    return float(out) if out.ndim == 0 else out


def phase_rate(speed, speeds, cycle_lengths) -> np.ndarray:
    """Cycles per second of the synchronised phase of a speed blend (no foot sliding).

    The moving clips sit in a 1D blend space at their natural ``speeds`` ``vᵢ`` with
    cycle lengths ``Dᵢ``; at speed ``v`` their weights ``wᵢ(v)`` (linear between the
    two neighbours, clamped at the ends) blend the stride lengths ``Lᵢ = vᵢ Dᵢ`` and
    the phase advances at ``v / Σᵢ wᵢ Lᵢ`` cycles per second, so one blended stride
    covers the ground the character travels. At a clip's own speed this is ``1 / Dᵢ``
    (the clip plays as authored); below the slowest clip its stride is kept and the
    cadence slows down (0 at speed 0); above the fastest it speeds up.

    Parameters
    ----------
    speed : array_like, shape (...)
        Ground speeds (units/s, ``>= 0``).
    speeds : array_like, shape (N,)
        Natural speeds of the clips, strictly increasing, ``> 0``.
    cycle_lengths : array_like, shape (N,)
        The clips' cycle lengths (s, ``> 0``).

    Returns
    -------
    ndarray, shape (...)
        Cycles per second (``>= 0``).

    Raises
    ------
    ValueError
        On a negative or non-finite speed, ``speeds`` not strictly increasing or not
        positive, or a non-positive cycle length.

    Examples
    --------
    >>> float(phase_rate(2.0, [1.0, 3.0], [1.0, 0.5]))      # stride 1.25 m, 2 m/s
    1.6
    """
    v = as_float_array(speed, "speed")
    p = as_float_array(speeds, "speeds")
    d = as_float_array(cycle_lengths, "cycle_lengths")
    if p.ndim != 1 or len(p) < 1 or d.shape != p.shape:
        raise ValueError(f"speeds, cycle_lengths: expected two arrays of shape (N,), got "
                         f"{p.shape} and {d.shape}")
    if np.any(p <= 0) or np.any(np.diff(p) <= 0):
        raise ValueError(f"speeds: expected positive, strictly increasing speeds, got "
                         f"{p.tolist()}")
    if np.any(d <= 0):
        raise ValueError(f"cycle_lengths: expected durations > 0, got {d.tolist()}")
    if np.any(v < 0):
        raise ValueError(f"speed: expected a speed >= 0, got {np.ravel(v)[np.ravel(v) < 0][0]!r}")
    return v / _stride(v, p, p * d)


def _stride(v, p, strides):
    """Stride of the blend at speeds ``v``: ``Σ wᵢ(v) Lᵢ`` (linear, clamped weights)."""
    if len(p) == 1:
        return np.full(np.shape(v), strides[0])
    return np.interp(v, p, strides)
