import json

import pytest
from scipy.spatial.transform import Rotation

from teachbot.errors import FormatError, TeachbotError
from teachbot.hardware.scene import PLATFORM_TOP_Z, list_scene_names, load_scene


def test_every_named_scene_loads():
    names = list_scene_names()
    assert "lay_out_table_setup_10" in names and "pour_liquid_setup_1" in names
    for name in names:
        scene = load_scene(name)
        assert scene.name == name
        assert scene.find("table").model == "platform"


def test_demonstration_setup_converts_mm_and_degrees():
    scene = load_scene("lay_out_table_demo")
    placemat = scene.find("placemat")
    assert placemat.pose[:2] == pytest.approx((0.536, -0.316))
    assert placemat.pose[2] == pytest.approx(PLATFORM_TOP_Z)
    yaw = Rotation.from_quat(placemat.pose[3:]).as_euler("xyz", degrees=True)[2]
    assert yaw == pytest.approx(44.0)
    start = Rotation.from_quat(scene.robot_start[3:]).as_euler("xyz", degrees=True)
    assert start == pytest.approx([0, 50, 0], abs=1e-9)
    assert scene.robot_start[:3] == pytest.approx((0.489, 0.0, 0.446))


def test_test_setup_adds_differences_and_raises_supports():
    scene = load_scene("lay_out_table_setup_8")
    knife = scene.find("knife")
    assert knife.pose[:2] == pytest.approx((0.578, 0.251))
    assert knife.pose[2] == pytest.approx(PLATFORM_TOP_Z + 0.049)
    small_dz = load_scene("lay_out_table_setup_1").find("knife")
    assert small_dz.pose[2] == pytest.approx(PLATFORM_TOP_Z)
    yaw = Rotation.from_quat(scene.find("fork").pose[3:]).as_euler("xyz", degrees=True)[2]
    assert yaw == pytest.approx(28.0)


def test_scene_file_round_trip_and_errors(tmp_path):
    scene = load_scene("pour_liquid_setup_3")
    path = tmp_path / "s.json"
    scene.save(path)
    again = load_scene(path)
    assert [(o.name, o.model) for o in again.objects] == [(o.name, o.model) for o in scene.objects]
    for a, b in zip(again.objects, scene.objects):
        assert a.pose == pytest.approx(b.pose)
    assert again.robot_start == pytest.approx(scene.robot_start)
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"format": "teachbot-scene/1", "objects": [{"model": "cup"}], "robot_start": [0] * 7}))
    with pytest.raises(FormatError) as info:
        load_scene(bad)
    assert info.value.key == "objects[0].pose" and "bad.json" in str(info.value)
    with pytest.raises(TeachbotError, match="no scene called"):
        load_scene("kitchen")


def test_the_workcell_gives_each_body_its_models_torsional_friction():
    from teachbot.hardware import models
    from teachbot.hardware.workcell import Workcell, WorkcellConfig

    with Workcell(WorkcellConfig(beads=0), load_scene("pour_liquid_demo")) as cell:
        bottle = cell.p.getDynamicsInfo(cell.body("bottle").uid, -1, physicsClientId=cell.client)
        cup = cell.p.getDynamicsInfo(cell.body("cup").uid, -1, physicsClientId=cell.client)
    with Workcell(WorkcellConfig(beads=0), load_scene("lay_out_table_demo")) as cell:
        knife = cell.p.getDynamicsInfo(cell.body("knife").uid, -1, physicsClientId=cell.client)
    # index 7: spinning friction. The foam blocks the fingers hold over flat faces resist twisting
    # in them; the bottle and the cup keep the default
    assert knife[7] == pytest.approx(models.BLOCK_SPINNING_FRICTION)
    assert bottle[7] == pytest.approx(models.model_spec("bottle").spinning_friction)
    assert cup[7] == pytest.approx(models.model_spec("cup").spinning_friction)
    assert bottle[7] == cup[7]
    assert knife[7] > 2 * cup[7]


def test_the_support_force_is_the_weight_the_support_carries():
    from teachbot.hardware.workcell import Workcell, WorkcellConfig

    with Workcell(WorkcellConfig(beads=20), load_scene("pour_liquid_demo")) as cell:
        bottle, cup = cell.body("bottle"), cell.body("cup")
        cell.advance(0.5)
        standing = cell.support_force(bottle)
        empty = cell.support_force(cup)
        lifted = cell.object_pose(cup)
        cell.p.resetBasePositionAndOrientation(cup.uid, [lifted[0], lifted[1], lifted[2] + 0.2], lifted[3:],
                                               physicsClientId=cell.client)
        cell.step_period()
        in_the_air = cell.support_force(cup)
        held = cell.held_body()
    # the bottle presses on the platform with at least its own weight (its beads' contacts with
    # it do not count as support), the empty cup with its weight; lifted, nothing supports the
    # cup; and the hand holds nothing
    assert standing > 9.81 * bottle.spec.mass * 0.9
    assert empty == pytest.approx(9.81 * cup.spec.mass, rel=0.1)
    assert in_the_air == 0.0 and held is None


def test_every_object_of_the_thesis_setups_stands_upright_in_the_workcell():
    """Raised objects get supports of their own; none may reach over a higher one (setup 9's knife did,
    and stood tilted on the placemat's support)."""
    import math

    from scipy.spatial.transform import Rotation

    from teachbot.hardware.scene import list_scene_names
    from teachbot.hardware.workcell import Workcell, WorkcellConfig

    with Workcell(WorkcellConfig(beads=0)) as cell:
        for name in list_scene_names():
            if name == "workcell":
                continue
            cell.load(load_scene(name))
            cell.advance(0.5)
            for body in cell.bodies:
                if body.spec.model in ("platform", "support"):
                    continue
                up = Rotation.from_quat(cell.object_pose(body)[3:]).apply([0.0, 0.0, 1.0])
                assert math.degrees(math.acos(min(1.0, up[2]))) < 1.0, (name, body.scene_object.name)
