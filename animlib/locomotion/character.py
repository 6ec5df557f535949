"""A skinned character ready for locomotion: skeleton, mesh, clips, legs and measured gait.

:class:`Character` gathers what the controller needs from a glTF model and measures
each clip's gait once (:class:`Gait`): the natural speed (from how fast the planted feet
travel backwards under the body of an in-place clip), the cycle length, the phase of the
reference foot's mid-stance (used to align the clips' phases) and a table of stance
weights (:func:`~animlib.locomotion.gait.stance_weight` of every foot over the cycle).
The clips are baked into tables of local transforms at their key times, which is what
the controller's ``"sample"`` stage interpolates.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from animlib.skeleton import forward_kinematics
from animlib.skinning import Influences

from .gait import HEIGHT_BAND, SPEED_BAND, stance_weight

__all__ = ["Character", "Leg", "Gait"]

#: Phases per cycle of the gait tables (stance weights, measurement).
GAIT_SAMPLES = 256
#: Longest interval (s) between two rows of a baked clip table.
BAKE_STEP = 1.0 / 60.0

_UPPER = {"hind": ("leg01", "upleg", "upperleg", "thigh"),
          "fore": ("upperarm", "arm01", "frontleg01")}
_SIDES = ("left", "right")


@dataclass(frozen=True)
class Leg:
    """One leg: a two-bone chain hip → knee → ankle and the joint that touches the ground.

    Attributes
    ----------
    label : str
        ``"left hind"``, ``"right fore"``, …
    hip, knee, ankle : int
        Skeleton indices of the chain (``ankle`` is the two-bone IK's end joint).
    contact : int
        The joint on the ground when the foot is planted (the toe, or ``ankle``).
    lengths : (float, float)
        Bind-pose lengths hip–knee and knee–ankle (model units).
    """

    label: str
    hip: int
    knee: int
    ankle: int
    contact: int
    lengths: tuple

    @property
    def reach(self) -> float:
        """``lengths[0] + lengths[1]``: the straight leg's length."""
        return float(self.lengths[0] + self.lengths[1])


@dataclass(frozen=True)
class Gait:
    """A clip's gait, measured from its motion (never keyed by hand).

    Attributes
    ----------
    clip : str
    cycle : float
        Cycle length (s): the clip's duration.
    speed : float
        Natural speed (units/s): how fast the planted feet travel backwards under the
        body of the in-place clip -- for each foot the mean backwards (−z) speed over
        the phases where it is within 10 % of its lift above its lowest point, and the
        median over the feet (0 for the standing clip).
    stride : float
        ``speed · cycle``: ground covered per cycle.
    offset : float
        Phase (``[0, 1)``) of the reference (first) leg's mid-stance: the clip is played
        at ``(φ + offset) mod 1`` so that every moving clip has that foot mid-stance at the
        shared phase ``φ = 0``.
    stance : ndarray, shape (GAIT_SAMPLES + 1, L)
        Stance weight of each leg at phases ``k / GAIT_SAMPLES`` of the clip's own
        time (the last row repeats the first).
    height : ndarray, shape (GAIT_SAMPLES + 1, L)
        Each contact joint's height above its lowest point in the clip.
    foot_speed : ndarray, shape (GAIT_SAMPLES + 1, L)
        Each contact joint's speed relative to the ground, moving at :attr:`speed`.
    sole : ndarray, shape (L,)
        Each contact joint's lowest height in the clip (model space, the clip's floor
        at ``y = 0``).
    """

    clip: str
    cycle: float
    speed: float
    stride: float
    offset: float
    stance: np.ndarray
    height: np.ndarray
    foot_speed: np.ndarray
    sole: np.ndarray


@dataclass(frozen=True)
class _Baked:
    """A clip as a table of local transforms at increasing times (nlerp between rows)."""

    times: np.ndarray        # (K,)
    rotation: np.ndarray     # (K, J, 4), consecutive rows in one hemisphere
    translation: np.ndarray  # (K, J, 3)
    scale: np.ndarray | None  # (K, J, 3), None when the clip keeps the bind scale


class Character:
    """A skinned character with its clips, legs and gait (build with :meth:`fox`).

    Parameters
    ----------
    model : GltfModel
        From :func:`animlib.io.gltf.load`.
    idle : str
        The standing clip (speed 0).
    moving : sequence of str
        The moving clips (in place, walking along +z), sorted by their measured speed.
    legs : sequence of (label, hip, knee, ankle, contact), optional
        Joint names of each leg; default found by name (:meth:`find_legs`).
    pelvis : str, optional
        The joint lowered by the pelvis offset (an ancestor of every leg); default the
        deepest common ancestor of the legs' hips.
    height_band, speed_band : (float, float)
        Of :func:`~animlib.locomotion.gait.stance_weight`.

    Attributes
    ----------
    skeleton, mesh, inverse_bind, joints
        As :class:`~animlib.io.gltf.GltfModel` (``joints``: skeleton index of each skin
        joint).
    influences : Influences
        The mesh's weights, validated once.
    clips : dict of str to Clip
    legs : tuple of Leg
    pelvis : int
    gaits : dict of str to Gait
        One per clip in ``(idle, *moving)``.
    sole : ndarray, shape (L,)
        Each contact joint's lowest height over the clips: its height above the ground
        when planted (the toe's or paw's own thickness).
    moving : tuple of str
        Sorted by natural speed.

    Raises
    ------
    ValueError
        When a clip is missing, a leg cannot be found (the message lists the joint
        names) or is not a chain, or a moving clip does not move.
    """

    def __init__(self, model, *, idle: str = "Survey", moving=("Walk", "Run"), legs=None,
                 pelvis: str | None = None, height_band=HEIGHT_BAND, speed_band=SPEED_BAND):
        for attr in ("skeleton", "mesh", "clips", "inverse_bind", "joints"):
            if not hasattr(model, attr):
                raise TypeError(f"model: expected a GltfModel (animlib.io.gltf), got "
                                f"{type(model).__name__}")
        sk = model.skeleton
        names = (idle, *moving)
        for c in names:
            if c not in model.clips:
                raise ValueError(f"clips: the model has no animation {c!r}; it has "
                                 f"{sorted(model.clips)}")
        if len(moving) < 1:
            raise ValueError("moving: need at least one moving clip")
        self.model = model
        self.skeleton = sk
        self.mesh = model.mesh
        self.inverse_bind = np.asarray(model.inverse_bind, dtype=float)
        self.joints = np.asarray(model.joints, dtype=np.int64)
        self.influences = Influences(self.mesh.joints, self.mesh.weights, len(self.joints))
        self.clips = {c: model.clips[c] for c in names}
        self.idle = idle
        self.legs = tuple(self._legs(legs))
        self.pelvis = self._pelvis(pelvis)
        self.height_band, self.speed_band = tuple(height_band), tuple(speed_band)
        stance_weight(0.0, 0.0, self.height_band, self.speed_band)      # validates the bands
        self._baked = {c: _bake(self.clips[c], sk) for c in names}
        gaits = {c: self._measure(c, moving=c != idle) for c in names}
        order = sorted(moving, key=lambda c: gaits[c].speed)
        for a, b in zip(order, order[1:], strict=False):
            if not gaits[b].speed > gaits[a].speed:
                raise ValueError(f"moving: clips {a!r} and {b!r} have the same speed "
                                 f"{gaits[a].speed:.4g}")
        self.moving = tuple(order)
        self.gaits = gaits
        self.sole = np.min([g.sole for g in gaits.values()], axis=0)

    # -- construction -------------------------------------------------------------
    @classmethod
    def fox(cls) -> "Character":
        """The Khronos Fox (``animlib.data.gltf("Fox")``): Survey, Walk, Run; four legs.

        Returns
        -------
        Character
            Legs left hind, right hind, left fore, right fore; pelvis ``b_Hip_01``.
        """
        from animlib import data

        return cls.from_gltf(data.gltf("Fox"))

    @classmethod
    def from_gltf(cls, model, **kwargs) -> "Character":
        """A character from a loaded glTF model (keywords as the class).

        Parameters
        ----------
        model : GltfModel
        **kwargs
            ``idle``, ``moving``, ``legs``, ``pelvis``, ``height_band``, ``speed_band``.

        Returns
        -------
        Character
        """
        return cls(model, **kwargs)

    @staticmethod
    def find_legs(skeleton) -> list:
        """Leg chains found by joint name: ``(label, hip, knee, ankle, contact)`` names.

        A hind leg's upper joint has ``Leg01``/``UpLeg``/``UpperLeg``/``Thigh`` in its
        name, a fore leg's ``UpperArm``/``Arm01``, with ``Left``/``Right`` (any case);
        the knee and ankle are its child and grand-child, the contact joint the ankle's
        only child if it has one (a toe), else the ankle.

        Parameters
        ----------
        skeleton : Skeleton

        Returns
        -------
        list of tuple
            Hind legs first, then fore legs; left before right.

        Raises
        ------
        ValueError
            When no leg is found, or a leg's joint lacks the two joints below it.
        """
        names = skeleton.names
        out = []
        for kind in ("hind", "fore"):
            for side in _SIDES:
                hits = [j for j, n in enumerate(names)
                        if side in n.lower() and any(k in n.lower() for k in _UPPER[kind])]
                if not hits:
                    continue
                hip = hits[0]
                chain = [hip]
                while len(chain) < 4:
                    kids = skeleton.children(chain[-1])
                    if len(kids) != 1:
                        break
                    chain.append(int(kids[0]))
                if len(chain) < 3:
                    raise ValueError(f"legs: joint {names[hip]!r} ({side} {kind} leg) needs a "
                                     "knee and an ankle below it (one child each)")
                contact = chain[3] if len(chain) > 3 else chain[2]
                out.append((f"{side} {kind}", names[chain[0]], names[chain[1]],
                            names[chain[2]], names[contact]))
        if not out:
            raise ValueError("legs: no leg joints found by name (Left/Right with Leg01, UpLeg, "
                             f"Thigh or UpperArm); joints are {list(names)}; pass legs=")
        return out

    def _legs(self, legs):
        sk = self.skeleton
        spec = self.find_legs(sk) if legs is None else list(legs)
        bind = sk.bind_positions()
        out = []
        for i, item in enumerate(spec):
            if len(item) != 5:
                raise ValueError(f"legs[{i}]: expected (label, hip, knee, ankle, contact), "
                                 f"got {item!r}")
            label, *joints = item
            try:
                hip, knee, ankle, contact = (sk.index(j) for j in joints)
            except ValueError as exc:
                raise ValueError(f"legs[{i}] ({label}): {exc}") from None
            if sk.parents[knee] != hip or sk.parents[ankle] != knee:
                raise ValueError(f"legs[{i}] ({label}): {joints[:3]} is not a parent → child "
                                 "→ grand-child chain")
            if contact != ankle and ankle not in sk.chain(contact):
                raise ValueError(f"legs[{i}] ({label}): contact {joints[3]!r} is not below "
                                 f"the ankle {joints[2]!r}")
            l1 = float(np.linalg.norm(bind[knee] - bind[hip]))
            l2 = float(np.linalg.norm(bind[ankle] - bind[knee]))
            if not (l1 > 0 and l2 > 0):
                raise ValueError(f"legs[{i}] ({label}): a bone of zero length")
            out.append(Leg(str(label), hip, knee, ankle, contact, (l1, l2)))
        return out

    def _pelvis(self, pelvis):
        sk = self.skeleton
        if pelvis is not None:
            p = sk.index(pelvis)
            for leg in self.legs:
                if p not in sk.chain(leg.hip)[:-1]:
                    raise ValueError(f"pelvis: {sk.names[p]!r} is not above the {leg.label} "
                                     "leg's hip")
            return p
        common = None
        for leg in self.legs:
            anc = list(sk.chain(leg.hip)[:-1])
            common = anc if common is None else [a for a in common if a in anc]
        return int(common[-1])

    # -- gait ---------------------------------------------------------------------
    def _measure(self, name: str, *, moving: bool) -> Gait:
        clip = self.clips[name]
        n = GAIT_SAMPLES
        dur = float(clip.duration)
        if not dur > 0:
            raise ValueError(f"clips: {name!r} has no duration")
        ph = np.arange(n + 1) / n
        world = forward_kinematics(self.skeleton, clip.sample(ph * dur, base=self.skeleton))
        contact = [leg.contact for leg in self.legs]
        p = world[:, contact][..., :3, 3]                                 # (n+1, L, 3)
        vel = (np.roll(p[:-1], -1, axis=0) - np.roll(p[:-1], 1, axis=0)) * (n / (2 * dur))
        vel = np.concatenate([vel, vel[:1]])
        height = p[..., 1] - p[..., 1].min(axis=0)
        speed = 0.0
        if moving:
            # each foot's mean backwards speed while it is low (within 10 % of its lift
            # above its lowest point): the travel of the planted foot over its stance time
            low = height[:-1] <= 0.1 * height.max(axis=0)
            per_leg = [-vel[:-1, k, 2][low[:, k]].mean() for k in range(len(self.legs))]
            speed = float(np.median(per_leg))
            if not speed > 0:
                raise ValueError(f"moving: clip {name!r} does not move forward (+z): its "
                                 f"planted feet travel at {speed:.4g} units/s")
        ground_vel = vel + np.array([0.0, 0.0, speed])
        fs = np.linalg.norm(ground_vel, axis=-1)
        w = stance_weight(height, fs, self.height_band, self.speed_band)
        # the reference foot's mid-stance: circular mean of the phases, weighted by stance
        z = np.sum(w[:-1, 0] * np.exp(2j * np.pi * ph[:-1]))
        offset = float(np.mod(np.angle(z) / (2 * np.pi), 1.0)) if moving and abs(z) > 0 else 0.0
        return Gait(name, dur, speed, speed * dur, offset, w, height, fs, p[..., 1].min(axis=0))

    def stance(self, name: str, phase) -> np.ndarray:
        """Stance weights of every leg at clip phases ``phase`` (linear in the table).

        Parameters
        ----------
        name : str
            A clip of :attr:`gaits`.
        phase : array_like, shape (...)
            The clip's own normalised time (wrapped to ``[0, 1)``).

        Returns
        -------
        ndarray, shape (..., L)
        """
        if name not in self.gaits:
            raise ValueError(f"name: no gait {name!r}; have {sorted(self.gaits)}")
        return _table_lerp(self.gaits[name].stance, np.asarray(phase, dtype=float))

    @property
    def reach(self) -> np.ndarray:
        """Each leg's straight length ``(L,)`` (model units)."""
        return np.array([leg.reach for leg in self.legs])

    def __repr__(self) -> str:
        g = ", ".join(f"{c} {self.gaits[c].speed:.1f} u/s" for c in (self.idle, *self.moving))
        return (f"Character({self.skeleton.n_joints} joints, {len(self.mesh.vertices)} vertices, "
                f"{len(self.legs)} legs; {g})")


def _table_lerp(table, phase):
    """Rows of a periodic table ``(n+1, ...)`` at phases (linear, wrapped)."""
    n = len(table) - 1
    f = np.mod(phase, 1.0) * n
    i = np.minimum(f.astype(np.int64), n - 1)
    u = (f - i)[..., None]
    return (1 - u) * table[i] + u * table[i + 1]


def _bake(clip, skeleton) -> _Baked:
    """The clip at its key times (and in between, at most :data:`BAKE_STEP` apart)."""
    keys = [np.asarray(ch.track.times, dtype=float) for ch in clip.channels]
    dur = float(clip.duration)
    t = np.unique(np.concatenate(keys + [np.array([0.0, dur])]))
    t = t[(t >= 0) & (t <= dur)]
    fine = [t[:1]]
    for a, b in zip(t[:-1], t[1:], strict=True):
        k = max(1, int(np.ceil((b - a) / BAKE_STEP - 1e-9)))
        fine.append(a + (b - a) * np.arange(1, k + 1) / k)
    t = np.concatenate(fine)
    pose = clip.sample(t, base=skeleton)
    # consecutive rows in one hemisphere, so that nlerp between them takes the short way
    q = np.array(pose.rotation)
    for k in range(1, len(q)):
        flip = np.sum(q[k] * q[k - 1], axis=-1) < 0
        q[k, flip] = -q[k, flip]
    scale = pose.scale
    const = np.allclose(scale, skeleton.bind.scale[None], atol=1e-12)
    return _Baked(t, q, pose.translation, None if const else scale)
