"""Tests for animlib.io.gltf: skinned glTF characters and malformed files."""
from __future__ import annotations

import base64
import json
import shutil
import struct

import numpy as np
import pytest

from animlib import data
from animlib import quaternion as quat
from animlib import skinning as sk
from animlib.io import gltf


# ------------------------------------------------------------ a synthetic file


def _data_uri(b: bytes) -> str:
    return "data:application/octet-stream;base64," + base64.b64encode(b).decode()


def _tiny(interp_rot="CUBICSPLINE", interp_tr="STEP"):
    """Two joints on the y axis, a 4-vertex strip, rotation and translation keys."""
    pos = np.array([[-0.5, 0, 0], [0.5, 0, 0], [-0.5, 2, 0], [0.5, 2, 0]], np.float32)
    idx = np.array([0, 1, 2, 1, 3, 2], np.uint16)
    jnt = np.array([[0, 1, 0, 0]] * 4, np.uint8)
    wgt = np.array([[1, 0, 0, 0], [1, 0, 0, 0], [0.5, 0.5, 0, 0], [0, 1, 0, 0]], np.float32)
    ibm = np.stack([np.eye(4), np.eye(4)]).astype(np.float32)
    ibm[1, :3, 3] = [0, -1, 0]
    ibm_cm = np.ascontiguousarray(ibm.transpose(0, 2, 1))      # column-major storage
    times = np.array([0.0, 1.0, 2.0], np.float32)
    q = quat.from_axis_angle([0.0, 0, 1], np.array([0.0, 0.8, 1.6]))
    qx = quat.to_xyzw(q).astype(np.float32)
    if interp_rot == "CUBICSPLINE":
        tang = np.zeros_like(qx)
        rot_out = np.stack([tang, qx, tang], axis=1).reshape(-1, 4)
    else:
        rot_out = qx
    tr = np.array([[0, 1, 0], [0, 1.5, 0], [0, 2, 0]], np.float32)
    chunks = [idx.tobytes() + b"\0\0", pos.tobytes(), jnt.tobytes(), wgt.tobytes(),
              ibm_cm.tobytes(), times.tobytes(), rot_out.astype(np.float32).tobytes(),
              tr.tobytes()]
    offs = np.cumsum([0] + [len(c) for c in chunks])
    blob = b"".join(chunks)
    views = [{"buffer": 0, "byteOffset": int(offs[i]), "byteLength": len(chunks[i])}
             for i in range(len(chunks))]
    views[0]["byteLength"] = 12
    acc = [
        {"bufferView": 0, "componentType": 5123, "count": 6, "type": "SCALAR"},
        {"bufferView": 1, "componentType": 5126, "count": 4, "type": "VEC3"},
        {"bufferView": 2, "componentType": 5121, "count": 4, "type": "VEC4"},
        {"bufferView": 3, "componentType": 5126, "count": 4, "type": "VEC4"},
        {"bufferView": 4, "componentType": 5126, "count": 2, "type": "MAT4"},
        {"bufferView": 5, "componentType": 5126, "count": 3, "type": "SCALAR"},
        {"bufferView": 6, "componentType": 5126, "count": len(rot_out), "type": "VEC4"},
        {"bufferView": 7, "componentType": 5126, "count": 3, "type": "VEC3"},
    ]
    doc = {
        "asset": {"version": "2.0"},
        "scene": 0, "scenes": [{"nodes": [0, 1]}],
        "nodes": [{"mesh": 0, "skin": 0, "name": "strip"},
                  {"name": "root", "children": [2]},
                  {"name": "tip", "translation": [0, 1, 0]}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 1, "JOINTS_0": 2,
                                                   "WEIGHTS_0": 3}, "indices": 0}]}],
        "skins": [{"joints": [1, 2], "inverseBindMatrices": 4}],
        "animations": [{"name": "bend", "samplers": [
            {"input": 5, "output": 6, "interpolation": interp_rot},
            {"input": 5, "output": 7, "interpolation": interp_tr}],
            "channels": [{"sampler": 0, "target": {"node": 2, "path": "rotation"}},
                         {"sampler": 1, "target": {"node": 2, "path": "translation"}}]}],
        "buffers": [{"byteLength": len(blob), "uri": _data_uri(blob)}],
        "bufferViews": views, "accessors": acc,
    }
    return doc, blob, q


def _write(tmp_path, doc, name="m.gltf"):
    p = tmp_path / name
    p.write_text(json.dumps(doc))
    return p


