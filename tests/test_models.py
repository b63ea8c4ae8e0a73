"""The MJCF models: they compile, step without warnings, carry the AUVParams defaults, share
one vehicle body, and bad files fail with a ValueError naming the file."""

from __future__ import annotations

import shutil

import mujoco
import numpy as np
import pytest

from armftc.vehicles.assets import MODELS_DIR, model_path
from armftc.model.params import AUVParams
from armftc.plants.mujoco import MujocoPlant

MODELS = {"auv.xml": 6, "auv_4dof.xml": 4}


def _load(name: str) -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_path(str(model_path(name)))


@pytest.mark.parametrize("name", sorted(MODELS))
def test_model_steps_10s_random_thrust_without_warnings(name):
    plant = MujocoPlant(dof=MODELS[name], model_path=name)
    plant.reset(eta=(0.0, 1.0, 0.0, 0.0))
    rng = np.random.default_rng(1234)
    tau_max = plant.params.tau_max_array
    for _ in range(100):                       # 100 random commands held for 0.1 s each
        tau = rng.uniform(-tau_max, tau_max)
        for _ in range(100):
            plant.step(tau)
    assert plant.t == pytest.approx(10.0)
    assert not plant.data.warning.number.any()
    assert np.all(np.isfinite(plant.state_vector()))
    # the plant really moved (the thrust acts), and stayed within a physical speed
    assert np.linalg.norm(plant.position) > 0.5
    assert np.abs(plant.nu).max() < 20.0


@pytest.mark.parametrize("name", sorted(MODELS))
def test_mjcf_inertia_equals_auvparams_defaults(name):
    m = _load(name)
    p = AUVParams()
    body = m.body("auv")
    assert body.mass[0] == pytest.approx(p.mass)
    np.testing.assert_allclose(body.inertia, p.inertia)
    np.testing.assert_allclose(body.ipos, p.cg)
    np.testing.assert_allclose(body.iquat, [1, 0, 0, 0])
    # no other body carries mass, and the visual geoms add none
    assert m.body_mass.sum() == pytest.approx(p.mass)


@pytest.mark.parametrize("name", sorted(MODELS))
def test_mjcf_options_and_names(name):
    m = _load(name)
    assert m.opt.timestep == pytest.approx(1e-3)
    assert m.opt.integrator == mujoco.mjtIntegrator.mjINT_EULER
    np.testing.assert_allclose(m.opt.gravity, [0, 0, -9.81])
    assert m.opt.density == 0 and m.opt.viscosity == 0        # armftc owns the fluid
    assert m.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_CONTACT
    assert np.all(m.geom_contype == 0) and np.all(m.geom_conaffinity == 0)
    cam = m.camera("chase")
    assert int(cam.mode[0]) in (int(mujoco.mjtCamLight.mjCAMLIGHT_TRACKCOM),
                                int(mujoco.mjtCamLight.mjCAMLIGHT_TRACK))
    assert cam.bodyid[0] == m.body("auv").id
    assert cam.pos[0] < 0 and cam.pos[2] > 0                 # behind and above
    key = m.key("neutral")
    assert key.qpos.shape == (m.nq,)
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, key.id)
    mujoco.mj_forward(m, d)
    np.testing.assert_allclose(d.xpos[m.body("auv").id], 0.0, atol=1e-12)
    np.testing.assert_allclose(d.xquat[m.body("auv").id], [1, 0, 0, 0], atol=1e-12)
    site = m.site("thrust_origin")
    np.testing.assert_allclose(site.pos, 0.0)
    assert site.bodyid[0] == m.body("auv").id
    assert sum(m.site(i).name.startswith("thruster_") for i in range(m.nsite)) >= 3


@pytest.mark.parametrize("name", sorted(MODELS))
def test_visual_hull_is_an_auv_and_clears_the_helix(name):
    m = _load(name)
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    auv = m.body("auv").id
    hull = [g for g in range(m.ngeom) if m.geom_bodyid[g] == auv]
    assert len(hull) >= 8                                         # hull, nose, cone, fins, ...
    assert all(m.geom_group[g] == 2 for g in hull)
    # about 1.6 m long along body x: the extent of the geoms' bounding boxes
    lo = min(d.geom_xpos[g][0] - m.geom_rbound[g] for g in hull
             if m.geom_type[g] != mujoco.mjtGeom.mjGEOM_MESH)
    hi = max(d.geom_xpos[g][0] + m.geom_rbound[g] for g in hull
             if m.geom_type[g] != mujoco.mjtGeom.mjGEOM_MESH)
    assert 1.4 < hi - lo < 2.0
    seabed = m.geom("seabed")
    assert seabed.type[0] == mujoco.mjtGeom.mjGEOM_PLANE
    assert -4.0 < seabed.pos[2] < -2.5                     # helix spans z in [0, 6]


