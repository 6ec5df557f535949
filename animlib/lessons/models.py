"""Procedural subjects the lessons use by default: skeletons, clips (and meshes).

Sections
--------
1. Skeletons — :func:`humanoid` (21 joints, Y up, metres, facing +Z, T-pose
   bind) and :func:`arm` (a shoulder–elbow–wrist–hand chain along +X).
2. Clips — cyclic procedural clips on the humanoid: :func:`walk`, :func:`run`,
   :func:`strafe_left`, :func:`strafe_right`, :func:`run_left`, :func:`run_right` (the
   lecture's fast run left / right), :func:`aim_up`,
   :func:`aim_straight`, :func:`aim_down`, :func:`wave` (all in :func:`clips`).
3. Meshes — skinned tubes for the skinning lessons: :func:`candy_cylinder` (the
   candy-wrapper subject, 2 or more bones) and :func:`arm_mesh` (shoulder, elbow,
   wrist on a tapered tube), with palettes :func:`twist_palette`,
   :func:`bend_palette`, :func:`chain_palette` and :func:`ring_radius`.

Clip conventions (ready for blending): every clip loops (``loop=True``), its
last key equals its first, and the locomotion clips (walk, run, strafes) are
**phase aligned**: the left foot is planted at normalised time 0 and the right
foot at 0.5. Locomotion is *in place*: the root does not travel; the speed of
travel is the metachannel ``"root_velocity"`` (m/s, model space), and the
metachannel ``"left_contact"`` / ``"right_contact"`` is 1 while that foot is
planted. The pose is built from joint-angle curves (sums of periodic bumps),
then the hips are lifted frame by frame so the lower foot touches the ground
(``y = 0``) — a one-line form of procedural foot planting.
"""
from __future__ import annotations

import numpy as np

from animlib import quaternion as quat
from animlib.clip import Clip, Track
from animlib.skeleton import Pose, Skeleton, forward_kinematics

__all__ = [
    "humanoid", "arm", "HUMANOID_JOINTS",
    "walk", "run", "strafe_left", "strafe_right", "run_left", "run_right", "aim_up",
    "aim_straight", "aim_down", "wave", "clips", "CLIP_NAMES", "LOCOMOTION",
]

# =========================================================================== 1. skeletons

#: (name, parent, offset from the parent in metres) in topological order.
HUMANOID_JOINTS = (
    ("hips", None, (0.0, 0.95, 0.0)),
    ("spine", "hips", (0.0, 0.10, 0.0)),
    ("chest", "spine", (0.0, 0.15, 0.0)),
    ("neck", "chest", (0.0, 0.22, 0.0)),
    ("head", "neck", (0.0, 0.10, 0.02)),
    ("l_shoulder", "chest", (0.18, 0.17, 0.0)),
    ("l_elbow", "l_shoulder", (0.28, 0.0, 0.0)),
    ("l_wrist", "l_elbow", (0.25, 0.0, 0.0)),
    ("l_hand", "l_wrist", (0.08, 0.0, 0.0)),
    ("r_shoulder", "chest", (-0.18, 0.17, 0.0)),
    ("r_elbow", "r_shoulder", (-0.28, 0.0, 0.0)),
    ("r_wrist", "r_elbow", (-0.25, 0.0, 0.0)),
    ("r_hand", "r_wrist", (-0.08, 0.0, 0.0)),
    ("l_hip", "hips", (0.09, -0.05, 0.0)),
    ("l_knee", "l_hip", (0.0, -0.42, 0.0)),
    ("l_ankle", "l_knee", (0.0, -0.42, 0.0)),
    ("l_toe", "l_ankle", (0.0, -0.06, 0.13)),
    ("r_hip", "hips", (-0.09, -0.05, 0.0)),
    ("r_knee", "r_hip", (0.0, -0.42, 0.0)),
    ("r_ankle", "r_knee", (0.0, -0.42, 0.0)),
    ("r_toe", "r_ankle", (0.0, -0.06, 0.13)),
)


def _skeleton_from_table(table) -> Skeleton:
    names = [n for n, _, _ in table]
    parents = [-1 if p is None else names.index(p) for _, p, _ in table]
    off = np.array([o for _, _, o in table], dtype=float)
    J = len(names)
    return Skeleton(names, parents, Pose(np.ones((J, 3)), quat.identity((J,)), off))


