"""Tests of the visual checker ``animlib.check``: verdicts from data, classic wrong answers
caught under the right sub-test, statuses, the card and the picture."""
from __future__ import annotations

import time

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from animlib import check
from animlib import quaternion as quat
from animlib.check import Case, CheckResult, SubTest, metrics, pictures


@pytest.fixture(autouse=True)
def _registry_restored():
    """Checkers a test registers (``_test_*``) leave the registry with the test, so a test
    that walks every checker (tests/test_check_forbid.py) never sees them, in any order."""
    from animlib.check import _core

    check.available()  # the topic modules loaded before the snapshot
    before = dict(_core.registry)
    yield
    _core.registry.clear()
    _core.registry.update(before)

# -- independent, single-case answers written the way a student would --------------------


def hamilton(p, q):
    w1, x1, y1, z1 = p
    w2, x2, y2, z2 = q
    return np.array([w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
                     w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                     w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
                     w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2])


def hamilton_swapped(p, q):          # cross-product sign flipped: q·p
    return hamilton(q, p)


def hamilton_normalised(p, q):
    r = hamilton(p, q)
    return r / np.linalg.norm(r)


def slerp_ok(p, q, t):
    if np.dot(p, q) < 0:
        q = -q
    th = np.arccos(np.clip(np.dot(p, q), -1.0, 1.0))
    if th < 1e-8:
        r = (1 - t) * p + t * q
        return r / np.linalg.norm(r)
    return (np.sin((1 - t) * th) * p + np.sin(t * th) * q) / np.sin(th)


def slerp_no_shortest(p, q, t):
    th = np.arccos(np.clip(np.dot(p, q), -1.0, 1.0))
    if th < 1e-8:
        return p.copy()
    return (np.sin((1 - t) * th) * p + np.sin(t * th) * q) / np.sin(th)


def slerp_no_guard(p, q, t):          # 0/0 when p == q
    if np.dot(p, q) < 0:
        q = -q
    th = np.arccos(np.clip(np.dot(p, q), -1.0, 1.0))
    return (np.sin((1 - t) * th) * p + np.sin(t * th) * q) / np.sin(th)


def nlerp_ok(p, q, t):
    if np.dot(p, q) < 0:
        q = -q
    r = (1 - t) * p + t * q
    return r / np.linalg.norm(r)


def lerp_only(p, q, t):               # the non-normalised result
    if np.dot(p, q) < 0:
        q = -q
    return (1 - t) * p + t * q


def nlerp_no_shortest(p, q, t):
    r = (1 - t) * p + t * q
    return r / np.linalg.norm(r)


def matrix_ok(q):
    w, x, y, z = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def matrix_transposed(q):
    return matrix_ok(q).T


def rotate_ok(q, v):
    return hamilton(hamilton(q, np.r_[0.0, v]), q * [1, -1, -1, -1])[1:]


def rotate_inverse(q, v):             # q* v q
    return hamilton(hamilton(q * [1, -1, -1, -1], np.r_[0.0, v]), q)[1:]


def axis_angle_ok(axis, angle):
    a = np.asarray(axis) / np.linalg.norm(axis)
    return np.r_[np.cos(angle / 2), np.sin(angle / 2) * a]


def axis_angle_full(axis, angle):     # forgot the half angle
    a = np.asarray(axis) / np.linalg.norm(axis)
    return np.r_[np.cos(angle), np.sin(angle) * a]


def axis_angle_unnormalised(axis, angle):
    return np.r_[np.cos(angle / 2), np.sin(angle / 2) * np.asarray(axis)]


def negated(fn):
    return lambda *a: -np.asarray(fn(*a))


def stub(*args):
    raise NotImplementedError


def passed_names(r: CheckResult):
    return [s.name for s in r.subtests if s.passed]


# -- right answers pass ------------------------------------------------------------------

