"""The vehicle description: one compiled model with the parameters written in, placed from a
pose in either joint layout, handed unchanged to the plant; model names resolve inside the
package only."""

from __future__ import annotations

import math
import os

import mujoco
import numpy as np
import pytest

import armftc
from armftc.vehicles.assets import MODELS_DIR, model_path
from armftc.model.params import AUVParams
from armftc.plants.mujoco import MujocoPlant
from armftc.vehicles.presets import VEHICLES
from armftc.vehicles.vehicle import Vehicle


def _quat(roll, pitch, yaw):
    q = np.empty(4)
    mujoco.mju_euler2Quat(q, [roll, pitch, yaw], "XYZ")
    return q


def test_default_vehicles_and_their_layouts():
    six, four = Vehicle.load(), Vehicle.load(dof=4)
    assert six.path == MODELS_DIR / "auv.xml" and six.layout == "free"
    assert four.path == MODELS_DIR / "auv_4dof.xml" and four.layout == "slides+yaw"
    assert six.body == "auv" and six.body_id == six.model.body("auv").id
    assert six.joint_types() == [int(mujoco.mjtJoint.mjJNT_FREE)]
    assert armftc.Vehicle is Vehicle


def test_parameters_are_written_into_the_model():
    p = AUVParams(mass=120.0, inertia=(11.0, 31.0, 41.0), cg=(0.01, -0.02, -0.1),
                  gravity=9.7)
    v = Vehicle.load(params=p)
    b = v.model.body("auv")
    assert v.params is p
    assert b.mass[0] == 120.0
    np.testing.assert_array_equal(b.inertia, [11.0, 31.0, 41.0])
    np.testing.assert_array_equal(b.ipos, [0.01, -0.02, -0.1])
    np.testing.assert_array_equal(b.iquat, [1, 0, 0, 0])
    np.testing.assert_array_equal(v.model.opt.gravity, [0, 0, -9.7])
    # the CG marker the viewer shows follows the written CG, on both models' bodies
    for model in ("auv.xml", "bluerov2_heavy.xml"):
        v = Vehicle.load(model, params=p)
        site = v.model.site("cg")
        assert v.model.site_bodyid[site.id] == v.model.body("auv").id
        np.testing.assert_array_equal(site.pos, [0.01, -0.02, -0.1])


@pytest.mark.parametrize("dof", [6, 4])
def test_set_pose_places_the_body(dof):
    v = Vehicle.load(dof=dof)
    d = mujoco.MjData(v.model)
    pos, q = np.array([1.5, -2.0, 0.7]), _quat(0.3, -0.2, 2.5)
    v.set_pose(d, pos, q)
    mujoco.mj_kinematics(v.model, d)
    np.testing.assert_allclose(d.xpos[v.body_id], pos, atol=1e-12)
    # the 4-DOF layout keeps the yaw only (roll and pitch are not its degrees of freedom)
    want = q if dof == 6 else _quat(0.0, 0.0, 2.5)
    got = d.xquat[v.body_id]
    assert abs(abs(got @ want) - 1.0) < 1e-12


def test_set_pose_4dof_yaw_beyond_pi_and_identity():
    v = Vehicle.load(dof=4)
    d = mujoco.MjData(v.model)
    for yaw in (0.0, -3.0, 3.1):
        v.set_pose(d, [0, 0, 0], [math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)])
        assert d.qpos[3] == pytest.approx(yaw, abs=1e-12)


def _write(tmp_path, body_xml, name="v.xml"):
    p = tmp_path / name
    p.write_text(f"<mujoco><worldbody>{body_xml}</worldbody></mujoco>")
    return p


def test_other_layouts_are_refused_where_a_pose_is_needed(tmp_path):
    hinge = _write(tmp_path, "<body name='auv'><joint type='hinge'/><geom size='0.1'/></body>")
    v = Vehicle.load(hinge)
    assert v.layout is None
    with pytest.raises(ValueError, match="free joint"):
        v.set_pose(mujoco.MjData(v.model), [0, 0, 0], [1, 0, 0, 0])
    with pytest.raises(ValueError, match="one free joint"):
        MujocoPlant(vehicle=v)
    tilted = _write(tmp_path, "<body name='auv'><joint type='slide' axis='1 0 0'/>"
                    "<joint type='slide' axis='0 1 0'/><joint type='slide' axis='0 0 1'/>"
                    "<joint type='hinge' axis='0 1 0'/><geom size='0.1'/></body>", "t.xml")
    assert Vehicle.load(tilted).layout is None  # the hinge is not a yaw hinge


