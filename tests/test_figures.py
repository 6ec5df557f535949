"""Image regression for the library's own figures (animlib.viz, the checker's pictures).

Each case draws one figure from fixed, seeded data at a fixed size and DPI, with
matplotlib's default style and its bundled DejaVu Sans font, and compares it with
``tests/baseline/<case>.png``: both images are blurred with a 3x3 box (so a one-pixel
shift of an anti-aliased edge does not count) and the RMS difference over all pixels and
channels (0-255 scale) must stay below ``RMS_TOLERANCE``.

On a mismatch the test fails and writes, for a person to look at,
``tests/artifacts/figures/<case>-new.png`` (drawn now), ``<case>-baseline.png`` and
``<case>-diff.png`` (the absolute difference, amplified).

Refresh the baselines on purpose, after a deliberate change to a figure, with::

    bash dev refresh-baselines

(``pytest tests/test_figures.py --refresh-baselines``, an option of tests/conftest.py that sets
``ANIMLIB_REFRESH_BASELINES=1``). A refreshing run writes the PNGs and FAILS every figure test
("refreshed, re-run to compare"): it never passes, so a run with the option left on cannot look
green. Look at the new PNGs, then run the tests again to compare.
"""
from __future__ import annotations

import io
import os
from pathlib import Path

import numpy as np
import pytest

from animlib._atomic import write_bytes
from animlib.viz._png import encode_png

REPO = Path(__file__).resolve().parents[1]
BASELINE = REPO / "tests" / "baseline"
ARTIFACTS = REPO / "tests" / "artifacts" / "figures"
RMS_TOLERANCE = 2.0
DPI = 80
RC = {  # deterministic text and size, as matplotlib's own image tests do
    "font.family": ["DejaVu Sans"],
    "mathtext.fontset": "dejavusans",
    "text.hinting": "none",
    "figure.dpi": DPI,
    "savefig.dpi": DPI,
    "svg.hashsalt": "animlib",
}


def refreshing() -> bool:
    return os.environ.get("ANIMLIB_REFRESH_BASELINES", "").strip().lower() in {"1", "true", "yes"}


# --------------------------------------------------------------------------- images


def _read_png(path: Path) -> np.ndarray:
    from PIL import Image

    with Image.open(path) as im:
        return np.asarray(im.convert("RGB"))


def _figure_image(fig) -> np.ndarray:
    """A matplotlib figure as an RGB array, drawn at ``DPI`` (then closed)."""
    import matplotlib.pyplot as plt
    from PIL import Image

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=DPI, facecolor="white")
    plt.close(fig)
    buf.seek(0)
    with Image.open(buf) as im:
        return np.asarray(im.convert("RGB"))


def _blur(img: np.ndarray) -> np.ndarray:
    """3x3 box blur (edges repeated), float."""
    a = np.pad(img.astype(float), ((1, 1), (1, 1), (0, 0)), mode="edge")
    h, w = img.shape[:2]
    return sum(a[i:i + h, j:j + w] for i in range(3) for j in range(3)) / 9.0


def image_rms(a: np.ndarray, b: np.ndarray) -> float:
    """RMS difference (0-255 scale) of two same-shape RGB images after a 3x3 blur."""
    if a.shape != b.shape:
        raise ValueError(f"b: shape {b.shape} differs from a's {a.shape}")
    return float(np.sqrt(np.mean((_blur(a) - _blur(b)) ** 2)))