def humanoid() -> Skeleton:
    """A 21-joint humanoid in a T-pose: Y up, metres, facing +Z, 1.7 m tall.

    Joints: hips (root, 0.95 m above the ground), spine, chest, neck, head;
    l_/r_ shoulder, elbow, wrist, hand (arms along ±X); l_/r_ hip, knee, ankle,
    toe. Every bind rotation is the identity, so a joint's local axes are the
    model axes in the bind pose. See :data:`HUMANOID_JOINTS`.
    """
    return _skeleton_from_table(HUMANOID_JOINTS)


def arm(lengths=(0.3, 0.25, 0.08), names=("shoulder", "elbow", "wrist", "hand")) -> Skeleton:
    """A serial chain along +X: ``len(lengths) + 1`` joints, identity bind rotations.

    Parameters
    ----------
    lengths : sequence of float
        Bone lengths in metres (zero is allowed).
    names : sequence of str
        ``len(lengths) + 1`` joint names.
    """
    lengths = np.asarray(lengths, dtype=float)
    if lengths.ndim != 1 or np.any(~np.isfinite(lengths)) or np.any(lengths < 0):
        raise ValueError(f"lengths: expected finite non-negative bone lengths, got {lengths}")
    names = tuple(names)
    if len(names) != len(lengths) + 1:
        raise ValueError(f"names: expected {len(lengths) + 1} names for {len(lengths)} bones")
    J = len(names)
    off = np.zeros((J, 3))
    off[1:, 0] = lengths
    return Skeleton(names, np.arange(J) - 1, Pose(np.ones((J, 3)), quat.identity((J,)), off))


# =========================================================================== 2. clips

CLIP_NAMES = ("walk", "run", "strafe_left", "strafe_right", "run_left", "run_right", "aim_up",
              "aim_straight", "aim_down", "wave")
LOCOMOTION = ("walk", "run", "strafe_left", "strafe_right", "run_left", "run_right")
_KEYS = 33  # keys per cycle (the last repeats the first)
_X, _Y, _Z = np.eye(3)


def _bump(phase, centre, width):
    """A smooth periodic bump (von Mises shape) of height 1 at ``centre``."""
    return np.exp((np.cos(2 * np.pi * (phase - centre)) - 1.0) / (2 * np.pi * width) ** 2)


def _rot(axis, angle):
    return quat.from_axis_angle(np.broadcast_to(axis, np.shape(angle) + (3,)), angle)


def _compose(*qs):
    out = qs[0]
    for q in qs[1:]:
        out = quat.mul(out, q)
    return out


class _Builder:
    """Joint rotations over the key phases of one cycle."""

    def __init__(self, sk: Skeleton, n: int = _KEYS):
        self.sk = sk
        self.phase = np.linspace(0.0, 1.0, n)
        self.rot = np.tile(quat.identity(), (n, sk.n_joints, 1))
        self.root = np.broadcast_to(sk.bind.translation[0], (n, 3)).copy()

    def set(self, joint, q):
        self.rot[:, self.sk.index(joint)] = q

    def pose(self, plant: bool = True) -> Pose:
        t = np.broadcast_to(self.sk.bind.translation, self.rot.shape[:2] + (3,)).copy()
        t[:, 0] = self.root
        pose = Pose(np.ones(t.shape), self.rot, t)
        if plant:  # lift/lower the hips so the lower ankle stays at its bind height
            m = forward_kinematics(self.sk, pose)
            ank = [self.sk.index("l_ankle"), self.sk.index("r_ankle")]
            lowest = m[:, ank, 1, 3].min(axis=1)
            t[:, 0, 1] += self.sk.bind_positions()[ank[0], 1] - lowest
            pose = Pose(pose.scale, pose.rotation, t)
        return pose


def _arms_down(b: _Builder, swing_l, swing_r, elbow, spread=1.25):
    # arms from the T-pose down to the sides (about z), then swung about x (pitch)
    b.set("l_shoulder", _compose(_rot(_X, -swing_l), _rot(_Z, -spread)))
    b.set("r_shoulder", _compose(_rot(_X, -swing_r), _rot(_Z, spread)))
    # the forearm bends forwards: about the arm's own y axis
    b.set("l_elbow", _rot(_Y, -elbow))
    b.set("r_elbow", _rot(_Y, elbow))


