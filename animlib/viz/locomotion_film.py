"""The capstone's film (lesson 14): a fixed walk rendered off-screen as a strip and a GIF.

:func:`walk_film` steps a controller through a list of speeds, renders every frame with the
scene of :mod:`animlib.viz.locomotion` (the Fox, the ground drawn around it, the camera
following it) and returns a :class:`Film`: the frames, a PNG strip of a few of them labelled
with time and speed, and an animated GIF (Pillow) of all of them. Both names are also
available from :mod:`animlib.viz.locomotion`.
"""
from __future__ import annotations

import io
from dataclasses import dataclass, field

import numpy as np

from ._png import encode_png
from .locomotion import _aim, _build_scene, _follow_ground
from .scene import screenshot

__all__ = ["Film", "walk_film"]


@dataclass
class Film:
    """A fixed run of the controller, rendered: frames, a strip and an animated GIF.

    Attributes
    ----------
    frames : list of numpy.ndarray
        ``(H, W, 3)`` ``uint8`` pictures, one per film frame.
    times : numpy.ndarray, shape (F,)
        Seconds since the start of the film.
    speeds : numpy.ndarray, shape (F,)
        The speed asked for at each frame.
    timings : list of dict
        Each frame's per-stage milliseconds (``Frame.timings``).
    strip : bytes
        A PNG: ``n_strip`` frames side by side, each labelled with its time and speed.
    gif : bytes
        An animated GIF of every frame (loops forever).
    strip_index : list of int
        Which frames the strip shows.

    Displayed in a notebook: the strip and the GIF (HTML), the strip alone as the PNG.
    """

    frames: list
    times: np.ndarray
    speeds: np.ndarray
    timings: list
    strip: bytes
    gif: bytes
    strip_index: list = field(default_factory=list)

    def _repr_mimebundle_(self, **kwargs):
        import base64

        gif = base64.b64encode(self.gif).decode("ascii")
        strip = base64.b64encode(self.strip).decode("ascii")
        html = (f'<div><img src="data:image/png;base64,{strip}" style="max-width:100%" '
                f'alt="{len(self.strip_index)} frames of the walk side by side"/><br/>'
                f'<img src="data:image/gif;base64,{gif}" alt="the Fox walking over the '
                f'ground, {len(self.frames)} frames"/></div>')
        return {"image/png": self.strip, "text/html": html,
                "text/plain": f"Film({len(self.frames)} frames, strip {len(self.strip)} B, "
                              f"GIF {len(self.gif)} B)"}


def _label(img: np.ndarray, text: str) -> np.ndarray:
    from PIL import Image, ImageDraw

    im = Image.fromarray(img)
    ImageDraw.Draw(im).text((6, 4), text, fill=(40, 40, 40))
    return np.asarray(im)


def _gif(frames, fps: float) -> bytes:
    from PIL import Image

    ims = [Image.fromarray(f).quantize(colors=64, method=Image.Quantize.MEDIANCUT)
           for f in frames]
    buf = io.BytesIO()
    ims[0].save(buf, format="GIF", save_all=True, append_images=ims[1:],
                duration=int(round(1000 / fps)), loop=0, optimize=True, disposal=1)
    return buf.getvalue()


def walk_film(controller, speeds, *, fps: float = 15.0, window_size=(320, 220),
              n_strip: int = 6) -> Film:
    """Walk ``controller`` through ``speeds`` (one per frame) and render every frame off-screen.

    Parameters
    ----------
    controller : animlib.locomotion.Locomotion
        Stepped by ``1 / fps`` per frame (it keeps walking from where it is).
    speeds : array_like, shape (F,)
        The speed of each frame (model units per second), F ≥ 1.
    fps : float
        Frames per second of the film (and of the GIF).
    window_size : (int, int)
        Pixels of a frame.
    n_strip : int
        Frames in the strip (evenly spaced, at least 1).

    Returns
    -------
    Film

    Raises
    ------
    ValueError
        If ``speeds`` is empty or holds a negative or non-finite value, or ``fps`` or
        ``n_strip`` is not positive.
    """
    speeds = np.asarray(speeds, dtype=float).reshape(-1)
    if speeds.size == 0:
        raise ValueError("speeds: expected at least one frame, got none")
    bad = np.flatnonzero(~np.isfinite(speeds) | (speeds < 0))
    if bad.size:
        raise ValueError(f"speeds[{bad[0]}]: expected a finite speed ≥ 0, got {speeds[bad[0]]!r}")
    fps = float(fps)
    if not (np.isfinite(fps) and fps > 0):
        raise ValueError(f"fps: expected a positive frame rate, got {fps!r}")
    if int(n_strip) < 1:
        raise ValueError(f"n_strip: expected at least 1, got {n_strip!r}")
    frame = controller.step(1.0 / fps, float(speeds[0]))
    p, fox, ground, centre = _build_scene(controller, frame, tuple(window_size),
                                          interactive=False)
    frames, timings = [], []
    try:
        for k, s in enumerate(speeds):
            if k:
                frame = controller.step(1.0 / fps, float(s))
            fox.points = np.asarray(frame.vertices, dtype=np.float64)
            centre = _follow_ground(ground, controller.ground, frame, centre)
            _aim(p, frame)
            frames.append(screenshot(p))
            timings.append(dict(frame.timings))
    finally:
        p.close()
    times = np.arange(len(frames)) / fps
    idx = np.unique(np.linspace(0, len(frames) - 1, min(int(n_strip), len(frames)))
                    .round().astype(int)).tolist()
    strip = np.concatenate([_label(frames[i], f"t {times[i]:.1f} s  speed {speeds[i]:.0f}")
                            for i in idx], axis=1)
    return Film(frames, times, speeds, timings, encode_png(strip), _gif(frames, fps), idx)
