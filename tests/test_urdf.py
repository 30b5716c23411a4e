"""Robots from URDF (wmrdyn.from_urdf): the composite inertia equals Pinocchio's on generated files with
random masses, inertias, inertial origins and rpy; wheels, castors and supports are recognised; the
overrides, the report, `wmrdyn inspect`, `[robot] urdf` in scenario files and the shipped TurtleBot3-like
description and its template."""

import math
import re
import tomllib
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("yourdfpy")
pin = pytest.importorskip("pinocchio")
from scipy.spatial.transform import Rotation  # noqa: E402

import wmrdyn  # noqa: E402
from wmrdyn import CastorWheel, FixedWheel, SteerableWheel, SwedishWheel, from_urdf  # noqa: E402
from wmrdyn.io.cli import main  # noqa: E402
from wmrdyn.io.scenario import ScenarioError, load_scenario, template  # noqa: E402
from wmrdyn.io.urdf import resolve  # noqa: E402

TURTLEBOT3 = "package://wmrdyn/data/robots/turtlebot3_burger.urdf"


# -- a generator of random descriptions ---------------------------------------------------------------


def _v(x) -> str:
    return " ".join(repr(float(a)) for a in x)


def _rpy(R) -> np.ndarray:
    """URDF's rpy of R = Rz(yaw) Ry(pitch) Rx(roll): scipy's extrinsic "xyz"."""
    return Rotation.from_matrix(R).as_euler("xyz")


def _R(rpy) -> np.ndarray:
    return Rotation.from_euler("xyz", rpy).as_matrix()


def _inertial(rng, mass_range=(0.5, 4.0), spread=0.2) -> str:
    m = float(rng.uniform(*mass_range))
    a, b = map(float, rng.uniform(0.01, 0.2, size=2))
    c = float(rng.uniform(abs(a - b) + 1e-3, a + b))  # principal moments that a real body can have
    return (
        f'<inertial><origin xyz="{_v(rng.uniform(-spread, spread, 3))}" rpy="{_v(rng.uniform(-math.pi, math.pi, 3))}"/>'
        f'<mass value="{m!r}"/><inertia ixx="{a!r}" ixy="0" ixz="0" iyy="{b!r}" iyz="0" izz="{c!r}"/></inertial>'
    )


def random_urdf(seed: int, n_wheels: int = 4) -> tuple[str, list[str]]:
    """A chassis of a base and two welded links (random origins and rpy), and wheels on continuous joints
    with random rpy, some on the welded links, each axis chosen in its own frame so that it ends horizontal
    in B (all parallel, some reversed: a layout that can move)."""
    rng = np.random.default_rng(seed)
    frames = {"base": np.eye(3)}
    out = ['<?xml version="1.0"?>', f'<robot name="random_{seed}">', f'<link name="base">{_inertial(rng)}</link>']
    parent = "base"
    for k in range(2):  # a chain of welded links: base -> plate0 -> plate1
        name = f"plate{k}"
        rpy = rng.uniform(-math.pi, math.pi, 3)
        out.append(f'<joint name="{name}_joint" type="fixed"><parent link="{parent}"/><child link="{name}"/>'
                   f'<origin xyz="{_v(rng.uniform(-0.3, 0.3, 3))}" rpy="{_v(rpy)}"/></joint>')  # fmt: skip
        out.append(f'<link name="{name}">{_inertial(rng)}</link>')
        frames[name] = frames[parent] @ _R(rpy)
        parent = name
    wheels = []
    theta = rng.uniform(-math.pi, math.pi)  # one axle direction in B (or its opposite): a layout that can move
    for k in range(n_wheels):
        name = f"wheel{k}"
        parent = ("base", "plate0", "plate1")[k % 3]
        rpy = rng.uniform(-math.pi, math.pi, 3)
        R_child = frames[parent] @ _R(rpy)  # the wheel frame in B
        sign = rng.choice([-1.0, 1.0])
        axis = R_child.T @ (sign * np.array([math.cos(theta), math.sin(theta), 0.0]))  # horizontal in B
        # a tyre: a cylinder along the axle (its own z turned onto the axis), or a sphere
        z = np.array([0.0, 0.0, 1.0])
        turn = Rotation.align_vectors([axis], [z])[0].as_matrix()
        shape = (f'<cylinder radius="{float(rng.uniform(0.05, 0.2))!r}" length="0.04"/>' if k % 2 == 0
                 else f'<sphere radius="{float(rng.uniform(0.05, 0.2))!r}"/>')  # fmt: skip
        out.append(f'<joint name="{name}_joint" type="continuous"><parent link="{parent}"/><child link="{name}"/>'
                   f'<origin xyz="{_v(rng.uniform(-0.4, 0.4, 3))}" rpy="{_v(rpy)}"/><axis xyz="{_v(axis)}"/></joint>')  # fmt: skip
        out.append(f'<link name="{name}">{_inertial(rng, (0.1, 1.0), 0.05)}'
                   f'<collision><origin xyz="0 0 0" rpy="{_v(_rpy(turn))}"/><geometry>{shape}</geometry></collision></link>')  # fmt: skip
        wheels.append(f"{name}_joint")
    out.append("</robot>")
    return "\n".join(out), wheels


