"""Checkers for the capstone's exercises (lesson 14): the foot-IK weight, the pelvis drop and
the costliest stage of the pipeline.

- ``stance_weight`` — ``fn(foot_height, foot_speed) -> w``, judged on grids of heights and
  speeds against :func:`animlib.locomotion.stance_weight` with its default bands;
- ``pelvis_offset`` — ``fn(hips, targets, leg_lengths) -> drop`` for the Fox's four legs,
  against :func:`animlib.locomotion.pelvis_offset`;
- ``costliest_stage`` — ``fn(frames) -> stage name`` for a list of per-frame timings dicts:
  the stage with the largest *median* time, so that a slow first frame or one long pause
  does not decide. Judged on made-up timings whose winner changes from case to case (no
  stage name can be hard-coded) and on the Fox's own measured timings, where the reference
  reads the same measurement as the student's function (a slow or busy computer changes
  the answer for both alike).
"""
from __future__ import annotations

import numpy as np

from animlib import locomotion
from animlib.locomotion.gait import HEIGHT_BAND, SPEED_BAND

from . import metrics, pictures
from ._core import Case, OutputProblem, SubTest, checker, stack_calls

__all__ = ["stance_weight", "pelvis_offset", "costliest_stage", "costliest_stage_reference"]

TOL_WEIGHT = 1e-9
STAGES = tuple(locomotion.STAGES)


# -- stance_weight (warm-up) --------------------------------------------------------------

def _stance_reference(foot_height, foot_speed):
    return locomotion.stance_weight(foot_height, foot_speed)


_H0, _H1 = HEIGHT_BAND
_S0, _S1 = SPEED_BAND


def _grid_call(fn, case):
    pairs = case.data["pairs"]
    return stack_calls(fn, pairs, (), what=[f"height {h:g}, speed {s:g}" for h, s in pairs])


def _grid(label, heights, speeds, along):
    """One case: the weight on a grid; ``along`` names the axis the picture uses."""
    h = np.broadcast_to(np.asarray(heights, dtype=float), np.shape(speeds) or np.shape(heights))
    s = np.broadcast_to(np.asarray(speeds, dtype=float), h.shape)
    pairs = [(float(a), float(b)) for a, b in zip(h.ravel(), s.ravel(), strict=True)]
    x = h.ravel() if along == "height" else s.ravel()
    return Case((), label, data={"pairs": pairs, "x": x, "along": along})


def _stance_cases(kind):
    def gen(rng):
        if kind == "planted":
            return [_grid(f"low and still: h < {_H0:g}, speed < {_S0:g}",
                          rng.uniform(0.0, _H0, 8), rng.uniform(0.0, _S0, 8), "height")]
        if kind == "raised":
            return [_grid(f"raised: h > {_H1:g} at any speed", rng.uniform(_H1, 4 * _H1, 8),
                          rng.uniform(0.0, 1.3 * _S1, 8), "height")]
        if kind == "sliding":
            return [_grid(f"low but moving fast: speed > {_S1:g}", rng.uniform(0.0, _H0, 8),
                          rng.uniform(_S1, 3 * _S1, 8), "speed")]
        if kind == "height fade":
            return [_grid(f"still foot, h from 0 to {1.3 * _H1:g}", np.linspace(0, 1.3 * _H1, 25),
                          np.zeros(25), "height")]
        if kind == "speed fade":
            return [_grid(f"foot on the ground, speed from 0 to {1.3 * _S1:g}", np.zeros(25),
                          np.linspace(0.0, 1.3 * _S1, 25), "speed")]
        if kind == "both":
            return [_grid("inside both bands", np.linspace(_H0, _H1, 9),
                          np.linspace(_S1, _S0, 9), "height"),
                    _grid("inside both bands (random)", rng.uniform(_H0, _H1, 9),
                          rng.uniform(_S0, _S1, 9), "height")]
        return [_grid("below the lowest point: h < 0", rng.uniform(-2 * _H1, 0.0, 8),
                      rng.uniform(0.0, _S0, 8), "height")]
    return gen


def _stance_picture(rec):
    x = rec.case.data["x"]
    order = np.argsort(x, kind="stable")
    return x[order], np.asarray(rec.ref)[order], np.asarray(rec.out)[order]