def _gait(duration, hip_amp, knee_amp, lean, arm_amp, elbow, bob, speed, sideways=0,
          name=""):
    """A phase-aligned cyclic gait: left foot planted at phase 0, right at 0.5.

    ``sideways`` = 0 walks forward (+Z); ±1 steps to the model's left (+X) or right.
    """
    sk = humanoid()
    b = _Builder(sk)
    ph = b.phase
    w = 2 * np.pi * ph
    # leg swing: a leg is furthest forward (front of the step) at its contact
    swing_l = hip_amp * np.cos(w)
    swing_r = hip_amp * np.cos(w + np.pi)
    # knee: flexes in the swing phase (centred a quarter cycle before contact)
    knee_l = 0.08 + knee_amp * _bump(ph, 0.72, 0.09) + 0.15 * knee_amp * _bump(ph, 0.1, 0.05)
    knee_r = 0.08 + knee_amp * _bump(ph, 0.22, 0.09) + 0.15 * knee_amp * _bump(ph, 0.6, 0.05)
    if sideways == 0:
        # forward swing = negative rotation about +x; the thigh lifts with the knee
        b.set("l_hip", _rot(_X, -swing_l - 0.5 * knee_l))
        b.set("r_hip", _rot(_X, -swing_r - 0.5 * knee_r))
    else:
        # side steps: the stance opens and closes once per cycle, wide when the
        # leading foot lands (left at 0 for strafe_left, right at 0.5 for strafe_right);
        # +z rotation swings the left leg out to +x, -z the right leg out to -x
        spread = 0.03 + hip_amp * (0.5 + 0.5 * sideways * np.cos(w))
        b.set("l_hip", _compose(_rot(_Z, spread), _rot(_X, -0.4 * knee_l)))
        b.set("r_hip", _compose(_rot(_Z, -spread), _rot(_X, -0.4 * knee_r)))
    b.set("l_knee", _rot(_X, knee_l))
    b.set("r_knee", _rot(_X, knee_r))
    b.set("l_ankle", _rot(_X, -0.4 * knee_l + 0.15 * np.sin(w)))
    b.set("r_ankle", _rot(_X, -0.4 * knee_r + 0.15 * np.sin(w + np.pi)))
    b.set("spine", _compose(_rot(_X, lean), _rot(_Y, 0.08 * hip_amp * np.cos(w))))
    b.set("chest", _rot(_Y, -0.15 * hip_amp * np.cos(w)))
    # arms swing against the legs
    _arms_down(b, arm_amp * np.cos(w + np.pi), arm_amp * np.cos(w), elbow)
    b.root[:, 1] -= bob * np.cos(4 * np.pi * ph)
    pose = b.pose()
    times = ph * duration
    vel = np.zeros(3)
    vel[2 if sideways == 0 else 0] = speed if sideways == 0 else speed * sideways
    meta = {
        "root_velocity": Track([0.0, duration], np.stack([vel, vel])),
        "left_contact": Track(times, (np.cos(w) > -0.2).astype(float)[:, None], "step"),
        "right_contact": Track(times, (np.cos(w + np.pi) > -0.2).astype(float)[:, None], "step"),
    }
    return Clip.from_dense(sk.names, times, pose, interpolation="cubic", loop=True,
                           meta=meta, name=name)


def walk(duration: float = 1.1) -> Clip:
    """A cyclic walk in place (1.3 m/s), left foot planted at phase 0."""
    return _gait(duration, 0.42, 1.1, 0.04, 0.35, 0.25, 0.02, 1.3, name="walk")


def run(duration: float = 0.7) -> Clip:
    """A cyclic run in place (3.5 m/s): bigger strides, knees and arms; forward lean."""
    return _gait(duration, 0.65, 1.7, 0.18, 0.6, 1.3, 0.04, 3.5, name="run")


def strafe_left(duration: float = 1.1) -> Clip:
    """Side-stepping to the model's left (+X, 1 m/s), phase aligned with :func:`walk`."""
    return _gait(duration, 0.25, 0.9, 0.02, 0.1, 0.3, 0.015, 1.0, sideways=1, name="strafe_left")


