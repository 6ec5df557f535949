"""Checkers for the skeleton and clip exercises (lessons 06, 07).

* ``chain_fk(fn)`` -- ``fn(angles, lengths) -> (n + 1, 2)``: joint positions of
  a planar chain; ``angles (n,)`` are *relative* joint angles (radians,
  counter-clockwise), ``lengths (n,)`` the bone lengths; the chain starts at the
  origin pointing along +x. Row 0 is the root (the origin), row ``k`` the end of
  bone ``k``.
* ``forward_kinematics(fn)`` -- ``fn(parents, local) -> (J, 4, 4)``: model
  matrices from local 4×4 matrices ``local (J, 4, 4)`` and parent indices
  ``parents (J,)`` in topological order (``parents[0] == -1``):
  ``model[j] = model[parents[j]] @ local[j]``.
* ``sample_linear(fn)`` -- ``fn(times, values, t) -> (D,)``: a keyframed
  channel sampled at a float ``t`` with linear interpolation, holding the end
  keys outside ``[times[0], times[-1]]``; ``times (K,)`` strictly increasing,
  not evenly spaced; ``values (K, D)``.

* ``model_to_local(fn)`` -- ``fn(parents, model) -> (J, 4, 4)``: forward kinematics
  inverted, ``local[j] = inv(model[parents[j]]) @ model[j]`` (the root's own matrix);
  scaled joints included, so a transpose is not an inverse.
* ``sign_continuity(fn)`` -- ``fn(q) -> (F, 4)``: quaternions ``q (F, 4)`` along time
  with signs flipped so consecutive ones have ``dot >= 0``, frame 0 kept
  (:func:`animlib.quaternion.align_signs`); compared component by component.
* ``pendulum_period(fn)`` -- ``fn(length, amplitude, g=9.81) -> float``: the exact
  period (s) of a simple pendulum released at rest at ``amplitude`` (rad, up to
  150°); relative error, tolerance 0.1 %.

Positions are compared by distance (metres), matrices element by element.
"""
from __future__ import annotations

import numpy as np

from animlib import quaternion as quat
from animlib.clip import Track
from animlib.skeleton import Pose, Skeleton
from animlib.skeleton import forward_kinematics as _fk

from . import metrics
from . import pictures
from ._core import Case, SubTest, checker, stack_calls

__all__ = ["chain_fk", "forward_kinematics", "sample_linear", "model_to_local", "sign_continuity",
           "pendulum_period"]

TOL = 1e-9


def _distance(out, ref, case=None):
    return metrics.distance(out, ref, case)


_distance.unit = "m"


def _max_abs(out, ref, case=None):
    return np.abs(np.asarray(out, float) - np.asarray(ref, float))


_max_abs.unit = ""


# -- chain_fk ---------------------------------------------------------------------------

def reference_chain_fk(angles, lengths):
    """Planar chain FK through :func:`animlib.skeleton.forward_kinematics`."""
    a = np.asarray(angles, dtype=float)
    n = len(a)
    t = np.zeros((n + 1, 3))
    t[1:, 0] = np.asarray(lengths, dtype=float)
    sk = Skeleton([f"j{k}" for k in range(n + 1)], np.arange(n + 1) - 1,
                  Pose(np.ones((n + 1, 3)), quat.identity((n + 1,)), t))
    ang = np.concatenate([a, [0.0]])
    q = quat.from_axis_angle(np.tile([0.0, 0.0, 1.0], (n + 1, 1)), ang)
    return _fk(sk, sk.bind.replace(rotation=q))[:, :2, 3]


def _chain_straight(rng):
    return [Case((np.zeros(3), np.array([1.0, 0.5, 0.25])), "all angles 0 (straight along +x)")]


def _chain_one_joint(rng):
    return [Case((np.array([0.0, np.pi / 2, 0.0]), np.array([1.0, 1.0, 1.0])),
                 "only joint 1 bent by 90°: bones 2 and 3 turn with it"),
            Case((np.array([np.pi / 4, 0.0, 0.0, 0.0]), np.ones(4)),
                 "only the root turned by 45°: the whole chain turns")]