def test_synthetic_file_mesh_skin_and_clips(tmp_path):
    doc, _, q = _tiny()
    m = gltf.load(_write(tmp_path, doc))
    assert m.skeleton.names == ("root", "tip")
    np.testing.assert_array_equal(m.joints, [0, 1])
    np.testing.assert_allclose(m.mesh.faces, [[0, 1, 2], [1, 3, 2]])
    np.testing.assert_allclose(m.mesh.weights.sum(axis=1), 1.0)
    np.testing.assert_allclose(m.palette(), np.tile(np.eye(4), (2, 1, 1)), atol=1e-7)
    clip = m.clips["bend"]
    assert clip.duration == pytest.approx(2.0)
    # CUBICSPLINE with zero tangents passes through the keys ...
    pose = m.sample("bend", np.array([0.0, 1.0, 2.0]))
    r = pose.rotation[:, 1]
    assert np.all(np.abs(np.abs(np.einsum("ki,ki->k", r, q)) - 1) < 1e-6)
    # ... and STEP holds the last key
    np.testing.assert_allclose(m.sample("bend", 1.7).translation[1], [0, 1.5, 0], atol=1e-7)
    # the tip vertex (all on joint 1) turns about the joint at (0, 1.5, 0) at t = 1
    pal = m.palette(m.sample("bend", 1.0))
    v = sk.lbs(m.mesh.vertices, m.mesh.joints, m.mesh.weights, pal)
    expect = quat.to_matrix(q[1]) @ [0.5, 1.0, 0] + [0, 1.5, 0]
    np.testing.assert_allclose(v[3], expect, atol=1e-6)
    # raw channels are kept with their interpolation
    ch = {c.path: c for c in m.channels["bend"]}
    assert ch["rotation"].interpolation == "CUBICSPLINE"
    assert ch["rotation"].in_tangents.shape == (3, 4)


def test_linear_rotation_is_slerp(tmp_path):
    doc, _, q = _tiny(interp_rot="LINEAR", interp_tr="LINEAR")
    m = gltf.load(_write(tmp_path, doc))
    r = m.sample("bend", 0.5).rotation[1]
    np.testing.assert_allclose(quat.to_axis_angle(r)[1], 0.4, atol=1e-6)
    np.testing.assert_allclose(m.sample("bend", 0.5).translation[1], [0, 1.25, 0], atol=1e-7)


def test_external_buffer_glb_and_interleaved(tmp_path):
    doc, blob, _ = _tiny()
    doc["buffers"] = [{"byteLength": len(blob), "uri": "data.bin"}]
    (tmp_path / "data.bin").write_bytes(blob)
    ref = gltf.load(_write(tmp_path, doc))
    # the same content as a .glb (JSON chunk + BIN chunk, 4-byte aligned)
    doc2 = json.loads(json.dumps(doc))
    doc2["buffers"] = [{"byteLength": len(blob)}]
    js = json.dumps(doc2).encode()
    js += b" " * (-len(js) % 4)
    bn = blob + b"\0" * (-len(blob) % 4)
    glb = (struct.pack("<III", 0x46546C67, 2, 12 + 8 + len(js) + 8 + len(bn))
           + struct.pack("<II", len(js), 0x4E4F534A) + js + struct.pack("<II", len(bn), 0x004E4942)
           + bn)
    (tmp_path / "m.glb").write_bytes(glb)
    m = gltf.load(tmp_path / "m.glb")
    np.testing.assert_allclose(m.mesh.vertices, ref.mesh.vertices)
    np.testing.assert_allclose(m.inverse_bind, ref.inverse_bind)
    # interleave POSITION with 4 bytes of padding per vertex (byteStride 16)
    pos = np.frombuffer(blob, np.float32, count=12, offset=doc["bufferViews"][1]["byteOffset"])
    inter = np.concatenate([pos.reshape(4, 3), np.full((4, 1), 7.0, np.float32)], 1).tobytes()
    blob3 = blob + inter
    doc3 = json.loads(json.dumps(doc))
    doc3["buffers"] = [{"byteLength": len(blob3), "uri": "data3.bin"}]
    (tmp_path / "data3.bin").write_bytes(blob3)
    doc3["bufferViews"].append({"buffer": 0, "byteOffset": len(blob), "byteLength": 64,
                                "byteStride": 16})
    doc3["accessors"][1]["bufferView"] = len(doc3["bufferViews"]) - 1
    m3 = gltf.load(_write(tmp_path, doc3, "m3.gltf"))
    np.testing.assert_allclose(m3.mesh.vertices, ref.mesh.vertices)


# ---------------------------------------------------------------- malformed


def test_uri_leaving_the_folder_is_rejected(tmp_path):
    doc, blob, _ = _tiny()
    sub = tmp_path / "model"
    sub.mkdir()
    (tmp_path / "secret.bin").write_bytes(blob)
    doc["buffers"] = [{"byteLength": len(blob), "uri": "../secret.bin"}]
    with pytest.raises(ValueError, match=r"buffers\[0\]: uri '../secret.bin' leaves"):
        gltf.load(_write(sub, doc))
    doc["buffers"] = [{"byteLength": len(blob), "uri": str(tmp_path / "secret.bin")}]
    with pytest.raises(ValueError, match="leaves the model's folder"):
        gltf.load(_write(sub, doc))


