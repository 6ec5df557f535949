"""animlib — small, correct, vectorised computer-animation maths for teaching.

One module per topic of the lecture (see ``notebooks/00_index.ipynb``):
``rotation`` and ``quaternion`` first; the later topics land module by module.

Conventions used everywhere: quaternions are ``(w, x, y, z)`` (scalar first,
Hamilton product); matrices act on column vectors (``v' = M v``); angles are in
radians, times in seconds; every function broadcasts over leading axes.
"""
__version__ = "0.1.0"
