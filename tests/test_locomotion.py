"""Tests of animlib.locomotion: the Fox's gait, foot IK on uneven ground, blends, crowd."""
from __future__ import annotations

import numpy as np
import pytest

from animlib import locomotion as loco
from animlib import data
from animlib import skinning as sk
from animlib.locomotion import _kernels as K
from animlib.locomotion.character import _table_lerp
from animlib.skeleton import forward_kinematics

DT = 1.0 / 30.0


@pytest.fixture(scope="module")
def fox():
    return loco.Character.fox()


@pytest.fixture(scope="module")
def waves():
    return loco.HeightField.waves(amplitude=8.0, wavelength=150.0)


def walk(ctrl, speeds, dt=DT):
    return [ctrl.step(dt, s) for s in speeds]


# ----------------------------------------------------------------------------- character

def test_fox_legs_pelvis_and_gait_are_found_and_measured(fox):
    names = fox.skeleton.names
    assert [leg.label for leg in fox.legs] == ["left hind", "right hind", "left fore",
                                               "right fore"]
    assert [names[leg.contact] for leg in fox.legs][:2] == ["b_LeftFoot02_018",
                                                           "b_RightFoot02_022"]
    assert names[fox.pelvis] == "b_Hip_01"
    for leg in fox.legs:
        assert fox.skeleton.parents[leg.knee] == leg.hip
        assert fox.skeleton.parents[leg.ankle] == leg.knee
    g = fox.gaits
    assert fox.moving == ("Walk", "Run")
    assert g["Survey"].speed == 0.0
    assert 0 < g["Walk"].speed < g["Run"].speed
    # natural speed = how fast the planted feet travel backwards under the body: recomputed
    # here foot by foot, as the distance travelled while low over the time spent low
    for name, lo, hi in (("Walk", 60, 150), ("Run", 150, 300)):
        clip = fox.clips[name]
        n = 512
        t = np.arange(n + 1) / n * clip.duration
        world = forward_kinematics(fox.skeleton, clip.sample(t, base=fox.skeleton))
        per_foot = []
        for leg in fox.legs:
            p = world[:, leg.contact, :3, 3]
            h = p[:-1, 1] - p[:-1, 1].min()
            low = h <= 0.1 * h.max()
            dz = np.diff(p[:, 2])                        # forward differences, per segment
            per_foot.append(-dz[low].sum() / (low.sum() * clip.duration / n))
        assert lo < g[name].speed < hi
        assert g[name].speed == pytest.approx(np.median(per_foot), rel=0.05), name
    assert all(0 <= g[c].offset < 1 for c in g)
    assert "Walk" in repr(fox)


def test_character_errors_name_the_problem():
    simple = data.gltf("SimpleSkin")
    with pytest.raises(ValueError, match="legs: no leg joints found by name"):
        loco.Character.find_legs(simple.skeleton)
    fox_model = data.gltf("Fox")
    with pytest.raises(ValueError, match="clips: the model has no animation 'Trot'"):
        loco.Character(fox_model, moving=("Walk", "Trot"))
    with pytest.raises(ValueError, match=r"legs\[0\] \(front\): joint: no joint named 'nope'"):
        loco.Character(fox_model, legs=[("front", "nope", "a", "b", "c")])
    with pytest.raises(ValueError, match="not a parent"):
        loco.Character(fox_model, legs=[("x", "b_LeftLeg01_015", "b_LeftFoot01_017",
                                         "b_LeftLeg02_016", "b_LeftFoot02_018")])
    with pytest.raises(ValueError, match="moving: clip 'Survey' does not move"):
        loco.Character(fox_model, idle="Walk", moving=("Survey", "Run"))
    with pytest.raises(TypeError, match="model: expected a GltfModel"):
        loco.Character("Fox")


