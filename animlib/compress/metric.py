"""ACL's error metric: virtual vertices on a shell around each joint.

Not per channel but on *virtual vertices*: three points at a shell distance
(ACL's default 3 cm) along each joint's axes, moved to model space through the
whole hierarchy (:func:`shell_error`). A rotation error near the root moves
every descendant. The tolerance of :func:`~animlib.compress.compress` bounds
the *largest* error over all joints and frames of the decompressed clip
(measured, not estimated).

Also here: the raw size of a clip as ACL counts it (:func:`raw_nbytes`) and the
*lever* of each joint (the farthest descendant vertex), which scales the
channel tolerances of the keyframe method.
"""
from __future__ import annotations

import numpy as np

from animlib.skeleton import Pose, Skeleton, forward_kinematics

__all__ = ["SHELL_DISTANCE", "raw_nbytes", "shell_points", "shell_error"]

#: ACL's default virtual-vertex distance, 3 cm, in metres.
SHELL_DISTANCE = 0.03


def raw_nbytes(n_frames: int, n_joints: int) -> int:
    """Raw size of a clip: 10 float32 per joint per sample (ACL's convention).

    Parameters
    ----------
    n_frames, n_joints : int
        Samples and joints of the clip.

    Returns
    -------
    int
        ``n_frames × n_joints × 10 × 4`` bytes (scale 3, rotation 4,
        translation 3 float32).

    See Also
    --------
    CompressedClip.nbytes : the compressed size.
    """
    return int(n_frames) * int(n_joints) * 10 * 4


def shell_points(*, shell_distance: float = SHELL_DISTANCE) -> np.ndarray:
    """The three virtual vertices of a joint, ``shell_distance`` along its x, y, z axes.

    Parameters
    ----------
    shell_distance : float
        Distance from the joint, in the skeleton's length unit (3 cm = 0.03 m).

    Returns
    -------
    ndarray, shape (3, 4)
        One homogeneous point ``(x, y, z, 1)`` per row, in the joint's frame.

    See Also
    --------
    shell_error
    """
    return np.hstack([np.eye(3) * float(shell_distance), np.ones((3, 1))])


def shell_error(skeleton: Skeleton, raw: Pose, lossy: Pose, *,
                shell_distance: float = SHELL_DISTANCE) -> np.ndarray:
    """ACL's error: distance of virtual vertices between raw and lossy poses, in model space.

    Each joint carries three vertices at ``shell_distance`` along its local axes
    (ACL's *shell distance*, :func:`shell_points`); both poses go through forward
    kinematics and the error of a joint in a frame is its largest vertex
    displacement.

    Parameters
    ----------
    skeleton : Skeleton
        ``J`` joints.
    raw, lossy : Pose, frame shape (...)
        Local poses of ``skeleton``; the frame shapes broadcast.
    shell_distance : float
        Shell distance in the skeleton's length unit (3 cm = 0.03 m).

    Returns
    -------
    ndarray, shape (..., J)
        Largest vertex displacement per frame and joint, in the skeleton's
        length unit.

    See Also
    --------
    shell_points, compress
    """
    a = forward_kinematics(skeleton, raw)
    b = forward_kinematics(skeleton, lossy)
    v = shell_points(shell_distance=shell_distance).T   # (4, 3) columns
    d = (a - b)[..., :3, :] @ v                        # (..., J, 3, 3): column k = vertex k
    return np.sqrt((d * d).sum(axis=-2)).max(axis=-1)


def _levers(skeleton: Skeleton, pose: Pose, distance: float) -> np.ndarray:
    """Per joint: the farthest distance from it to a descendant's vertex, over frames (J,)."""
    pos = forward_kinematics(skeleton, pose)[..., :3, 3].reshape(-1, skeleton.n_joints, 3)
    J = skeleton.n_joints
    lever = np.zeros(J)
    # ancestor matrix (J, J): anc[a, k] = a is k or an ancestor of k (one pass per level)
    anc = np.eye(J, dtype=bool)
    par = skeleton.parents
    for idx in skeleton.levels[1:]:
        anc[:, idx] |= anc[:, par[idx]]
    for a in range(J):  # J is small (tens); the work inside is vectorised over frames
        k = np.flatnonzero(anc[a])
        lever[a] = np.linalg.norm(pos[:, k] - pos[:, a:a + 1], axis=-1).max()
    return lever + distance * np.sqrt(3.0)