def compare_with_baseline(name: str, img: np.ndarray) -> None:
    """Assert ``img`` matches ``tests/baseline/<name>.png`` (or write it when refreshing)."""
    img = np.ascontiguousarray(np.asarray(img)[..., :3], dtype=np.uint8)
    base = BASELINE / f"{name}.png"
    if refreshing():
        BASELINE.mkdir(parents=True, exist_ok=True)
        write_bytes(base, encode_png(img))   # atomic: a failed refresh keeps the old one
        pytest.fail(f"{name}: baseline refreshed ({base.relative_to(REPO)}), nothing compared; "
                    "look at it, then re-run without --refresh-baselines to compare")
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    new = ARTIFACTS / f"{name}-new.png"
    how = ("if the change is intended, refresh with `bash dev refresh-baselines` "
           "(pytest --refresh-baselines) and look at tests/baseline/ before committing")
    if not base.is_file():
        new.write_bytes(encode_png(img))
        pytest.fail(f"no baseline {base.relative_to(REPO)}; the figure drawn now is in {new}; "
                    + how)
    ref = _read_png(base)
    if ref.shape != img.shape:
        new.write_bytes(encode_png(img))
        pytest.fail(f"{name}: size {img.shape[1]}x{img.shape[0]} differs from the baseline's "
                    f"{ref.shape[1]}x{ref.shape[0]}; see {new}; " + how)
    rms = image_rms(ref, img)
    if rms > RMS_TOLERANCE:
        diff = np.clip(np.abs(ref.astype(int) - img.astype(int)) * 4, 0, 255)
        new.write_bytes(encode_png(img))
        (ARTIFACTS / f"{name}-baseline.png").write_bytes(base.read_bytes())
        (ARTIFACTS / f"{name}-diff.png").write_bytes(encode_png(255 - diff))
        pytest.fail(f"{name}: RMS difference {rms:.2f} > {RMS_TOLERANCE} against "
                    f"{base.relative_to(REPO)}; see {new} and {name}-diff.png in {ARTIFACTS}; "
                    + how)


# --------------------------------------------------------------------------- the cases
# Each returns an RGB image; data are fixed or drawn from a seeded generator.


def _rotations_2d(n: int, rng) -> np.ndarray:
    a = rng.uniform(-np.pi, np.pi, n)
    c, s = np.cos(a), np.sin(a)
    return np.stack([np.stack([c, -s], -1), np.stack([s, c], -1)], -2)


def plot_frames_2d():
    from animlib import viz

    rng = np.random.default_rng(1)
    m = _rotations_2d(3, rng)
    fig = viz.frames_2d(m, origins=[[0, 0], [2.5, 0], [5, 0]], labels=["A", "B", "C"])
    return _figure_image(fig)


def plot_orthonormality_drift():
    from animlib import viz

    steps = np.arange(0, 1001, 100)
    errors = {"plain products": 1e-16 * (1 + steps) ** 1.5, "re-orthonormalised": 0 * steps}
    return _figure_image(viz.orthonormality_drift(steps, errors))


def plot_timings():
    from animlib import viz

    return _figure_image(viz.timings({"matrix": 0.31, "quaternion": 0.18, "axis-angle": 0.45},
                                      title="1000 rotations"))


def plot_matrix_interpolation_error():
    from animlib import viz

    t = np.linspace(0, 1, 41)
    det = 1 - np.sin(np.pi * t) * 0.9
    return _figure_image(viz.matrix_interpolation_error(t, det, np.sin(np.pi * t)))


def plot_angle_vs_t():
    from animlib import viz

    t = np.linspace(0, 1, 41)
    theta = np.radians(160)
    nlerp = 2 * np.arctan2(t * np.sin(theta / 2), (1 - t) + t * np.cos(theta / 2))
    fig = viz.angle_vs_t(t, {"slerp": theta * t, "nlerp": nlerp}, marker_t=0.75)
    return _figure_image(fig)


def plot_ik_chain_and_convergence():
    import matplotlib.pyplot as plt

    from animlib import viz

    fig, (a, b) = plt.subplots(1, 2, figsize=(8, 3.5), layout="constrained")
    viz.ik_chain([[0, 0], [1, 0.2], [1.6, 0.9], [1.8, 1.5]], target=[1.9, 1.6], reach=2.2, ax=a)
    hist = 0.8 ** np.arange(21)[:, None] * np.array([1.0, 2.0, 0.5])
    viz.ik_convergence({"CCD": hist, "two-bone": np.r_[1.0, np.zeros(20)]}, tol=1e-4, ax=b)
    return _figure_image(fig)


def plot_curves_basis():
    from animlib import viz

    return _figure_image(viz.basis())


def plot_curves_catmull_rom():
    from animlib import curves, viz

    pts = np.array([[0, 0], [1, 1.5], [2.5, 1.2], [3.2, -0.4], [4.5, 0.3]])
    c = curves.CatmullRom(pts)
    fig = viz.curve(c, tangents=True)
    return _figure_image(fig)