def test_baked_sampling_matches_the_clip(fox):
    rng = np.random.default_rng(0)
    for name in ("Walk", "Run", "Survey"):
        clip = fox.clips[name]
        t = rng.uniform(0, clip.duration, 40)
        q, tr, sc = K.sample(fox._baked[name], t)
        ref = clip.sample(t, base=fox.skeleton)
        q = K.qnormalize(q)
        cos = np.abs(np.sum(q * ref.rotation, axis=-1))
        assert np.all(cos > np.cos(1e-3 / 2)), name       # nlerp vs slerp: < 1 mrad
        np.testing.assert_allclose(tr, ref.translation, atol=1e-9)
        assert sc is None
        # at the key times the table is the clip exactly
        kt = fox._baked[name].times
        q, tr, _ = K.sample(fox._baked[name], kt)
        np.testing.assert_allclose(np.abs(np.sum(q * clip.sample(kt, base=fox.skeleton)
                                                 .rotation, -1)), 1.0, atol=1e-12)


# ----------------------------------------------------------------------------- pure functions

def test_stance_weight_values_shape_and_errors():
    assert loco.stance_weight(0.0, 0.0) == 1.0
    assert loco.stance_weight(100.0, 0.0) == 0.0
    assert loco.stance_weight(0.0, 1000.0) == 0.0
    h = np.linspace(-1, 10, 200)
    w = loco.stance_weight(h, 0.0, (2.0, 6.0))
    assert np.all(np.diff(w) <= 0) and w[0] == 1 and w[-1] == 0
    assert loco.stance_weight(4.0, 0.0, (2.0, 6.0)) == pytest.approx(0.5)   # smoothstep's middle
    assert loco.stance_weight(4.0, 110.0, (2.0, 6.0), (60, 160)) == pytest.approx(0.25)
    assert loco.stance_weight(np.zeros((3, 4)), np.zeros(4)).shape == (3, 4)
    with pytest.raises(ValueError, match="foot_speed: a speed is >= 0"):
        loco.stance_weight(0.0, -1.0)
    with pytest.raises(ValueError, match="height_band: expected"):
        loco.stance_weight(0.0, 0.0, (3.0, 3.0))
    with pytest.raises(ValueError, match="foot_height"):
        loco.stance_weight(np.nan, 0.0)


def test_stance_weight_is_one_in_stance_zero_in_swing_from_the_clip(fox):
    g = fox.gaits["Walk"]
    clip = fox.clips["Walk"]
    ph = np.arange(257) / 256
    world = forward_kinematics(fox.skeleton, clip.sample(ph * clip.duration, base=fox.skeleton))
    for k, leg in enumerate(fox.legs):
        y = world[:, leg.contact, 1, 3]
        assert g.stance[np.argmax(y), k] == 0.0, leg.label          # the top of the swing
        assert g.stance[:, k].max() == 1.0, leg.label               # planted somewhere
        assert 0.2 < np.mean(g.stance[:-1, k] > 0.5) < 0.8          # a stance and a swing
        # the table is stance_weight of the clip's own foot height and ground speed
        np.testing.assert_allclose(g.height[:, k], y - y.min(), atol=1e-9)
    w = loco.stance_weight(g.height, g.foot_speed, fox.height_band, fox.speed_band)
    np.testing.assert_array_equal(w, g.stance)
    assert np.all(fox.gaits["Survey"].stance == 1.0)                 # standing: all planted