RIGHT = [
    ("mul", hamilton), ("mul", negated(hamilton)),
    ("slerp", slerp_ok), ("slerp", negated(slerp_ok)),
    ("nlerp", nlerp_ok), ("nlerp", negated(nlerp_ok)),
    ("to_matrix", matrix_ok),
    ("rotate", rotate_ok),
    ("from_axis_angle", axis_angle_ok), ("from_axis_angle", negated(axis_angle_ok)),
    ("conj", lambda q: q * [1, -1, -1, -1]),
]
#: the library's own functions: right, but what the exercise forbids (tests/test_check_forbid.py)
LIBRARY = [("mul", quat.mul), ("slerp", quat.slerp), ("nlerp", quat.nlerp),
           ("to_matrix", quat.to_matrix), ("rotate", quat.rotate)]


@pytest.mark.parametrize("name, fn", RIGHT)
def test_right_answers_pass(name, fn):
    r = getattr(check, name)(fn)
    assert r.status == "passed", str(r)
    assert r.passed and not r.failed
    assert all(s.worst is not None and s.worst <= s.tol for s in r.subtests)


@pytest.mark.parametrize("name, fn", LIBRARY)
def test_the_library_agrees_with_its_checker_when_nothing_is_forbidden(name, fn):
    from animlib.check._core import run

    c = getattr(check, name)
    r = run(name, fn, c.reference, c.subtests, forbid=())
    assert r.status == "passed", str(r)
    assert c(fn).status == "failed"  # as a student's answer it is forbidden


# -- classic wrong answers fail under the right sub-test ---------------------------------

WRONG = [
    ("mul", hamilton_swapped, "order: p·q, not q·p"),
    ("mul", hamilton_normalised, "non-unit quaternions (do not normalise)"),
    ("slerp", slerp_no_shortest, "shortest path (p·q < 0)"),
    ("slerp", nlerp_ok, "constant angular speed"),
    ("slerp", slerp_no_guard, "equal and nearly equal quaternions"),
    ("nlerp", lerp_only, "unit norm (normalise the result)"),
    ("nlerp", nlerp_no_shortest, "shortest path (p·q < 0)"),
    ("nlerp", slerp_ok, "matches nlerp on a t grid"),
    ("to_matrix", matrix_transposed, "M v = q v q* (columns are the rotated axes, not transposed)"),
    ("rotate", rotate_inverse, "90° about x, y, z: v' = q v q*, not q* v q"),
    ("from_axis_angle", axis_angle_full, "half angle: w = cos(θ/2)"),
    ("from_axis_angle", axis_angle_unnormalised, "non-unit axis (normalise it)"),
]


@pytest.mark.parametrize("name, fn, subtest", WRONG)
def test_classic_wrong_answers_fail_the_named_subtest(name, fn, subtest):
    r = getattr(check, name)(fn)
    assert r.status == "failed", str(r)
    assert not r.passed
    s = r.subtest(subtest)
    assert not s.passed
    assert s.where and s.hint
    assert subtest in str(r) and s.hint in str(r)


def test_each_mistake_is_isolated():
    # the mistake fails its own sub-test and leaves the unrelated ones green
    assert check.mul(hamilton_swapped).failed == ["order: p·q, not q·p"]
    assert check.mul(hamilton_normalised).failed == ["non-unit quaternions (do not normalise)"]
    assert check.slerp(slerp_no_shortest).failed == ["shortest path (p·q < 0)"]
    assert check.nlerp(lerp_only).failed == ["unit norm (normalise the result)"]
    r = check.to_matrix(matrix_transposed)
    assert r.failed == ["M v = q v q* (columns are the rotated axes, not transposed)"]
    assert r.subtest("orthonormal").passed       # Mᵀ is still a rotation
    r = check.slerp(nlerp_ok)
    assert "constant angular speed" in r.failed
    assert r.subtest("endpoints").passed and r.subtest("shortest path").passed


