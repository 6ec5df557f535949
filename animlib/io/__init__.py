"""File formats: :mod:`animlib.io.bvh` (motion capture); glTF lives in ``animlib.io.gltf``.

Every loader reads only the file (and, for formats with external parts, only
inside the folder) it was given, and reports a malformed file with a clear
:class:`ValueError`.
"""
