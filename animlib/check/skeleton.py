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

Positions are compared by distance (metres), matrices element by element.
"""
from __future__ import annotations

import numpy as np

from animlib import quaternion as quat
from animlib.clip import Track
from animlib.skeleton import Pose, Skeleton
from animlib.skeleton import forward_kinematics as _fk

from . import pictures
from ._core import Case, SubTest, checker, stack_calls

__all__ = ["chain_fk", "forward_kinematics", "sample_linear"]

TOL = 1e-9


def _distance(out, ref, case=None):
    return np.linalg.norm(np.asarray(out, float) - np.asarray(ref, float), axis=-1)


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
