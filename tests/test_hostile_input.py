"""Issue 14 §3–§4: loaders with bounded memory and located errors, numerics that degrade
gracefully (each test failed before its fix)."""
from __future__ import annotations

import json
import shutil
import time

import numpy as np
import pytest
from _limited import run_limited

from animlib import compress, data, ik
from animlib import quaternion as quat
from animlib.clip import Clip, Track
from animlib.io import gltf

RIGGED = data.path("gltf/RiggedSimple/RiggedSimple.gltf")


def _rigged(tmp_path, mutate):
    """RiggedSimple with ``mutate(json)`` applied, written next to a copy of its .bin."""
    g = json.loads(RIGGED.read_text())
    mutate(g)
    shutil.copy(RIGGED.with_name("RiggedSimple0.bin"), tmp_path / "RiggedSimple0.bin")
    p = tmp_path / "m.gltf"
    p.write_text(json.dumps(g))
    return p


def _load_ok(path):
    gltf.load(path)
    return "loaded"


def _raises(tmp_path, mutate, *where):
    """The mutated file fails with a ValueError naming each of ``where`` (in a child
    process under a memory limit)."""
    out = run_limited(_load_ok, _rigged(tmp_path, mutate))
    assert out[0] == "raised" and out[1] == "ValueError", out
    for w in where:
        assert w in out[2], (w, out[2])
    return out[2]


# ------------------------------------------------------------------ §3 glTF: located errors

def test_gltf_unchanged_file_still_loads(tmp_path):
    assert run_limited(_load_ok, _rigged(tmp_path, lambda g: None)) == ("ok", "loaded")


def test_gltf_mesh_index_out_of_range(tmp_path):
    _raises(tmp_path, lambda g: g["nodes"][2].update(mesh=7), "nodes[2].mesh", "7")


def test_gltf_sampler_index_out_of_range(tmp_path):
    def m(g):
        g["animations"][0]["channels"][1]["sampler"] = 3
    _raises(tmp_path, m, "animations[0].channels[1].sampler", "animations[0].samplers[3]")


def test_gltf_sampler_index_negative(tmp_path):
    def m(g):
        g["animations"][0]["channels"][0]["sampler"] = -1
    _raises(tmp_path, m, "animations[0].channels[0].sampler", "-1")


def test_gltf_accessor_count_negative(tmp_path):
    _raises(tmp_path, lambda g: g["accessors"][5].update(count=-1), "accessors[5].count", "-1")


def test_gltf_accessor_without_view_is_bounded(tmp_path):
    # 2 KB of JSON asking for a 4e8 × 16 float32 (25 GB) zero-filled matrix accessor
    def m(g):
        a = g["accessors"][9]
        a.pop("bufferView")
        a["count"] = 400_000_000
    _raises(tmp_path, m, "accessors[9]", "count")


def test_gltf_sparse_accessor_without_view_is_bounded(tmp_path):
    def m(g):
        a = g["accessors"][3]
        a.pop("bufferView")
        a["count"] = 1_000_000_000
        a["sparse"] = {"count": 1, "indices": {"bufferView": 0, "componentType": 5123},
                       "values": {"bufferView": 2}}
    _raises(tmp_path, m, "accessors[3]", "count")


def test_gltf_inverse_bind_of_wrong_type(tmp_path):
    def m(g):   # 2 joints, 32 floats: the same bytes as 2 MAT4 but typed VEC4
        g["accessors"][9].update(type="VEC4", count=8)
    _raises(tmp_path, m, "skins[0].inverseBindMatrices", "MAT4")


def test_gltf_normal_of_wrong_type(tmp_path):
    def m(g):
        g["accessors"][2].update(type="VEC2")
    _raises(tmp_path, m, "meshes[0].primitives[0].attributes.NORMAL", "VEC3")


def test_gltf_node_cycle(tmp_path):
    def m(g):   # Bone (3) -> 4 -> 3: a cycle that is not above the root
        g["nodes"][4]["children"] = [3]
        g["nodes"][1]["children"] = [2]
    _raises(tmp_path, m, "nodes[", "cycle")