def test_pelvis_offset_reaches_and_is_smallest():
    assert loco.pelvis_offset([[0, 10, 0]], [[0, 0, 0]], [10.0]) == 0.0
    assert loco.pelvis_offset([[0, 10, 0]], [[6, -2, 0]], [10.0]) == pytest.approx(4.0)
    rng = np.random.default_rng(1)
    hips = rng.normal(size=(200, 4, 3)) * [5, 2, 5] + [0, 40, 0]
    targets = rng.normal(size=(200, 4, 3)) * [10, 6, 10]
    reach = np.array([38.0, 38.0, 42.0, 42.0])
    d = loco.pelvis_offset(hips, targets, reach)
    assert d.shape == (200,) and np.all(d >= 0)
    up = np.array([0, 1, 0])
    # where one drop can serve every leg (each leg reaches for drops in [lo, hi]) ...
    rel = hips - targets
    room = reach ** 2 - rel[..., 0] ** 2 - rel[..., 2] ** 2
    lo = rel[..., 1] - np.sqrt(np.maximum(room, 0))
    hi = rel[..., 1] + np.sqrt(np.maximum(room, 0))
    ok = np.all(room >= 0, axis=1) & (lo.max(axis=1) <= hi.min(axis=1))
    assert ok.sum() > 100 and np.any(d[ok] > 0)
    dist = np.linalg.norm(hips - d[:, None, None] * up - targets, axis=-1)
    assert np.all(dist[ok] <= reach + 1e-9)              # ... every leg reaches after the drop
    less = np.linalg.norm(hips - (d[:, None, None] - 1e-3) * up - targets, axis=-1)
    assert np.all((d == 0) | np.any(less > reach, axis=-1))   # and no smaller drop does
    # swinging legs are ignored; weights scale the drops
    w = np.array([1.0, 0.0, 1.0, 1.0])
    dw = loco.pelvis_offset(hips, targets, reach, np.broadcast_to(w, (200, 4)))
    assert np.all(dw <= d + 1e-12)
    with pytest.raises(ValueError, match="leg_lengths: expected lengths > 0"):
        loco.pelvis_offset([[0, 1, 0]], [[0, 0, 0]], [0.0])
    with pytest.raises(ValueError, match="weights: expected values in"):
        loco.pelvis_offset([[0, 1, 0]], [[0, 0, 0]], [1.0], [2.0])
    with pytest.raises(ValueError, match="do not broadcast"):
        loco.pelvis_offset(np.zeros((2, 3)), np.zeros((3, 3)), [1.0, 1.0])
    with pytest.raises(ValueError, match="hips"):
        loco.pelvis_offset([[0, np.inf, 0]], [[0, 0, 0]], [1.0])


def test_phase_rate_matches_the_clips_and_is_continuous(fox):
    v = np.array([fox.gaits[c].speed for c in fox.moving])
    d = np.array([fox.gaits[c].cycle for c in fox.moving])
    np.testing.assert_allclose(loco.phase_rate(v, v, d), 1 / d)
    assert loco.phase_rate(0.0, v, d) == 0.0
    s = np.linspace(0, 1.5 * v[-1], 2001)
    r = loco.phase_rate(s, v, d)
    assert np.max(np.abs(np.diff(r))) < 0.01 and np.all(r >= 0)
    with pytest.raises(ValueError, match="speed: expected a speed >= 0"):
        loco.phase_rate(-1.0, v, d)
    with pytest.raises(ValueError, match="speeds: expected positive, strictly increasing"):
        loco.phase_rate(1.0, v[::-1], d)


# ----------------------------------------------------------------------------- ground