def test_worst_error_and_where_are_meaningful():
    s = check.mul(hamilton_swapped).subtest("order")
    # p·q and q·p differ by twice the rotation angle of the commutator; 180° for 180°x·90°z
    assert s.worst == pytest.approx(np.pi, abs=1e-9)
    assert "180° about (1, 0, 0)" in s.where
    s = check.slerp(slerp_no_guard).subtest("equal")
    assert "NaN" in s.problem and "p = q" in s.where


# -- statuses -----------------------------------------------------------------------------

@pytest.mark.parametrize("name", ["mul", "conj", "from_axis_angle", "rotate", "to_matrix",
                                  "slerp", "nlerp"])
def test_stub_is_not_attempted(name):
    r = getattr(check, name)(stub)
    assert r.status == "not attempted" and not r.passed
    assert "not attempted" in str(r)
    assert r.image is None               # nothing to draw, no cost
    assert "not attempted" in r._repr_html_()


def test_exception_is_error_with_message_line_and_case():
    def broken(p, q):
        return p / 0 if p[0] > 2 else hamilton(p, q)[5]

    r = check.mul(broken)
    assert r.status == "error" and not r.passed
    assert "IndexError" in r.message and "index 5" in r.message
    assert "in broken" in r.message and "p = identity" in r.message
    assert "IndexError" in str(r)


def test_partly_implemented_is_an_error_not_not_attempted():
    def partial(p, q):
        if p[0] < 0.5:
            raise NotImplementedError("only small angles")
        return hamilton(p, q)

    r = check.mul(partial)
    assert r.status == "error"
    assert "NotImplementedError" in r.message


@pytest.mark.parametrize("fn, words", [
    (lambda p, q: hamilton(p, q)[:3], "shape (3,), expected (4,)"),
    (lambda p, q: hamilton(p, q)[None], "shape (1, 4), expected (4,)"),
    (lambda p, q: None, "returned None"),
    (lambda p, q: "1, 0, 0, 0", "not an array of real numbers"),
    (lambda p, q: hamilton(p, q) + 0j, "not an array of real numbers"),
    (lambda p, q: [1.0, [0.0, 0.0], 0.0], "not an array of real numbers"),
    (lambda p, q: hamilton(p, q) * np.nan, "returned NaN"),
    (lambda p, q: hamilton(p, q) + [np.inf, 0, 0, 0], "returned infinity"),
])
def test_wrong_shapes_none_and_nan_are_named(fn, words):
    r = check.mul(fn)
    assert r.status == "failed"
    assert all(not s.passed for s in r.subtests)
    assert words in r.subtests[0].problem
    assert words in str(r)


def test_shape_problem_inside_a_grid_names_the_t():
    def short(p, q, t):
        return slerp_ok(p, q, t)[:3] if t > 0.45 else slerp_ok(p, q, t)

    r = check.slerp(short)
    assert r.status == "failed"
    assert "for t = 0.5" in r.subtest("shortest path").problem


def test_not_a_function_is_an_error():
    r = check.mul(42)
    assert r.status == "error" and "function" in r.message


def test_student_cannot_corrupt_the_reference_by_mutating_inputs():
    def vandal(p, q):
        r = hamilton(p, q)
        p[:] = 0.0
        q[:] = 0.0
        return r

    assert check.mul(vandal).passed


def test_vectorised_and_single_case_answers_both_work():
    def vectorised(p, q):
        p, q = np.asarray(p), np.asarray(q)
        w = p[..., :1] * q[..., :1] - np.sum(p[..., 1:] * q[..., 1:], axis=-1, keepdims=True)
        v = p[..., :1] * q[..., 1:] + q[..., :1] * p[..., 1:] + np.cross(p[..., 1:], q[..., 1:])
        return np.concatenate([w, v], axis=-1)

    assert check.mul(vectorised).passed and check.mul(hamilton).passed


def test_cases_are_deterministic():
    a, b = check.slerp(nlerp_ok), check.slerp(nlerp_ok)
    assert [(s.worst, s.where) for s in a.subtests] == [(s.worst, s.where) for s in b.subtests]


# -- expect: the lesson pattern ---------------------------------------------------------------

