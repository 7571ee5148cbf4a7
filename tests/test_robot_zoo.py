"""The humanoids of the example-robot-data wheel as published (installed
with drake-ivc): Talos and Romeo with their mimic joints locked, a sole
frame standing as its foot body does, up found for a y-up model, and the
models that cannot stand refused by name (docs/method.md §11.1)."""

import functools
import json
import logging
import math
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from pydrake.systems.framework import DiagramBuilder

from drake_ivc.cli import main
from drake_ivc.robots.builder import add_robot
from drake_ivc.robots.loading import resolve_model_path
from drake_ivc.scenario import RobotConfig, Scenario, vary
from drake_ivc.systems.foot_sensor import FootReading

R = "package://example-robot-data/robots/"
ROMEO = R + "romeo_description/urdf/romeo_small.urdf"
ICUB = R + "icub_description/robots/icub_reduced.urdf"
TALOS = R + "talos_data/robots/talos_reduced.urdf"


def robot(model, foot, **changes):
    config = RobotConfig(name="zoo", model_file=model, stance_foot_body=foot, sole_polygon=[])
    for key, value in changes.items():
        setattr(config, key, value)
    return add_robot(DiagramBuilder(), robot=config, gravity=[0.0, 0.0, -9.81])


def urdf_joints(model):
    return ET.parse(resolve_model_path(model)).getroot().findall("joint")


MOVING = ("revolute", "continuous", "prismatic")


def test_talos_loads_its_gripper_mimics_untagged_and_its_warnings_filtered(caplog, rng):
    """talos_reduced's gripper mimics are fixed joints (Drake refuses a 0-DOF
    joint that mimics): the tag goes, the joints stay fixed; the file's joint
    friction and differential transmissions are said once here, not per
    joint; its simple transmissions' effort limits are off the actuators."""
    joints = urdf_joints(TALOS)
    assert sum(j.find("mimic") is not None and j.get("type") == "fixed" for j in joints) == 12
    caplog.set_level(logging.WARNING, logger="drake")
    talos = robot(TALOS, "left_sole_link")
    assert not [r for r in caplog.records if "friction" in r.getMessage()]
    assert not [r for r in caplog.records if "SimpleTransmission" in r.getMessage()]
    plant = talos.plant
    assert plant.num_velocities() == sum(j.get("type") in MOVING for j in joints) == 32
    assert talos.locked_joints == {}  # no moving mimic joint in this file
    assert all(
        plant.get_joint_actuator(a).effort_limit() == math.inf
        for a in plant.GetJointActuatorIndices()
    )
    # q̈ = u: the computed torque is the plant's (Drake's InverseDynamics).
    scenario = vary(
        Scenario(robot=RobotConfig(name="talos", model_file=TALOS,
                                   stance_foot_body="left_sole_link", sole_polygon=[])),
        {"reference.amplitude_deg": {}, "reference.frequency_hz": {},
         "reference.offset_deg": {}, "initial_q_deg": {}},
    )  # fmt: skip
    from drake_ivc.diagram import build_diagram

    balance = build_diagram(scenario)
    context = balance.diagram.CreateDefaultContext()
    balance.configure(context, scenario)
    plant_context = balance.plant.GetMyMutableContextFromRoot(context)
    balance.plant.SetPositions(plant_context, rng.uniform(-0.3, 0.3, 32))
    balance.plant.SetVelocities(plant_context, rng.uniform(-1.0, 1.0, 32))
    u = rng.uniform(-2.0, 2.0, 32)
    balance.switch.GetMyMutableContextFromRoot(context).SetDiscreteState(0, u)
    qdd = balance.plant.get_generalized_acceleration_output_port().Eval(plant_context)
    np.testing.assert_allclose(qdd, u, atol=1e-8)


@pytest.mark.parametrize(
    "name", ["talos_reduced_box", "talos_reduced_corrected", "talos_full_v2", "talos_full_v2_box"]
)
def test_every_talos_humanoid_file_loads(name):
    """The other four: materials named before they are defined (the full
    files define them at the end), one defined twice in two colours, one
    never defined; the full files' grippers move, their mimics locked."""
    model = R + f"talos_data/robots/{name}.urdf"
    joints = urdf_joints(model)
    mimics = {
        j.get("name") for j in joints if j.find("mimic") is not None and j.get("type") in MOVING
    }
    talos = robot(model, "left_sole_link")
    assert set(talos.locked_joints) == mimics
    assert len(mimics) == (12 if "full" in name else 0)
    assert talos.plant.num_velocities() == sum(j.get("type") in MOVING for j in joints) - len(
        mimics
    )


