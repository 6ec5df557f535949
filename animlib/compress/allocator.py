"""Bit allocation of the ``"segments"`` method: a greedy search through the hierarchy.

From the top rate, a round robin lowers each component one step wherever the
largest shell error of its joint's subtree (recomputed by forward kinematics
of that subtree only, its parent's matrices being exact for the current state)
stays within the tolerance. Leaf joints such as the thumbs, whose vertices
sit 3 cm from them, end up with few bits; the hips with many.

*Rounding search* (``rounding="search"``, the default). Rounding every value to the
nearest code spends the error budget blindly: the tolerance is a bound on the worst
sample, and a coarser step is refused because of a few frames where the rounding errors
of a joint's components happen to add up. There, the lowered component's code may move
one step up or down, alone or together with one other component of the same joint moved
one of its own steps (the worst frame is tried first, alone, then batches of 8 frames, all
the moves of a batch in one vectorised forward kinematics); a frame takes the first move that
brings its subtree within the tolerance, and the coarser step is kept when every frame of the
segment fits (a segment gives up at its first frame that no move fixes).

The round robin starts at the coarsest rate at which every component at once keeps the
skeleton within half the tolerance (:meth:`_Allocator._start`): the rounds above it would all
be accepted, so this gives the same allocation in fewer trials.
The codes stay integers on their steps, so the byte format and the decoder do not change;
a moved code costs a slightly larger prediction residual. On the three CMU takes at 24 fps
and 0.01 cm this stores 10.6 % fewer bytes than nearest rounding (18.6:1 → 20.8:1; at 120 fps
31.8:1). It is a greedy form of the trellis search of rate-distortion optimised quantisation,
with the max-norm of the shell error as the constraint.

A trial refused once is not tried again until a joint it depends on (itself, its ancestors,
its subtree) has changed: the state it was refused in has not, so neither would the answer.

A rebalancing pass (``rebalance=True``) can then raise one component (a root rotation
buys budget for every descendant) and lower all the others again while the clip shrinks.

References: N. Frechette, *Animation Compression Library*, https://github.com/nfrechette/acl
(the shell metric and the hierarchical allocation); A. Ortega, K. Ramchandran,
"Rate-distortion methods for image and video compression", IEEE Signal Processing
Magazine 15 (6), 1998 (choosing quantised values by their cost, not by nearness alone).
"""
from __future__ import annotations

import numpy as np