def crba(path: Path):
    model = pin.buildModelFromUrdf(str(path), pin.JointModelPlanar())
    data = model.createData()
    M = pin.crba(model, data, pin.neutral(model))
    M = np.triu(M) + np.triu(M, 1).T
    return model, M


@pytest.mark.parametrize("seed", range(8))
def test_composite_inertia_is_pinocchios(tmp_path, seed):
    """The issue's test: Pinocchio's crba at q = 0 on a planar root joint. Its planar block is the robot's
    D with the wheel masses included; each wheel joint's diagonal entry is that wheel's spin inertia."""
    text, joints = random_urdf(seed)
    path = tmp_path / "robot.urdf"
    path.write_text(text, encoding="utf-8")
    robot = from_urdf(path)
    model, M = crba(path)
    assert robot.joints == tuple(joints)
    np.testing.assert_allclose(robot.body.inertia_matrix(), M[:3, :3], rtol=0, atol=1e-12)
    for joint, wheel in zip(joints, robot.wheels):
        v = model.joints[model.getJointId(joint)].idx_v
        assert wheel.spin_inertia == pytest.approx(M[v, v], rel=0, abs=1e-12)
    # the same from the text as from the file
    again = from_urdf(text)
    np.testing.assert_array_equal(again.body.inertia_matrix(), robot.body.inertia_matrix())


def test_wheel_geometry_from_the_joint_frames(tmp_path):
    """Positions, rolling directions and radii come from the joint frames composed along the chain."""
    text, joints = random_urdf(3)
    path = tmp_path / "robot.urdf"
    path.write_text(text, encoding="utf-8")
    robot = from_urdf(path)
    model = pin.buildModelFromUrdf(str(path), pin.JointModelPlanar())
    data = model.createData()
    pin.forwardKinematics(model, data, pin.neutral(model))
    for joint, wheel in zip(joints, robot.wheels):
        centre = data.oMi[model.getJointId(joint)].translation  # the joint origin in B
        assert isinstance(wheel, FixedWheel) and wheel.radius > 0
        # the wheel centre lies on the axle through the joint origin: it moved across e only
        e = np.array([math.cos(wheel.orientation), math.sin(wheel.orientation)])
        assert abs((np.array(wheel.position) - centre[:2]) @ e) < 1e-12


def _body(name, mass, extra=""):
    return (f'<link name="{name}"><inertial><mass value="{mass}"/>'
            f'<inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>{extra}</link>')  # fmt: skip


def _wheel_joint(name, parent, child, xyz, axis="0 1 0", kind="continuous"):
    return (f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
            f'<origin xyz="{xyz}"/><axis xyz="{axis}"/></joint>')  # fmt: skip


CYLINDER = '<collision><origin rpy="1.5707963267948966 0 0"/><geometry><cylinder radius="0.1" length="0.03"/></geometry></collision>'


def _castor_robot(offset: float) -> str:
    return "\n".join([
        '<robot name="castor">', _body("base", 5.0),
        _body("left", 0.5, CYLINDER), _wheel_joint("left_joint", "base", "left", "0 0.2 0.1"),
        _body("right", 0.5, CYLINDER), _wheel_joint("right_joint", "base", "right", "0 -0.2 0.1"),
        _body("fork", 0.2), _wheel_joint("castor_pivot", "base", "fork", "-0.3 0 0.1", axis="0 0 1"),
        _body("castor_wheel", 0.1, CYLINDER.replace("0.1", "0.05")), _wheel_joint("castor_wheel_joint", "fork", "castor_wheel", f"{-offset!r} 0 -0.05"),
        "</robot>",
    ])  # fmt: skip


