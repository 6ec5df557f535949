"""The animation pipeline on one page: clip -> sample -> blend -> IK -> FK -> palette -> skin.

Run from the repository: ``python examples/pipeline.py``. It needs only animlib's core
(numpy, scipy, pygltflib) and the data shipped inside the package.
"""
import numpy as np

from animlib import blend, data, ik, skinning
from animlib.skeleton import forward_kinematics

# 1. a motion-capture take (CMU subject 2, a walk): skeleton + keyframed clip
walk = data.cmu("02_01")
skel, clip = walk.skeleton, walk.clip
print(f"clip {walk.name}: {skel.n_joints} joints, {walk.n_frames} frames "
      f"at {walk.fps:g} fps ({clip.duration:.3f} s)")

# 2. sample two moments of the walk and blend them half-way (per-joint NLERP)
a, b = clip.sample(0.5, base=skel), clip.sample(1.0, base=skel)
pose = blend.lerp_pose(a, b, 0.5)

# 3. two-bone IK: lift the left foot a fifth of the way to the hip; pole: 10 units +z of the knee
foot = skel.index("LeftFoot")
knee, hip = skel.parents[foot], skel.parents[skel.parents[foot]]
p = forward_kinematics(skel, pose)[:, :3, 3]
target = p[foot] + 0.2 * (p[hip] - p[foot])
pose = ik.two_bone(skel, target, p[knee] + [0.0, 0.0, 10.0], end="LeftFoot", pose=pose).pose

# 4. forward kinematics and the skinning palette (the bind pose would give identities)
world = forward_kinematics(skel, pose)
palette = skinning.palette(world, skel.inverse_bind_matrices())
hip_bind = np.append(skel.bind_positions()[hip], 1.0)  # the palette moves bind -> posed
print(f"IK: left foot {np.linalg.norm(world[foot, :3, 3] - target):.1e} from its target "
      f"({target.round(3).tolist()}); palette {palette.shape}: bind-pose hip to posed hip "
      f"within {np.linalg.norm((palette[hip] @ hip_bind)[:3] - world[hip, :3, 3]):.1e}")

# 5. the Fox, running: sample, FK, palette, dual-quaternion skinning of its mesh
fox = data.gltf("Fox")
t = 0.5 * fox.clips["Run"].duration
world = forward_kinematics(fox.skeleton, fox.sample("Run", t))
palette = skinning.palette(world[fox.joints], fox.inverse_bind)
mesh = fox.mesh
v = skinning.dqs(mesh.vertices, mesh.joints, mesh.weights, palette)
print(f"Fox at t={t:.3f} s: {len(v)} vertices skinned with DQS, centroid "
      f"{v.mean(axis=0).round(3).tolist()}, largest move "
      f"{np.linalg.norm(v - mesh.vertices, axis=1).max():.3f}")