def test_expect_passes_passed_and_not_attempted_and_raises_otherwise():
    ok = check.mul(hamilton)
    assert check.expect(ok) is ok
    na = check.mul(stub)
    assert check.expect(na) is na
    with pytest.raises(AssertionError, match="order: p·q, not q·p"):
        check.expect(check.mul(hamilton_swapped))
    with pytest.raises(AssertionError, match="ZeroDivisionError"):
        check.expect(check.mul(lambda p, q: 1 / 0))
    with pytest.raises(TypeError):
        check.expect(True)


# -- card and picture -------------------------------------------------------------------------

def test_text_and_html_card_say_the_same():
    r = check.to_matrix(matrix_transposed)
    text, page = str(r), r._repr_html_()
    assert repr(r) == text
    assert text.startswith("check.to_matrix: ✗ failed (3/4 sub-tests passed)")
    assert text.count("✓") == 3 and text.count("✗") == 2
    for s in r.subtests:
        assert s.name in text
    assert "data-status='failed'" in page
    assert "not transposed" in page and "hint:" in page
    assert "data:image/png;base64," in page
    assert r.png.startswith(b"\x89PNG")


def _red_and_green(img):
    img = img.astype(int)
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    red = np.count_nonzero((r > 150) & (g < 90) & (b < 90))
    green = np.count_nonzero((g > 100) & (r < 90) & (b < 110))
    return red, green


def test_3d_picture_colours_by_error_and_marks_the_worst():
    good, bad = check.mul(hamilton), check.mul(hamilton_swapped)
    for r in (good, bad):
        assert r.image.dtype == np.uint8 and r.image.ndim == 3 and r.image.shape[2] == 3
        assert r.image.std() > 5                    # not blank
    red_good, green_good = _red_and_green(good.image)
    red_bad, green_bad = _red_and_green(bad.image)
    assert green_good > 100
    assert red_bad > red_good + 200                 # red arrows and the worst-case ring
    assert bad.worst.subtest == "order: p·q, not q·p" and not bad.worst.ok


def test_2d_picture_is_a_matplotlib_figure_of_the_t_grid():
    from matplotlib.figure import Figure

    r = check.slerp(nlerp_ok)
    assert isinstance(r.figure, Figure)
    ax = r.figure.axes[-1]
    assert ax.get_xlabel() == "t"
    assert "constant angular speed" in ax.get_title()
    ref_line = ax.lines[0].get_ydata()
    # the reference (slerp) is straight in angle against t: constant angular speed
    assert np.allclose(np.diff(ref_line), np.diff(ref_line)[0], atol=1e-9)


def test_picture_is_built_only_when_asked_for():
    # the verdict costs no rendering; the card (or .image/.figure/.png) builds the picture once
    # (how long a call takes is measured outside the unit tests, never asserted here)
    r = check.mul(hamilton_swapped)
    assert not r._picture_done
    first = r.png
    assert r._picture_done and r.png is first and r._repr_html_().count(";base64,") == 1


def test_broken_picture_never_changes_the_verdict():
    def bad_picture(result):
        raise RuntimeError("no display")

    @check.checker(reference=np.square, name="_test_square_bad_pic",
                   subtests=[SubTest("squares", [Case((2.0,), "x = 2")], metrics.close, 1e-12)],
                   picture=bad_picture)
    def square(fn):
        """Check ``fn(x) -> x²``."""

    r = square(lambda x: x * x)
    assert r.passed and r.image is None
    assert "no picture" in r._repr_html_() and "no display" in r.picture_error


def test_matplotlib_fallback_for_3d_pictures():
    from matplotlib.figure import Figure

    r = check.mul(hamilton_swapped)
    fig = pictures.frames_3d(lambda q, case: quat.to_matrix(q / np.linalg.norm(q)).T,
                             backend="matplotlib")(r)
    assert isinstance(fig, Figure)


# -- the framework is generic: a new checker in a few lines --------------------------------------