def test_gltf_negative_offsets_and_bad_strides(tmp_path):
    _raises(tmp_path, lambda g: g["bufferViews"][2].update(byteOffset=-12),
            "bufferViews[2].byteOffset")
    _raises(tmp_path, lambda g: g["accessors"][3].update(byteOffset=-4),
            "accessors[3].byteOffset")
    _raises(tmp_path, lambda g: g["bufferViews"][2].update(byteStride=-12),
            "bufferViews[2].byteStride")
    _raises(tmp_path, lambda g: g["bufferViews"][2].update(byteStride=2),
            "bufferViews[2].byteStride")
    _raises(tmp_path, lambda g: g["bufferViews"][2].update(byteLength=-5),
            "bufferViews[2].byteLength")


# ------------------------------------------------------------------ §3 Clip.times bound

def test_clip_times_is_bounded():
    tr = Track([0.0, 1.0], np.zeros((2, 1, 3)), "linear")
    c = Clip(["a"], [("translation", [0], tr)])
    assert len(c.times(30)) == 31
    out = run_limited(c.times, 1e9)
    assert out[0] == "raised" and out[1] == "ValueError", out
    assert "fps" in out[2] and str(Clip.MAX_SAMPLES) in out[2].replace("_", "")
    long = Clip(["a", "b"], [("translation", [0], Track([0.0, 1e6], np.zeros((2, 1, 3)),
                                                      "linear"))])
    out = run_limited(long.to_dense, 8.0)        # 8e6 frames × 2 joints
    assert out[0] == "raised" and out[1] == "ValueError" and "MAX_SAMPLES" in out[2], out


def test_gltf_motion_is_bounded():
    m = gltf.load(data.path("gltf/RiggedSimple/RiggedSimple.gltf"))
    name = next(iter(m.clips))
    m.clips[name].duration = 1e9
    out = run_limited(lambda: m.motion(name, fps=30.0))
    assert out[0] == "raised" and out[1] == "ValueError" and "MAX_SAMPLES" in out[2], out


# ------------------------------------------------------------------ §4 numerics

@pytest.mark.parametrize("mag", [1e-200, 1e-160, 1e160, 1e200, 1e300])
def test_normalize_and_inv_at_extreme_magnitudes(mag):
    q = np.array([1.0, -2.0, 3.0, 0.5])
    u = q / np.linalg.norm(q)
    np.testing.assert_allclose(quat.normalize(q * mag), u, rtol=1e-15, atol=1e-16)
    qi = quat.inv(q * mag)
    if mag < 1e300:   # 1/1e300² is below the smallest double: inv underflows honestly
        np.testing.assert_allclose(quat.mul(q * mag, qi), [1, 0, 0, 0], atol=1e-14)
    np.testing.assert_allclose(quat.norm(q * mag), np.linalg.norm(q) * mag, rtol=1e-15)


def test_normalize_fast_path_unchanged():
    rng = np.random.default_rng(0)
    q = rng.normal(size=(1000, 4))
    np.testing.assert_array_equal(quat.normalize(q),
                                  q / np.sqrt(np.einsum("...i,...i->...", q, q))[..., None])


def test_exp_overflow_is_a_clear_error():
    with pytest.raises(ValueError, match=r"q: .*overflow"):
        quat.exp([1000.0, 0, 0, 0])
    out = quat.exp([1.0, 1e200, 0, 0])   # huge vector part: finite, |e^q| = e
    assert np.all(np.isfinite(out)) and np.isclose(np.linalg.norm(out), np.e)
    np.testing.assert_allclose(quat.exp([700.0, 0, 0, 0])[0], np.exp(700.0))


@pytest.mark.parametrize("scale", [1e-200, 1e-150, 1.0, 1e150, 1e200])
def test_two_bone_at_extreme_scales(scale):
    a, b, c = np.zeros(3), np.array([0, 1.0, 0]), np.array([0, 2.0, 0.1])
    t, p = np.array([1.0, 1.0, 0.3]), np.array([0, 1.0, 1.0])
    ref = ik.two_bone(a, t, p, mid=b, end=c)
    r = ik.two_bone(a * scale, t * scale, p * scale, mid=b * scale, end=c * scale,
                    tol=1e-6 * scale)
    assert np.all(np.isfinite(r.mid)) and np.all(np.isfinite(r.root_rotation))
    np.testing.assert_allclose(r.root_rotation, ref.root_rotation, atol=1e-9)
    np.testing.assert_allclose(r.mid_rotation, ref.mid_rotation, atol=1e-9)
    np.testing.assert_allclose(r.end / scale, ref.end, atol=1e-9)
    assert bool(r.reached) == bool(ref.reached)