def test_both_models_share_the_body_through_include():
    for name in MODELS:
        text = (MODELS_DIR / name).read_text()
        assert '<include file="auv_body.xml"/>' in text
        assert "<inertial" not in text and "<geom" not in text
    m6, m4 = _load("auv.xml"), _load("auv_4dof.xml")
    assert m6.ngeom == m4.ngeom and m6.nsite == m4.nsite
    # 4-DOF: world slides x, y, z and a yaw hinge through the body origin
    jt = mujoco.mjtJoint
    assert list(m4.jnt_type) == [jt.mjJNT_SLIDE] * 3 + [jt.mjJNT_HINGE]
    np.testing.assert_allclose(m4.jnt_axis, [[1, 0, 0], [0, 1, 0], [0, 0, 1], [0, 0, 1]])
    np.testing.assert_allclose(m4.jnt_pos[3], 0.0)
    assert list(m6.jnt_type) == [jt.mjJNT_FREE]


def test_missing_model_raises_value_error_naming_the_file(tmp_path):
    missing = tmp_path / "nope.xml"
    with pytest.raises(ValueError, match="nope.xml"):
        MujocoPlant(model_path=missing)


def test_malformed_model_raises_value_error_naming_the_file(tmp_path):
    bad = tmp_path / "broken.xml"
    bad.write_text("<mujoco><worldbody><body name='auv'></worldbody></mujoco>")
    with pytest.raises(ValueError, match="broken.xml") as info:
        MujocoPlant(model_path=bad)
    assert "\n" not in str(info.value)


def test_malformed_model_error_carries_mujocos_reason(tmp_path):
    """The one-line error is MuJoCo's own report, every line of it joined (its first line
    alone, "XML parse error 14:", says nothing), not a generic text."""
    bad = tmp_path / "broken.xml"
    bad.write_text("<mujoco><worldbody><body name='auv'></worldbody></mujoco>")
    try:
        mujoco.MjModel.from_xml_path(str(bad))
    except ValueError as exc:
        lines = [ln.strip() for ln in str(exc).strip().splitlines() if ln.strip()]
    with pytest.raises(ValueError) as info:
        MujocoPlant(model_path=bad)
    msg = str(info.value)
    assert msg.startswith(f"could not load MJCF model {bad.resolve()}: {lines[0]}")
    assert "\n" not in msg and len(lines) > 1
    for line in lines[1:]:          # the cause and the line number are kept
        assert line.replace("Error=", "") in msg


# The vehicle body with the right joints, plus one more moving body elsewhere (nv grows).
_EXTRA_BODY = "<body name='float' pos='3 0 0'><joint type='slide' axis='1 0 0'/><geom size='0.1'/></body>"
_JOINTS = {
    6: "<freejoint/>",
    4: ("<joint type='slide' axis='1 0 0'/><joint type='slide' axis='0 1 0'/>"
        "<joint type='slide' axis='0 0 1'/><joint type='hinge' axis='0 0 1'/>"),
}


@pytest.mark.parametrize("dof, want", [(6, "one free joint"),
                                       (4, "x, y, z slide joints followed by a yaw hinge "
                                           "through the body origin")])
def test_model_with_the_right_joints_but_extra_dofs_is_rejected(tmp_path, dof, want):
    """Both the vehicle's joint types and the model's nv are required: another moving body
    (nv = 7 or 5) would make the added-mass Jacobians the wrong size."""
    good = _write(tmp_path / "good.xml", _JOINTS[dof])
    assert MujocoPlant(dof=dof, model_path=good).model.nv == dof
    extra = _write(tmp_path / "extra.xml", _JOINTS[dof], _EXTRA_BODY)
    with pytest.raises(ValueError, match=f"must have {want} \\(dof={dof}\\).*nv={dof + 1}"):
        MujocoPlant(dof=dof, model_path=extra)
    # the other dof's joints are refused with the same message
    other = _write(tmp_path / "other.xml", _JOINTS[4 if dof == 6 else 6])
    with pytest.raises(ValueError, match=f"must have {want}"):
        MujocoPlant(dof=dof, model_path=other)