def test_new_checker_in_a_few_lines_is_registered():
    def grid(rng):
        return [Case((t,), f"t = {t:g}") for t in np.linspace(0, 1, 5)] + \
               [Case((float(t),), "random t") for t in rng.random(3)]

    def basis(t):
        return np.array([2 * t**3 - 3 * t**2 + 1, t**3 - 2 * t**2 + t, -2 * t**3 + 3 * t**2,
                         t**3 - t**2])

    @check.checker(
        reference=basis,
        subtests=[SubTest("F0..F3 on a t grid", grid, metrics.close, tol=1e-12,
                          hint="F0 = 2t³ − 3t² + 1")],
        picture=pictures.series(lambda r: (np.arange(4), r.ref, r.out),
                                xlabel="basis function", ylabel="value"),
        name="_test_hermite_basis",
    )
    def hermite_basis(fn):
        """Check ``fn(t) -> (4,)``."""

    assert check._test_hermite_basis is hermite_basis
    assert "_test_hermite_basis" in check.available()
    assert hermite_basis(basis).passed
    r = hermite_basis(lambda t: basis(t) * [1, 1, 1, 1.01])
    assert r.status == "failed" and r.subtest("F0..F3").worst > 1e-4
    assert r.figure is not None


def test_unknown_checker_is_an_attribute_error_listing_the_available():
    with pytest.raises(AttributeError, match="available: .*'mul'"):
        check.no_such_exercise  # noqa: B018


def test_lesson_checkers_exist():
    for name in ["mul", "to_matrix", "rotate", "slerp", "nlerp", "from_axis_angle", "conj"]:
        assert name in check.available()
        doc = getattr(check, name).__doc__
        assert "fn(" in doc and "shape" in doc      # the calling convention is documented


# -- metrics ---------------------------------------------------------------------------------------

@settings(max_examples=60, deadline=None)
@given(st.floats(0.0, np.pi), st.integers(0, 2**31 - 1))
def test_angle_error_is_the_rotation_angle_and_ignores_sign(theta, seed):
    rng = np.random.default_rng(seed)
    q = quat.random(rng=rng)
    axis = rng.normal(size=3)
    r = quat.mul(q, quat.from_axis_angle(axis, theta))
    assert metrics.angle_error(q, r) == pytest.approx(theta, abs=1e-7)
    assert metrics.angle_error(q, -r) == pytest.approx(theta, abs=1e-7)
    assert metrics.angle_error(2.0 * q, r) == pytest.approx(theta, abs=1e-7)


def test_angle_error_edge_cases():
    q = quat.from_axis_angle([0, 0, 1], 0.3)
    assert metrics.angle_error(q, q) == 0.0
    tiny = quat.mul(q, quat.from_axis_angle([1, 0, 0], 1e-10))
    assert metrics.angle_error(q, tiny) == pytest.approx(1e-10, rel=1e-5)
    assert metrics.angle_error(np.zeros(4), q) == np.inf
    assert metrics.angle_error([np.nan, 0, 0, 0], q) == np.inf
    batch = metrics.angle_error(np.stack([q, -q]), q)
    assert batch.shape == (2,) and np.all(batch == 0)


def test_other_metrics():
    assert metrics.unit_norm(np.array([0.0, 3, 4, 0])) == pytest.approx(4.0)
    assert metrics.close(np.ones(3), np.zeros(3)).max() == 1.0
    m = quat.to_matrix(quat.from_axis_angle([0, 1, 0], 0.7))
    assert metrics.matrix_rotation_angle(m, np.eye(3)) == pytest.approx(0.7)
    assert metrics.matrix_rotation_angle(m.T, m) == pytest.approx(1.4)
    assert metrics.rotation_angle.unit == "rad"


# -- rotation-matrix checkers ----------------------------------------------------------------

def _rodrigues(axis, angle, transposed=False, normalise=True):
    a = np.asarray(axis, dtype=float)
    if normalise:
        a = a / np.linalg.norm(a)
    x, y, z = a
    k = np.array([[0, -z, y], [z, 0, -x], [-y, x, 0]])
    if transposed:
        k = k.T
    return np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * k @ k


