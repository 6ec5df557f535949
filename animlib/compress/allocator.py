"""Bit allocation of the ``"segments"`` method: a greedy search through the hierarchy.

From the top rate, a round robin lowers each component one step wherever the
largest shell error of its joint's subtree (recomputed by forward kinematics
of that subtree only, its parent's matrices being exact for the current state)
stays within the tolerance; then a rebalancing pass raises one component (a
root rotation buys budget for every descendant) and lowers all the others
again while the clip shrinks. Leaf joints such as the thumbs, whose vertices
sit 3 cm from them, end up with few bits; the hips with many.
"""
from __future__ import annotations

import numpy as np

from animlib.compress.compressed import _TARGETS
from animlib.compress.metric import shell_points
from animlib.skeleton import _sqt_to_matrix_impl, forward_kinematics


def _unfold(xyz):
    """Drop-W rotations back to unit quaternions (``w >= 0`` rebuilt from the norm)."""
    w = np.sqrt(np.maximum(1.0 - (xyz * xyz).sum(-1), 0.0))[..., None]
    q = np.concatenate([w, xyz], axis=-1)
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


class _Allocator:
    """Greedy per-segment bit allocation under the shell metric, through the hierarchy.

    State: a rate index (0..``top``) per animated component and segment. A trial lowers one
    component's rate by one step in every segment at once; forward kinematics
    is redone for that joint's subtree only (its parent's model matrices do not
    change), and a segment keeps the lower rate when the largest shell error
    of the subtree's joints over the segment's frames stays within the
    tolerance. All other joints are untouched, so the whole skeleton stays
    within the tolerance after every accepted step.
    """

    def __init__(self, skeleton, model_raw, values, comps, folded, starts, tol, distance, top):
        self.sk, self.raw, self.values = skeleton, model_raw, values   # values: target -> (J, F, D)
        self.comps, self.folded, self.starts, self.tol = comps, folded, starts, tol
        self.F, self.top = model_raw.shape[0], int(top)
        self.seg_of = np.searchsorted(starts, np.arange(self.F), side="right") - 1
        self.V = shell_points(shell_distance=distance).T
        J = skeleton.n_joints
        par = skeleton.parents
        depth = skeleton.depth
        self.subtree = []
        for j in range(J):
            d = np.concatenate([[j], skeleton.descendants(j)]).astype(int)
            lv = [d[depth[d] == k] for k in np.unique(depth[d])]
            order = np.concatenate(lv)
            pos = {int(k): i for i, k in enumerate(order)}
            steps = [(np.array([pos[int(par[k])] for k in idx]),
                      np.array([pos[int(k)] for k in idx]), idx) for idx in lv[1:]]
            self.subtree.append((order, steps))
        self.par = par
        self.local = self._local_all()
        self.model = forward_kinematics(skeleton, self.local)

    def _local_all(self):
        v = self.values
        rot = v["rotation"].copy()
        rot[self.folded] = _unfold(rot[self.folded][..., 1:])
        return _sqt_to_matrix_impl(v["scale"], rot, v["translation"]).swapaxes(0, 1)

    def _local_joint(self, j, override=None):
        v = {k: self.values[k][j] for k in _TARGETS}
        if override is not None:
            tgt, k, x = override
            v[tgt] = v[tgt].copy()
            v[tgt][:, k] = x
        rot = _unfold(v["rotation"][:, 1:]) if self.folded[j] else v["rotation"]
        return _sqt_to_matrix_impl(v["scale"], rot, v["translation"])

    def trial(self, j, local_j):
        """Model matrices and errors of ``j``'s subtree with a new local transform."""
        order, steps = self.subtree[j]
        p = self.par[j]
        sub_model = np.empty((self.F, len(order), 4, 4))
        sub_model[:, 0] = local_j if p < 0 else self.model[:, p] @ local_j
        for pi, ii, idx in steps:          # one step per depth level of the subtree
            sub_model[:, ii] = sub_model[:, pi] @ self.local[:, idx]
        d = (self.raw[:, order] - sub_model)[..., :3, :] @ self.V
        err = np.sqrt((d * d).sum(axis=-2)).max(axis=-1)            # (F, n)
        return order, sub_model, err

    def _step(self, c, delta, bits, levels_of):
        """Move component ``c``'s rate by ``delta`` in every segment where the subtree's
        shell error stays within the tolerance; returns the number of segments moved."""
        tgt, j, k = self.comps[c]
        cand = bits[c] > 0 if delta < 0 else bits[c] < self.top
        if not cand.any():
            return 0
        tb = bits[c] + delta * cand
        x = levels_of[c][tb[self.seg_of], np.arange(self.F)]
        order, sub_model, err = self.trial(j, self._local_joint(j, (tgt, k, x)))
        seg_err = np.maximum.reduceat(err.max(axis=1), self.starts)
        ok = cand & (seg_err <= self.tol)
        if ok.any():
            bits[c, ok] += delta
            fm = ok[self.seg_of]
            self.values[tgt][j][fm, k] = x[fm]
            self.local[fm, j] = self._local_joint(j)[fm]
            self.model[np.ix_(fm, order)] = sub_model[fm]
        return int(ok.sum())

    def _lower(self, bits, levels_of, seq, max_rounds):
        for _ in range(max_rounds):   # each round lowers every component by at most one step
            if not sum(self._step(c, -1, bits, levels_of) for c in seq):
                break

    def _snapshot(self):
        return ({k: v.copy() for k, v in self.values.items()}, self.local.copy(),
                self.model.copy())

    def _restore(self, snap):
        vals, self.local, self.model = snap
        for k, v in vals.items():
            self.values[k][:] = v

    def run(self, levels_of, cost, max_rounds=80, rebalance=None):
        """Allocate the bit rates; ``levels_of[c]`` is component c's decoded ``(B, F)``.

        1. Round robin from the top rate: every component is lowered by one step per
           round wherever the tolerance allows, until no step is accepted (this
           shares the error budget out evenly rather than first come, first served).
        2. Rebalance: for each component (the ``rebalance`` first, nearest the
           root first; default all), raise its rate by one step and lower all the
           others again; keep the change when the clip gets smaller (``cost``:
           bits per component, rate and segment). A component near the root
           buys error budget for all its descendants.
        """
        S = len(self.starts)
        bits = np.full((len(self.comps), S), self.top)
        seq = sorted(range(len(self.comps)), key=lambda c: -self.sk.depth[self.comps[c][1]])
        self._lower(bits, levels_of, seq, max_rounds)

        rows = np.arange(len(self.comps))[:, None]
        cols = np.arange(S)[None]

        def size(b):
            return float(cost[rows, b, cols].sum())

        heads = sorted(range(len(self.comps)), key=lambda c: self.sk.depth[self.comps[c][1]])
        for c in heads[:len(heads) if rebalance is None else rebalance]:
            for _ in range(3):
                snap, before, old = self._snapshot(), size(bits), bits.copy()
                if not self._step(c, +1, bits, levels_of):
                    break
                self._lower(bits, levels_of, [s for s in seq if s != c], 4)
                if size(bits) < before:
                    continue
                self._restore(snap)
                bits[:] = old
                break
        return bits
