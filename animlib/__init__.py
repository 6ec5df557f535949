"""animlib — small, correct, vectorised computer-animation maths for teaching.

The package is layered; imports point one way only (maths ← pipeline ← around ←
presentation), and the lessons in ``notebooks/`` walk it in the same order.

Maths (no skeleton)
    ``rotation``, ``quaternion`` — rotation matrices, quaternions, LERP/NLERP/SLERP (lessons
    01–02); ``dualquat`` — dual quaternions, ScLERP (13); ``curves`` — Hermite, Catmull-Rom,
    Kochanek-Bartels, arc length, easing, rotation curves (03–05); ``testing`` —
    ``assert_same_rotation`` (q ≡ −q) for tests.
The pipeline, one stage per module in the order the data flows
    ``skeleton`` (Skeleton, Pose, forward kinematics; 06) → ``clip`` (tracks, sampling) and
    ``motion`` (a sampled take; 07) → ``blend`` (pose blends, additive, trees, blend spaces,
    transitions; 08) → ``ik`` (chain, two-bone, arm7, CCD, DLS, FABRIK; 10–11) →
    ``skinning`` (weights and palette, linear, rotation-based methods, mesh; 12–13) and
    ``rig`` (helper twist joints; 13).
Around the pipeline
    ``compress`` (shell error, quantisation, key reduction, segmented streams, entropy coding;
    09), ``dynamics`` (a pendulum chain; 07), ``mocap`` (clean-up of a take; 07), ``io.bvh``
    and ``io.gltf`` (file formats), ``data`` (the shipped CMU takes and glTF characters).
Presentation (nothing above imports it)
    ``viz`` — the lessons' figures and 3D views (one slider framework, one error colour scale);
    ``check`` — the visual checker; ``lessons`` — procedural subjects (``lessons.models``),
    student copies, the student workspace and the published site.

The pipeline: ``Clip --sample--> Pose --blend--> Pose --ik--> Pose --forward_kinematics-->``
model matrices ``--palette-->`` skinning ``-->`` vertices (``examples/pipeline.py``).
Submodules are imported on demand (``from animlib import quaternion``), so ``import animlib``
stays cheap, and the core (all but the presentation layer) needs only numpy, scipy and
pygltflib.

Conventions used everywhere: quaternions are ``(w, x, y, z)`` (scalar first,
Hamilton product); matrices act on column vectors (``v' = M v``); angles are in
radians, times in seconds; every function broadcasts over leading axes.
"""
__version__ = "0.1.0"