def _from_matrix_w_branch_only(m):
    w = np.sqrt(1 + np.trace(m)) / 2
    v = np.array([m[2, 1] - m[1, 2], m[0, 2] - m[2, 0], m[1, 0] - m[0, 1]]) / (4 * w)
    return np.r_[w, v]


def _shepperd(m):
    # an independent robust answer: the eigenvector of Bar-Itzhack's symmetric 4x4 matrix
    k = np.array([
        [m[0, 0] + m[1, 1] + m[2, 2], m[2, 1] - m[1, 2], m[0, 2] - m[2, 0], m[1, 0] - m[0, 1]],
        [m[2, 1] - m[1, 2], m[0, 0] - m[1, 1] - m[2, 2], m[0, 1] + m[1, 0], m[0, 2] + m[2, 0]],
        [m[0, 2] - m[2, 0], m[0, 1] + m[1, 0], m[1, 1] - m[0, 0] - m[2, 2], m[1, 2] + m[2, 1]],
        [m[1, 0] - m[0, 1], m[0, 2] + m[2, 0], m[1, 2] + m[2, 1], m[2, 2] - m[0, 0] - m[1, 1]]])
    vals, vecs = np.linalg.eigh(k)
    return vecs[:, np.argmax(vals)]


@pytest.mark.parametrize("name, fn, failing", [
    ("matrix_2d", lambda a: np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]]), None),
    ("matrix_2d", lambda a: np.array([[np.cos(a), np.sin(a)], [-np.sin(a), np.cos(a)]]),
     "counter-clockwise: R(90°) maps x to y"),
    ("matrix_3d", _rodrigues, None),
    ("matrix_3d", lambda ax, a: _rodrigues(ax, a, transposed=True),
     "90° about x, y, z (right-hand rule)"),
    ("matrix_3d", lambda ax, a: _rodrigues(ax, a, normalise=False), "non-unit axis (normalise it)"),
    ("from_matrix", _shepperd, None),
    ("from_matrix", _from_matrix_w_branch_only,
     "180° and near 180° (w ≈ 0): pick the largest component"),
])
def test_rotation_checkers(name, fn, failing):
    r = getattr(check, name)(fn)
    if failing is None:
        assert r.passed, str(r)
    else:
        assert r.status == "failed" and failing in r.failed, str(r)
    if name == "matrix_3d" and failing == "non-unit axis (normalise it)":
        assert r.failed == [failing]


def test_w_branch_from_matrix_is_named_at_180_degrees():
    s = check.from_matrix(_from_matrix_w_branch_only).subtest("180°")
    assert "180° about (1, 0, 0)" in s.where
    assert "infinity" in s.problem or "NaN" in s.problem


# -- never a hang, and NaN located on a t grid ------------------------------------------------

def test_endless_loop_is_stopped_and_reported():
    def spin(x):
        while True:
            try:
                x = x + 1
            except Exception:          # a student's catch-all must not swallow the time limit
                pass

    @check.checker(reference=np.square, name="_test_square_loop", time_limit=0.2,
                   subtests=[SubTest("squares", [Case((2.0,), "x = 2"), Case((3.0,), "x = 3")],
                                     metrics.close, 1e-12)])
    def square(fn):
        """Check ``fn(x) -> x²``."""

    t0 = time.perf_counter()
    r = square(spin)
    assert time.perf_counter() - t0 < 30.0          # stopped (without the limit: forever)
    assert r.status == "error"
    assert "did not return within 0.2 s" in r.message and "x = 2" in r.message
    assert square(lambda x: x * x).passed           # the alarm is disarmed afterwards


def test_nan_on_a_t_grid_names_the_t():
    r = check.nlerp(nlerp_no_shortest)
    s = r.subtest("shortest path")
    assert "returned NaN for t = 0.5" in s.problem and "antipodal" in s.where