def _chain_random(rng):
    out = []
    for n in (2, 4, 6):
        out.append(Case((rng.uniform(-np.pi, np.pi, n), rng.uniform(0.2, 1.5, n)),
                        f"random {n}-bone chain"))
    return out


def _chain_picture_extract(rec):
    return rec.ref, rec.out


@checker(
    reference=reference_chain_fk,
    forbid=("animlib.skeleton.forward_kinematics", "animlib.ik.chain_positions",
            "animlib.ik.Chain.forward", "animlib.dynamics.pendulum_positions"),
    subtests=[
        SubTest("straight chain: bones laid end to end", _chain_straight, _distance, TOL,
                "With every angle 0 the joints sit at the running sums of the lengths "
                "along +x, starting with the root at the origin (n + 1 rows)."),
        SubTest("a joint's rotation moves all its descendants", _chain_one_joint, _distance,
                TOL, "Angles are relative: the direction of bone k is the sum of angles "
                "0..k. Accumulate the angle (or multiply the rotations) down the chain."),
        SubTest("random chains", _chain_random, _distance, TOL,
                "Joint k+1 = joint k + length_k · (cos θ_k, sin θ_k), θ_k = a_0 + … + a_k."),
    ],
    picture=pictures.points_2d(_chain_picture_extract, title="joint positions"),
)
def chain_fk(fn):
    """Check ``fn(angles (n,), lengths (n,)) -> (n + 1, 2)``: planar chain joint positions."""


# -- forward_kinematics --------------------------------------------------------------------

def reference_forward_kinematics(parents, local):
    sk = Skeleton([f"j{k}" for k in range(len(parents))], parents)
    return _fk(sk, local)