def test_missing_or_short_buffer(tmp_path):
    doc, blob, _ = _tiny()
    doc["buffers"] = [{"byteLength": len(blob), "uri": "nowhere.bin"}]
    with pytest.raises(ValueError, match=r"buffers\[0\]: file 'nowhere.bin' not found"):
        gltf.load(_write(tmp_path, doc))
    (tmp_path / "short.bin").write_bytes(blob[:100])
    doc["buffers"] = [{"byteLength": len(blob), "uri": "short.bin"}]
    with pytest.raises(ValueError, match=r"buffers\[0\]: byteLength is \d+ but only 100 bytes"):
        gltf.load(_write(tmp_path, doc))


def test_accessor_past_its_buffer(tmp_path):
    doc, _, _ = _tiny()
    doc["accessors"][1]["count"] = 40
    with pytest.raises(ValueError, match=r"accessors\[1\]: 40 elements of 12 bytes"):
        gltf.load(_write(tmp_path, doc))
    doc, _, _ = _tiny()
    doc["bufferViews"][7]["byteLength"] = 10_000
    with pytest.raises(ValueError, match=r"bufferViews\[7\]: bytes .* run past buffer 0"):
        gltf.load(_write(tmp_path, doc))


def test_not_gltf_and_bad_references(tmp_path):
    p = tmp_path / "junk.gltf"
    p.write_text("{ not json")
    with pytest.raises(ValueError, match="not a readable glTF file"):
        gltf.load(p)
    with pytest.raises(ValueError, match="path: no file"):
        gltf.load(tmp_path / "absent.glb")
    doc, _, _ = _tiny()
    with pytest.raises(ValueError, match="skin: file has 1 skins, no skin 3"):
        gltf.load(_write(tmp_path, doc), skin=3)
    doc["skins"][0]["joints"] = [1, 9]
    with pytest.raises(ValueError, match=r"skins\[0\]: joints \[1, 9\] are not valid nodes"):
        gltf.load(_write(tmp_path, doc))
    doc2, _, _ = _tiny()
    doc2["asset"]["version"] = "1.0"
    with pytest.raises(ValueError, match="not a glTF 2.0 file"):
        gltf.load(_write(tmp_path, doc2, "old.gltf"))


# ------------------------------------------- the shipped characters (animlib.data)


def test_rigged_simple():
    m = gltf.load(data.path("gltf/RiggedSimple/RiggedSimple.gltf"))
    assert m.mesh.vertices.shape == (160, 3)
    assert [m.skeleton.names[j] for j in m.joints] == ["Bone", "Bone.001"]
    # at rest every palette matrix is the same rigid transform: the mesh is undeformed
    pal = m.palette()
    np.testing.assert_allclose(pal[1], pal[0], atol=1e-6)
    np.testing.assert_allclose(pal[0, :3, :3] @ pal[0, :3, :3].T, np.eye(3), atol=1e-6)
    clip = next(iter(m.clips.values()))
    raw = {c.path: c for c in next(iter(m.channels.values()))}
    k = len(raw["rotation"].times) // 2
    pose = clip.sample(raw["rotation"].times[k], base=m.skeleton)
    jb = m.joints[1]
    assert abs(abs(np.dot(pose.rotation[jb], raw["rotation"].values[k])) - 1) < 1e-6
    np.testing.assert_allclose(pose.translation[jb], raw["translation"].values[k], atol=1e-6)


def test_simple_skin():
    m = gltf.load(data.path("gltf/SimpleSkin/SimpleSkin.gltf"))
    assert m.mesh.vertices.shape == (10, 3) and m.mesh.faces.shape == (8, 3)
    np.testing.assert_allclose(m.palette(), np.tile(np.eye(4), (2, 1, 1)), atol=1e-6)
    raw = m.channels[next(iter(m.channels))][0]
    assert raw.path == "rotation" and raw.interpolation == "LINEAR"
    k = 2
    pal = m.palette(m.sample(next(iter(m.clips)), raw.times[k]))
    # joint 1 sits at (0, 1, 0) and turns about z by the key's rotation
    np.testing.assert_allclose(pal[1] @ [0, 1, 0, 1], [0, 1, 0, 1], atol=1e-6)
    np.testing.assert_allclose(pal[1, :3, :3], quat.to_matrix(raw.values[k]), atol=1e-6)