def test_a_vertical_joint_carrying_an_offset_wheel_is_a_castor():
    robot = from_urdf(_castor_robot(0.04))
    kinds = [w.kind for w in robot.wheels]
    assert kinds == ["fixed", "fixed", "castor"] and robot.joints[2] == "castor_pivot"
    castor = robot.wheels[2]
    assert isinstance(castor, CastorWheel)
    assert castor.position == pytest.approx((-0.3, 0.0), abs=1e-15) and castor.offset == pytest.approx(0.04, abs=1e-15)
    # the wheel trails the pivot along -e: at -x of the pivot, so e points along +x
    assert math.cos(castor.orientation) == pytest.approx(1.0, abs=1e-15)
    assert castor.radius == pytest.approx(0.05)
    # a castor is massless in the model: its fork and wheel are the chassis'
    assert float(robot.body.mass) == pytest.approx(5.0 + 0.5 + 0.5 + 0.2 + 0.1, abs=1e-12)
    assert robot.type == (2, 0)


def test_a_vertical_joint_carrying_a_centred_wheel_is_a_steerable_wheel():
    robot = from_urdf(_castor_robot(0.0))
    steer = robot.wheels[2]
    assert isinstance(steer, SteerableWheel) and steer.position == pytest.approx((-0.3, 0.0), abs=1e-15)
    assert steer.mass == pytest.approx(0.3) and steer.spin_inertia == pytest.approx(0.01)
    assert float(robot.body.mass) == pytest.approx(6.3, abs=1e-12)


def test_a_ball_caster_is_a_frictionless_support():
    robot = from_urdf(TURTLEBOT3)
    assert [s.name for s in robot.supports] == ["caster_back_link"]
    support = robot.supports[0]
    assert support.position == pytest.approx((-0.081, 0.0), abs=1e-15) and support.radius == 0.006
    assert robot.n_wheels == 2  # it adds no wheel and no constraint


def test_the_shipped_turtlebot3_like_file():
    robot = from_urdf(TURTLEBOT3)
    assert robot.joints == ("wheel_left_joint", "wheel_right_joint")
    assert robot.type == (2, 0)
    left, right = robot.wheels
    assert left.position == pytest.approx((0.0, 0.08), abs=1e-15) and right.position == pytest.approx((0.0, -0.08), abs=1e-15)
    assert left.radius == right.radius == 0.033
    assert math.cos(left.orientation) == pytest.approx(1.0, abs=1e-12)  # forward
    assert left.spin_inertia == pytest.approx(1.5518e-05, rel=1e-12) and left.mass == 0.0285
    assert float(robot.body.mass) == pytest.approx(0.825 + 2 * 0.0285 + 0.005 + 0.114, abs=1e-12)
    model, M = crba(resolve(TURTLEBOT3))
    np.testing.assert_allclose(robot.body.inertia_matrix(), M[:3, :3], rtol=0, atol=1e-12)


def test_kinds_urdf_cannot_say_come_by_joint_name():
    text, joints = random_urdf(1)
    robot = from_urdf(
        text, wheels={joints[0]: {"kind": "swedish", "roller_angle": math.pi / 4}, joints[1]: {"radius": 0.3, "driven": False}}
    )
    assert isinstance(robot.wheels[0], SwedishWheel) and robot.wheels[0].roller_angle == math.pi / 4
    assert robot.wheels[1].radius == 0.3 and not robot.wheels[1].driven
    base = from_urdf(text)
    # the masses stay where they are: the same composite D
    np.testing.assert_allclose(robot.body.inertia_matrix(), base.body.inertia_matrix(), rtol=0, atol=1e-13)
    given = SwedishWheel((0.1, 0.2), 0.0, 0.05, -math.pi / 4)
    assert from_urdf(text, wheels={joints[2]: given}).wheels[2] is given


