"""Locomotion: the whole pipeline on the Fox -- speed blend, foot IK on uneven ground, skinning.

The capstone of the course (issue 18) puts every stage together, per frame::

    sample -> blend -> ik -> fk -> palette -> skin

- **sample**: each clip (Survey, Walk, Run) at its own phase, from a table baked once per
  clip (:class:`Character` bakes them; linear keys between table rows, quaternions by nlerp);
- **blend**: Walk and Run by a 1D blend space over speed at one shared, *synchronised*
  normalised phase (advanced by :func:`phase_rate`, so the feet stay in step), and a
  cross-fade between Survey (standing, speed 0) and the moving blend when the speed
  crosses zero;
- **ik**: each leg's two-bone IK (:func:`animlib.ik.two_bone`) puts its foot on the
  :class:`HeightField` under it, weighted by :func:`stance_weight` (1 in stance, 0 in
  swing, computed from the clips' foot height and speed); the pelvis is lowered by
  :func:`pelvis_offset` so the planted legs can reach;
- **fk**: model and world matrices of every joint (the character placed in the world by
  its position and heading);
- **palette**: ``F(j) · IBM(j)``;
- **skin**: dual-quaternion skinning (``"dqs"``, the default) or linear blend skinning
  (``"lbs"``).

Public API
----------
``Character.fox()`` / ``Character.from_gltf(model)``
    The skeleton, rest mesh, weights, clips and the legs (:class:`Leg`: hip, knee, ankle
    and contact joint found by name) with the gait measured from the clips
    (:class:`Gait`: natural speed, cycle length, phase alignment, stance weights).
``HeightField(x, z, heights)`` / ``HeightField.waves(...)`` / ``HeightField.flat(...)``
    The ground: ``heights(x, z)``, ``normals(x, z)``, ``mesh()`` for drawing.
``Locomotion(character, ground, skinning="dqs")``
    One character: ``step(dt, speed) -> Frame`` (``vertices (V, 3)``, ``joints_world
    (J, 4, 4)``, ``ik_weight (L,)``, ``pelvis_offset``, ``timings {stage: ms}``, ...);
    ``place(position, heading)`` puts it in the world.
``Crowd(character, ground, n=100)``
    ``n`` characters at once: ``step(dt, speeds) -> CrowdFrame`` (``vertices (n, V, 3)``,
    ...), every stage vectorised over the crowd axis. Member ``i`` equals a
    :class:`Locomotion` placed at ``crowd.positions[i]``, ``crowd.headings[i]`` and driven
    with the same speeds.
``stance_weight``, ``pelvis_offset``, ``phase_rate``
    The pure functions of the capstone's exercises (vectorised, small).
``STAGES``
    ``("sample", "blend", "ik", "fk", "palette", "skin")``: the keys of every ``timings``.

Conventions
-----------
Lengths are the Fox's model units (its shoulder is about 50 units above the ground: a
unit is roughly a centimetre), speeds in units per second, times in seconds. +y is up;
a character's heading is the angle (radians) of its forward direction from +z towards +x
(heading 0 walks along +z, the clips' forward). Legs are ordered as
:attr:`Character.legs` (for the Fox: left hind, right hind, left fore, right fore).

Edges: ``speed == 0`` stands (Survey, after the cross-fade); a negative or non-finite
speed is a ``ValueError`` (the clips have no backwards walk); a ground too low for a leg
to reach gives that leg straight (stretched towards it), never NaN.
"""
from animlib.locomotion.character import Character, Gait, Leg
from animlib.locomotion.controller import STAGES, Crowd, CrowdFrame, Frame, Locomotion
from animlib.locomotion.gait import pelvis_offset, phase_rate, stance_weight
from animlib.locomotion.ground import HeightField

__all__ = [
    "Character",
    "Leg",
    "Gait",
    "HeightField",
    "Locomotion",
    "Crowd",
    "Frame",
    "CrowdFrame",
    "STAGES",
    "stance_weight",
    "pelvis_offset",
    "phase_rate",
]
