"""Channel compression of animation clips (the lecture's "komprese kanálů").

A game holds thousands of clips; stored raw, every joint costs 10 floats per
sample (scale 3, rotation 4, translation 3). This package compresses a densely
sampled clip the way runtimes such as ACL (Animation Compression Library) and
ozz-animation do, and measures the error the way ACL does: on virtual vertices
3 cm from each joint, through the whole hierarchy (:func:`shell_error`). The
tolerance bounds the *largest* error over all joints and frames of the
decompressed clip (measured, not estimated).

:func:`compress` has two methods: ``method="segments"`` (the default: every sample
kept, quantisation steps per component and segment chosen through the hierarchy,
lossless prediction in time and across related joints + Rice coding, written as a byte
string that holds every track, the bone offsets too, and that :func:`decompress` reads back
in any process without the skeleton) and ``method="keys"`` (keyframe
reduction, for smooth clips; the lessons' method, without a byte format);
``"auto"`` runs both. A list of clips is compressed in a process pool;
:func:`report` tabulates a set of clips. The ratio counts the raw size as ACL
does, 10 float32 per joint per sample (``CompressedClip.ratio7``: 7 floats,
rotation and translation).

Where things are, in the order data flows
-----------------------------------------
- :mod:`~animlib.compress.metric` -- the error metric: :data:`SHELL_DISTANCE`,
  :func:`shell_points`, :func:`shell_error`; :func:`raw_nbytes`.
- :mod:`~animlib.compress.quantize` -- quantisation: :func:`quantize_rotations`
  / :func:`dequantize_rotations` (smallest three), :func:`quantize_range` /
  :func:`dequantize_range`.
- :mod:`~animlib.compress.keys` -- keyframe reduction, the ``"keys"`` method:
  :func:`reduce_keys`, :func:`cubic_through_keys`.
- :mod:`~animlib.compress.segments` -- segmented ACL-style streams, the
  ``"segments"`` method: :data:`SEGMENT_FRAMES`, :data:`SEGMENT_STEPS`, value
  formats and their sizes.
- :mod:`~animlib.compress.bitio` -- bit streams (fields, Elias gamma, Rice codes),
  bounds-checked reading.
- :mod:`~animlib.compress.container` -- the byte format: header, CRC-32, layout
  (:data:`MAGIC`, :data:`VERSION`, :data:`HEADER_BYTES`, :data:`MAX_SEGMENT`).
- :mod:`~animlib.compress.decoder` -- :func:`decompress`: a clip from its bytes.
- :mod:`~animlib.compress.allocator` -- the greedy bit allocation of the
  ``"segments"`` method through the hierarchy.
- :mod:`~animlib.compress.entropy` -- lossless coding: :func:`predict_residuals`,
  :func:`integrate_residuals`, :func:`zigzag`, :func:`unzigzag`,
  :func:`rice_encode`, :func:`rice_decode`.
- :mod:`~animlib.compress.compressed` -- the result :class:`CompressedClip`
  (its bytes, size, decoder: ``to_bytes``, ``sample``, ``decompress``).
- :mod:`~animlib.compress.codec` -- :func:`compress` (one clip, or a list in a
  process pool with a text progress line).
- :mod:`~animlib.compress.report` -- :func:`report`, :class:`Report`,
  :class:`ReportRow` (a set of clips; an optional ``progress(done, total)``
  callback such as :func:`animlib.viz.progress_bar`).

Nothing here draws or imports a widget library (presentation lives in
:mod:`animlib.viz`).

References: N. Frechette, *Animation Compression Library*,
https://github.com/nfrechette/acl (its error metric; on the CMU database at
24 fps with a 0.01 cm threshold per clip, v2.0.0: 19.81:1, max error 0.0725 cm,
99.86 % of samples within; v2.1.0: 21.77:1, 0.0495 cm, 99.96 %); quaternion smallest-three after
J. Blow, "Hacking Quaternions", Game Developer, 2002; R. F. Rice, "Some
practical universal noiseless coding techniques", JPL Publication 79-22, 1979.
"""
from animlib.compress.codec import compress
from animlib.compress.compressed import CompressedClip
from animlib.compress.container import HEADER_BYTES, MAGIC, MAX_SEGMENT, VERSION
from animlib.compress.decoder import decompress
from animlib.compress.entropy import (integrate_residuals, predict_residuals, rice_decode,
                                      rice_encode, unzigzag, zigzag)
from animlib.compress.keys import cubic_through_keys, reduce_keys
from animlib.compress.metric import SHELL_DISTANCE, raw_nbytes, shell_error, shell_points
from animlib.compress.quantize import (dequantize_range, dequantize_rotations, quantize_range,
                                       quantize_rotations)
from animlib.compress.report import Report, ReportRow, report
from animlib.compress.segments import SEGMENT_FRAMES, SEGMENT_STEPS

__all__ = [
    # metric
    "SHELL_DISTANCE", "raw_nbytes", "shell_points", "shell_error",
    # quantisation
    "quantize_rotations", "dequantize_rotations", "quantize_range", "dequantize_range",
    # key reduction
    "reduce_keys", "cubic_through_keys",
    # segmented streams and entropy coding
    "SEGMENT_FRAMES", "SEGMENT_STEPS", "predict_residuals", "integrate_residuals", "zigzag",
    "unzigzag", "rice_encode", "rice_decode",
    # the compressed clip, compress, reports
    "CompressedClip", "compress", "report", "Report", "ReportRow",
    # the byte format
    "decompress", "MAGIC", "VERSION", "HEADER_BYTES", "MAX_SEGMENT",
]