def plot_curves_speed_and_samples():
    import matplotlib.pyplot as plt

    from animlib import curves, viz

    pts = np.array([[0, 0], [1, 1.5], [2.5, 1.2], [3.2, -0.4], [4.5, 0.3]])
    c = curves.CatmullRom(pts)
    fig, (a, b) = plt.subplots(1, 2, figsize=(8, 3), layout="constrained")
    viz.curve(c, ax=a)
    viz.samples(c.evaluate(np.linspace(c.grid[0], c.grid[-1], 13)), ax=a)
    viz.speed(c, ax=b, label="Catmull-Rom")
    return _figure_image(fig)


def _view_env():
    from animlib.viz._headless import configure

    configure(off_screen=True)


def view_rotated_object():
    _view_env()
    from animlib import quaternion as quat
    from animlib import viz

    q = quat.from_axis_angle([1.0, 1.0, 0.5] / np.linalg.norm([1.0, 1.0, 0.5]), np.radians(70))
    p = viz.rotated_object(q, axis=[1.0, 1.0, 0.5], window_size=(320, 240))
    try:
        return viz.screenshot(p)
    finally:
        p.close()


def view_frames():
    _view_env()
    from animlib import quaternion as quat
    from animlib import viz

    t = np.linspace(0, 1, 6)
    q = quat.slerp(quat.identity(), quat.from_axis_angle([0, 0, 1], np.radians(150)), t)
    p = viz.frames(q, positions=np.c_[3 * t, np.zeros((6, 2))], scale=0.4,
                    window_size=(320, 240))
    try:
        return viz.screenshot(p)
    finally:
        p.close()


def _screenshot(p):
    from animlib import viz

    try:
        return viz.screenshot(p)
    finally:
        p.close()


def view_skeleton_scene():
    _view_env()
    from animlib import viz
    from animlib.lessons import models

    return _screenshot(viz.skeleton_scene(models.humanoid(), window_size=(320, 280)))


def view_skin_weights():
    _view_env()
    from animlib import viz
    from animlib.lessons import models

    mesh = models.candy_cylinder(2, rings=21, segments=16)
    return _screenshot(viz.weights_view(mesh, joint=1, window_size=(480, 300)))


def check_picture_lbs_wrong():
    """The checker's 3D picture of LBS that uses only each vertex's first joint (rigid)."""
    from animlib import check

    def rigid(vertices, joints, weights, palette):
        v = np.asarray(vertices, float)
        m = np.asarray(palette, float)[np.asarray(joints)[:, 0]]
        return np.einsum("vij,vj->vi", m[:, :3, :3], v) + m[:, :3, 3]

    return _wrong_result(check.lbs(rigid))


def check_picture_two_bone_wrong():
    """The checker's picture of a two-bone solution that points the arm straight at the target."""
    from animlib import check

    def straight(l1, l2, target):
        t = np.asarray(target, float)
        return np.array([np.arctan2(t[1], t[0]), 0.0])

    return _wrong_result(check.two_bone_2d(straight))


def check_picture_chain_fk_wrong():
    """The checker's picture of planar FK that forgets to accumulate the angles."""
    from animlib import check

    def fk(angles, lengths):
        a, l = np.asarray(angles, float), np.asarray(lengths, float)
        steps = l[:, None] * np.stack([np.cos(a), np.sin(a)], -1)  # angles not summed
        return np.vstack([np.zeros(2), np.cumsum(steps, axis=0)])

    return _wrong_result(check.chain_fk(fk))


def _wrong_result(result):
    assert result.status == "failed", f"the wrong answer was not failed: {result.status}"
    assert result.image is not None, f"no picture: {getattr(result, 'picture_error', '')}"
    return result.image


def check_picture_mul_wrong():
    """The checker's picture of a wrong Hamilton product (the factors swapped)."""
    from animlib import check

    def swapped(p, q):       # the Hamilton product written out, with the factors swapped
        (w1, x1, y1, z1), (w2, x2, y2, z2) = np.asarray(q, float), np.asarray(p, float)
        return np.array([w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
                         w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                         w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
                         w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2])

    return _wrong_result(check.mul(swapped))