def test_bad_input(tmp_path):
    with pytest.raises(ValueError, match="dof"):
        Vehicle.load(dof=5)
    with pytest.raises(ValueError, match="AUVParams"):
        Vehicle.load(params={"mass": 1})
    with pytest.raises(ValueError, match="not found"):
        Vehicle.load("nope.xml")
    with pytest.raises(ValueError, match="no body named 'auv'"):
        Vehicle.load(_write(tmp_path, "<body name='x'><freejoint/><geom size='0.1'/></body>"))
    with pytest.raises(ValueError, match="other than the world"):
        Vehicle.load(body="world")
    bad = tmp_path / "bad.xml"
    bad.write_text("<mujoco><worldbody><body name='auv'>")
    with pytest.raises(ValueError, match="bad.xml"):
        Vehicle.load(bad)


def test_a_compiler_error_without_text_is_named_by_its_type(monkeypatch):
    import types

    import armftc.vehicles.vehicle as vehicle_module

    def fail(path):
        raise ValueError("")

    fake = types.SimpleNamespace(MjModel=types.SimpleNamespace(from_xml_path=fail))
    monkeypatch.setattr(vehicle_module, "mujoco", fake)
    vehicle_module._compiled.cache_clear()          # compile for real (with the fake) again
    monkeypatch.setattr(vehicle_module, "copy", types.SimpleNamespace(copy=lambda m: m))
    with pytest.raises(ValueError, match=r"could not load MJCF model .*auv\.xml: ValueError$"):
        Vehicle.load()


def test_a_vehicle_body_of_another_name(tmp_path):
    p = _write(tmp_path, "<body name='float'><geom size='0.2'/></body>"
                         "<body name='sub' pos='1 0 0'><freejoint/><geom size='0.1'/></body>")
    v = Vehicle.load(p, body="sub")
    assert v.body == "sub" and v.body_id == v.model.body("sub").id and v.layout == "free"
    assert v.model.body("sub").mass[0] == v.params.mass
    assert v.model.body("float").mass[0] != v.params.mass
    assert repr(v) == f"Vehicle({str(p.resolve())!r}, body='sub', layout='free')"


def test_a_simple_body_of_another_name_flies_the_same_on_the_physics_only_model(tmp_path):
    """A vehicle body that MuJoCo compiles as "simple" (its inertial at its origin), named
    other than 'auv': its physics-only model (the geom that draws it removed) is compiled
    not simple like the full one, so the CG the parameters move it to holds, and it flies
    the full model's numbers bit for bit."""
    p = _write(tmp_path, "<body name='sub'><freejoint/><inertial pos='0 0 0' mass='10' "
                         "diaginertia='1 2 3'/><geom size='0.1' contype='0' conaffinity='0'/>"
                         "</body>")
    assert mujoco.MjModel.from_xml_path(str(p)).body("sub").simple[0]   # the case at hand
    v = Vehicle.load(p, body="sub")
    bare = v.physics_only()
    assert v.params.cg[2] != 0.0 and v.model.ngeom == 1 and bare.model.ngeom == 0
    runs = []
    for vehicle in (v, bare):
        plant = MujocoPlant(vehicle=vehicle)
        for _ in range(50):
            plant.step(np.array([100.0, 0.0, 0.0, 0.0]))
        runs.append(plant.nu6)
    assert runs[0][4] != 0.0                                # the CG couples surge into pitch
    np.testing.assert_array_equal(runs[0], runs[1])


def test_loads_are_independent_copies_and_see_a_changed_file(tmp_path):
    """The compiled file is cached, but each load owns its model, and a new version of the
    file is compiled again."""
    a, b = Vehicle.load(), Vehicle.load(params=AUVParams(mass=20.0))
    assert a.model is not b.model and a.model.body("auv").mass[0] == 10.0
    p = _write(tmp_path, "<body name='auv'><freejoint/><geom size='0.1'/></body>")
    assert Vehicle.load(p).model.ngeom == 1
    p.write_text("<mujoco><worldbody><body name='auv'><freejoint/><geom size='0.1'/>"
                 "<geom size='0.2' pos='1 0 0'/></body></worldbody></mujoco>")
    assert Vehicle.load(p).model.ngeom == 2
    _edits_are_seen(p, lambda: Vehicle.load(p).model.geom_size[1][0])