@checker(
    reference=_stance_reference,
    forbid=("animlib.locomotion.stance_weight", "animlib.locomotion.gait.stance_weight"),
    subtests=[
        SubTest("planted: a low, still foot has weight 1", _stance_cases("planted"),
                metrics.close, tol=TOL_WEIGHT, call=_grid_call,
                hint="below both bands each factor is 1: 1 − S(0) = 1"),
        SubTest("swinging: a raised foot has weight 0", _stance_cases("raised"),
                metrics.close, tol=TOL_WEIGHT, call=_grid_call,
                hint=f"above {_H1:g} units the height factor is 1 − S(1) = 0, whatever the "
                     "speed"),
        SubTest("sliding: a low foot that moves fast has weight 0 (the speed counts)",
                _stance_cases("sliding"), metrics.close, tol=TOL_WEIGHT, call=_grid_call,
                hint=f"multiply by the speed factor: 1 − S((s − {_S0:g}) / ({_S1:g} − {_S0:g}))"),
        SubTest(f"the height fade: 1 − smoothstep between {_H0:g} and {_H1:g}", _stance_cases(
                "height fade"), metrics.close, tol=TOL_WEIGHT, call=_grid_call,
                hint=f"u = (h − {_H0:g}) / {_H1 - _H0:g} clipped to [0, 1]; weight "
                     "1 − (3u² − 2u³), not 1 − u"),
        SubTest(f"the speed fade: 1 − smoothstep between {_S0:g} and {_S1:g}", _stance_cases(
                "speed fade"), metrics.close, tol=TOL_WEIGHT, call=_grid_call,
                hint="the same smoothstep on the speed, with its own band"),
        SubTest("inside both bands: the product of the two fades", _stance_cases("both"),
                metrics.close, tol=TOL_WEIGHT, call=_grid_call,
                hint="w = (1 − S(u_h)) · (1 − S(u_s)): a product, not the smaller one or a sum"),
        SubTest("below the lowest point (h < 0): still planted", _stance_cases("below"),
                metrics.close, tol=TOL_WEIGHT, call=_grid_call,
                hint="clip u to [0, 1] at both ends: the cubic grows again below 0"),
    ],
    picture=pictures.series(_stance_picture, xlabel="foot height (units) or speed (units/s)",
                            ylabel="IK weight", title="the weight on each grid (grey: "
                            "reference)"),
)
def stance_weight(fn):
    """Check ``fn(foot_height, foot_speed) -> w``: the foot-IK weight of one foot.

    ``foot_height`` is the foot's height above its lowest point in the clip (model units)
    and ``foot_speed`` its speed over the ground (units/s, ≥ 0), two floats. Return the
    weight in [0, 1]: ``(1 − S(u_h)) · (1 − S(u_s))`` with the smoothstep
    ``S(u) = 3u² − 2u³``, ``u_h = (h − h₀) / (h₁ − h₀)`` and ``u_s = (s − s₀) / (s₁ − s₀)``,
    each clipped to [0, 1]; the bands ``(h₀, h₁)`` and ``(s₀, s₁)`` are
    :data:`animlib.locomotion.gait.HEIGHT_BAND` and ``SPEED_BAND`` (the Fox's
    ``height_band`` and ``speed_band``).
    """


# -- pelvis_offset (core) -----------------------------------------------------------------

def _pelvis_reference(hips, targets, leg_lengths):
    return locomotion.pelvis_offset(hips, targets, leg_lengths)


def _legs(rng, n=4):
    """Hips of a four-legged character, each leg's reach, targets straight below in reach."""
    hips = np.array([[-8.0, 40.0, -30.0], [8.0, 40.0, -30.0], [-8.0, 45.0, 35.0],
                     [8.0, 45.0, 35.0]])[:n] + rng.normal(0, 1.0, (n, 3))
    reach = rng.uniform(38.0, 48.0, n)
    return hips, reach


def _on_sphere_below(rng, hip, r, frac):
    """A target below ``hip`` at ``frac × r`` with a small horizontal offset."""
    off = rng.uniform(-0.3, 0.3, 2) * r * frac
    y = np.sqrt(max((frac * r) ** 2 - off @ off, 0.0))
    return hip + np.array([off[0], -y, off[1]])