def strafe_right(duration: float = 1.1) -> Clip:
    """Side-stepping to the model's right (−X, 1 m/s), phase aligned with :func:`walk`."""
    return _gait(duration, 0.25, 0.9, 0.02, 0.1, 0.3, 0.015, 1.0, sideways=-1,
                 name="strafe_right")


def run_left(duration: float = 0.7) -> Clip:
    """The lecture's fast run to the left (+X, 3 m/s): wide, quick side steps, phase aligned."""
    return _gait(duration, 0.45, 1.5, 0.1, 0.3, 0.9, 0.03, 3.0, sideways=1, name="run_left")


def run_right(duration: float = 0.7) -> Clip:
    """The lecture's fast run to the right (−X, 3 m/s), the mirror of :func:`run_left`."""
    return _gait(duration, 0.45, 1.5, 0.1, 0.3, 0.9, 0.03, 3.0, sideways=-1, name="run_right")


def _aim(pitch: float, name: str, duration: float = 2.0) -> Clip:
    """Both arms held forward along +Z at ``pitch`` (positive up), breathing slightly."""
    sk = humanoid()
    b = _Builder(sk)
    breath = 0.02 * np.sin(2 * np.pi * b.phase)
    b.set("spine", _rot(_X, -0.3 * pitch + breath))
    b.set("chest", _rot(_X, -0.3 * pitch))
    b.set("neck", _rot(_X, -0.3 * pitch))
    arm_pitch = -0.4 * pitch  # what the spine does not do, the arms do
    # left arm: +x turned to +z is a rotation of -90° about y; then pitch about x
    b.set("l_shoulder", _compose(_rot(_X, arm_pitch), _rot(_Y, -np.pi / 2 + 0.35)))
    b.set("r_shoulder", _compose(_rot(_X, arm_pitch), _rot(_Y, np.pi / 2 - 0.35)))
    b.set("l_elbow", _rot(_Y, -0.6))  # forearms bend in towards the midline
    b.set("r_elbow", _rot(_Y, 0.6))
    b.set("l_knee", _rot(_X, np.full_like(b.phase, 0.1)))
    b.set("r_knee", _rot(_X, np.full_like(b.phase, 0.1)))
    pose = b.pose()
    meta = {"aim_pitch": Track([0.0, duration], [[pitch], [pitch]])}
    return Clip.from_dense(sk.names, b.phase * duration, pose, interpolation="cubic",
                           loop=True, meta=meta, name=name)


def aim_up(duration: float = 2.0) -> Clip:
    """Arms held forward and 45° up (a cycle of breathing), for a directional blend."""
    return _aim(np.pi / 4, "aim_up", duration)


def aim_straight(duration: float = 2.0) -> Clip:
    """Arms held forward, horizontal."""
    return _aim(0.0, "aim_straight", duration)


def aim_down(duration: float = 2.0) -> Clip:
    """Arms held forward and 45° down."""
    return _aim(-np.pi / 4, "aim_down", duration)


def wave(duration: float = 1.0) -> Clip:
    """The right arm raised, the forearm waving side to side once per cycle."""
    sk = humanoid()
    b = _Builder(sk)
    w = 2 * np.pi * b.phase
    _arms_down(b, np.zeros_like(w), np.zeros_like(w), 0.15)
    # right arm up to the side (about z), forearm pointing up and swinging about z
    b.set("r_shoulder", _rot(_Z, np.full_like(w, -0.35)))
    b.set("r_elbow", _rot(_Z, -1.4 + 0.5 * np.sin(w)))
    b.set("r_wrist", _rot(_Z, 0.2 * np.sin(w)))
    b.set("head", _rot(_Y, 0.1 * np.sin(w)))
    pose = b.pose()
    return Clip.from_dense(sk.names, b.phase * duration, pose, interpolation="cubic",
                           loop=True, name="wave")


def clips() -> dict:
    """All procedural clips by name (see :data:`CLIP_NAMES`)."""
    return {n: globals()[n]() for n in CLIP_NAMES}


# =========================================================================== 3. meshes
# Skinned meshes for the skinning lessons (12, 13): closed tubes along the model's
# +x axis, bound to a chain of joints lying on that axis, with smooth convex weights
# (a smoothstep across every inner joint) and at most two influences per vertex.
# They return an :class:`animlib.skinning.SkinnedMesh` with its Skeleton.