def test_romeo_locks_its_22_finger_mimics_at_their_leaders_zero():
    model = R + "romeo_description/urdf/romeo.urdf"
    joints = urdf_joints(model)
    mimics = {
        j.get("name"): (
            j.find("mimic").get("joint"),
            float(j.find("mimic").get("multiplier", 1.0)) * 0.0
            + float(j.find("mimic").get("offset", 0.0)),
        )
        for j in joints
        if j.find("mimic") is not None and j.get("type") in MOVING
    }
    assert len(mimics) == 22
    romeo = robot(model, "l_sole")
    assert romeo.locked_joints == {
        name: {"angle_deg": pytest.approx(math.degrees(value)), "why": f"mimic of {leader}"}
        for name, (leader, value) in mimics.items()
    }
    moving = sum(j.get("type") in MOVING for j in joints)
    assert romeo.plant.num_velocities() == moving - 22
    for name in mimics:
        assert romeo.plant.GetJointByName(name).num_velocities() == 0


@functools.lru_cache
def _posture(model, foot, swing):
    """A balanced posture (pose's), the swing leg lifted, by joint name."""
    from drake_ivc.robots.pose import balanced_posture

    stand = robot(model, foot)
    return balanced_posture(
        stand, guess_q=np.zeros(stand.plant.num_positions()), fixed_deg=dict(swing)
    ).by_joint_deg


PAIRS = {
    # robot: (model, sole frame, the foot body it is welded under, swing leg, dance)
    "romeo": (ROMEO, "l_sole", "l_ankle", (("RKneePitch", 60.0), ("RHipPitch", -40.0)),
              {"LShoulderPitch": 40.0, "RShoulderPitch": 40.0, "LHipRoll": 2.2}),
    # iCub's foot frame has its z down: up is found (−z), a sole frame made.
    "icub": (ICUB, "l_sole", "l_foot", (("r_knee", -60.0), ("r_hip_pitch", 40.0)),
             {"l_shoulder_pitch": 40.0, "r_shoulder_pitch": 40.0, "l_hip_roll": 3.0}),
}  # fmt: skip


def _run(model, foot, contact, posture, dance):
    from drake_ivc.simulation import simulate

    scenario = vary(
        Scenario(robot=RobotConfig(name="pair", model_file=model, stance_foot_body=foot,
                                   sole_polygon=[], contact=contact)),
        {
            "reference.amplitude_deg": dance,
            "reference.frequency_hz": {name: 1.0 for name in dance},
            "reference.offset_deg": posture,
            "initial_q_deg": posture,
            "controller.margin_m": 0.002,
            "zmp.method": "wrench",
            "duration_s": 0.8,
        },
    )  # fmt: skip
    return simulate(scenario)