def test_height_field_grid_waves_mesh_and_errors():
    x, z = np.array([0.0, 1.0, 3.0]), np.array([0.0, 2.0])
    h = 2.0 * x[:, None] + 0.5 * z[None, :] + 1.0        # a plane: bilinear is exact
    g = loco.HeightField(x, z, h)
    px, pz = np.random.default_rng(2).uniform(0, 2, (2, 50))
    np.testing.assert_allclose(g.heights(px, pz), 2 * px + 0.5 * pz + 1)
    n = g.normals(px, pz)
    np.testing.assert_allclose(n, np.broadcast_to([-2, 1, -0.5], n.shape) / np.sqrt(5.25))
    assert g.heights(-10.0, 0.0) == g.heights(0.0, 0.0)  # clamped outside the grid
    w = loco.HeightField.waves(amplitude=5.0, wavelength=80.0)
    xs = np.linspace(-200, 200, 301)
    hs = w.heights(xs[:, None], xs[None, :])
    assert np.abs(hs).max() <= 5.0 + 1e-9 and np.ptp(hs) > 5.0
    e = 1e-5                                            # normals = gradient, checked numerically
    gx = (w.heights(10 + e, 7.0) - w.heights(10 - e, 7.0)) / (2 * e)
    gz = (w.heights(10.0, 7 + e) - w.heights(10.0, 7 - e)) / (2 * e)
    ref = np.array([-gx, 1.0, -gz]) / np.sqrt(gx ** 2 + gz ** 2 + 1)
    np.testing.assert_allclose(w.normals(10.0, 7.0), ref, atol=1e-7)
    v, f = w.mesh(resolution=20.0)
    fn = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    assert np.all(fn[:, 1] > 0)                         # faces look up
    np.testing.assert_allclose(v[:, 1], w.heights(v[:, 0], v[:, 2]))
    assert loco.HeightField.flat(3.0).heights(5.0, 5.0) == 3.0
    with pytest.raises(ValueError, match=r"x: must be strictly increasing; \[2\]"):
        loco.HeightField([0, 1, 1], [0, 1], np.zeros((3, 2)))
    with pytest.raises(ValueError, match=r"heights: expected shape \(2, 2\)"):
        loco.HeightField([0, 1], [0, 1], np.zeros((2, 3)))
    with pytest.raises(ValueError, match="heights"):
        loco.HeightField([0, 1], [0, 1], [[0, np.nan], [0, 0]])
    with pytest.raises(ValueError, match="wavelength: expected a length > 0"):
        loco.HeightField.waves(wavelength=0.0)
    with pytest.raises(ValueError, match="resolution: .* more than MAX_MESH_NODES"):
        w.mesh(resolution=1e-3)
    with pytest.raises(ValueError, match="x, z: shapes"):
        w.heights(np.zeros(3), np.zeros(4))


# ----------------------------------------------------------------------------- controller

def test_step_frame_fields_and_stage_timings(fox, waves):
    ctrl = loco.Locomotion(fox, waves)
    f = ctrl.step(DT, 60.0)
    assert f.vertices.shape == (len(fox.mesh.vertices), 3)
    assert f.joints_world.shape == (fox.skeleton.n_joints, 4, 4)
    assert f.ik_weight.shape == (4,) and isinstance(f.pelvis_offset, float)
    assert tuple(f.timings) == loco.STAGES + ("total",)
    assert all(v >= 0 for v in f.timings.values())
    assert sum(f.weights.values()) == pytest.approx(1.0)
    assert np.all(np.isfinite(f.vertices))


def test_feet_stay_on_uneven_ground_in_stance(fox, waves):
    """A planted foot's clearance over the waves is its clearance over flat ground."""
    on_waves = loco.Locomotion(fox, waves, speed=90.0)
    on_flat = loco.Locomotion(fox, loco.HeightField.flat(), speed=90.0)
    planted = 0
    for i in range(45):
        s = 90.0 if i < 25 else 130.0
        a, b = on_waves.step(DT, s), on_flat.step(DT, s)
        assert b.pelvis_offset == pytest.approx(0.0, abs=1e-9)   # flat: the legs reach
        np.testing.assert_allclose(a.ik_weight, b.ik_weight)
        m = (a.ik_weight > 0.999) & a.reached
        planted += m.sum()
        clear_a = a.feet[m, 1] - a.ground[m]
        clear_b = b.feet[m, 1] - b.ground[m]
        np.testing.assert_allclose(clear_a, clear_b, atol=0.05)
        # no foot sinks into the ground (swinging ones neither), up to the IK's own
        # horizontal motion of the foot over the slope
        ok = a.reached
        floor = a.ground + np.maximum(fox.sole, 0)
        assert np.all(a.feet[ok, 1] >= floor[ok] - 0.5)
    assert planted > 15
    heights = np.array([on_waves.step(DT, 90.0).ground for _ in range(5)])
    assert np.ptp(heights) > 2.0


def test_pelvis_lowers_when_the_ground_drops_under_a_planted_leg(fox):
    x = np.linspace(-100, 100, 101)
    h = np.zeros((101, 101))
    h[:, :] = np.where(x[None, :] < -20, -20.0, 0.0)     # a step down behind the fox (−z)
    g = loco.HeightField(x, x, h)
    f = loco.Locomotion(fox, g).step(0.0, 0.0)           # standing: every leg planted
    assert f.pelvis_offset > 0.5
    ankles = f.joints_world[[leg.ankle for leg in fox.legs], :3, 3]
    hips = f.joints_world[[leg.hip for leg in fox.legs], :3, 3]
    assert np.all(np.linalg.norm(hips - ankles, axis=-1) <= fox.reach + 1e-6)
    np.testing.assert_allclose(ankles, f.targets, atol=1e-6)


