"""A sampled take: a skeleton with one local pose per frame (what a capture file holds).

:class:`Motion` is the pipeline's type for motion capture and other dense,
regularly sampled animation: a :class:`~animlib.skeleton.Skeleton`, a
:class:`~animlib.skeleton.Pose` with a frame axis ``(F, J)`` and the time
between frames. The file formats produce it (:func:`animlib.io.bvh.load`,
:meth:`animlib.io.gltf.GltfModel.motion`), :mod:`animlib.mocap` cleans it up,
and :attr:`Motion.clip` turns it into a :class:`~animlib.clip.Clip` for
sampling and blending. It depends on no file format: a format's own layout
(BVH's channel list) rides along in :attr:`Motion.channels` only so that the
take can be written back the way it was read.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from animlib import quaternion as quat
from animlib.clip import Clip
from animlib.skeleton import Pose, Skeleton, forward_kinematics

__all__ = ["Motion"]


@dataclass
class Motion:
    """A take: a skeleton, local poses of every frame and a frame time.

    Attributes
    ----------
    skeleton : Skeleton
        ``J`` joints (for BVH: named as in the file, bind pose = offsets).
    pose : Pose, frame shape (F,)
        Local SQT poses of every frame.
    frame_time : float
        Seconds per frame (positive).
    end_sites : dict of int to ndarray, shape (3,)
        Offsets of end sites (leaves that are not joints), keyed by their
        parent joint; empty when the source has none.
    name : str
        The take's name (e.g. the file name).
    channels : tuple of tuple of str, or None
        The source file's per-joint channel layout (BVH), kept so the take
        can be saved the way it was read; ``None`` for the format's default.

    Raises
    ------
    ValueError
        On a pose without exactly one frame axis, a joint count different from
        the skeleton's, a non-positive frame time or a channel list of the
        wrong length.
    """

    skeleton: Skeleton
    pose: Pose
    frame_time: float
    end_sites: dict = field(default_factory=dict)
    name: str = ""
    channels: tuple | None = None

    def __post_init__(self):
        if not isinstance(self.skeleton, Skeleton):
            raise ValueError(f"skeleton: expected a Skeleton, got {type(self.skeleton).__name__}")
        if not isinstance(self.pose, Pose) or len(self.pose.shape) != 1:
            raise ValueError("pose: expected a Pose with one frame axis (F, J)")
        if self.pose.n_joints != self.skeleton.n_joints:
            raise ValueError(f"pose: has {self.pose.n_joints} joints but the skeleton has "
                             f"{self.skeleton.n_joints}")
        self.frame_time = float(self.frame_time)
        if not (np.isfinite(self.frame_time) and self.frame_time > 0):
            raise ValueError(f"frame_time: expected a positive number, got {self.frame_time!r}")
        self.end_sites = {int(k): np.asarray(v, dtype=np.float64) for k, v in
                          dict(self.end_sites).items()}
        if self.channels is not None:
            self.channels = tuple(tuple(c) for c in self.channels)
            if len(self.channels) != self.skeleton.n_joints:
                raise ValueError(f"channels: expected {self.skeleton.n_joints} joint entries, "
                                 f"got {len(self.channels)}")

    # -- shape ---------------------------------------------------------------------
    @property
    def n_frames(self) -> int:
        """Number of frames ``F``."""
        return self.pose.shape[0]

    @property
    def fps(self) -> float:
        """Frames per second, ``1 / frame_time``."""
        return 1.0 / self.frame_time

    @property
    def duration(self) -> float:
        """Time of the last frame, ``(F - 1) · frame_time``."""
        return max(self.n_frames - 1, 0) * self.frame_time

    @property
    def times(self) -> np.ndarray:
        """Frame times ``(F,)`` in seconds, from 0."""
        return np.arange(self.n_frames) * self.frame_time

    def __repr__(self) -> str:
        return (f"Motion({self.name!r}, {self.skeleton.n_joints} joints, {self.n_frames} frames "
                f"at {self.fps:g} fps)")

    # -- derived -----------------------------------------------------------------------
    @property
    def clip(self) -> Clip:
        """The take as a :class:`~animlib.clip.Clip`: one key per frame (slerp / linear)."""
        return Clip.from_dense(self.skeleton.names, self.times, self.pose,
                               targets=("rotation", "translation"), name=self.name)

    def model_matrices(self) -> np.ndarray:
        """Forward kinematics of every frame.

        Returns
        -------
        ndarray, shape (F, J, 4, 4)

        See Also
        --------
        world_positions, animlib.skeleton.forward_kinematics
        """
        return forward_kinematics(self.skeleton, self.pose)

    def world_positions(self, *, end_sites: bool = False) -> np.ndarray:
        """Joint positions of every frame (the skeleton's length unit).

        Parameters
        ----------
        end_sites : bool, keyword-only
            Append the end sites' positions, in the order of
            ``sorted(self.end_sites)``.

        Returns
        -------
        ndarray, shape (F, J, 3), or (F, J + E, 3) with ``end_sites``

        See Also
        --------
        model_matrices, skeleton_with_end_sites
        """
        m = self.model_matrices()
        p = m[..., :3, 3]
        if not end_sites or not self.end_sites:
            return p
        keys = sorted(self.end_sites)
        off = np.stack([self.end_sites[k] for k in keys])
        mk = m[:, keys]
        e = np.einsum("fjab,jb->fja", mk[..., :3, :3], off) + mk[..., :3, 3]
        return np.concatenate([p, e], axis=1)

    def skeleton_with_end_sites(self) -> Skeleton:
        """The skeleton with each end site added as a leaf joint named ``<parent>_end``.

        Returns
        -------
        Skeleton
            ``J + E`` joints; the end sites have unit scale and identity rotation.

        See Also
        --------
        world_positions
        """
        sk = self.skeleton
        keys = sorted(self.end_sites)
        names = list(sk.names) + [f"{sk.names[k]}_end" for k in keys]
        parents = list(sk.parents) + keys
        b = sk.bind
        E = len(keys)
        t = np.concatenate([b.translation, np.stack([self.end_sites[k] for k in keys])]) \
            if E else b.translation
        bind = Pose(np.concatenate([b.scale, np.ones((E, 3))]),
                    np.concatenate([b.rotation, quat.identity((E,))]), t)
        return Skeleton(names, parents, bind)

    def select_frames(self, index) -> "Motion":
        """A new motion with the frames ``pose[index]``.

        Parameters
        ----------
        index : int, slice or array_like of int
            Frames to keep (an int keeps a one-frame motion).

        Returns
        -------
        Motion

        See Also
        --------
        with_pose
        """
        pose = self.pose[index]
        if not pose.shape:
            pose = Pose.stack([pose])
        return Motion(self.skeleton, pose, self.frame_time, dict(self.end_sites), self.name,
                      self.channels)

    def with_pose(self, pose: Pose, *, frame_time: float | None = None) -> "Motion":
        """The same take (skeleton, end sites, name, channels) with other frames.

        Parameters
        ----------
        pose : Pose, frame shape (F',)
        frame_time : float, optional
            Default this motion's.

        Returns
        -------
        Motion

        See Also
        --------
        select_frames, animlib.mocap.resample
        """
        return Motion(self.skeleton, pose, self.frame_time if frame_time is None else frame_time,
                      dict(self.end_sites), self.name, self.channels)
