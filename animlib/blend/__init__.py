"""Clip blending (the lecture's "Míchání klipů").

Everything here works on local SQT poses (:class:`animlib.skeleton.Pose`) and
is vectorised over leading (frame or character) axes. The package follows the
lecture's order:

1. :mod:`~animlib.blend.poses` -- **pose blending**: :func:`lerp_pose` (two
   poses, LERP on scale and translation, NLERP or SLERP on rotations,
   optionally per joint), :func:`blend_poses` (N poses with weights, the
   rotations by a normalised weighted sum on one hemisphere),
   :func:`joint_mask` and :func:`masked` (partial blending: upper body from one
   clip, legs from another), :func:`normalize_blend_weights`.
2. :mod:`~animlib.blend.additive` -- **additive blending**: :func:`difference`
   / :func:`difference_clip` (a pose or clip relative to a reference) and
   :func:`add` (apply it with a weight). Adding a clip's difference to its own
   reference gives the clip back.
3. :mod:`~animlib.blend.trees` and :mod:`~animlib.blend.spaces` -- **blend
   trees**: small nodes evaluated at a normalised time (phase):
   :class:`ClipNode`, :class:`Blend`, :class:`BlendSpace1D`,
   :class:`BlendSpace2D` (gradient-band interpolation), :class:`Additive`,
   :class:`Mask`; weights come from named parameters.
4. :mod:`~animlib.blend.transitions` -- **transitions**:
   :func:`crossfade_weight` (smooth weight curves) and :class:`Transition`
   (cross-fade between two clips or trees, synchronised, frozen or
   independent).

Conventions
-----------
Quaternions are ``(w, x, y, z)``, Hamilton product. Blends take the shortest
path (q ≡ −q) unless ``shortest=False``. Weights are validated: finite,
non-negative, and (where the function says so) normalised to sum to 1; a set
of weights summing to 0 is a ``ValueError``. Times are seconds; a *phase* is a
normalised time in ``[0, 1)`` (time / cycle duration), the way blend trees keep
the feet of phase-aligned clips (walk, run, strafes) in step.

The difference (additive) rotation is ``d = r⁻¹ · q`` (local, on the right of
the reference) and applying it with weight ``w`` gives
``q' = b · slerp(1, d, w)``; translations add ``w (t − t_r)``, scales multiply
by ``(s / s_r)^w``.

References: ozz-animation's BlendingJob and additive blending; Unity Mecanim
blend trees; gradient-band interpolation from R. S. Johansen, *Automated
Semi-Procedural Animation for Character Locomotion*, MSc thesis, Aarhus
University, 2009 (section 6.3), which Mecanim's "2D Freeform Cartesian" uses.
"""
from animlib.blend.additive import add, difference, difference_clip
from animlib.blend.poses import blend_poses, joint_mask, lerp_pose, masked, normalize_blend_weights
from animlib.blend.spaces import (
    BlendSpace1D,
    BlendSpace2D,
    blend_space_1d_weights,
    gradient_band_weights,
)
from animlib.blend.transitions import CURVES, Transition, crossfade_weight
from animlib.blend.trees import Additive, Blend, ClipNode, Mask, Node

__all__ = [
    "normalize_blend_weights", "lerp_pose", "blend_poses", "joint_mask", "masked",
    "difference", "difference_clip", "add",
    "Node", "ClipNode", "Blend", "BlendSpace1D", "BlendSpace2D", "Additive", "Mask",
    "blend_space_1d_weights", "gradient_band_weights",
    "crossfade_weight", "Transition", "CURVES",
]
