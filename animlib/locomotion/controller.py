"""The locomotion controller: one character (:class:`Locomotion`) or a crowd (:class:`Crowd`).

Both run one engine whose arrays carry a leading crowd axis (``n = 1`` for one
character), so a crowd member and a single controller compute exactly the same thing.
Each :meth:`Locomotion.step` runs the six stages of :data:`STAGES` and times each one.

State per character: the synchronised phase ``φ`` of the moving clips (advanced by
:func:`~animlib.locomotion.gait.phase_rate`), the idle clip's own time, the cross-fade
ramp between standing and moving (it rises over ``fade`` seconds while the speed is
positive and falls while it is 0; the weight is its smoothstep), the position ``(x, z)``
and the heading. The body's base height is the mean ground height under the feet's
rest positions; the feet are then put on the ground by IK, and no contact joint goes
below the ground by more than its own sole height (a swinging foot over a crest is lifted).
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from animlib._validate import as_float_array
from animlib.blend import blend_space_1d_weights

from . import _kernels as K
from .character import Character, _table_lerp
from .gait import pelvis_offset, phase_rate
from .ground import HeightField

__all__ = ["STAGES", "Frame", "CrowdFrame", "Locomotion", "Crowd"]

#: The pipeline's stages, in order (the keys of every ``timings``).
STAGES = ("sample", "blend", "ik", "fk", "palette", "skin")
SKINNING = ("dqs", "lbs")


@dataclass
class Frame:
    """One character's frame (what :meth:`Locomotion.step` returns).

    Attributes
    ----------
    vertices : ndarray, shape (V, 3)
        The skinned mesh in world space (faces: ``character.mesh.faces``).
    joints_world : ndarray, shape (J, 4, 4)
        World matrices of every skeleton joint.
    ik_weight : ndarray, shape (L,)
        Each leg's stance (IK) weight, legs as ``character.legs``.
    pelvis_offset : float
        How far the pelvis was lowered (model units, ``>= 0``).
    timings : dict of str to float
        Milliseconds of each stage of :data:`STAGES`, and ``"total"``.
    phase : float
        The moving clips' synchronised phase in ``[0, 1)``.
    speed : float
    weights : dict of str to float
        The clips' blend weights (summing to 1).
    position : ndarray, shape (3,)
        The root's world position (``y`` the body's base height).
    heading : float
        Radians from +z towards +x.
    feet : ndarray, shape (L, 3)
        World positions of the contact joints after IK.
    targets : ndarray, shape (L, 3)
        The IK targets of the ankles.
    ground : ndarray, shape (L,)
        Ground height under each contact joint.
    reached : ndarray of bool, shape (L,)
        Whether each leg reached its target.
    """

    vertices: np.ndarray
    joints_world: np.ndarray
    ik_weight: np.ndarray
    pelvis_offset: float
    timings: dict
    phase: float
    speed: float
    weights: dict
    position: np.ndarray
    heading: float
    feet: np.ndarray
    targets: np.ndarray
    ground: np.ndarray
    reached: np.ndarray


@dataclass
class CrowdFrame:
    """A crowd's frame: the fields of :class:`Frame` with a leading axis ``n``.

    ``vertices (n, V, 3)``, ``joints_world (n, J, 4, 4)``, ``ik_weight (n, L)``,
    ``pelvis_offset (n,)``, ``phase (n,)``, ``speed (n,)``, ``weights`` dict of
    ``(n,)``, ``position (n, 3)``, ``heading (n,)``, ``feet``/``targets (n, L, 3)``,
    ``ground``/``reached (n, L)``; ``timings`` is per frame for the whole crowd (ms).
    """

    vertices: np.ndarray
    joints_world: np.ndarray
    ik_weight: np.ndarray
    pelvis_offset: np.ndarray
    timings: dict
    phase: np.ndarray
    speed: np.ndarray
    weights: dict
    position: np.ndarray
    heading: np.ndarray
    feet: np.ndarray
    targets: np.ndarray
    ground: np.ndarray
    reached: np.ndarray = field(default=None)

    def member(self, i: int) -> Frame:
        """Character ``i``'s frame as a :class:`Frame`.

        Parameters
        ----------
        i : int

        Returns
        -------
        Frame
        """
        n = len(self.phase)
        if not (isinstance(i, (int, np.integer)) and -n <= i < n):
            raise ValueError(f"i: expected an index in [0, {n}), got {i!r}")
        return Frame(self.vertices[i], self.joints_world[i], self.ik_weight[i],
                     float(self.pelvis_offset[i]), dict(self.timings), float(self.phase[i]),
                     float(self.speed[i]), {k: float(v[i]) for k, v in self.weights.items()},
                     self.position[i], float(self.heading[i]), self.feet[i],
                     self.targets[i], self.ground[i], self.reached[i])


def _positive(x, name, *, zero_ok=False):
    v = float(as_float_array(x, name))
    if not (v > 0 or (zero_ok and v == 0)):
        raise ValueError(f"{name}: expected a value {'>=' if zero_ok else '>'} 0, got {x!r}")
    return v


class _Engine:
    """The batched pipeline behind :class:`Locomotion` and :class:`Crowd`."""

    def __init__(self, character, ground, n, skinning, positions, headings, phases, speed,
                 fade, foot_offset, max_drop):
        if not isinstance(character, Character):
            raise TypeError(f"character: expected a locomotion.Character, got "
                            f"{type(character).__name__}")
        if not isinstance(ground, HeightField):
            raise TypeError(f"ground: expected a locomotion.HeightField, got "
                            f"{type(ground).__name__}")
        if skinning not in SKINNING:
            raise ValueError(f"skinning: {skinning!r} is not one of {SKINNING}")
        self.ch, self.ground, self.n = character, ground, n
        #: the stages' clock (seconds): wall time; ``time.thread_time`` counts CPU time only
        self.clock = time.perf_counter
        self.skinning = skinning
        self.fade = _positive(fade, "fade")
        self.foot_offset = float(as_float_array(foot_offset, "foot_offset"))
        self.max_drop = (0.5 * float(character.reach.min()) if max_drop is None
                         else _positive(max_drop, "max_drop", zero_ok=True))
        self.position = np.zeros((n, 2))
        self.heading = np.zeros(n)
        self.place(positions, headings)
        ph = as_float_array(phases, "phases")
        self.phase = np.mod(np.broadcast_to(ph, (n,)).astype(float), 1.0)
        sp = self._speeds(speed)
        self.ramp = (sp > 0).astype(float)
        self.speed = sp
        self.idle_time = np.zeros(n)
        ch = character
        self._gm = [ch.gaits[c] for c in ch.moving]
        self._speeds_nat = np.array([g.speed for g in self._gm])
        self._cycles = np.array([g.cycle for g in self._gm])
        self._skinner = K.Skinner(ch.mesh.vertices, ch.influences)
        legs = ch.legs
        self._hip = np.array([leg.hip for leg in legs])
        self._knee = np.array([leg.knee for leg in legs])
        self._ankle = np.array([leg.ankle for leg in legs])
        self._contact = np.array([leg.contact for leg in legs])
        self._hip_parent = ch.skeleton.parents[self._hip]
        self._reach = ch.reach
        self._floor = np.maximum(ch.sole, 0.0)      # lowest a contact joint may go, above ground
        bind = ch.skeleton.bind_positions()
        self._rest_xz = bind[self._contact][:, [0, 2]]             # (L, 2), model space
        self._pelvis_parent = int(ch.skeleton.parents[ch.pelvis])

    # -- state -------------------------------------------------------------------
    def _speeds(self, speeds):
        s = as_float_array(speeds, "speed")
        try:
            s = np.broadcast_to(s, (self.n,)).astype(float)
        except ValueError:
            raise ValueError(f"speed: expected one speed or {self.n}, got shape "
                             f"{np.shape(speeds)}") from None
        if np.any(s < 0):
            i = int(np.flatnonzero(s < 0)[0])
            raise ValueError(f"speed: the clips only walk forwards, a speed is >= 0; got "
                             f"{s[i]!r} at [{i}]")
        return s

    def place(self, positions=None, headings=None):
        if positions is not None:
            p = as_float_array(positions, "position", trailing=(2,))
            try:
                self.position = np.array(np.broadcast_to(p, (self.n, 2)), dtype=float)
            except ValueError:
                raise ValueError(f"position: expected (x, z) or {self.n} of them, got shape "
                                 f"{p.shape}") from None
        if headings is not None:
            h = as_float_array(headings, "heading")
            try:
                self.heading = np.array(np.broadcast_to(h, (self.n,)), dtype=float)
            except ValueError:
                raise ValueError(f"heading: expected one angle or {self.n}, got shape "
                                 f"{h.shape}") from None

    def advance(self, dt, speeds):
        dt = float(as_float_array(dt, "dt"))
        if dt < 0:
            raise ValueError(f"dt: expected a time step >= 0, got {dt!r}")
        s = self._speeds(speeds)
        self.speed = s
        self.ramp = np.clip(self.ramp + np.where(s > 0, dt, -dt) / self.fade, 0.0, 1.0)
        rate = phase_rate(s, self._speeds_nat, self._cycles)
        self.phase = np.mod(self.phase + rate * dt, 1.0)
        self.idle_time = np.mod(self.idle_time + dt, self.ch.gaits[self.ch.idle].cycle)
        fwd = np.stack([np.sin(self.heading), np.cos(self.heading)], axis=-1)
        self.position = self.position + (s * dt)[:, None] * fwd

    # -- the pipeline ----------------------------------------------------------------
    def evaluate(self):
        ch = self.ch
        tm = {}
        clock = self.clock
        t0 = clock()
        # sample: every clip at its own time (moving clips at the shared phase + offset)
        times = [self.idle_time] + [np.mod(self.phase + g.offset, 1.0) * g.cycle
                                    for g in self._gm]
        names = (ch.idle, *ch.moving)
        samples = [K.sample(ch._baked[c], t) for c, t in zip(names, times, strict=True)]
        t1 = clock()
        tm["sample"] = t1 - t0
        # blend: 1D blend space over speed, then the cross-fade from standing
        m = self.ramp * self.ramp * (3 - 2 * self.ramp)
        wm = blend_space_1d_weights(self._speeds_nat, self.speed)  # (N, n)
        w = np.concatenate([(1 - m)[None], m[None] * wm])          # (1 + N, n)
        rot, trans, scale = K.blend(samples, w)
        idle = ch.gaits[ch.idle]
        stance = (w[0][:, None] * _table_lerp(idle.stance, times[0] / idle.cycle)
                  + sum(w[1 + k][:, None] * _table_lerp(g.stance, times[1 + k] / g.cycle)
                        for k, g in enumerate(self._gm)))
        stance = np.clip(stance, 0.0, 1.0)                          # (n, L)
        t2 = clock()
        tm["blend"] = t2 - t1
        # ik: place the body, put the feet on the ground, lower the pelvis
        ik = self._ik(rot, trans, scale, stance)
        rot, trans, root = ik["rot"], ik["trans"], ik["root"]
        t3 = clock()
        tm["ik"] = t3 - t2
        world = K.fk(ch.skeleton, K.local_matrices(rot, trans, scale), root)
        t4 = clock()
        tm["fk"] = t4 - t3
        pal = K.palette(world, ch.joints, ch.inverse_bind)
        t5 = clock()
        tm["palette"] = t5 - t4
        verts = self._skinner.dqs(pal) if self.skinning == "dqs" else self._skinner.lbs(pal)
        t6 = clock()
        tm["skin"] = t6 - t5
        timings = {k: 1e3 * v for k, v in tm.items()}
        timings["total"] = 1e3 * (t6 - t0)
        weights = {c: w[i] for i, c in enumerate(names)}
        pos3 = np.stack([self.position[:, 0], root[:, 1, 3], self.position[:, 1]], axis=-1)
        return CrowdFrame(verts, world, stance, ik["drop"], timings, self.phase.copy(),
                          self.speed.copy(), weights, pos3, self.heading.copy(),
                          world[:, self._contact][..., :3, 3], ik["targets"], ik["ground"],
                          ik["reached"])

    def _ik(self, rot, trans, scale, stance):
        ch, n = self.ch, self.n
        c, s = np.cos(self.heading), np.sin(self.heading)
        # the body's base height: mean ground height under the feet's rest positions
        rx = self.position[:, None, 0] + c[:, None] * self._rest_xz[:, 0] \
            + s[:, None] * self._rest_xz[:, 1]
        rz = self.position[:, None, 1] - s[:, None] * self._rest_xz[:, 0] \
            + c[:, None] * self._rest_xz[:, 1]
        base = self.ground._heights(rx, rz).mean(axis=1)            # (n,)
        root = np.zeros((n, 4, 4))
        root[:, 0, 0], root[:, 0, 2], root[:, 2, 0], root[:, 2, 2] = c, s, -s, c
        root[:, 1, 1] = root[:, 3, 3] = 1.0
        root[:, 0, 3], root[:, 1, 3], root[:, 2, 3] = self.position[:, 0], base, \
            self.position[:, 1]
        world = K.fk(ch.skeleton, K.local_matrices(rot, trans, scale), root)
        p = world[..., :3, 3]
        hip, knee, ankle = p[:, self._hip], p[:, self._knee], p[:, self._ankle]
        cont = p[:, self._contact]
        ground = self.ground._heights(cont[..., 0], cont[..., 2])   # (n, L)
        up = np.array([0.0, 1.0, 0.0])
        lift = (ground - base[:, None] + self.foot_offset)[..., None] * up
        on_ground = ankle + lift                                    # ankle targets, planted
        drop = np.minimum(pelvis_offset(hip, on_ground, self._reach, stance), self.max_drop)
        drop = np.atleast_1d(np.asarray(drop, dtype=float))
        down = drop[:, None, None] * up
        fk_ankle = ankle - down
        targets = fk_ankle + stance[..., None] * (on_ground - fk_ankle)
        # no foot through the ground: a (swinging) contact joint stays above its sole height
        lowest = ground + self._floor + self.foot_offset - (cont[..., 1] - ankle[..., 1])
        targets[..., 1] = np.maximum(targets[..., 1], lowest)
        side = np.broadcast_to(root[:, None, :3, 0], hip.shape)      # the body's x axis
        rr, rm, _, reached = K.two_bone_legs(hip - down, knee - down, ankle - down, targets,
                                             side)                  # (n, L, 3, 3)
        R = world[..., :3, :3]
        R = R / np.linalg.norm(R, axis=-2, keepdims=True)           # drop any (uniform) scale
        rp, rh, rk = R[:, self._hip_parent], R[:, self._hip], R[:, self._knee]
        tr = lambda a: np.swapaxes(a, -1, -2)                       # noqa: E731
        # each joint's new local rotation is the world-space correction seen in its
        # parent's frame, times the old one: hip (rr), knee (rm), ankle (undo both, so
        # the foot keeps its world orientation)
        frames = np.concatenate([rp, rh, rk], axis=1)                # (n, 3L, 3, 3)
        fix = np.concatenate([rr, rm, tr(rr @ rm)], axis=1)
        g = K.matrix_to_quat(tr(frames) @ fix @ frames)
        idx = np.concatenate([self._hip, self._knee, self._ankle])
        rot = rot.copy()
        rot[:, idx] = K.qnormalize(K.qmul(g, rot[:, idx]))
        trans = trans.copy()
        if self._pelvis_parent >= 0:
            mp = world[:, self._pelvis_parent, :3, :3]
            trans[:, ch.pelvis] -= np.linalg.solve(mp, down[:, 0, :, None])[..., 0]
        else:
            root[:, 1, 3] -= drop
        return {"rot": rot, "trans": trans, "root": root, "drop": drop, "targets": targets,
                "ground": ground, "reached": reached}


class Locomotion:
    """One character walking over the ground: ``step(dt, speed) -> Frame``.

    Parameters
    ----------
    character : Character
        E.g. :meth:`Character.fox`.
    ground : HeightField, optional
        Default flat at 0.
    skinning : {"dqs", "lbs"}
        Dual-quaternion (default) or linear blend skinning; change it any time with
        the attribute of that name. The batched DQS takes the palette as rigid (the
        Fox's is, to the float32 precision of its file); a character whose clips scale
        its bones wants ``"lbs"``.
    position : (float, float)
        Start ``(x, z)`` of the root.
    heading : float
        Radians from +z towards +x.
    phase : float
        Start phase of the moving clips.
    speed : float
        Start speed; a positive one starts moving (no cross-fade in).
    fade : float
        Length of the standing ↔ moving cross-fade (s).
    foot_offset : float
        Extra height of planted feet above the ground (model units).
    max_drop : float, optional
        Most the pelvis is lowered (default half the shortest leg): a ground out of a
        leg's reach leaves that leg stretched towards it.

    Raises
    ------
    TypeError
        For a character or ground of the wrong type.
    ValueError
        For an unknown skinning method or a bad number.

    Examples
    --------
    >>> fox = Character.fox()
    >>> ctrl = Locomotion(fox, HeightField.waves())
    >>> f = ctrl.step(1 / 30, speed=60.0)
    >>> f.vertices.shape, sorted(f.timings) == sorted(STAGES + ("total",))
    ((1728, 3), True)
    """

    def __init__(self, character, ground=None, skinning: str = "dqs", *, position=(0.0, 0.0),
                 heading: float = 0.0, phase: float = 0.0, speed: float = 0.0,
                 fade: float = 0.3, foot_offset: float = 0.0, max_drop=None):
        ground = HeightField.flat() if ground is None else ground
        self._e = _Engine(character, ground, 1, skinning, position, heading, phase, speed,
                          fade, foot_offset, max_drop)

    character = property(lambda self: self._e.ch)
    ground = property(lambda self: self._e.ground)

    @property
    def skinning(self) -> str:
        """``"dqs"`` or ``"lbs"`` (settable)."""
        return self._e.skinning

    @skinning.setter
    def skinning(self, value):
        if value not in SKINNING:
            raise ValueError(f"skinning: {value!r} is not one of {SKINNING}")
        self._e.skinning = value

    @property
    def position(self) -> np.ndarray:
        """The root's ``(x, z)``."""
        return self._e.position[0].copy()

    @property
    def heading(self) -> float:
        return float(self._e.heading[0])

    @property
    def phase(self) -> float:
        return float(self._e.phase[0])

    def place(self, position=None, heading=None) -> None:
        """Move the character to ``position`` ``(x, z)`` and/or turn it to ``heading``.

        Parameters
        ----------
        position : (float, float), optional
        heading : float, optional
            Radians from +z towards +x.

        Returns
        -------
        None
            The next :meth:`step` starts there.
        """
        self._e.place(position, heading)

    def step(self, dt: float, speed: float) -> Frame:
        """Advance by ``dt`` seconds at ground speed ``speed`` and compute the frame.

        Parameters
        ----------
        dt : float
            Seconds (``>= 0``; 0 recomputes the current frame).
        speed : float
            Units per second, ``>= 0``; 0 stands (Survey, after the cross-fade).

        Returns
        -------
        Frame

        Raises
        ------
        ValueError
            On a negative or non-finite ``dt`` or ``speed``.
        """
        self._e.advance(dt, speed)
        return self._e.evaluate().member(0)


class Crowd:
    """``n`` characters at once, every stage vectorised over the crowd axis.

    Parameters
    ----------
    character : Character
    ground : HeightField, optional
        Default flat at 0.
    n : int
        Number of characters (``>= 1``).
    skinning : {"dqs", "lbs"}
    positions : array_like, shape (n, 2), optional
        Start ``(x, z)`` of each; default a square grid ``spacing`` apart, centred on 0.
    headings, phases : array_like, shape (n,), optional
        Default 0 and evenly spread phases ``i / n``.
    spacing : float
        Of the default grid (model units).
    **kwargs
        ``speed``, ``fade``, ``foot_offset``, ``max_drop`` as :class:`Locomotion`.

    Member ``i`` computes exactly what ``Locomotion(character, ground, skinning,
    position=positions[i], heading=headings[i], phase=phases[i], ...)`` does when stepped
    with the same ``dt`` and ``speeds[i]``.
    """

    def __init__(self, character, ground=None, n: int = 100, skinning: str = "dqs", *,
                 positions=None, headings=None, phases=None, spacing: float = 120.0, **kwargs):
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
            raise ValueError(f"n: expected a positive number of characters, got {n!r}")
        n = int(n)
        ground = HeightField.flat() if ground is None else ground
        if positions is None:
            side = int(np.ceil(np.sqrt(n)))
            i = np.arange(n)
            positions = spacing * np.stack([i % side - (side - 1) / 2,
                                            i // side - (side - 1) / 2], axis=-1)
        phases = np.arange(n) / n if phases is None else phases
        headings = 0.0 if headings is None else headings
        kw = {"speed": 0.0, "fade": 0.3, "foot_offset": 0.0, "max_drop": None}
        unknown = set(kwargs) - set(kw)
        if unknown:
            raise TypeError(f"Crowd: unexpected keyword {sorted(unknown)[0]!r}")
        kw.update(kwargs)
        self._e = _Engine(character, ground, n, skinning, positions, headings, phases,
                          kw["speed"], kw["fade"], kw["foot_offset"], kw["max_drop"])

    n = property(lambda self: self._e.n)
    positions = property(lambda self: self._e.position.copy(), doc="``(n, 2)`` roots' (x, z).")
    headings = property(lambda self: self._e.heading.copy(), doc="``(n,)`` radians.")
    phases = property(lambda self: self._e.phase.copy(), doc="``(n,)`` in [0, 1).")

    def place(self, positions=None, headings=None) -> None:
        """Move / turn the characters (``positions (n, 2)``, ``headings (n,)``; broadcast).

        Parameters
        ----------
        positions : array_like, shape (n, 2) or (2,), optional
        headings : array_like, shape (n,) or (), optional

        Returns
        -------
        None
            The next :meth:`step` starts there.
        """
        self._e.place(positions, headings)

    def step(self, dt: float, speeds) -> CrowdFrame:
        """Advance every character by ``dt`` at its speed and compute the crowd's frame.

        Parameters
        ----------
        dt : float
            Seconds (``>= 0``).
        speeds : array_like, shape (n,) or ()
            Units per second, each ``>= 0``.

        Returns
        -------
        CrowdFrame
            ``vertices (n, V, 3)``, ``timings`` for the whole crowd, ….

        Raises
        ------
        ValueError
            On a negative or non-finite ``dt`` or speed, or speeds of the wrong shape.
        """
        self._e.advance(dt, speeds)
        return self._e.evaluate()