def test_fox():
    m = gltf.load(data.path("gltf/Fox/Fox.glb"))
    assert set(m.clips) == {"Survey", "Walk", "Run"}
    assert m.mesh.vertices.shape == (1728, 3) and m.mesh.faces.shape == (576, 3)
    assert len(m.joints) == 24
    sk.validate_weights(m.mesh.joints, m.mesh.weights, len(m.joints))
    np.testing.assert_allclose(m.palette(), np.tile(np.eye(4), (24, 1, 1)), atol=1e-4)
    size = np.ptp(m.mesh.vertices, axis=0).max()
    t = np.linspace(0, m.clips["Walk"].duration, 5)
    pals = m.palette(m.sample("Walk", t))                 # (5, 24, 4, 4) in one call
    assert pals.shape == (5, 24, 4, 4)
    lbs = sk.lbs(m.mesh.vertices, m.mesh.joints, m.mesh.weights, pals[2])
    dqs = sk.dqs(m.mesh.vertices, m.mesh.joints, m.mesh.weights, pals[2])
    assert np.all(np.isfinite(lbs))
    assert 0.01 * size < np.abs(lbs - m.mesh.vertices).max() < size
    assert np.abs(lbs - dqs).max() < 0.05 * size           # the methods agree roughly
    np.testing.assert_allclose(np.linalg.norm(m.mesh.normals, axis=1), 1.0, atol=1e-6)


def test_copy_of_asset_folder_loads_from_anywhere(tmp_path):
    shutil.copytree(data.path("gltf/SimpleSkin/SimpleSkin.gltf").parent, tmp_path / "ss")
    m = gltf.load(tmp_path / "ss" / "SimpleSkin.gltf")
    assert m.mesh.vertices.shape == (10, 3)


def test_sparse_accessor_overrides_its_base(tmp_path):
    doc, blob, _ = _tiny()
    # move vertex 3 by a sparse POSITION accessor: index 3 -> (0.5, 3.0, 0)
    extra = (np.array([3], np.uint16).tobytes() + b"\0\0"
             + np.array([0.5, 3.0, 0], np.float32).tobytes())
    blob2 = blob + extra
    doc["buffers"] = [{"byteLength": len(blob2), "uri": _data_uri(blob2)}]
    doc["bufferViews"] += [{"buffer": 0, "byteOffset": len(blob), "byteLength": 2},
                           {"buffer": 0, "byteOffset": len(blob) + 4, "byteLength": 12}]
    nv = len(doc["bufferViews"])
    doc["accessors"][1]["sparse"] = {"count": 1,
                                     "indices": {"bufferView": nv - 2, "componentType": 5123},
                                     "values": {"bufferView": nv - 1}}
    m = gltf.load(_write(tmp_path, doc))
    np.testing.assert_allclose(m.mesh.vertices[3], [0.5, 3.0, 0.0])
    np.testing.assert_allclose(m.mesh.vertices[:3], [[-0.5, 0, 0], [0.5, 0, 0], [-0.5, 2, 0]])
    doc["accessors"][1]["sparse"]["count"] = 5              # runs past its values view
    with pytest.raises(ValueError, match=r"accessors\[1\]\.sparse\.indices: 5 elements"):
        gltf.load(_write(tmp_path, doc))


def test_fox_walk_as_a_motion_goes_through_mocap_and_bvh(tmp_path):
    from animlib import mocap
    from animlib.io import bvh
    from animlib.motion import Motion

    m = gltf.load(data.path("gltf/Fox/Fox.glb"))
    take = m.motion("Walk", fps=24.0)
    assert isinstance(take, Motion) and take.name == "Walk" and take.fps == pytest.approx(24.0)
    assert take.n_frames == int(np.floor(m.clips["Walk"].duration * 24.0 + 1e-9)) + 1
    t = take.times[[0, 3, 7]]
    ref = m.sample("Walk", t)
    np.testing.assert_allclose(take.pose.rotation[[0, 3, 7]], ref.rotation, atol=1e-12)
    # the file-format-free take goes through the mocap clean-up
    smooth = mocap.smooth(take, sigma=1.0)
    assert isinstance(smooth, Motion) and smooth.n_frames == take.n_frames
    half = mocap.resample(take, 12.0)
    np.testing.assert_allclose(half.world_positions(), take.world_positions()[::2][:half.n_frames],
                               atol=1e-6)
    with pytest.raises(ValueError, match="no animation"):
        m.motion("Dance")
    # and out as BVH (positions on every joint: glTF animates any translation)
    chans = [("Xposition", "Yposition", "Zposition", "Zrotation", "Xrotation", "Yrotation")]
    as_bvh = Motion(take.skeleton, take.pose, take.frame_time, name="walk",
                    channels=chans * take.skeleton.n_joints)
    bvh.save(as_bvh, tmp_path / "fox.bvh", precision=8)
    back = bvh.load(tmp_path / "fox.bvh")
    perm = [back.skeleton.index(n) for n in take.skeleton.names]
    np.testing.assert_allclose(back.world_positions()[:, perm], take.world_positions(), atol=1e-6)