def test_a_joint_named_that_is_not_there_is_refused_with_the_joints_that_are():
    text, joints = random_urdf(2)
    with pytest.raises(
        ValueError, match=r"wheels: no joint 'front_left_wheel_joint' in <string> \(its joints: plate0_joint, plate1_joint, wheel0_joint"
    ):
        from_urdf(text, wheels={"front_left_wheel_joint": {"kind": "swedish", "roller_angle": 0.5}})
    with pytest.raises(ValueError, match=r"wheels: joint 'plate0_joint' is not a wheel"):
        from_urdf(text, wheels={"plate0_joint": {"radius": 0.1}})
    with pytest.raises(ValueError, match=r"base_link: no link 'chassis'"):
        from_urdf(text, base_link="chassis")
    with pytest.raises(ValueError, match=r"roller_angle: a swedish wheel needs"):
        from_urdf(text, wheels={joints[0]: {"kind": "swedish"}})
    with pytest.raises(ValueError, match=r"unknown key 'offset' for a fixed wheel"):
        from_urdf(text, wheels={joints[0]: {"offset": 0.1}})
    with pytest.raises(ValueError, match=r"source: no such file: 'nowhere.urdf'"):
        from_urdf("nowhere.urdf")


def test_a_continuous_joint_without_a_radius_is_named():
    text = "\n".join(
        ['<robot name="r">', _body("base", 5.0), _body("w", 0.5), _wheel_joint("w_joint", "base", "w", "0 0.2 0.1"), "</robot>"]
    )
    with pytest.raises(ValueError, match=r"joint 'w_joint': .* give it, wheels=\{'w_joint': \{'radius': R\}\}"):
        from_urdf(text)
    assert from_urdf(text, wheels={"w_joint": {"radius": 0.1}}).wheels[0].radius == 0.1


def test_describe_reports_what_was_read():
    report = from_urdf(TURTLEBOT3).describe()
    assert "type (2, 0): degree of mobility 2, degree of steerability 0" in report
    assert re.search(
        r"wheel 0 \(wheel_left_joint\): fixed at \(0, 0\.08\) m, rolling direction 0 deg, radius 0\.033 m, mass 0\.0285 kg, spin inertia 1\.5518e-05",
        report,
    )
    assert "caster_back_link: sphere of radius 0.006 m at (-0.081, 0) m in B, mass 0.005 kg" in report
    assert "imu_link: no <inertial>: massless" in report and "base_footprint: no <inertial>" in report
    assert re.search(r"composite: mass 1\.001 kg, centroid \(-?[0-9.e-]+, [0-9.e-]+\) m in B, yaw inertia", report)
    castor = from_urdf(_castor_robot(0.04)).describe()
    assert "wheel 2 (castor_pivot): castor at (-0.3, 0) m" in castor and "offset 0.04 m" in castor
    # any WheeledRobot has the report
    assert "wheel 1 (right): fixed" in wmrdyn.DifferentialDrive(wmrdyn.RigidBody(1.0, 0.1), 0.05, 0.2).describe()


def test_wmrdyn_inspect(capsys):
    assert main(["inspect", TURTLEBOT3]) == 0
    out = capsys.readouterr().out
    assert out == from_urdf(TURTLEBOT3).describe()
    assert main(["inspect", "nowhere.urdf"]) == 2
    assert "wmrdyn inspect: error: source: no such file: 'nowhere.urdf'" in capsys.readouterr().err


# -- scenario files --------------------------------------------------------------------------------


SCENARIO = """
[robot]
urdf = "{urdf}"
{extra}
[input]
wheel_torques = [0.01, 0.01]

[simulation]
duration = 0.05
dt = 0.01
"""


def test_a_scenario_urdf_path_is_relative_to_the_scenario_file(tmp_path, monkeypatch):
    folder = tmp_path / "robots"
    folder.mkdir()
    (folder / "tb3.urdf").write_text(resolve(TURTLEBOT3).read_text(encoding="utf-8"), encoding="utf-8")
    path = folder / "run.toml"
    path.write_text(SCENARIO.format(urdf="tb3.urdf", extra="[robot.wheels.wheel_left_joint]\nradius = 0.034\n"), encoding="utf-8")
    monkeypatch.chdir(tmp_path)
    scenario = load_scenario(path)
    assert scenario.robot.wheels[0].radius == 0.034 and scenario.robot.wheels[1].radius == 0.033


