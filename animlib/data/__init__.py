"""Real animation data shipped with animlib: three CMU mocap takes and three glTF characters.

The files live inside the installed package, so the lessons, the tests and your
own scripts can load them anywhere, with no download:

========================================  ==========================================
name                                      what it is
========================================  ==========================================
``bvh/02_01.bvh``                         CMU subject 2, take 1: walk (120 fps)
``bvh/02_03.bvh``                         CMU subject 2, take 3: run / jog (120 fps)
``bvh/02_04.bvh``                         CMU subject 2, take 4: jump, balance (120 fps)
``gltf/Fox/Fox.glb``                      Khronos "Fox": 24 joints, Survey / Walk / Run
``gltf/RiggedSimple/RiggedSimple.gltf``   Khronos "Rigged Simple": a 2-bone cylinder
``gltf/SimpleSkin/SimpleSkin.gltf``       Khronos "Simple Skin": the 2-joint tutorial skin
========================================  ==========================================

(the two ``.gltf`` models come with their ``.bin`` buffers beside them; see
:func:`names`). Who made each file, its licence and the credit it asks for are in
``ATTRIBUTION.md`` in this folder.

Examples
--------
>>> from animlib import data
>>> walk = data.cmu("02_01")                  # an animlib.motion.Motion
>>> fox = data.gltf("Fox")                    # an animlib.io.gltf.GltfModel
>>> data.path("bvh/02_03.bvh").name
'02_03.bvh'

The CMU files are in CMU's own skeleton units (the hip is about 17 units high);
``data.cmu("02_01", length_scale=data.CMU_TO_METRES)`` gives roughly metres. Frame 0
of every take is a T-pose added by the BVH conversion, not captured motion.
"""
from __future__ import annotations

from pathlib import Path

__all__ = ["path", "names", "cmu", "gltf", "CMU_TAKES", "GLTF_MODELS", "CMU_TO_METRES"]

#: The CMU motion-capture takes shipped (subject 2: walk, run/jog, jump).
CMU_TAKES: tuple[str, ...] = ("02_01", "02_03", "02_04")

#: The glTF characters shipped.
GLTF_MODELS: tuple[str, ...] = ("Fox", "RiggedSimple", "SimpleSkin")

#: Approximate length of one CMU skeleton unit in metres (pass it as ``length_scale``).
CMU_TO_METRES: float = 0.056444

_HERE = Path(__file__).resolve().parent
_GLTF_FILES = {"Fox": "gltf/Fox/Fox.glb",
               "RiggedSimple": "gltf/RiggedSimple/RiggedSimple.gltf",
               "SimpleSkin": "gltf/SimpleSkin/SimpleSkin.gltf"}


def names() -> list[str]:
    """The shipped data files, as names that :func:`path` accepts.

    Returns
    -------
    list of str
        Sorted paths relative to the data folder, with ``/`` separators, e.g.
        ``"bvh/02_01.bvh"`` or ``"gltf/Fox/Fox.glb"`` (buffers included).

    See Also
    --------
    path : the file behind one name.
    """
    return sorted(p.relative_to(_HERE).as_posix()
                  for sub in ("bvh", "gltf") for p in (_HERE / sub).rglob("*") if p.is_file())


def path(name: str) -> Path:
    """The path of one shipped data file.

    Parameters
    ----------
    name : str
        The file's name relative to the data folder, as listed by :func:`names`,
        e.g. ``"bvh/02_01.bvh"`` or ``"gltf/Fox/Fox.glb"``.

    Returns
    -------
    pathlib.Path
        An absolute path to an existing file inside the installed package.

    Raises
    ------
    FileNotFoundError
        When no shipped file has that name; the message lists the names there are.

    See Also
    --------
    names : every name this function accepts.
    cmu, gltf : load a take or a character in one call.
    """
    have = names()
    key = str(name).replace("\\", "/")
    if key not in have:
        raise FileNotFoundError(
            f"animlib.data has no file {name!r}; the shipped files are: {', '.join(have)}")
    return _HERE / key


def cmu(take: str, **load_kwargs):
    """Load one of the shipped CMU motion-capture takes.

    Parameters
    ----------
    take : str
        ``"02_01"`` (walk), ``"02_03"`` (run / jog) or ``"02_04"`` (jump, balance);
        see :data:`CMU_TAKES`.
    **load_kwargs
        Passed to :func:`animlib.io.bvh.load`, e.g. ``length_scale=data.CMU_TO_METRES``.

    Returns
    -------
    animlib.motion.Motion
        The take with its 31-joint skeleton, its clip and frame time (1/120 s);
        frame 0 is the converter's T-pose.

    Raises
    ------
    FileNotFoundError
        For a take that is not shipped; the message lists :data:`CMU_TAKES`.

    See Also
    --------
    gltf : load a shipped glTF character.
    animlib.io.bvh.load : load any BVH file.
    """
    if take not in CMU_TAKES:
        raise FileNotFoundError(
            f"animlib.data has no CMU take {take!r}; the shipped takes are: {', '.join(CMU_TAKES)}")
    from animlib.io import bvh

    return bvh.load(path(f"bvh/{take}.bvh"), **load_kwargs)


def gltf(name: str, **load_kwargs):
    """Load one of the shipped glTF characters.

    Parameters
    ----------
    name : str
        ``"Fox"``, ``"RiggedSimple"`` or ``"SimpleSkin"``; see :data:`GLTF_MODELS`.
    **load_kwargs
        Passed to :func:`animlib.io.gltf.load` (e.g. ``skin=0``).

    Returns
    -------
    animlib.io.gltf.GltfModel
        Its skeleton, skinned mesh and animation clips.

    Raises
    ------
    FileNotFoundError
        For a model that is not shipped; the message lists :data:`GLTF_MODELS`.

    See Also
    --------
    cmu : load a shipped motion-capture take.
    animlib.io.gltf.load : load any glTF 2.0 file.
    """
    if name not in GLTF_MODELS:
        raise FileNotFoundError(
            f"animlib.data has no glTF model {name!r}; the shipped models are: "
            f"{', '.join(GLTF_MODELS)}")
    from animlib.io import gltf as _gltf

    return _gltf.load(path(_GLTF_FILES[name]), **load_kwargs)