@pytest.mark.parametrize("contact", ["welded", "ground"])
@pytest.mark.parametrize("name", sorted(PAIRS))
def test_a_sole_frame_and_its_foot_body_give_the_same_run(name, contact):
    """Naming the massless sole frame or the foot body it is welded to: the
    same composite foot, the same sole (from the foot's mesh), the same run,
    the robot only placed elsewhere (each named frame's origin over the
    world's): joints, commands and the ZMP and CoP relative to the sole frame
    agree."""
    model, sole, body, swing, dance = PAIRS[name]
    posture = _posture(model, sole, swing)
    runs = [_run(model, foot, contact, posture, dance) for foot in (sole, body)]
    a, b = (run.logs for run in runs)
    assert runs[0].summary["outcome"] == runs[1].summary["outcome"] == "balanced"
    assert runs[0].summary["corrective_steps"] > 0  # Algorithm 2 at work
    # The foot's tilt column and its CoP's, of FootReading.
    assert (FootReading.get_fields()[0], FootReading.get_fields()[4]) == ("tilt_deg", "cop_x")
    assert runs[0].summary["corrective_steps"] == runs[1].summary["corrective_steps"]

    def p_WS(run):  # where the sole frame is, in each run's world
        plant = run.balance.plant
        return plant.GetBodyByName(sole).EvalPoseInWorld(plant.CreateDefaultContext())

    X = [p_WS(run) for run in runs]
    # iCub's file turns its sole frame by rpy 3.14159, not π: 2.7e-6 rad off
    # the foot's own −z, which the foot body's run stands on.
    for X_WS in X:
        np.testing.assert_allclose(X_WS.rotation().matrix(), np.eye(3), atol=1e-5)
    offset = X[1].translation() - X[0].translation()
    np.testing.assert_allclose(offset[2], 0.0, atol=1e-7)  # the same height
    # Measured: Romeo welded to 1e-14; on the ground (SAP) q to 4e-8 rad, u
    # to 2e-5 rad/s², the CoP to 35 µm; iCub (the 2.7e-6 rad) q to 1e-6 rad,
    # τ to 4e-4 N·m, the ZMP to 1.5 µm.
    exact = name == "romeo" and contact == "welded"
    tol = {"q": 1e-5, "qdot": 1e-3, "u": 1e-3, "tau": 1e-3, "zmp": 1e-5, "cop": 1e-4}
    for key in ("q", "qdot", "u", "tau"):
        scale = max(1.0, float(np.abs(a[key]).max()))
        np.testing.assert_allclose(a[key], b[key], atol=(1e-12 if exact else tol[key]) * scale)
    zmp_tol = 1e-12 if exact else tol["zmp"]
    np.testing.assert_allclose(a["zmp_applied"], b["zmp_applied"] - offset[:2], atol=zmp_tol)
    np.testing.assert_allclose(a["max_h_applied"], b["max_h_applied"], atol=zmp_tol)
    if contact == "ground":
        np.testing.assert_allclose(a["foot"][:, 0], b["foot"][:, 0], atol=1e-3)  # tilt, deg
        cop = [np.column_stack([log["foot"][:, 4], log["foot"][:, 5]]) for log in (a, b)]
        np.testing.assert_allclose(cop[0], cop[1] - offset[:2], atol=tol["cop"])


def test_a_y_up_model_stands_upright_on_its_foot():
    """human.urdf writes y up and has visual meshes only: the sole comes from
    the foot's mesh, the foot is welded with its y up, and the robot stands:
    its head about 1.5 m above the sole, over the foot."""
    human = robot(R + "human_description/robots/human.urdf", "left_foot")
    assert human.sole_frame["sole_normal_F"] == [0.0, 1.0, 0.0]
    assert human.sole_frame["sole_geometry"] == "visual"
    plant = human.plant
    context = plant.CreateDefaultContext()
    X_WF = plant.GetBodyByName("left_foot").EvalPoseInWorld(context)
    np.testing.assert_allclose(X_WF.rotation().matrix()[:, 1], [0.0, 0.0, 1.0], atol=1e-12)
    head = plant.GetBodyByName("middle_head").EvalPoseInWorld(context).translation()
    # The file's offsets along y from the knee to the head: the thigh 0.439,
    # the hip 0.1 below the pelvis, the abdomen 0.223, the thorax 0.25.
    knee_z = plant.GetBodyByName("left_lowerleg").EvalPoseInWorld(context).translation()[2]
    assert head[2] - knee_z == pytest.approx(0.439 + 0.1 + 0.223 + 0.25, abs=1e-9)
    assert head[2] > 1.3
    com = plant.CalcCenterOfMassPositionInWorld(context)
    assert com[2] > 0.8 and np.linalg.norm(com[:2] - X_WF.translation()[:2]) < 0.2
    # The sole lies on the ground: the foot mesh's lowest point at z = 0.
    assert min(v[2] for v in human.contact_points_F.T) == pytest.approx(0.0, abs=1e-12)


def test_a_wrong_sole_normal_puts_a_link_under_the_ground(tmp_path, capsys):
    """Told its foot's z is up (and given a sole), human.urdf lies on its
    side, an arm through the ground: refused before running."""
    path = tmp_path / "human.yaml"
    path.write_text(
        f"""name: human_flat
robot: {{name: human, model_file: {R}human_description/robots/human.urdf,
        stance_foot_body: left_foot, sole_normal_F: [0, 0, 1],
        sole_polygon: [[-0.05, 0.04], [0.15, 0.04], [0.15, -0.04], [-0.05, -0.04]]}}
reference: {{amplitude_deg: {{}}, frequency_hz: {{}}, offset_deg: {{}}}}
initial_q_deg: {{}}
duration_s: 0.01
"""
    )
    assert main(["run", str(path)]) == 2
    (err,) = capsys.readouterr().err.strip().splitlines()
    assert "impossible start: link 'left_upperarm' is" in err and "mm below the ground" in err