def _pelvis_cases(kind):
    def gen(rng):
        out = []
        for k in range(5):
            hips, reach = _legs(rng)
            targets = np.array([_on_sphere_below(rng, h, r, rng.uniform(0.6, 0.95))
                                for h, r in zip(hips, reach, strict=True)])
            if kind == "reach":
                label = "every foot within reach"
            elif kind == "one":
                i = int(rng.integers(4))
                targets[i, 1] -= rng.uniform(8.0, 20.0)
                label = f"leg {i} on lower ground"
            elif kind == "worst":
                drops = rng.permutation([rng.uniform(12.0, 20.0), rng.uniform(3.0, 8.0),
                                         rng.uniform(3.0, 8.0), 0.0])
                targets[:, 1] -= drops
                label = f"three legs lower, by {np.round(drops, 1).tolist()}"
            elif kind == "sideways":
                i = int(rng.integers(4))
                side = rng.normal(size=2)
                side *= rng.uniform(0.55, 0.8) * reach[i] / np.linalg.norm(side)
                targets[i] = hips[i] + np.array([side[0], -np.sqrt(reach[i] ** 2 - side @ side)
                                                 - rng.uniform(3.0, 10.0), side[1]])
                label = f"leg {i}'s target far to the side"
            elif kind == "far":
                i = int(rng.integers(4))
                side = rng.normal(size=2)
                side *= rng.uniform(1.05, 1.4) * reach[i] / np.linalg.norm(side)
                targets[i] = hips[i] + np.array([side[0], -rng.uniform(5.0, 15.0), side[1]])
                label = f"leg {i}'s target farther than the leg, sideways"
            else:
                shift = np.array([rng.uniform(-500, 500), rng.uniform(50, 300),
                                  rng.uniform(-500, 500)])
                i = int(rng.integers(4))
                targets[i, 1] -= rng.uniform(5.0, 15.0)
                hips, targets = hips + shift, targets + shift
                label = f"the character at {np.round(shift).tolist()}"
            out.append(Case((hips, targets, reach), label, data={"k": k}))
        return out
    return gen


def _pelvis_picture(result):
    """Per leg: the hip's height above its target after the drop, against the most it may be
    for the leg to reach (a bar): a hip above its bar leaves that foot hanging."""
    recs = pictures.pick(result, 4)
    if not recs:
        return None
    fig = pictures.new_figure(3.0 * len(recs) + 0.4, 3.0)
    axs = fig.subplots(1, len(recs), squeeze=False)[0]
    for ax, rec in zip(axs, recs, strict=True):
        hips, targets, reach = rec.case.args
        d = hips - targets
        room = reach ** 2 - d[:, 0] ** 2 - d[:, 2] ** 2
        top = np.where(room >= 0, np.sqrt(np.maximum(room, 0.0)), 0.0)   # highest that reaches
        legs = np.arange(len(reach))
        ax.bar(legs, top, 0.6, color="#e8e8e8", edgecolor="#999999", label="reach")
        ref_h = d[:, 1] - float(np.ravel(rec.ref)[0])
        out_h = d[:, 1] - float(np.ravel(rec.out)[0])
        ax.scatter(legs, ref_h, s=140, color=pictures.GHOST, label="reference", zorder=2)
        err = np.abs(out_h - ref_h)
        cols = [pictures.error_colour(float(e), 1e-6) for e in err]
        ax.scatter(legs, out_h, s=40, c=cols, edgecolors="k", linewidths=0.4, label="yours",
                   zorder=3)
        ax.set_xticks(legs, [f"leg {i}" for i in legs], fontsize=7)
        ax.tick_params(labelsize=7)
        mark = "✓" if rec.ok else "✗"
        ax.set_title(f"{mark} {rec.subtest[:30]}\n{rec.case.label[:38]}", fontsize=8,
                     color="#1a7f37" if rec.ok else "#cf222e")
    axs[0].set_ylabel("hip above its target after the drop", fontsize=8)
    axs[0].legend(fontsize=6, loc="lower left")
    fig.suptitle("every hip must end at or below its bar (the leg reaches), the highest one "
                 "on it (no needless drop)", fontsize=9)
    return fig