from animlib import skeleton as skel  # noqa: E402
from animlib import skinning as sk  # noqa: E402
from animlib.curves.easing import _smoothstep_impl as _smoothstep  # noqa: E402

__all__ += ["candy_cylinder", "arm_mesh", "tube", "chain_palette", "twist_palette",
            "bend_palette", "ring_radius", "angle_stripes"]


def tube(profile_x, profile_r, joint_x, *, segments: int = 32, blend_width: float = 0.5,
         names=None) -> sk.SkinnedMesh:
    """A closed tube around the x axis bound to a chain of joints on the axis.

    Parameters
    ----------
    profile_x, profile_r : array_like, shape (R,)
        Ring positions along x (increasing) and their radii (> 0).
    joint_x : array_like, shape (J,)
        Joint positions along x (increasing); joint ``i`` drives the segment from
        ``joint_x[i]`` to ``joint_x[i+1]`` (the last one to the end of the tube).
    segments : int
        Vertices per ring.
    blend_width : float
        Length of the weight transition centred on each inner joint; the weights
        go from one bone to the next by a smoothstep, so the ring at a joint has
        weights ½, ½.
    names : sequence of str, optional
        Joint names (default ``bone0``, ``bone1``, ...).

    Returns
    -------
    SkinnedMesh
        ``R·segments + 2`` vertices (two cap centres), outward triangles,
        ``(V, 2)`` influences and per-vertex normals.
    """
    xs = np.asarray(profile_x, dtype=np.float64)
    rs = np.asarray(profile_r, dtype=np.float64)
    jx = np.asarray(joint_x, dtype=np.float64)
    if xs.ndim != 1 or xs.shape != rs.shape or len(xs) < 2:
        raise ValueError(f"profile_x: expected matching 1-D profiles, got {xs.shape}, {rs.shape}")
    if np.any(np.diff(xs) <= 0):
        raise ValueError("profile_x: ring positions must increase")
    if np.any(rs <= 0):
        raise ValueError(f"profile_r: radius {rs.min():g} is not positive")
    if jx.ndim != 1 or len(jx) < 1 or np.any(np.diff(jx) <= 0):
        raise ValueError("joint_x: joint positions must be a 1-D increasing array")
    if segments < 3:
        raise ValueError(f"segments: need at least 3, got {segments}")
    if not blend_width > 0:
        raise ValueError(f"blend_width: must be positive, got {blend_width!r}")
    n_r, n_s, n_j = len(xs), int(segments), len(jx)
    a = np.linspace(0.0, 2 * np.pi, n_s, endpoint=False)
    ring = np.stack([np.zeros(n_s), np.cos(a), np.sin(a)], axis=1)
    side = ring[None, :, :] * rs[:, None, None]
    side[..., 0] = xs[:, None]
    verts = np.concatenate([side.reshape(-1, 3), [[xs[0], 0, 0], [xs[-1], 0, 0]]])
    # normals: radial, tilted by the profile's slope; caps point along ∓x
    slope = np.gradient(rs, xs)
    nr = np.concatenate([-slope[:, None, None] * np.ones((n_r, n_s, 1)),
                         np.broadcast_to(ring[None, :, 1:], (n_r, n_s, 2))], axis=2)
    nr = nr / np.linalg.norm(nr, axis=2, keepdims=True)
    normals = np.concatenate([nr.reshape(-1, 3), [[-1.0, 0, 0], [1.0, 0, 0]]])
    # faces (counter-clockwise seen from outside)
    i, s = np.meshgrid(np.arange(n_r - 1), np.arange(n_s), indexing="ij")
    a00 = (i * n_s + s).ravel()
    a01 = (i * n_s + (s + 1) % n_s).ravel()
    a10 = ((i + 1) * n_s + s).ravel()
    a11 = ((i + 1) * n_s + (s + 1) % n_s).ravel()
    quads = np.concatenate([np.stack([a00, a11, a10], 1), np.stack([a00, a01, a11], 1)])
    c0, c1 = n_r * n_s, n_r * n_s + 1
    s1 = np.arange(n_s)
    cap0 = np.stack([np.full(n_s, c0), (s1 + 1) % n_s, s1], 1)
    last = (n_r - 1) * n_s
    cap1 = np.stack([np.full(n_s, c1), last + s1, last + (s1 + 1) % n_s], 1)
    faces = np.concatenate([quads, cap0, cap1]).astype(np.int64)
    # weights: step_i(x) rises from 0 to 1 across inner joint i; bone i gets step_i - step_{i+1}
    x = verts[:, 0]
    steps = [np.ones_like(x)]
    steps += [_smoothstep((x - jx[b]) / blend_width + 0.5) for b in range(1, n_j)]
    steps.append(np.zeros_like(x))
    dense = np.stack([steps[b] - steps[b + 1] for b in range(n_j)], axis=1)
    joints, weights = sk.from_dense(np.clip(dense, 0.0, None), k=min(2, n_j))
    names = [f"bone{b}" for b in range(n_j)] if names is None else list(names)
    parents = np.arange(n_j) - 1
    offsets = np.zeros((n_j, 3))
    offsets[:, 0] = np.diff(np.concatenate([[0.0], jx]))
    bind = skel.Pose(np.ones((n_j, 3)), quat.identity(n_j), offsets)
    skeleton = skel.Skeleton(names, parents, bind)
    return sk.SkinnedMesh(vertices=verts, faces=faces, joints=joints, weights=weights,
                          bind_world=skeleton.bind_matrices(), parents=parents, names=names,
                          normals=normals, skeleton=skeleton,
                          extra={"rings": n_r, "segments": n_s, "profile_x": xs,
                                 "profile_r": rs})