def test_unreachable_ground_leaves_legs_straight_not_nan(fox):
    x = np.linspace(-200, 200, 81)
    h = np.where((np.abs(x[:, None]) < 200) & (x[None, :] < -20), -500.0, 0.0)
    ctrl = loco.Locomotion(fox, loco.HeightField(x, x, h))
    f = ctrl.step(0.0, 0.0)
    assert np.all(np.isfinite(f.vertices)) and np.all(np.isfinite(f.joints_world))
    assert f.pelvis_offset == pytest.approx(ctrl._e.max_drop)
    hind = [0, 1]
    assert not np.any(f.reached[hind])
    hips = f.joints_world[[fox.legs[k].hip for k in hind], :3, 3]
    ankles = f.joints_world[[fox.legs[k].ankle for k in hind], :3, 3]
    np.testing.assert_allclose(np.linalg.norm(hips - ankles, axis=-1), fox.reach[hind],
                               rtol=1e-6)                 # stretched straight


def test_phase_sync_aligns_foot_contacts_across_the_blend(fox):
    # each moving clip has the reference (left hind) foot mid-stance at shared phase 0
    for c in fox.moving:
        g = fox.gaits[c]
        ph = np.arange(256) / 256
        w = _table_lerp(g.stance, np.mod(ph + g.offset, 1.0))[:, 0]
        centre = np.angle(np.sum(w * np.exp(2j * np.pi * ph))) / (2 * np.pi)
        assert abs(centre) < 0.01, c
    # in the blend (between Walk and Run) the foot plants once per cycle, around φ = 0
    v = 0.5 * (fox.gaits["Walk"].speed + fox.gaits["Run"].speed)
    ctrl = loco.Locomotion(fox, speed=v)
    frames = walk(ctrl, [v] * 60)
    ph = np.array([f.phase for f in frames])
    w0 = np.array([f.ik_weight[0] for f in frames])
    assert np.all(np.diff(np.unwrap(2 * np.pi * ph)) > 0)          # the phase advances
    near = np.minimum(ph, 1 - ph) < 0.1
    assert w0[near].mean() > w0[~near].mean() + 0.2
    # the phase runs at the blended rate
    rate = loco.phase_rate(v, [fox.gaits[c].speed for c in fox.moving],
                           [fox.gaits[c].cycle for c in fox.moving])
    assert (frames[1].phase - frames[0].phase) % 1 == pytest.approx(rate * DT)


def test_crossfade_at_zero_speed_is_continuous(fox):
    ctrl = loco.Locomotion(fox, fade=0.3)
    speeds = [0.0] * 20 + [120.0] * 40 + [0.0] * 40
    frames = walk(ctrl, speeds, dt=1 / 60)
    ws = np.array([f.weights["Survey"] for f in frames])
    assert ws[0] == 1.0 and ws[19] == 1.0 and ws[59] == 0.0 and ws[-1] == 1.0
    assert np.max(np.abs(np.diff(ws))) <= 1.5 * (1 / 60) / 0.3 + 1e-9
    # no pose jump: joint positions relative to the root move little from frame to frame
    rel = np.array([f.joints_world[:, :3, 3] - f.position for f in frames])
    step = np.linalg.norm(np.diff(rel, axis=0), axis=-1).max(axis=1)
    steady = step[25:58].max()                          # while walking steadily
    assert step.max() <= 1.5 * steady
    # exactly 0: standing still, the phase frozen, the position unchanged
    assert frames[-1].phase == frames[-2].phase
    np.testing.assert_array_equal(frames[-1].position, frames[-2].position)