@checker(
    reference=_pelvis_reference,
    forbid=("animlib.locomotion.pelvis_offset", "animlib.locomotion.gait.pelvis_offset"),
    subtests=[
        SubTest("every foot reaches: no drop (0, never negative)", _pelvis_cases("reach"),
                metrics.close, tol=1e-6, hint="the pelvis only goes down: max(0, …)"),
        SubTest("one foot on lower ground: the drop that leg needs", _pelvis_cases("one"),
                metrics.close, tol=1e-6,
                hint="δ = a − √(r² − q): a the hip's height above the target, q the squared "
                     "horizontal distance"),
        SubTest("several legs lower: the largest drop decides", _pelvis_cases("worst"),
                metrics.close, tol=1e-6,
                hint="every planted leg must reach: take the maximum over the legs"),
        SubTest("a target to the side: the horizontal distance counts", _pelvis_cases(
                "sideways"), metrics.close, tol=1e-6,
                hint="the leg's reach is a sphere: only √(r² − q) of it is left vertically"),
        SubTest("a target farther than the leg: hip level with it, no NaN", _pelvis_cases(
                "far"), metrics.close, tol=1e-6,
                hint="when q > r² there is no √: the closest the hip gets is level, δ = a"),
        SubTest("the character anywhere in the world", _pelvis_cases("moved"),
                metrics.close, tol=1e-6, hint="use hip − target, not the hip's own height"),
    ],
    picture=_pelvis_picture,
)
def pelvis_offset(fn):
    """Check ``fn(hips, targets, leg_lengths) -> drop``: how far to lower the pelvis.

    ``hips`` and ``targets`` are ``(4, 3)`` world positions (+y up) of the Fox's four hip
    joints and of the points on the ground their feet should reach; ``leg_lengths`` the
    ``(4,)`` reaches. Return one float ``≥ 0``: the smallest downward move of the pelvis
    after which every leg reaches its target (``max(0, maxᵢ δᵢ)``, ``δᵢ = a − √(r² − q)``,
    or ``a`` when the target is horizontally out of reach).
    """


# -- costliest_stage (stretch) ------------------------------------------------------------

def costliest_stage_reference(frames) -> str:
    """The stage with the largest median milliseconds over ``frames`` (timings dicts)."""
    names = list(frames[0])
    table = np.array([[f[k] for k in names] for f in frames], dtype=float)
    return names[int(np.argmax(np.median(table, axis=0)))]


def _stage_call(fn, case):
    out = fn(*case.args)
    if not isinstance(out, str) or out not in STAGES:
        raise OutputProblem(f"returned {out!r}, not one of the stage names {list(STAGES)}")
    return (np.array(STAGES) == out).astype(float)


_BASE = {"sample": 0.35, "blend": 0.25, "ik": 0.6, "fk": 0.45, "palette": 0.15, "skin": 1.2}


def _timings(rng, winner, n, order=STAGES):
    base = {k: _BASE[k] * rng.uniform(0.8, 1.2) for k in STAGES}
    base[winner] = max(base.values()) * rng.uniform(1.6, 2.5)
    return [{k: float(base[k] * rng.uniform(0.9, 1.1)) for k in order} for _ in range(n)]


def _stage_cases(kind):
    def gen(rng):
        out = []
        for winner in rng.permutation(STAGES)[:4 if kind != "steady" else 6]:
            winner = str(winner)
            n = int(rng.integers(20, 40))
            other = str(rng.choice([s for s in STAGES if s != winner]))
            if kind == "steady":
                frames, label = _timings(rng, winner, n), f"{n} steady frames"
            elif kind == "warm-up":
                frames = _timings(rng, winner, n)
                frames[0][other] += rng.uniform(150.0, 300.0)
                label = f"{n} frames, the first one slow in {other}"
            elif kind == "pause":
                frames = _timings(rng, winner, n)
                frames[int(rng.integers(2, n - 2))][other] += rng.uniform(200.0, 400.0)
                label = f"{n} frames, one long pause in {other}"
            elif kind == "order":
                order = tuple(str(s) for s in rng.permutation(STAGES))
                frames, label = _timings(rng, winner, n, order), "stages in another order"
            else:
                frames, label = _timings(rng, winner, 1), "one frame only"
            out.append(Case((frames,), label, data={"frames": frames}))
        return out
    return gen