LYING = """<robot name="lying">
  <link name="foot"><inertial><mass value="1"/><inertia ixx="1e-3" iyy="1e-3" izz="1e-3"
    ixy="0" ixz="0" iyz="0"/></inertial>
    <collision><geometry><box size="0.2 0.1 0.02"/></geometry></collision></link>
  <link name="body"><inertial><origin xyz="0.5 0 0"/><mass value="20"/><inertia ixx="1"
    iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="ankle" type="revolute"><parent link="body"/><child link="foot"/>
    <origin xyz="0 0 -0.05"/><axis xyz="0 1 0"/>
    <limit lower="-1" upper="1" effort="100" velocity="5"/></joint>
</robot>
"""


def test_a_robot_lying_down_at_the_start_is_refused(tmp_path, capsys):
    """A body lying 5 cm over its foot, its mass centre 0.5 m out, nothing
    under the ground: the centre of mass 6 cm up, its links reaching 0.48 m."""
    (tmp_path / "lying.urdf").write_text(LYING)
    args = ["run", "two_dof_sine", "--set", f"robot.model_file={tmp_path / 'lying.urdf'}"]
    for item in ("robot.stance_foot_body=foot", "robot.sole_polygon=[]", "controller.weights=[]",
                 "reference.amplitude_deg={}", "reference.frequency_hz={}",
                 "reference.offset_deg={}", "initial_q_deg={}"):  # fmt: skip
        args += ["--set", item]
    assert main([*args, "--set", "robot.sole_normal_F=[0, 0, 1]"]) == 2
    (err,) = capsys.readouterr().err.strip().splitlines()
    # The foot's frame 10 mm up (its box's half height), the body 50 mm above it.
    com = np.array([20 * 0.5, 20 * 0.06 + 1 * 0.01]) / 21  # (x, z)
    reach = np.hypot(com[0], com[1] - 0.01)  # the foot's mass centre from it
    assert (
        f"impossible start: the robot lies down (its centre of mass is {1000 * com[1]:.0f} mm "
        f"above the ground, its links reach {1000 * reach:.0f} mm from it)"
    ) in err, err
    # Without the normal, up is found: the body stands straight above the box
    # foot's end face (x = −0.1 m), a 100 × 20 mm sole.
    pole = robot(str(tmp_path / "lying.urdf"), "foot")
    assert pole.sole_frame["sole_normal_F"] == [1.0, 0.0, 0.0]
    np.testing.assert_allclose(np.ptp(np.array(pole.sole_F), axis=0), [0.02, 0.1], atol=1e-12)


def test_a_link_below_the_ground_at_the_start_is_named_with_its_depth(tmp_path, capsys):
    """simple_humanoid has no geometry: with a sole given its ankle frame is
    on the ground, and the other foot's mass centre, 0.2 m below its ankle in
    the file, is 200 mm under it."""
    model = R + "simple_humanoid_description/urdf/simple_humanoid.urdf"
    links = ET.parse(resolve_model_path(model)).getroot().findall("link")
    (link,) = [x for x in links if x.get("name") == "r_ankle"]
    depth_mm = -1000 * float(link.find("inertial/origin").get("xyz").split()[2])
    path = tmp_path / "simple.yaml"
    path.write_text(
        f"""name: simple
robot: {{name: simple, model_file: {R}simple_humanoid_description/urdf/simple_humanoid.urdf,
        stance_foot_body: l_ankle, sole_polygon: [[-0.05, 0.04], [0.15, 0.04], [0.15, -0.04],
        [-0.05, -0.04]], fall_rule: link_below_ground}}
reference: {{amplitude_deg: {{}}, frequency_hz: {{}}, offset_deg: {{}}}}
initial_q_deg: {{}}
duration_s: 0.01
"""
    )
    assert main(["run", str(path)]) == 2
    assert main(["pose", str(path)]) == 2
    run, pose = capsys.readouterr().err.strip().splitlines()
    assert f"link 'r_ankle' is {depth_mm:.1f} mm below the ground" in run
    assert "swing foot" in pose and "'r_ankle'" in pose