@pytest.mark.parametrize("dof", [6, 4])
def test_body_without_inertial_gets_the_cg_offset(tmp_path, dof):
    """A user model whose vehicle body has no <inertial> (inertia from its geom) is compiled
    as a "simple" body by MuJoCo; the plant must still put the CG where AUVParams says: the
    first step from rest is nu_dot = (M_RB + M_A)^-1 [F, 0] with the CG coupling of surge
    into pitch (Fossen eq. 3.44), exactly as with the shipped model."""
    path = _write(tmp_path / "bare.xml", _JOINTS[dof])
    assert mujoco.MjModel.from_xml_path(str(path)).body("auv").simple[0]   # the case at hand
    p = AUVParams()
    bare = MujocoPlant(p, dof=dof, model_path=path)
    shipped = MujocoPlant(p, dof=dof)
    for plant in (bare, shipped):
        plant.step(np.array([100.0, 0.0, 0.0, 0.0]))
    np.testing.assert_array_equal(bare.nu6, shipped.nu6)
    if dof == 6:
        expected = np.linalg.solve(p.mass_matrix, [100.0, 0, 0, 0, 0, 0])
        assert expected[4] != 0.0                                      # pitch couples in
        np.testing.assert_allclose(bare.nu6 / bare.dt, expected, rtol=1e-9, atol=1e-6)


@pytest.mark.parametrize("joints", [
    # hinge off the body origin: yaw would swing the origin around, not turn it in place
    _JOINTS[4].replace("type='hinge' axis='0 0 1'", "type='hinge' axis='0 0 1' pos='0.2 0 0'"),
    # slides in another order: q would not be [u, v, w, r]
    _JOINTS[4].replace("axis='1 0 0'", "axis='9 9 9'").replace("axis='0 1 0'", "axis='1 0 0'")
    .replace("axis='9 9 9'", "axis='0 1 0'"),
    # a roll hinge instead of yaw
    _JOINTS[4].replace("type='hinge' axis='0 0 1'", "type='hinge' axis='1 0 0'"),
], ids=["hinge-off-origin", "slides-swapped", "roll-hinge"])
def test_4dof_model_needs_world_slides_and_a_yaw_hinge_through_the_origin(tmp_path, joints):
    path = _write(tmp_path / "wrong.xml", joints)
    with pytest.raises(ValueError, match="yaw hinge through the body origin"):
        MujocoPlant(dof=4, model_path=path)


def _write(path, joints, more=""):
    path.write_text(f"<mujoco><worldbody><body name='auv'>{joints}<geom size='0.1'/>"
                    f"</body>{more}</worldbody></mujoco>")
    return path


def test_model_without_the_vehicle_body_raises(tmp_path):
    other = tmp_path / "other.xml"
    other.write_text("<mujoco><worldbody><body name='x'><freejoint/>"
                     "<geom size='0.1'/></body></worldbody></mujoco>")
    with pytest.raises(ValueError, match="auv"):
        MujocoPlant(model_path=other)


def test_model_copy_outside_the_package_loads(tmp_path):
    """model_path accepts any path; includes resolve relative to the model file."""
    for f in MODELS_DIR.glob("*.xml"):
        shutil.copy(f, tmp_path / f.name)
    plant = MujocoPlant(dof=4, model_path=tmp_path / "auv_4dof.xml")
    plant.step(np.array([10.0, 0.0, 0.0, 0.0]))
    assert plant.nu[0] > 0


@pytest.mark.parametrize("dof", [6, 4])
def test_plant_data_is_renderable_chase_camera_follows(dof):
    """After every step the plant's mjData has its cameras and lights updated, and the chase
    camera keeps a fixed world offset from the vehicle (trackcom)."""
    plant = MujocoPlant(dof=dof)
    m, d = plant.model, plant.data
    cam, body = m.camera("chase").id, m.body("auv").id
    offset0 = d.cam_xpos[cam] - d.subtree_com[body]
    assert offset0[0] < -2.0 and offset0[2] > 0.5           # behind and above
    for _ in range(2000):
        plant.step(np.array([100.0, 30.0, 20.0, 40.0]))
    assert np.linalg.norm(plant.position) > 1.0
    np.testing.assert_allclose(d.cam_xpos[cam] - d.subtree_com[body], offset0, atol=1e-9)
    np.testing.assert_allclose(d.xpos[body], plant.position)