_FOX: dict = {}


def _fox_cases(rng):
    """The Fox's own timings: 40 frames of the real pipeline, measured now."""
    if "ctrl" not in _FOX:
        fox = locomotion.Character.fox()
        ground = locomotion.HeightField.waves()
        _FOX["ctrl"] = locomotion.Locomotion(fox, ground)
    ctrl = _FOX["ctrl"]
    frames = []
    for k in range(40):
        t = ctrl.step(1 / 30, 60.0 + 20.0 * np.sin(k / 7)).timings
        frames.append({s: float(t[s]) for s in STAGES})
    return [Case((frames,), "the Fox's own timings, measured now", data={"frames": frames})]


def _stage_picture(result):
    recs = pictures.pick(result, 4)
    if not recs:
        return None
    fig = pictures.new_figure(3.2 * len(recs) + 0.4, 2.9)
    axs = fig.subplots(1, len(recs), squeeze=False)[0]
    for ax, rec in zip(axs, recs, strict=True):
        frames = rec.case.data["frames"]
        names = list(STAGES)
        table = np.array([[f[k] for k in names] for f in frames], dtype=float)
        med, mean = np.median(table, axis=0), table.mean(axis=0)
        x = np.arange(len(names))
        ax.bar(x - 0.2, med, 0.4, color=pictures.GHOST, label="median")
        ax.bar(x + 0.2, mean, 0.4, color="#bbbbbb", hatch="//", label="mean")
        ref_i, out_i = int(np.argmax(rec.ref)), int(np.argmax(rec.out))
        ax.scatter([ref_i], [med[ref_i]], marker="v", s=120, color="k", label="reference",
                   zorder=3)
        ax.scatter([out_i], [max(med[out_i], mean[out_i]) * 1.05], marker="*", s=160,
                   color=pictures.error_colour(0.0 if rec.ok else 1e9, 1.0), edgecolors="k",
                   label="yours", zorder=4)
        ax.set_xticks(x, names, rotation=45, fontsize=7)
        ax.set_yscale("log")
        mark = "✓" if rec.ok else "✗"
        ax.set_title(f"{mark} {rec.subtest[:30]}\n{rec.case.label[:38]}", fontsize=8,
                     color="#1a7f37" if rec.ok else "#cf222e")
    axs[0].set_ylabel("ms per frame", fontsize=8)
    axs[0].legend(fontsize=6)
    fig.suptitle("median and mean milliseconds per stage (log scale)", fontsize=9)
    return fig


@checker(
    reference=costliest_stage_reference,
    forbid=(),
    subtests=[
        SubTest("steady frames: the stage with the most milliseconds", _stage_cases("steady"),
                metrics.close, tol=0.5, call=_stage_call,
                hint="look at every stage's times over all the frames, then pick the largest"),
        SubTest("a slow first frame does not decide", _stage_cases("warm-up"), metrics.close,
                tol=0.5, call=_stage_call,
                hint="the first frame pays for warming up: a mean or a maximum follows it; "
                     "the median does not"),
        SubTest("one long pause does not decide", _stage_cases("pause"), metrics.close,
                tol=0.5, call=_stage_call,
                hint="one frame paused by the computer is not the stage's cost: use the "
                     "median over the frames"),
        SubTest("the stages in another order", _stage_cases("order"), metrics.close, tol=0.5,
                call=_stage_call, hint="take the names from the dicts' keys, not positions"),
        SubTest("one frame only", _stage_cases("one"), metrics.close, tol=0.5,
                call=_stage_call, hint="with one frame the median is that frame"),
        SubTest("the Fox's own timings, measured now", _fox_cases, metrics.close, tol=0.5,
                call=_stage_call, hint="the same rule on real measurements"),
    ],
    picture=_stage_picture,
)
def costliest_stage(fn):
    """Check ``fn(frames) -> name``: the costliest stage of the pipeline.

    ``frames`` is a list of per-frame timings dicts ``{stage: milliseconds}`` (the
    ``Frame.timings`` of successive frames, every dict with the same keys, in any order).
    Return the name (a key) of the stage whose **median** time over the frames is the
    largest, so that a slow first frame or one long pause does not decide.
    """
