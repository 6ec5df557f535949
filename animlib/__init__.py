"""animlib — small, correct, vectorised computer-animation maths for teaching.

One module per topic of the lecture (the lessons in ``notebooks/`` follow the same order):

- ``rotation``, ``quaternion`` — rotation matrices, quaternions, LERP/NLERP/SLERP (lessons 01–02)
- ``curves`` — Hermite, Catmull-Rom, Kochanek-Bartels, arc length, rotation curves (03–05)
- ``skeleton``, ``clip``, ``motion``, ``mocap``, ``io.bvh``, ``dynamics`` — skeletons, forward
  kinematics, keyframed clips, sampled takes (``Motion``), motion capture, forward dynamics (06–07)
- ``blend``, ``compress`` — clip blending and channel compression (08–09)
- ``ik`` — inverse kinematics (10)
- ``skinning``, ``dualquat``, ``rig``, ``io.gltf`` — rigid, linear blend, dual quaternion and
  advanced skinning; glTF characters (11–12)
- ``data`` — real data shipped with the package: CMU motion capture, glTF characters
- ``viz`` — the lessons' figures and 3D views (one slider framework, one error colour scale);
  ``check`` — the visual checker; ``lessons`` — procedural subjects (``lessons.models``), student
  copies and workspace, the published site (``lessons.student``, ``lessons.workspace``,
  ``lessons.site``)

The pipeline: ``Clip --sample--> Pose --blend--> Pose --ik--> Pose --forward_kinematics-->``
model matrices ``--palette-->`` skinning ``-->`` vertices. Submodules are imported on demand
(``from animlib import quaternion``), so ``import animlib`` stays cheap.

Conventions used everywhere: quaternions are ``(w, x, y, z)`` (scalar first,
Hamilton product); matrices act on column vectors (``v' = M v``); angles are in
radians, times in seconds; every function broadcasts over leading axes.
"""
__version__ = "0.1.0"