def candy_cylinder(n_bones: int = 2, *, radius: float = 0.5, length: float = 4.0,
                   rings: int = 41, segments: int = 32, blend_width: float | None = None
                   ) -> sk.SkinnedMesh:
    """The classic candy-wrapper subject: a cylinder along x with a chain of bones.

    Parameters
    ----------
    n_bones : int
        Bones of equal length ``length / n_bones`` (2 or 3 in the lessons; more
        bones = the twist spread over helper joints).
    radius, length : float
        Cylinder size; it spans ``x ∈ [0, length]``.
    rings, segments : int
        Rings along the axis and vertices per ring. With an odd ``rings`` and
        two bones a ring lies exactly at the middle joint (weights ½, ½).
    blend_width : float, optional
        Width of the weight transition at each inner joint (default: the bone
        length).

    Returns
    -------
    SkinnedMesh
    """
    if int(n_bones) != n_bones or n_bones < 1:
        raise ValueError(f"n_bones: must be a positive integer, got {n_bones!r}")
    n_bones = int(n_bones)
    bone = length / n_bones
    xs = np.linspace(0.0, length, int(rings))
    jx = bone * np.arange(n_bones)
    return tube(xs, np.full_like(xs, radius), jx, segments=segments,
                blend_width=bone if blend_width is None else blend_width)


def arm_mesh(*, upper: float = 3.0, fore: float = 2.6, hand: float = 1.0,
             radius: float = 0.45, rings: int = 57, segments: int = 28) -> sk.SkinnedMesh:
    """A procedural arm: shoulder, elbow and wrist joints on a tapered tube.

    The radius narrows from the shoulder to the wrist, swells a little at the
    biceps and forearm, and flattens into the hand; joints ``shoulder``,
    ``elbow`` and ``wrist`` sit at ``x = 0, upper, upper + fore``.
    """
    total = upper + fore + hand
    # rings spaced evenly per bone, with one ring exactly at every joint
    bounds = np.array([0.0, upper, upper + fore, total])
    per = np.maximum(2, np.round((int(rings) - 1) * np.diff(bounds) / total).astype(int))
    xs = np.unique(np.concatenate([np.linspace(a, b, n + 1)
                                   for a, b, n in zip(bounds[:-1], bounds[1:], per, strict=True)]))
    u = xs / total
    r = radius * (1.0 - 0.45 * u + 0.12 * np.sin(np.pi * np.clip(xs / upper, 0, 1))
                  + 0.06 * np.sin(np.pi * np.clip((xs - upper) / fore, 0, 1)))
    r = r * np.where(xs > upper + fore, 1.0 - 0.35 * (xs - upper - fore) / hand, 1.0)
    jx = np.array([0.0, upper, upper + fore])
    return tube(xs, r, jx, segments=segments, blend_width=0.35 * fore,
                names=["shoulder", "elbow", "wrist"])