def _random_local(rng, J, scale=False):
    q = rng.normal(size=(J, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    s = rng.uniform(0.5, 1.5, (J, 3)) if scale else np.ones((J, 3))
    return Pose(s, q, rng.normal(size=(J, 3))).matrices()


def _fk_chain(rng):
    return [Case((np.array([-1, 0, 1, 2]), _random_local(rng, 4)), "a 4-joint chain")]


def _fk_order(rng):
    # non-commuting local transforms: parent · local, not local · parent
    return [Case((np.array([-1, 0]), _random_local(rng, 2)), "root and one child")]


def _fk_tree(rng):
    parents = np.array([-1, 0, 1, 1, 0, 4, 4, 6])
    return [Case((parents, _random_local(rng, 8)), "a branching tree of 8 joints"),
            Case((parents, _random_local(rng, 8, scale=True)), "a tree with scaled joints")]


def _fk_extract(rec):
    return rec.ref[:, [0, 1], 3], rec.out[:, [0, 1], 3]


@checker(
    reference=reference_forward_kinematics,
    forbid=("animlib.skeleton.forward_kinematics",),
    subtests=[
        SubTest("order: model(parent) @ local, not local @ model(parent)", _fk_order, _max_abs,
                TOL, "Matrices act on column vectors: a child's point goes through its own "
                "local matrix first, then its parent's model matrix: M_parent @ L_child."),
        SubTest("a chain: transforms accumulate from the root", _fk_chain, _max_abs, TOL,
                "The root's model matrix is its local matrix; every other joint multiplies "
                "its parent's model matrix (already computed: parents come first)."),
        SubTest("a branching tree (and scale)", _fk_tree, _max_abs, TOL,
                "Use parents[j], not j − 1: siblings share a parent."),
    ],
    picture=pictures.points_2d(_fk_extract, title="joint positions (x, y)", equal=True),
)
def forward_kinematics(fn):
    """Check ``fn(parents (J,), local (J, 4, 4)) -> (J, 4, 4)``: model matrices of a skeleton."""


# -- sample_linear ---------------------------------------------------------------------------

def reference_sample_linear(times, values, t):
    return Track(times, values, "linear").sample(float(t))


def _sample_call(fn, case):
    times, values = case.args
    grid = case.data["t"]
    return stack_calls(fn, [(times.copy(), values.copy(), float(t)) for t in grid],
                       (values.shape[1],), [f"t = {t:.3g}" for t in grid])


def _sample_shape(case):
    return (len(case.data["t"]), case.args[1].shape[1])


_KEYS_T = np.array([0.0, 0.4, 1.0, 1.3, 2.5])
_KEYS_V = np.array([[0.0, 1.0], [2.0, 0.0], [1.0, -1.0], [1.5, 0.5], [-1.0, 2.0]])


def _sample_at_keys(rng):
    return [Case((_KEYS_T, _KEYS_V), "exactly at the key times", data={"t": _KEYS_T.copy()})]


def _sample_between(rng):
    grid = np.sort(np.concatenate([rng.uniform(0, 2.5, 12), [0.2, 0.7, 1.9]]))
    return [Case((_KEYS_T, _KEYS_V), "between keys (uneven spacing)", data={"t": grid})]


def _sample_outside(rng):
    return [Case((_KEYS_T, _KEYS_V), "before the first and after the last key",
                 data={"t": np.array([-1.0, -0.01, 2.51, 4.0])})]


def _sample_extract(rec):
    return rec.case.data["t"], rec.ref[:, 0], rec.out[:, 0]


@checker(
    reference=reference_sample_linear,
    forbid=("animlib.clip.Track", "animlib.clip.Track.sample"),
    subtests=[
        SubTest("at the keys the keys come back", _sample_at_keys, _max_abs, TOL,
                "At t = times[i] return values[i] exactly, also at the last key.",
                call=_sample_call, shape=_sample_shape),
        SubTest("between keys: u = (t − t_i) / (t_{i+1} − t_i)", _sample_between, _max_abs,
                TOL, "Find the segment with t_i <= t < t_{i+1} (np.searchsorted) and "
                "normalise by that segment's own length: the keys are not evenly spaced.",
                call=_sample_call, shape=_sample_shape),
        SubTest("outside the keys the end values are held", _sample_outside, _max_abs, TOL,
                "Clamp: before the first key return the first value, after the last the "
                "last (no extrapolation).", call=_sample_call, shape=_sample_shape),
    ],
    picture=pictures.series(_sample_extract, xlabel="t (s)", ylabel="value[0]",
                            usable=lambda r: len(r.case.data["t"]) > 2),
)
def sample_linear(fn):
    """Check ``fn(times (K,), values (K, D), t) -> (D,)``: linear sampling with held ends."""


# -- model_to_local (lesson 06, stretch) -------------------------------------------------------

def reference_model_to_local(parents, model):
    """Local matrices back from model matrices: ``L_j = F_parent(j)⁻¹ F_j``, the root's own."""
    model = np.asarray(model, dtype=float)
    parents = np.asarray(parents)
    out = model.copy()
    child = parents >= 0
    out[child] = np.linalg.inv(model[parents[child]]) @ model[child]
    return out


def _model_of(parents, local):
    return reference_forward_kinematics(np.asarray(parents), local)


def _m2l_root(rng):
    parents = np.array([-1, 0, 1])
    return [Case((parents, _model_of(parents, _random_local(rng, 3))),
                 "a 3-joint chain: the root's local matrix is its model matrix")]


def _m2l_order(rng):
    parents = np.array([-1, 0])
    return [Case((parents, _model_of(parents, _random_local(rng, 2))),
                 "root and one child (F_parent⁻¹ · F, not F · F_parent⁻¹)")]


def _m2l_tree(rng):
    parents = np.array([-1, 0, 1, 1, 0, 4, 4, 6])
    return [Case((parents, _model_of(parents, _random_local(rng, 8))),
                 "a branching tree of 8 joints")]


def _m2l_scale(rng):
    parents = np.array([-1, 0, 1, 0])
    return [Case((parents, _model_of(parents, _random_local(rng, 4, scale=True))),
                 "scaled joints: the model matrices are not rigid")]


@checker(
    reference=reference_model_to_local,
    forbid=("animlib.skeleton.model_to_local",),
    subtests=[
        SubTest("the root keeps its model matrix", _m2l_root, _max_abs, 1e-8,
                "parents[root] == −1 has no parent: L_root = F_root. (In Python model[-1] is "
                "the *last* joint, not 'no parent'.)"),
        SubTest("order: inv(F_parent) @ F_j, not F_j @ inv(F_parent)", _m2l_order, _max_abs,
                1e-8, "Solve F_j = F_parent · L_j for L_j: multiply by F_parent⁻¹ on the left."),
        SubTest("a branching tree: divide by the parent, not the previous joint", _m2l_tree,
                _max_abs, 1e-8, "Use parents[j], not j − 1: siblings share a parent."),
        SubTest("scaled joints: a true inverse, not a transpose", _m2l_scale, _max_abs, 1e-8,
                "The transpose inverts only a rotation; with translation and scale use "
                "np.linalg.inv (or invert S, R, T separately)."),
    ],
    picture=pictures.points_2d(_fk_extract, title="local translations (x, y)", equal=True),
)
def model_to_local(fn):
    """Check ``fn(parents (J,), model (J, 4, 4)) -> (J, 4, 4)``: local matrices back from model."""


# -- sign_continuity (lesson 07, break and fix) -----------------------------------------------

def reference_sign_continuity(q):
    """Flip signs along time so consecutive quaternions have ``dot >= 0`` (the first frame kept)."""
    return quat.align_signs(np.asarray(q, dtype=float), axis=0)


def _turn(angles, axis=(0.3, 1.0, -0.2)):
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    return quat.from_axis_angle(np.tile(axis, (len(angles), 1)), np.asarray(angles, float))


def _signs_one(rng):
    q = _turn(np.linspace(0.1, 1.2, 12))
    q[7:] *= -1
    return [Case((q,), "one sign flip at frame 7 (and it stays flipped)")]


def _signs_many(rng):
    q = _turn(np.linspace(-0.4, 0.9, 16))
    s = np.ones(16)
    s[[3, 4, 5, 9, 11, 12]] = -1                      # flips on consecutive frames too
    return [Case((q * s[:, None],), "flips on several consecutive frames")]


def _signs_first(rng):
    q = _turn(np.linspace(0.2, 0.8, 8))
    return [Case((-q,), "the first frame has w < 0: keep it, follow it")]


def _signs_through_180(rng):
    # a turn that passes 180°: w changes sign *without* a flip; 'make w >= 0' breaks it
    q = _turn(np.linspace(2.6, 3.8, 13), axis=(0.0, 1.0, 0.0))
    q[6:] *= -1
    return [Case((q,), "a turn through 180° (w crosses 0 smoothly), with a flip")]


def _signs_extract(rec):
    return np.arange(len(rec.ref)), rec.ref[:, 0], rec.out[:, 0]


@checker(
    reference=reference_sign_continuity,
    forbid=("animlib.quaternion.align_signs",),
    subtests=[
        SubTest("a single flip is undone", _signs_one, _max_abs, 1e-12,
                "Where dot(q[f − 1], q[f]) < 0 use −q[f]; a flip persists, so every later "
                "frame needs the same correction."),
        SubTest("consecutive flips: compare with the corrected previous frame", _signs_many,
                _max_abs, 1e-12, "Compare q[f] with the already corrected q[f − 1], not the "
                "original one (or multiply the signs cumulatively)."),
        SubTest("the first frame is kept as it is", _signs_first, _max_abs, 1e-12,
                "Only consecutive frames are compared; frame 0 is the anchor, w < 0 is fine."),
        SubTest("continuity, not w >= 0: a turn through 180°", _signs_through_180, _max_abs,
                1e-12, "Forcing w >= 0 makes a flip where a rotation passes 180°. Test the dot "
                "product of neighbours, not the sign of w."),
    ],
    picture=pictures.series(_signs_extract, xlabel="frame", ylabel="w"),
)
def sign_continuity(fn):
    """Check ``fn(q (F, 4)) -> (F, 4)``: the same rotations with consecutive ``dot >= 0``."""


# -- pendulum_period (lesson 07, predict then verify) ---------------------------------------

def reference_pendulum_period(length, amplitude, g=9.81):
    """Exact period of a simple pendulum: ``2π √(l/g) / AGM(1, cos(θ₀/2))``."""
    a, b = 1.0, float(np.cos(0.5 * float(amplitude)))
    for _ in range(40):
        a, b = 0.5 * (a + b), np.sqrt(a * b)
    return 2 * np.pi * np.sqrt(float(length) / float(g)) / a


def _relative(out, ref, case=None):
    return np.abs(np.asarray(out, float) - np.asarray(ref, float)) / np.abs(ref)


_relative.unit = "(relative)"


def _period_small(rng):
    return [Case((l, 0.01), f"l = {l:g} m, amplitude 0.01 rad") for l in (0.25, 1.0, 2.5)]


def _period_g(rng):
    return [Case((1.0, 0.01, 1.62), "the Moon: g = 1.62 m/s²")]


def _period_large(rng):
    return [Case((l, a), f"l = {l:g} m, amplitude {np.degrees(a):.0f}°")
            for l, a in ((1.0, np.radians(60)), (0.5, np.radians(90)), (2.0, np.radians(150)))]


def _period_picture(result):
    """Every case as T / (2π √(l/g)) against the amplitude, on the exact curve (grey)."""
    recs = pictures.pick(result, 12)
    if not recs:
        return None
    fig = pictures.new_figure(5.2, 3.0)
    ax = fig.subplots()
    amp = np.radians(np.linspace(0, 150, 76))
    ax.plot(np.degrees(amp), [reference_pendulum_period(1.0, a, 1.0) / (2 * np.pi) for a in amp],
            color=pictures.GHOST, lw=5, alpha=0.6, label="exact", zorder=1)
    for rec in recs:
        length, a = rec.case.args[:2]
        g = rec.case.args[2] if len(rec.case.args) > 2 else 9.81
        small = 2 * np.pi * np.sqrt(length / g)
        err = float(_relative(rec.out, rec.ref))
        tol = next(s.tol for s in result.subtests if s.name == rec.subtest)
        ax.scatter([np.degrees(a)], [float(rec.out) / small],
                   c=[pictures.error_colour(err if np.isfinite(err) else np.inf, tol)],
                   s=30, edgecolors="k", linewidths=0.4, zorder=2)
        if rec is result.worst and not rec.ok:
            ax.scatter([np.degrees(a)], [float(rec.out) / small], s=180, facecolors="none",
                       edgecolors="red", linewidths=2, zorder=3, label="worst")
    ax.set_xlabel("amplitude (°)", fontsize=8)
    ax.set_ylabel("yours: T / (2π √(l / g))", fontsize=8)
    ax.legend(fontsize=7, loc="upper left")
    ax.tick_params(labelsize=7)
    return fig


@checker(
    reference=reference_pendulum_period,
    forbid=(),
    subtests=[
        SubTest("small swings: T ≈ 2π √(l / g)", _period_small, _relative, 1e-3,
                "Linearise sin θ ≈ θ: θ'' = −(g/l) θ, a harmonic oscillation with ω = √(g/l); "
                "the period is 2π/ω."),
        SubTest("gravity is an argument", _period_g, _relative, 1e-3,
                "Use the g you are given; the period grows as g shrinks (T ∝ 1/√g)."),
        SubTest("large amplitudes: the period grows", _period_large, _relative, 1e-3,
                "sin θ ≈ θ no longer holds: simulate one swing (dynamics.simulate_chain) and "
                "measure the time between turning points, or use the exact formula."),
    ],
    picture=lambda result: _period_picture(result),
    time_limit=10,
)
def pendulum_period(fn):
    """Check ``fn(length, amplitude, g=9.81) -> float``: the period (s) at any amplitude."""
