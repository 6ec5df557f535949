"""PNG encoding, in one place: every picture of the library (slider views, the checker's
cards, the image-regression test) goes through :func:`encode_png`."""
from __future__ import annotations

import io

import numpy as np

__all__ = ["encode_png"]


def encode_png(img) -> bytes:
    """Encode an image as PNG bytes.

    Parameters
    ----------
    img : array_like, shape (H, W), (H, W, 3) or (H, W, 4)
        ``uint8`` grey, RGB or RGBA pixels (other dtypes are cast to ``uint8``).

    Returns
    -------
    bytes
        The PNG file (it starts with ``b"\\x89PNG\\r\\n\\x1a\\n"``).
    """
    from PIL import Image

    a = np.ascontiguousarray(np.asarray(img), dtype=np.uint8)
    if a.ndim not in (2, 3) or (a.ndim == 3 and a.shape[-1] not in (3, 4)):
        raise ValueError(f"img: expected shape (H, W), (H, W, 3) or (H, W, 4), got {a.shape}")
    buf = io.BytesIO()
    Image.fromarray(a).save(buf, format="PNG")
    return buf.getvalue()