def test_dqs_and_lbs_differ_on_the_legs_and_match_the_library(fox, waves):
    a = loco.Locomotion(fox, waves, "dqs", speed=140.0)
    b = loco.Locomotion(fox, waves, "lbs", speed=140.0)
    fa, fb = walk(a, [140.0] * 8)[-1], walk(b, [140.0] * 8)[-1]
    np.testing.assert_allclose(fa.joints_world, fb.joints_world)
    pal = fa.joints_world[fox.joints] @ fox.inverse_bind
    # the file's float32 inverse-bind matrices are rigid to ~1e-7, which the library's DQS
    # splits off by a polar decomposition and the batched kernel ignores
    np.testing.assert_allclose(fa.vertices, sk.dqs(fox.mesh.vertices, fox.influences, None, pal),
                               atol=1e-4)
    np.testing.assert_allclose(fb.vertices, sk.lbs(fox.mesh.vertices, fox.influences, None, pal),
                               atol=1e-9)
    diff = np.linalg.norm(fa.vertices - fb.vertices, axis=-1)
    legs = {j for leg in fox.legs for j in (leg.knee, leg.ankle)}
    skin_of = {int(j): i for i, j in enumerate(fox.joints)}
    leg_cols = [skin_of[j] for j in legs]
    on_legs = np.isin(fox.mesh.joints, leg_cols).any(axis=1) & (fox.mesh.weights.max(1) < 0.9)
    assert diff[on_legs].max() > 0.2                     # visible on the bending legs
    assert diff[fox.mesh.weights.max(1) > 0.999].max() < 1e-4   # rigid vertices: the same
    a.skinning = "lbs"
    np.testing.assert_allclose(a.step(0.0, 140.0).vertices, fb.vertices, atol=1e-9)


def test_crowd_equals_single_controllers(fox, waves):
    n = 4
    rng = np.random.default_rng(3)
    pos = rng.uniform(-100, 100, (n, 2))
    head = rng.uniform(-np.pi, np.pi, n)
    ph = rng.uniform(0, 1, n)
    crowd = loco.Crowd(fox, waves, n=n, positions=pos, headings=head, phases=ph)
    singles = [loco.Locomotion(fox, waves, position=pos[i], heading=head[i], phase=ph[i])
               for i in range(n)]
    speeds = rng.uniform(0, 160, (12, n))
    speeds[:3, 1] = 0.0
    for s in speeds:
        cf = crowd.step(DT, s)
        assert cf.vertices.shape == (n, len(fox.mesh.vertices), 3)
        for i, c in enumerate(singles):
            f = c.step(DT, s[i])
            np.testing.assert_allclose(cf.vertices[i], f.vertices, atol=1e-9)
            np.testing.assert_allclose(cf.ik_weight[i], f.ik_weight, atol=1e-12)
            assert cf.pelvis_offset[i] == pytest.approx(f.pelvis_offset, abs=1e-9)
    m = cf.member(2)
    np.testing.assert_array_equal(m.vertices, cf.vertices[2])
    # the default crowd: a grid of foxes walking along +z
    c100 = loco.Crowd(fox, n=9, speed=90.0)
    f = c100.step(DT, 90.0)
    assert len(np.unique(np.round(f.position[:, 0]))) == 3
    assert tuple(f.timings) == loco.STAGES + ("total",)