def test_not_attempted_card_lists_what_will_be_checked():
    text = str(check.slerp(stub))
    assert "it will check:" in text and "constant angular speed" in text


def test_the_docstring_recipe_works_as_written():
    import re as _re

    doc = check.__doc__
    block = doc.split("You need a reference")[1].split("Then ``check.hermite_basis")[0]
    code = "\n".join(line[4:] for line in block.split("::", 1)[1].splitlines())
    check.available()                    # load every topic first, then swap the name
    saved = dict(check.registry)
    check.registry.pop("hermite_basis", None)
    ns = {"__name__": "recipe"}
    try:
        exec(compile(code, "recipe", "exec"), ns)  # noqa: S102
        assert check.registry["hermite_basis"] is ns["hermite_basis"]
    finally:
        check.registry.clear()
        check.registry.update(saved)
    from animlib import curves

    def basis(t):
        return np.array([2 * t**3 - 3 * t**2 + 1, 3 * t**2 - 2 * t**3, t**3 - 2 * t**2 + t,
                         t**3 - t**2])

    assert ns["hermite_basis"](basis).passed
    # the reference is what the exercise asks for: calling it is refused (forbid's default)
    assert "calls animlib.curves.hermite_basis" in ns["hermite_basis"](
        lambda t: curves.hermite_basis(t)).message
    r = ns["hermite_basis"](lambda t: basis(t)[::-1])
    assert r.status == "failed" and r.figure is not None
    assert _re.search(r"F0\.\.F3 on a t grid: worst error", str(r))


def test_a_name_taken_by_another_module_is_refused():
    def stub_fn(fn):
        """A clash."""

    stub_fn.__module__ = "somebody.else"
    with pytest.raises(ValueError, match="check.mul is already defined in animlib.check"):
        check.checker(reference=quat.mul, subtests=[], name="mul")(stub_fn)
    assert check.registry["mul"].__module__ == "animlib.check.quaternion"


def test_point_metrics():
    assert metrics.distance(np.array([[3.0, 4.0], [0, 0]]), np.zeros((2, 2))).tolist() == [5, 0]
    v = metrics.limit_violation([-2.0, 0.0, 3.0], -1.0, 2.0)
    assert v.tolist() == [1.0, 0.0, 1.0]


# -- robustness of the seeded cases: any seed, a reasonable right answer passes ---------------

SEEDED = [("mul", hamilton, hamilton_swapped, "order: p·q, not q·p"),
          ("slerp", slerp_ok, nlerp_ok, "constant angular speed"),
          ("nlerp", nlerp_ok, lerp_only, "unit norm (normalise the result)"),
          ("to_matrix", matrix_ok, matrix_transposed, "M v = q v q*"),
          ("rotate", rotate_ok, rotate_inverse, "90° about x, y, z"),
          ("from_axis_angle", axis_angle_ok, axis_angle_full, "half angle"),
          ("matrix_3d", _rodrigues, lambda ax, a: _rodrigues(ax, a, transposed=True), "90°"),
          ("from_matrix", _shepperd, _from_matrix_w_branch_only, "180°")]


@pytest.mark.parametrize("name, right, wrong, subtest", SEEDED)
@settings(max_examples=8, deadline=None)
@given(seed=st.integers(0, 2**32 - 1))
def test_any_seed_right_passes_and_wrong_fails(name, right, wrong, subtest, seed):
    from animlib.check._core import run

    c = getattr(check, name)
    r = run(name, right, c.reference, c.subtests, seed=seed)
    assert r.passed, str(r)
    w = run(name, wrong, c.reference, c.subtests, seed=seed)
    assert not w.subtest(subtest).passed


def test_an_error_inside_numpy_is_located_at_the_students_line():
    def uses_cross(p, q):
        v = np.cross(p[1:], q)          # shapes (3,) and (4,): numpy raises
        return np.r_[0.0, v]

    r = check.mul(uses_cross)
    assert r.status == "error"
    assert "in uses_cross" in r.message and "ValueError" in r.message