def chain_palette(mesh: sk.SkinnedMesh, local_rotations) -> np.ndarray:
    """Skinning palette ``F(j) A(j)⁻¹`` after rotating the chain's joints locally.

    Parameters
    ----------
    mesh : SkinnedMesh
        A mesh from this module (its skeleton's bind pose is kept for offsets).
    local_rotations : array_like, shape (..., J, 4)
        Local joint rotations (``(w, x, y, z)``) replacing the bind rotations.

    Returns
    -------
    ndarray, shape (..., J, 4, 4)
    """
    q = np.asarray(local_rotations, dtype=np.float64)
    pose = mesh.skeleton.rest_pose(shape=q.shape[:-2]).replace(rotation=q)
    world = skel.forward_kinematics(mesh.skeleton, pose)
    return sk.palette(world, mesh.inverse_bind)


def twist_palette(mesh: sk.SkinnedMesh, angle, *, spread: bool = False,
                  axis=(1.0, 0.0, 0.0)) -> np.ndarray:
    """Palette twisting the last bone by ``angle`` about the tube's axis.

    With ``spread=False`` only the last joint turns (the candy wrapper); with
    ``spread=True`` every joint after the root carries an equal share
    ``angle / (J - 1)`` (twist spreading over helper joints), so the end turns
    by the same total. ``angle`` may be an array ``(...)`` for many poses.
    """
    angle = np.asarray(angle, dtype=np.float64)
    n = mesh.n_joints
    share = np.zeros(n)
    if n > 1:
        if spread:
            share[1:] = 1.0 / (n - 1)
        else:
            share[-1] = 1.0
    q = quat.from_axis_angle(np.asarray(axis, float), angle[..., None] * share)
    return chain_palette(mesh, q)


def bend_palette(mesh: sk.SkinnedMesh, angle, *, axis=(0.0, 0.0, 1.0),
                 joints=None) -> np.ndarray:
    """Palette bending joints (default: all but the root) by ``angle`` about ``axis``."""
    angle = np.asarray(angle, dtype=np.float64)
    n = mesh.n_joints
    share = np.zeros(n)
    share[list(range(1, n)) if joints is None else list(joints)] = 1.0
    q = quat.from_axis_angle(np.asarray(axis, float), angle[..., None] * share)
    return chain_palette(mesh, q)


def ring_radius(mesh: sk.SkinnedMesh, vertices, ring: int) -> np.ndarray:
    """Mean distance of ring ``ring``'s skinned vertices from the ring's skinned centre.

    The centre is the mean of the ring's vertices; ``vertices`` may carry leading
    (frame) axes ``(..., V, 3)``.
    """
    s = mesh.extra["segments"]
    v = np.asarray(vertices)[..., ring * s:(ring + 1) * s, :]
    c = v.mean(axis=-2, keepdims=True)
    return np.linalg.norm(v - c, axis=-1).mean(axis=-1)


def angle_stripes(mesh: sk.SkinnedMesh, stripes: int = 8) -> np.ndarray:
    """Per-triangle stripes by the angle around the tube's x axis (a texture that shows twist).

    Triangle ``f`` gets ``0`` or ``1`` by which of ``stripes`` equal sectors of the angle
    ``atan2(z, y)`` of its bind-pose centre it lies in, alternating, so a tube painted
    with it carries ``stripes`` straight stripes along its length; a twist winds them
    into helices, and a flip of the twist shows as stripes that turn back.

    Returns
    -------
    ndarray, shape (F,)
        Cell scalars for ``mesh.faces``.
    """
    if int(stripes) != stripes or stripes < 2 or stripes % 2:
        raise ValueError(f"stripes: an even integer >= 2, got {stripes!r}")
    c = np.asarray(mesh.vertices, dtype=np.float64)[mesh.faces].mean(axis=1)
    phi = np.mod(np.arctan2(c[:, 2], c[:, 1]), 2 * np.pi)
    sector = np.floor(phi / (2 * np.pi) * stripes).astype(int) % int(stripes)
    return (sector % 2).astype(np.float64)