def _edits_are_seen(p, size):
    """Edit the second geom's size of ``p`` (0.2) twice and check that ``size()`` reads each
    version: the same file size with a new modification time (0.2 -> 0.3), then the same
    time with a new size (0.3 -> 0.35). The times are set, whatever the clock's tick."""
    st = p.stat()
    p.write_text(p.read_text().replace("0.2", "0.3"))
    os.utime(p, ns=(st.st_atime_ns, st.st_mtime_ns + 1_000_000))
    assert size() == pytest.approx(0.3)
    st = p.stat()
    p.write_text(p.read_text().replace("0.3", "0.35"))
    os.utime(p, ns=(st.st_atime_ns, st.st_mtime_ns))
    assert size() == pytest.approx(0.35)


def test_the_physics_only_model_sees_a_changed_file(tmp_path):
    """physics_only() caches its compiled model as load() does: a new version of the file,
    of the same size or with the same modification time, is compiled again."""
    p = _write(tmp_path, "<body name='auv'><freejoint/><geom size='0.1'/>"
                         "<geom size='0.2' pos='1 0 0'/></body>")

    def size():
        return Vehicle.load(p).physics_only().model.geom_size[1][0]
    assert size() == pytest.approx(0.2)
    _edits_are_seen(p, size)


def test_plant_simulates_a_copy_of_the_vehicle_and_matches_model_path():
    v = Vehicle.load()
    a = MujocoPlant(vehicle=v, dt=2e-3)
    b = MujocoPlant(model_path="auv.xml", dt=2e-3)
    assert a.vehicle is v and a.model is not v.model
    assert v.model.opt.timestep == 1e-3 and a.model.opt.timestep == 2e-3  # the MJCF's, kept
    tau = np.array([40.0, -20.0, 10.0, 3.0])
    for plant in (a, b):
        plant.reset(eta=(0.0, 1.0, 0.0, 0.3))
        for _ in range(200):
            plant.step(tau)
    np.testing.assert_array_equal(a.state_vector(), b.state_vector())
    with pytest.raises(ValueError, match="either vehicle"):
        MujocoPlant(vehicle=v, params=AUVParams())
    with pytest.raises(ValueError, match="either vehicle"):
        MujocoPlant(vehicle=v, model_path="auv.xml")
    with pytest.raises(ValueError, match="Vehicle"):
        MujocoPlant(vehicle="auv.xml")
    with pytest.raises(ValueError, match="slide"):
        MujocoPlant(vehicle=v, dof=4)
    assert MujocoPlant(vehicle=Vehicle.load(dof=4), dof=4).name == "mujoco-4dof"


def test_vehicle_parameters_reach_the_plant():
    p = AUVParams(mass=150.0)
    plant = MujocoPlant(vehicle=Vehicle.load(params=p))
    assert plant.params is p and plant.model.body("auv").mass[0] == 150.0


def test_bare_model_names_resolve_inside_the_package_only(tmp_path, monkeypatch):
    """An auv.xml in the working directory does not shadow the package's model; a path with
    a folder part (./auv.xml) is the user's file."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "auv.xml").write_text("<mujoco/>")
    assert model_path("auv.xml") == (MODELS_DIR / "auv.xml").resolve()
    assert model_path("./auv.xml") == (tmp_path / "auv.xml").resolve()
    assert model_path(tmp_path / "auv.xml") == (tmp_path / "auv.xml").resolve()
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "hull.xml").write_text("<mujoco/>")
    assert model_path("sub/hull.xml") == (tmp_path / "sub" / "hull.xml").resolve()
    with pytest.raises(ValueError, match="not found"):
        model_path("hull.xml")     # bare: looked for in the package, not here
    with pytest.raises(ValueError, match="not found"):
        model_path("sub")          # a folder is not a model file


def test_every_preset_is_one_consistent_entry():
    """A preset's parameters reach both of its models, its hold gains exist exactly where its
    6-DOF model has thrusters to hold with, and a hold asked of a vehicle without gains is
    refused rather than silently dropped."""
    from armftc.campaign.spec import CampaignSpec
    from armftc.model.disturbances import make_disturbance

    for name, vp in VEHICLES.items():
        for dof, layout in ((6, "free"), (4, "slides+yaw")):
            v = Vehicle.preset(name, dof=dof)
            assert v.params is vp.params and v.layout == layout
            assert v.path == model_path(vp.models[dof])
        assert (vp.hold is not None) == (Vehicle.preset(name).model.nu > 0)
        make_disturbance(vp.disturbance)
        spec = CampaignSpec(name="t", draws=1, duration=1.0,
                            grid={"vehicle": [name], "actuators": ["thrusters"],
                                  "roll_pitch_hold": [True]})
        factors = spec.run(0).factors
        if vp.hold is None:
            with pytest.raises(ValueError, match="no hold gains"):
                spec.plant_options(factors)
        else:
            assert spec.plant_options(factors).hold == vp.hold
    assert VEHICLES["paper"].params == AUVParams()


def test_the_old_preset_name_still_gives_the_presets_parameters():
    """Code written against AUVParams.preset keeps running, with a warning that names the new
    call, and gets the very parameters of the preset's one entry."""
    for name, vp in VEHICLES.items():
        with pytest.warns(DeprecationWarning, match=r"armftc.preset\(name\).params"):
            assert AUVParams.preset(name) is vp.params
    with pytest.warns(DeprecationWarning), pytest.raises(ValueError, match="unknown vehicle"):
        AUVParams.preset("nautilus")