@pytest.mark.parametrize(
    "extra, message",
    [
        (
            'type = "differential-drive"',
            r"\[robot\] type: unknown key \(expected one of: base_link, cg_height, coupled, gravity, urdf, wheels\)",
        ),
        (
            "[robot.wheels.front_wheel]\nradius = 0.1",
            r"\[robot\] urdf: wheels: no joint 'front_wheel' in .* \(its joints: base_joint, wheel_left_joint",
        ),
        ("[robot.wheels.wheel_left_joint]\nroller = 0.1", r"\[robot\] urdf: wheels\['wheel_left_joint'\]: unknown key 'roller'"),
        ('[robot.wheels.wheel_left_joint]\nkind = "omni"', r"\[robot.wheels.wheel_left_joint\] kind: "),
        ("base_link = 3", r"\[robot\] base_link: expected a link name"),
    ],
)
def test_scenario_urdf_errors_are_one_clear_line(tmp_path, extra, message):
    path = tmp_path / "run.toml"
    path.write_text(SCENARIO.format(urdf=TURTLEBOT3, extra=extra), encoding="utf-8")
    with pytest.raises(ScenarioError, match=message) as info:
        load_scenario(path)
    assert "\n" not in str(info.value)


def test_the_turtlebot3_template_runs(tmp_path, monkeypatch):
    text = re.sub(r"^duration = [0-9.]+", "duration = 0.5", template("turtlebot3"), count=1, flags=re.M)
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    path = elsewhere / "tb3.toml"
    path.write_text(text, encoding="utf-8")
    monkeypatch.chdir(tmp_path)
    scenario = load_scenario(path)
    assert tomllib.loads(text)["robot"]["urdf"] == TURTLEBOT3
    trajectory = wmrdyn.simulate(scenario.robot, backend="numpy", **scenario.simulation_options())
    u = trajectory.velocity[:, 0]
    # its XL430 motors at the full 11.1 V: the no-load speed R_w omega_nl = 0.033 m * 5.969 rad/s (docs/motors.md)
    assert np.all(np.isfinite(u)) and abs(u[-1] - 0.033 * 5.969) < 1e-3


# -- xacro: the Husky-like skid-steer ------------------------------------------------------------------

HUSKY = "package://wmrdyn/data/robots/husky.urdf.xacro"


def test_the_shipped_husky_like_xacro(tmp_path):
    pytest.importorskip("xacrodoc")
    robot = from_urdf(
        HUSKY,
        coupled=[["front_left_wheel", "rear_left_wheel"], ["front_right_wheel", "rear_right_wheel"]],
        ground=wmrdyn.Coulomb(0.6),
        wheels={"rear_left_wheel": {"driven": False}, "rear_right_wheel": {"driven": False}},
    )
    assert robot.joints == ("front_left_wheel", "front_right_wheel", "rear_left_wheel", "rear_right_wheel")
    assert robot.coupled == ((0, 2), (1, 3))
    assert [w.position for w in robot.wheels] == pytest.approx(
        [(0.256, 0.2854), (0.256, -0.2854), (-0.256, 0.2854), (-0.256, -0.2854)], abs=1e-12
    )
    assert all(w.radius == pytest.approx(0.1651, abs=1e-12) and w.mass == pytest.approx(2.637) for w in robot.wheels)
    assert float(robot.body.mass) == pytest.approx(39.5 + 4 * 2.637, abs=1e-12)
    # the expanded file against Pinocchio too
    from xacrodoc import XacroDoc

    path = tmp_path / "husky.urdf"
    path.write_text(XacroDoc.from_file(str(resolve(HUSKY))).to_urdf_string(), encoding="utf-8")
    model, M = crba(path)
    np.testing.assert_allclose(robot.body.inertia_matrix(), M[:3, :3], rtol=0, atol=1e-12)
    assert main(["inspect", HUSKY]) == 0


def test_the_husky_template_runs(tmp_path):
    pytest.importorskip("xacrodoc")
    text = re.sub(r"^duration = [0-9.]+", "duration = 0.05", template("husky"), count=1, flags=re.M)
    path = tmp_path / "husky.toml"
    path.write_text(text, encoding="utf-8")
    scenario = load_scenario(path)
    assert scenario.robot.ground is not None and scenario.robot.n_inputs == 2
    trajectory = wmrdyn.simulate(scenario.robot, backend="numpy", **scenario.simulation_options())
    assert np.all(np.isfinite(trajectory.velocity)) and trajectory.velocity[-1, 0] > 0