from animlib.compress.compressed import _TARGETS
from animlib.compress.container import STEPS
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
    within the tolerance after every accepted step. With ``search``, a frame over the
    tolerance may move codes by one step (:meth:`_repair`).
    """

    def __init__(self, skeleton, model_raw, values, comps, folded, starts, tol, distance, top,
                 search=True):
        self.sk, self.raw, self.values = skeleton, model_raw, values   # values: target -> (J, F, D)
        self.comps, self.folded, self.starts, self.tol = comps, folded, starts, tol
        self.F, self.top = model_raw.shape[0], int(top)
        self.search = bool(search)
        self.of_joint = {}
        for i, (_, jj, _) in enumerate(comps):
            self.of_joint.setdefault(jj, []).append(i)
        self.seg_of = np.searchsorted(starts, np.arange(self.F), side="right") - 1
        self.V = shell_points(shell_distance=distance).T
        self.raw_points = model_raw[..., :3, :] @ self.V               # (F, J, 3, vertices)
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
        # a trial of joint j reads its ancestors' model matrices and its subtree's transforms:
        # a step refused stays refused until one of these joints changes (``changed``)
        self.related = [np.concatenate([[j], skeleton.descendants(j), skeleton.ancestors(j)])
                        .astype(int) for j in range(J)]
        self.changed = np.zeros(J, int)
        self.stamp, self.failed = 0, {}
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
        d = self.raw_points[:, order] - sub_model[..., :3, :] @ self.V
        err = np.sqrt((d * d).sum(axis=-2)).max(axis=-1)            # (F, n)
        return order, sub_model, err

    def _step(self, c, delta, bits, levels_of):
        """Move component ``c``'s rate by ``delta`` in every segment where the subtree's
        shell error stays within the tolerance; returns the number of segments moved."""
        tgt, j, k = self.comps[c]
        cand = bits[c] > 0 if delta < 0 else bits[c] < self.top
        if not cand.any():
            return 0
        if delta < 0 and self.failed.get(c, -1) >= self.changed[self.related[j]].max():
            return 0                    # refused before, and nothing it depends on moved since
        tb = bits[c] + delta * cand
        x = levels_of[c][tb[self.seg_of], np.arange(self.F)]
        order, sub_model, err = self.trial(j, self._local_joint(j, (tgt, k, x)))
        fe = err.max(axis=1)
        nudges = []
        if delta < 0 and self.search:
            bad = (fe > self.tol) & cand[self.seg_of]
            if bad.any():
                x, fe, sub_model, nudges = self._repair(c, bits, tb, x, fe, sub_model, bad)
        seg_err = np.maximum.reduceat(fe, self.starts)
        ok = cand & (seg_err <= self.tol)
        if ok.any():
            bits[c, ok] += delta
            fm = ok[self.seg_of]
            self.values[tgt][j][fm, k] = x[fm]
            for t2, k2, fr, val in nudges:
                keep = fm[fr]
                self.values[t2][j][fr[keep], k2] = val[keep]
            self.local[fm, j] = self._local_joint(j)[fm]
            self.model[np.ix_(fm, order)] = sub_model[fm]
            self.stamp += 1
            self.changed[j] = self.stamp
        elif delta < 0:
            self.failed[c] = self.stamp
        return int(ok.sum())

    def _trial_moves(self, j, local, fr):
        """Shell errors of ``j``'s subtree at the frames ``fr (n,)`` for ``O`` candidate local
        transforms of ``j`` per frame (``local (O, n, 4, 4)``): the subtree below ``j`` does
        not change, so its transforms relative to ``j`` and their shell points are computed
        once and every candidate costs one product per joint. Returns ``A (O, n, 4, 4)`` (``j``'s
        model matrices), ``rel (n, m, 4, 4)`` (the subtree relative to ``j``: its model
        matrices are ``A @ rel``) and the errors ``(O, n)``."""
        order, steps = self.subtree[j]
        p = self.par[j]
        rel = np.empty((len(fr), len(order), 4, 4))
        rel[:, 0] = np.eye(4)
        loc = self.local[fr]
        for pi, ii, idx in steps:
            rel[:, ii] = rel[:, pi] @ loc[:, idx]
        A = local if p < 0 else self.model[fr, p][None] @ local
        d = self.raw_points[fr][:, order][None] - A[:, :, None, :3, :] @ (rel @ self.V)[None]
        return A, rel, np.sqrt((d * d).sum(axis=-2)).max(axis=-1).max(axis=-1)

    def _repair(self, c, bits, tb, x, fe, sub_model, bad):
        """Frames over the tolerance after lowering component ``c``: try its code one step up
        or down, then with one other component of the joint moved one of its own steps too;
        a frame keeps the first choice within the tolerance. Returns the new values of ``c``,
        the frame errors, the subtree's model matrices and the other components' moves
        ``(target, component, frames, values)``."""
        tgt, j, k = self.comps[c]
        fr = np.flatnonzero(bad)
        base = {t: self.values[t][j][fr].copy() for t in _TARGETS}
        base[tgt][:, k] = x[fr]
        own = STEPS[tb[self.seg_of[fr]]]
        others = [(c2, *self.comps[c2][::2]) for c2 in self.of_joint[j] if c2 != c]
        options = [((tgt, k, s * own),) for s in (1, -1)]
        for c2, t2, k2 in others:
            st = STEPS[bits[c2, self.seg_of[fr]]]
            for s2 in (1, -1):
                options += [((t2, k2, s2 * st),)] + [((tgt, k, s * own), (t2, k2, s2 * st))
                                                     for s in (1, -1)]
        x, fe, sub_model = x.copy(), fe.copy(), sub_model.copy()
        O = len(options)
        delta = {t: np.zeros((O, len(fr), base[t].shape[1])) for t in _TARGETS}
        for o, opt in enumerate(options):
            for t2, k2, dx in opt:
                delta[t2][o, :, k2] += dx
        seg = self.seg_of[fr]
        dead = np.zeros(len(self.starts), bool)
        todo = np.argsort(-fe[fr], kind="stable")           # the worst frames first
        picks, size = {}, 1                   # the worst frame alone first: it often decides
        while len(todo):
            todo = todo[~dead[seg[todo]]]
            batch, todo = todo[:size], todo[size:]
            size = 8
            if not len(batch):
                break
            n = len(batch)
            v = {t: (base[t][batch][None] + delta[t][:, batch]).reshape(O * n, -1)
                 for t in _TARGETS}
            rot = _unfold(v["rotation"][:, 1:]) if self.folded[j] else v["rotation"]
            local = _sqt_to_matrix_impl(v["scale"], rot, v["translation"]).reshape(O, n, 4, 4)
            A, rel, e = self._trial_moves(j, local, fr[batch])
            fixed = e <= self.tol
            dead[seg[batch[~fixed.any(axis=0)]]] = True
            for i in np.flatnonzero(fixed.any(axis=0)):
                o = int(fixed[:, i].argmax())                 # the first option that fits
                f, row = fr[batch[i]], o * n + i
                x[f], fe[f], sub_model[f] = v[tgt][row, k], e[o, i], A[o, i] @ rel[i]
                picks[int(batch[i])] = (o, row, v)
        moved = []
        for _, t2, k2 in others:
            hit = [(fr[b], v[t2][row, k2]) for b, (o, row, v) in picks.items()
                   if any(m[0] == t2 and m[1] == k2 for m in options[o])]
            if hit:
                moved.append((t2, k2, np.array([h[0] for h in hit]),
                              np.array([h[1] for h in hit])))
        return x, fe, sub_model, moved

    def _lower(self, bits, levels_of, seq, max_rounds, delta=-1):
        for _ in range(max_rounds):   # each round lowers every component by at most one step
            if not sum(self._step(c, delta, bits, levels_of) for c in seq):
                break

    def _snapshot(self):
        return ({k: v.copy() for k, v in self.values.items()}, self.local.copy(),
                self.model.copy())

    def _restore(self, snap):
        vals, self.local, self.model = snap
        self.failed.clear()
        for k, v in vals.items():
            self.values[k][:] = v

    def _start(self, levels_of):
        """The rate the round robin starts from: the coarsest at which every component at once
        keeps the whole skeleton within half the tolerance. The rounds from the top rate down
        to it would all be accepted (the errors there are far below the tolerance), so starting
        here gives the same allocation in fewer trials; the state is set to it."""
        rate = self.top
        for r in range(self.top - 1, -1, -1):
            vals = {t: v.copy() for t, v in self.values.items()}
            for c, (t, j, k) in enumerate(self.comps):
                vals[t][j][:, k] = levels_of[c][r]
            rot = vals["rotation"].copy()
            rot[self.folded] = _unfold(rot[self.folded][..., 1:])
            local = _sqt_to_matrix_impl(vals["scale"], rot, vals["translation"]).swapaxes(0, 1)
            model = forward_kinematics(self.sk, local)
            d = (self.raw - model)[..., :3, :] @ self.V
            if np.sqrt((d * d).sum(axis=-2)).max() > 0.5 * self.tol:
                break
            rate = r
        for c, (t, j, k) in enumerate(self.comps):
            self.values[t][j][:, k] = levels_of[c][rate]
        self.local = self._local_all()
        self.model = forward_kinematics(self.sk, self.local)
        return rate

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
        bits = np.full((len(self.comps), S), self._start(levels_of))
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