def check_picture_slerp_wrong():
    """The checker's picture of SLERP done as plain (unnormalised) LERP."""
    from animlib import check

    def lerp(p, q, t):
        p, q = np.asarray(p, float), np.asarray(q, float)
        return (1 - t) * p + t * q

    return _wrong_result(check.slerp(lerp))


def check_picture_hermite_wrong():
    """The checker's picture of a Hermite basis with F2 and F3 exchanged."""
    from animlib import check

    def basis(t):            # the four polynomials written out, F2 and F3 exchanged
        return np.array([2 * t**3 - 3 * t**2 + 1, -2 * t**3 + 3 * t**2, t**3 - t**2,
                         t**3 - 2 * t**2 + t])

    return _wrong_result(check.hermite_basis(basis))


CASES = [plot_frames_2d, plot_orthonormality_drift, plot_timings,
         plot_matrix_interpolation_error, plot_angle_vs_t, plot_ik_chain_and_convergence,
         plot_curves_basis, plot_curves_catmull_rom, plot_curves_speed_and_samples,
         view_rotated_object, view_frames,
         view_skeleton_scene, view_skin_weights, check_picture_mul_wrong,
         check_picture_slerp_wrong, check_picture_hermite_wrong, check_picture_lbs_wrong,
         check_picture_two_bone_wrong, check_picture_chain_fk_wrong]


@pytest.mark.parametrize("case", CASES, ids=lambda f: f.__name__)
def test_figure_matches_baseline(case):
    import matplotlib
    import matplotlib.style

    with matplotlib.style.context("default"), matplotlib.rc_context(RC):
        img = case()
    assert img.ndim == 3 and img.shape[2] >= 3 and img.dtype == np.uint8
    assert img.std() > 1, f"{case.__name__}: the figure is blank"
    compare_with_baseline(case.__name__, img)


# --------------------------------------------------------------------------- the comparison itself


def test_rms_ignores_tiny_shifts_but_not_real_changes():
    rng = np.random.default_rng(0)
    img = np.full((60, 80, 3), 255, np.uint8)
    img[20:40, 10:70] = (30, 80, 200)
    assert image_rms(img, img) == 0.0
    speck = img.copy()
    speck[5, 5] = 0  # one dark pixel: below tolerance after the blur
    assert image_rms(img, speck) < RMS_TOLERANCE
    moved = np.roll(img, 6, axis=1)  # the shape moved by 6 pixels: a real change
    assert image_rms(img, moved) > RMS_TOLERANCE
    noisy = np.clip(img + rng.normal(0, 40, img.shape), 0, 255).astype(np.uint8)
    assert image_rms(img, noisy) > RMS_TOLERANCE
    with pytest.raises(ValueError, match="b: shape"):
        image_rms(img, img[:10])


def test_a_mismatch_fails_and_leaves_images_to_look_at(tmp_path, monkeypatch):
    import _pytest.outcomes

    monkeypatch.setattr(f"{__name__}.BASELINE", tmp_path / "baseline")
    monkeypatch.setattr(f"{__name__}.ARTIFACTS", tmp_path / "artifacts")
    monkeypatch.setattr(f"{__name__}.REPO", tmp_path)
    img = np.full((30, 40, 3), 255, np.uint8)
    img[10:20, 10:30] = 0
    monkeypatch.setenv("ANIMLIB_REFRESH_BASELINES", "1")
    with pytest.raises(_pytest.outcomes.Failed, match="baseline refreshed .* re-run"):
        compare_with_baseline("demo", img)  # writes the baseline, and never passes
    assert (tmp_path / "baseline" / "demo.png").is_file()
    monkeypatch.delenv("ANIMLIB_REFRESH_BASELINES")
    compare_with_baseline("demo", img)  # the same picture passes
    with pytest.raises(_pytest.outcomes.Failed, match="RMS difference .* see"):
        compare_with_baseline("demo", np.roll(img, 8, axis=1))
    for suffix in ("new", "baseline", "diff"):
        assert (tmp_path / "artifacts" / f"demo-{suffix}.png").is_file()
    with pytest.raises(_pytest.outcomes.Failed, match="size 20x30 differs"):
        compare_with_baseline("demo", img[:, :20])
    with pytest.raises(_pytest.outcomes.Failed, match="no baseline"):
        compare_with_baseline("other", img)
