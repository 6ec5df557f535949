"""Parametric curves for animation: Hermite, Catmull-Rom, Kochanek-Bartels (TCB).

Lecture section "Křivky": a curve is a map ``t -> Q(t)``; one Hermite segment
is given by two points ``P0, P1`` and two tangent vectors ``P'0, P'1``::

    Q(u) = P0 F0(u) + P1 F1(u) + P'0 F2(u) + P'1 F3(u),   u in [0, 1]

with ``F0 = 2u³ - 3u² + 1``, ``F1 = -2u³ + 3u²``, ``F2 = u³ - 2u² + u`` and
``F3 = u³ - u²``. Catmull-Rom and Kochanek-Bartels splines are chains of such
segments with a rule for the tangents.

The protocol
------------
Every curve here has

* ``grid`` -- the knot parameters, shape ``(K,)``, strictly increasing;
* ``evaluate(t, derivative=0)`` -- positions (0), first (1) or second (2)
  derivatives with respect to ``t``, vectorised over an array ``t`` of any
  shape; the result has shape ``t.shape + (D,)`` for points of dimension ``D``
  (``t.shape`` for scalar keys given as a 1-D array).

``t`` outside ``[grid[0], grid[-1]]`` raises ``ValueError``; values within
``1e-12`` times the parameter range of an end are clamped to it (so that
``np.linspace(grid[0], grid[-1], n)`` never fails on rounding).

The package, in the order the lessons build it:

* :mod:`~animlib.curves.hermite` -- the Hermite basis, the shared
  piecewise-cubic kernel and :class:`Hermite`;
* :mod:`~animlib.curves.catmull_rom` -- :class:`CatmullRom` and
  :class:`KochanekBartels` (tangent rules on Hermite chains);
* :mod:`~animlib.curves.arc_length` -- :func:`by_arc_length`, which accepts any
  object with the protocol;
* :mod:`~animlib.curves.easing` -- speed profiles and :func:`smoothstep`;
* :mod:`~animlib.curves.rotation_curves` -- quaternion keys
  (:class:`SlerpCurve`, :class:`QuaternionKochanekBartels`).

Every constructor takes its options by keyword (``CatmullRom(p, closed=True,
alpha=0.5)``).

The references (Kochanek & Bartels 1984, Catmull & Rom 1974, Yuksel et al.
2011, Shoemake 1985) are given in the module that implements each method.
"""
from __future__ import annotations

from .arc_length import ArcLengthCurve, by_arc_length
from .catmull_rom import CatmullRom, KochanekBartels
from .easing import ease_in, ease_in_out, ease_out, linear, smoothstep
from .hermite import HERMITE_MATRIX, Hermite, hermite_basis
from .rotation_curves import QuaternionKochanekBartels, SlerpCurve

__all__ = [
    "HERMITE_MATRIX",
    "hermite_basis",
    "Hermite",
    "CatmullRom",
    "KochanekBartels",
    "ArcLengthCurve",
    "by_arc_length",
    "smoothstep",
    "linear",
    "ease_in",
    "ease_out",
    "ease_in_out",
    "SlerpCurve",
    "QuaternionKochanekBartels",
]