@pytest.mark.parametrize(
    "model, foot, message",
    [
        (R + "alex_description/urdf/alex_nub_hands.urdf", "Pelvis",
         "is the model's base ('Pelvis'): no leg chain"),
        (R + "solo_description/robots/solo12.urdf", "FL_FOOT",
         "'FL_FOOT' is a point, with no sole to balance on"),
        (R + "bolt_description/robots/bolt.urdf", "FL_FOOT",
         "'FL_FOOT' is a point, with no sole to balance on"),
    ],
)  # fmt: skip
def test_a_model_that_cannot_stand_on_the_foot_is_named(model, foot, message, capsys):
    args = ["run", "two_dof_sine", "--set", f"robot.model_file={model}"]
    args += ["--set", f"robot.stance_foot_body={foot}", "--set", "robot.sole_polygon=[]"]
    assert main(args) == 2
    (err,) = capsys.readouterr().err.strip().splitlines()
    assert message in err, err


def test_icub_model_torque_limits_skip_its_fixed_joints_limits():
    """iCub's fixed neck_yaw carries a <limit effort>: nothing to limit."""
    from drake_ivc.diagram import build_diagram

    joints = urdf_joints(ICUB)
    fixed = [j.get("name") for j in joints if j.get("type") == "fixed"]
    assert "neck_yaw" in fixed and any(
        j.get("name") == "neck_yaw" and j.find("limit") is not None for j in joints
    )
    scenario = vary(
        Scenario(robot=RobotConfig(name="icub", model_file=ICUB, stance_foot_body="l_sole",
                                   sole_polygon=[], torque_limits="model")),
        {"reference.amplitude_deg": {}, "reference.frequency_hz": {},
         "reference.offset_deg": {}, "initial_q_deg": {}},
    )  # fmt: skip
    balance = build_diagram(scenario)
    plant = balance.plant
    for j in joints:
        if j.get("type") in MOVING and j.find("limit") is not None:
            v = plant.GetJointByName(j.get("name")).velocity_start()
            assert balance.tau_max[v] == float(j.find("limit").get("effort"))


def test_the_logs_name_their_joint_columns(tmp_path):
    """logs.npz's joint_names label q's columns (the plant's order), as
    details.json lists them: Romeo's first column is not NeckYaw, the first
    joint of its file."""
    posture = _posture(ROMEO, "l_sole", PAIRS["romeo"][3])
    path = tmp_path / "romeo.yaml"
    path.write_text(
        f"""name: romeo_logs
robot: {{name: romeo, model_file: {ROMEO}, stance_foot_body: l_sole, sole_polygon: []}}
reference: {{amplitude_deg: {{}}, frequency_hz: {{}}, offset_deg: {json.dumps(posture)}}}
initial_q_deg: {json.dumps(posture)}
duration_s: 0.01
"""
    )
    assert main(["run", str(path), "--output", str(tmp_path / "out")]) == 0
    logs = np.load(tmp_path / "out" / "logs.npz")
    details = json.loads((tmp_path / "out" / "details.json").read_text())
    names = list(logs["joint_names"])
    assert names == details["joint_names"] and len(names) == logs["q"].shape[1]
    assert names[0] != "NeckYaw"
    assert details["actuated_joints"] == [n for n in names if n in details["actuated_joints"]]
    romeo = robot(ROMEO, "l_sole")
    for name in ("RKneePitch", "LAnkleRoll", "NeckYaw"):
        column = names.index(name)
        assert column == romeo.plant.GetJointByName(name).velocity_start()
        assert logs["q"][0, column] == pytest.approx(math.radians(posture.get(name, 0.0)))


def test_pose_names_the_constraint_it_misses(capsys):
    """G1's pose asked the impossible: the stance hip bent 70° (the torso
    follows), the CoM with no lateral joint to move it, a knee past its
    limit."""
    assert main(["pose", "g1_one_leg_dance", "--fix", "left_hip_pitch_joint=-70"]) == 2
    rolls = ["left_hip_roll_joint", "left_ankle_roll_joint", "waist_roll_joint",
             "left_hip_yaw_joint", "waist_yaw_joint", "right_hip_roll_joint"]  # fmt: skip
    args = ["pose", "g1_one_leg_dance"]
    for joint in rolls:
        args += ["--fix", f"{joint}=0"]
    assert main(args) == 2
    assert main(["pose", "g1_one_leg_dance", "--fix", "right_knee_joint=400"]) == 2
    torso, com, limit = capsys.readouterr().err.strip().splitlines()
    assert "the torso (base 'pelvis') is tilted" in torso
    tilt = float(torso.split("tilted ")[1].split("°")[0])
    assert 30.0 < tilt <= 90.0
    assert "no posture found with the CoM within 1 mm" in com
    assert "--fix right_knee_joint=400 is outside the joint's limits" in limit