def test_bad_input_and_edges(fox):
    ctrl = loco.Locomotion(fox)
    with pytest.raises(ValueError, match="speed: the clips only walk forwards"):
        ctrl.step(DT, -1.0)
    with pytest.raises(ValueError, match="speed"):
        ctrl.step(DT, np.nan)
    with pytest.raises(ValueError, match="dt: expected a time step >= 0"):
        ctrl.step(-DT, 1.0)
    with pytest.raises(ValueError, match="skinning: 'phong' is not one of"):
        loco.Locomotion(fox, skinning="phong")
    with pytest.raises(TypeError, match="character: expected a locomotion.Character"):
        loco.Locomotion("fox")
    with pytest.raises(TypeError, match="ground: expected a locomotion.HeightField"):
        loco.Locomotion(fox, ground=np.zeros((3, 3)))
    with pytest.raises(ValueError, match="n: expected a positive number"):
        loco.Crowd(fox, n=0)
    with pytest.raises(ValueError, match=r"speed: expected one speed or 3"):
        loco.Crowd(fox, n=3).step(DT, [1.0, 2.0])
    with pytest.raises(ValueError, match="fade: expected a value > 0"):
        loco.Locomotion(fox, fade=0.0)
    with pytest.raises(ValueError, match="position: expected"):
        ctrl.place((1.0, 2.0, 3.0))
    # speed exactly 0 from the start: the idle clip, nothing moves but the idle animation
    f0 = ctrl.step(0.0, 0.0)
    f1 = ctrl.step(DT, 0.0)
    assert f1.weights["Survey"] == 1.0 and f1.phase == f0.phase
    np.testing.assert_array_equal(f1.position, f0.position)
    # place / heading: walking along the heading
    ctrl.place((10.0, -5.0), np.pi / 2)
    walk(ctrl, [100.0] * 10)
    assert ctrl.position[0] == pytest.approx(10.0 + 100.0 * 10 * DT)
    assert ctrl.position[1] == pytest.approx(-5.0, abs=1e-9)


def test_leg_ik_kernel_is_the_library_two_bone():
    from animlib.ik import two_bone

    rng = np.random.default_rng(4)
    a = rng.normal(size=(50, 4, 3)) * 3 + [0, 40, 0]
    b = a + rng.normal(size=(50, 4, 3)) * 2 + [0, -18, 3]
    c = b + rng.normal(size=(50, 4, 3)) * 2 + [0, -17, -3]
    t = c + rng.normal(size=(50, 4, 3)) * 8          # some reachable, some not
    side = np.broadcast_to([1.0, 0.0, 0.0], a.shape)
    rr, rm, end, reached = K.two_bone_legs(a, b, c, t, side)
    ref = two_bone(a, t, mid=b, end=c)
    # bent legs agree to rounding; at full stretch arccos near 1 amplifies rounding to
    # ~sqrt(eps) of the leg's length
    reach = np.linalg.norm(b - a, axis=-1) + np.linalg.norm(c - b, axis=-1)
    bent = np.linalg.norm(t - a, axis=-1) < 0.99 * reach
    assert bent.sum() > 50 and (~bent).sum() > 20
    np.testing.assert_allclose(rr[bent], ref.root_rotation[bent], atol=1e-9)
    np.testing.assert_allclose(rm[bent], ref.mid_rotation[bent], atol=1e-9)
    np.testing.assert_allclose(end[bent], ref.end[bent], atol=1e-9)
    np.testing.assert_allclose(rr, ref.root_rotation, atol=1e-6)
    np.testing.assert_allclose(end, ref.end, atol=1e-5)
    assert reached.any() and not reached.all()
    np.testing.assert_array_equal(reached, ref.error <= 1e-6 * (
        np.linalg.norm(b - a, axis=-1) + np.linalg.norm(c - b, axis=-1)))
    # a straight leg bends about the given side axis, not into NaN
    a1, b1, c1 = np.zeros(3), np.array([0, -1.0, 0]), np.array([0, -2.0, 0])
    rr, rm, end, reached = K.two_bone_legs(a1, b1, c1, np.array([0, -1.5, 0.1]),
                                           np.array([1.0, 0, 0]))
    assert np.all(np.isfinite(rr)) and bool(reached)


def test_the_benchmarks_naive_loop_computes_the_same_frame(fox, waves):
    """benchmarks/bench_pipeline.py times a per-joint Python loop: it must be the same pipeline."""
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "benchmarks" / "bench_pipeline.py"
    spec = importlib.util.spec_from_file_location("bench_pipeline", path)
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    for method in ("lbs", "dqs"):
        ctrl = loco.Locomotion(fox, waves, method, speed=120.0, phase=0.3)
        f = walk(ctrl, [120.0, 150.0, 170.0])[-1]
        verts, timings = bench.naive_evaluate(ctrl._e)
        np.testing.assert_allclose(verts, f.vertices, atol=1e-4)
        assert tuple(timings) == loco.STAGES + ("total",)