def test_two_bone_overflowing_differences_is_a_clear_error():
    with pytest.raises(ValueError, match="overflow"):
        ik.two_bone([1e308, 0, 0], [0, 0, 0], None, mid=[-1e308, 0, 0], end=[0, 1, 0])


@pytest.mark.parametrize("bits", [0, -1, 33, 40, 64, 2.5])
def test_quantize_range_rejects_unsupported_bits(bits):
    x = np.linspace(0, 1, 10).reshape(10, 1)
    with pytest.raises(ValueError, match="bits"):
        compress.quantize_range(x, bits)
    with pytest.raises(ValueError, match="bits"):
        compress.dequantize_range(np.zeros((10, 1), np.uint32), bits, [0.0], [1.0])


@pytest.mark.parametrize("bits", [1, 8, 16, 24, 32])
def test_quantize_range_supported_bits_round_trip(bits):
    x = np.linspace(-3, 5, 101).reshape(101, 1)
    codes, lo, ext = compress.quantize_range(x, bits)
    assert codes.max() == 2 ** bits - 1
    back = compress.dequantize_range(codes, bits, lo, ext)
    assert np.all(np.isfinite(back))
    assert np.abs(back - x).max() <= 8 / (2 ** bits - 1) / 2 + 1e-5


def _straight(n, kind):
    joints = [ik.Ball()] * n if kind == "ball" else [ik.Hinge((1.0, 0, 0))] * n
    return ik.Chain(np.array([[0, 0, 0]] + [[0, 0, 1.0]] * n), joints + [ik.Fixed()])


_SOLVERS = {"ccd": ik.ccd, "dls": ik.dls, "fabrik": ik.fabrik}


@pytest.mark.parametrize("n", [3, 4, 6])
@pytest.mark.parametrize("solver", sorted(_SOLVERS))
@pytest.mark.parametrize("where", [0.1, 0.5, 0.9, -0.5])
def test_straight_chain_target_on_its_line(n, solver, where):
    t = np.array([0, 0, where * n])
    kinds = ["ball"] if solver == "fabrik" else ["ball", "hinge"]
    for kind in kinds:
        ch = _straight(n, kind)
        r = _SOLVERS[solver](ch, t, tol=1e-4, max_iter=500)
        assert bool(r.converged), (kind, float(r.error))
        assert np.all(ik.limit_violation(ch, r.angles) <= 1e-12)
        again = _SOLVERS[solver](ch, t, tol=1e-4, max_iter=500)   # deterministic
        np.testing.assert_array_equal(r.angles, again.angles)


def test_straight_chain_with_limits_respected():
    lim = ik.Hinge((1.0, 0, 0), lower=-0.6, upper=0.6)
    ch = ik.Chain(np.array([[0, 0, 0]] + [[0, 0, 1.0]] * 4), [lim] * 4 + [ik.Fixed()])
    for solver in ("ccd", "dls"):
        r = _SOLVERS[solver](ch, [0, 0, 3.9], tol=1e-4, max_iter=500)
        assert bool(r.converged), solver
        assert np.all(np.abs(r.angles) <= 0.6 + 1e-12)


def test_straight_chain_batch_solves_each_case():
    ch = _straight(4, "ball")
    t = np.array([[0, 0, 2.0], [0, 1.0, 1.0], [0, 0, -1.0]])
    for solver in ("ccd", "dls", "fabrik"):
        r = _SOLVERS[solver](ch, t, tol=1e-4, max_iter=500)
        assert np.all(r.converged), (solver, r.error)


def test_fast_paths_timing_reported(capsys):
    q = np.random.default_rng(1).normal(size=(10 ** 6, 4))
    t0 = time.perf_counter()
    quat.normalize(q)
    quat.inv(q)
    dt = time.perf_counter() - t0
    with capsys.disabled():
        print(f"\nnormalize + inv on 1e6 quaternions: {dt * 1e3:.1f} ms")