def test_joints_that_are_no_wheels_are_held_and_their_mass_counted(tmp_path):
    """A camera's tilt (revolute, horizontal axis, no round shape), a spinning LiDAR (vertical, no wheel),
    a lift (prismatic) and a castor: held at q = 0 in the chassis, so D is still Pinocchio's."""
    text = _castor_robot(0.04).replace("</robot>", "\n".join([
        _body("camera", 0.3, '<collision><geometry><box size="0.05 0.1 0.03"/></geometry></collision>'),
        _wheel_joint("tilt", "base", "camera", "0.2 0 0.3", kind="revolute").replace("</joint>", '<limit lower="-1" upper="1" effort="1" velocity="1"/></joint>'),
        _body("lidar", 0.2), _wheel_joint("spin", "base", "lidar", "0 0.05 0.4", axis="0 0 1"),
        _body("lift", 1.5), _wheel_joint("lift_joint", "base", "lift", "0.1 -0.1 0.2", axis="0 0 1", kind="prismatic").replace("</joint>", '<limit lower="0" upper="1" effort="1" velocity="1"/></joint>'),
        "</robot>",
    ]))  # fmt: skip
    path = tmp_path / "robot.urdf"
    path.write_text(text, encoding="utf-8")
    robot = from_urdf(path)
    assert [w.kind for w in robot.wheels] == ["fixed", "fixed", "castor"]
    reasons = dict(robot.ignored)
    assert "horizontal axis but no cylinder or sphere" in reasons["tilt"] and "counted in the chassis" in reasons["tilt"]
    assert "vertical axis that carries no wheel" in reasons["spin"] and "a prismatic joint" in reasons["lift_joint"]
    model, M = crba(path)
    np.testing.assert_allclose(robot.body.inertia_matrix(), M[:3, :3], rtol=0, atol=1e-12)
    for joint, wheel in zip(robot.joints[:2], robot.wheels[:2]):
        v = model.joints[model.getJointId(joint)].idx_v
        assert wheel.spin_inertia == pytest.approx(M[v, v], rel=0, abs=1e-12)


@pytest.mark.parametrize(
    "text, message",
    [
        ('<robot name="x"><link name="a"></robot>', r"<string>: not valid XML \(mismatched tag"),
        ("<sdf/>", r"<string>: not a URDF: expected a <robot> element, got <sdf>"),
        ('<robot name="x"><link name="a"/><link name="b"/></robot>', r"<string>: expected one root link .* got 2: a, b"),
    ],
)
def test_a_broken_file_is_one_clear_line(text, message, capfd):
    with pytest.raises(ValueError, match=message) as info:
        from_urdf(text)
    assert "\n" not in str(info.value)
    assert capfd.readouterr().err == ""  # yourdfpy's logger kept quiet


def test_on_a_tyre_law_a_ball_caster_carries_its_share_of_the_weight():
    # the TurtleBot3-like robot's centroid sits behind its axle: on ideal rolling the ball caster adds
    # nothing, on a tyre law it becomes a frictionless support, and the loads balance m g and its moment
    ideal = from_urdf("package://wmrdyn/data/robots/turtlebot3_burger.urdf")
    robot = from_urdf("package://wmrdyn/data/robots/turtlebot3_burger.urdf", ground=wmrdyn.LinearTyre(10.0, 10.0))
    assert ideal.n_wheels == 2 and robot.n_wheels == 3 and isinstance(robot.wheels[2], CastorWheel)
    traj = wmrdyn.simulate(robot, duration=0.2, dt=1e-3, method="ros2", wheel_torques=[0.01, 0.012], backend="numpy", progress=False)
    assert np.all(np.isfinite(traj.pose)) and traj.velocity[-1, 0] > 0.0
    drives = robot.wheels[:2]
    mass = float(robot.chassis.mass) + sum(float(w.mass) for w in drives)
    x_c = (float(robot.chassis.mass) * float(robot.chassis.centroid[0]) + sum(float(w.mass) * w.position[0] for w in drives)) / mass
    x_s = robot.supports[0].position[0]
    weight = mass * robot.gravity
    share = weight - float(traj.extra["normal_loads"][-1].sum())  # what the ball caster carries [N]
    assert x_c < 0.0 and share > 0.1 * weight
    assert share == pytest.approx(weight * x_c / x_s, rel=1e-9)  # moments about the axle (x = 0)