@pytest.mark.parametrize("plant, vehicle, controller", [
    ("mujoco", "paper", "armftc"), ("mujoco-4dof", "paper", "rise"),
    ("mujoco", "bluerov2-heavy", "known"), ("mujoco-4dof", "bluerov2-heavy", "armftc")])
def test_the_physics_only_model_flies_the_full_models_numbers_bit_for_bit(plant, vehicle,
                                                                          controller):
    """What a batch and the lockstep engine step (no textures, meshes, visual geoms) is the
    full model to the last bit: with the paper's disturbance, sensor noise, and on the
    BlueROV2 its thrusters, the roll-pitch hold and a Gauss-Markov current. A geom, site
    or option whose removal changed a step would show here."""
    from armftc.model.environment import SensorNoise
    from armftc.sim.factory import PlantOptions, make_vehicle_plant, plant_builder
    opts = PlantOptions() if vehicle == "paper" else PlantOptions(
        vehicle=vehicle, actuators="thrusters", hold=None if plant == "mujoco-4dof" else
        (8.0, 2.0), current=(0.2, 0.1, 0.0), current_tau=5.0, current_sigma=0.05, seed=3)
    runs = []
    for physics_only in (False, True):
        build, veh = plant_builder(plant, None, options=opts, physics_only=physics_only)
        p = build(veh.params)
        runs.append(armftc.simulate(
            p, armftc.make_controller(controller), armftc.Helix(), 1.5,
            disturbance=armftc.make_disturbance("paper"),
            sensor_noise=SensorNoise(sigma=(0.02,) * 4 + (0.01,) * 4, seed=5)))
        if not physics_only:                  # by default, the full model (it draws)
            assert p.model.ngeom == veh.model.ngeom > 0
            assert make_vehicle_plant(plant, options=opts)[0].model.ngeom == veh.model.ngeom
        else:
            assert p.model.ngeom == 0 and p.model.ntex == 0 and p.model.nmesh == 0
            assert p.model.nbuffer < veh.model.nbuffer / 100      # kilobytes, not megabytes
            assert p.model.nsite == veh.model.nsite and p.model.nu == veh.model.nu
    full, bare = runs
    assert full.error is None and bare.error is None
    for key in ("eta", "eta_dot", "nu", "tau_applied", "quat"):
        assert np.array_equal(getattr(full, key), getattr(bare, key)), key
    assert abs(full.eta[-1, 0] - full.eta[0, 0]) > 0.1        # it flew somewhere


def test_a_model_whose_geoms_carry_its_inertia_keeps_them(tmp_path):
    """physics_only() removes no geom that makes the body's mass: a model that takes its
    inertia from its geoms (and one whose geoms collide) is stepped whole."""
    xml = tmp_path / "geoms.xml"
    xml.write_text("""<mujoco><option><flag contact="disable"/></option>
      <worldbody><body name="auv"><freejoint/>
        <geom type="box" size="0.5 0.2 0.2" density="1000"/></body></worldbody></mujoco>""")
    v = Vehicle.load(xml)
    p = v.physics_only()
    assert p.model.ngeom == 1
    assert np.array_equal(p.model.body_mass, v.model.body_mass)
