"""Published robots as they are: Unitree G1's URDF from example-robot-data
(floating base, STL meshes, no transmissions, effort limits) welded at its
stance foot, and a hand-written pelvis-rooted URDF for the error cases."""

import numpy as np
import pytest
from pydrake.systems.framework import DiagramBuilder

from drake_ivc.cli import main
from drake_ivc.diagram import build_diagram
from drake_ivc.robots.builder import add_robot
from drake_ivc.robots.loading import resolve_model_path
from drake_ivc.scenario import RobotConfig, Scenario

G1_URL = "package://example-robot-data/robots/g1_description/urdf/g1_29dof_rev_1_0.urdf"
G1 = resolve_model_path(G1_URL)
G1 = G1 if G1 is not None and G1.is_file() else None
pytestmark = pytest.mark.skipif(G1 is None, reason="example-robot-data is not installed")


def g1_robot(**changes):
    config = RobotConfig(
        name="g1", model_file=str(G1), stance_foot_body="left_ankle_roll_link", sole_polygon=[]
    )
    for key, value in changes.items():
        setattr(config, key, value)
    return add_robot(DiagramBuilder(), robot=config, gravity=[0.0, 0.0, -9.81])


def test_g1_loads_as_published_welded_at_its_foot(tmp_path, monkeypatch):
    monkeypatch.setenv("DRAKE_IVC_CACHE", str(tmp_path / "cache"))
    before = G1.read_bytes()
    robot = g1_robot()
    plant = robot.plant
    assert G1.read_bytes() == before  # the user's file is not edited
    assert plant.num_positions() == plant.num_velocities() == plant.num_actuators() == 29
    assert len(robot.actuated_joints) == 29
    # The URDF's <limit effort>, kept (the plant's actuators are unlimited:
    # Drake's continuous plant would clamp at them and break q̈ = u).
    assert robot.effort_limits["left_knee_joint"] == 139.0
    assert robot.effort_limits["left_wrist_roll_joint"] == 25.0
    assert plant.GetJointActuatorByName("left_knee_joint").effort_limit() == np.inf
    # The four 5 mm foot spheres' lowest points lie on the ground.
    assert list((tmp_path / "cache" / "meshes").glob("*.obj"))  # STL converted
    foot = plant.GetBodyByName("left_ankle_roll_link")
    X_WF = foot.EvalPoseInWorld(plant.CreateDefaultContext())
    assert X_WF.translation()[2] == pytest.approx(0.035, abs=1e-12)


def test_g1_sole_is_the_hull_of_its_spheres_lowest_points():
    robot = g1_robot()
    expected = {(-0.05, 0.025), (-0.05, -0.025), (0.12, 0.03), (0.12, -0.03)}
    assert {tuple(np.round(v, 12)) for v in robot.sole_F} == expected
    # In the world: the same, the foot being welded without rotation.
    assert {tuple(np.round(v, 12)) for v in robot.sole.vertices} == expected


def test_g1_plant_accelerations_equal_u(rng):
    """q̈ = u in the plant (computed torque, self-contact filtered)."""
    scenario = Scenario(
        robot=RobotConfig(
            name="g1", model_file=str(G1), stance_foot_body="left_ankle_roll_link", sole_polygon=[]
        )
    )
    scenario.reference.amplitude_deg = [0.0] * 29
    scenario.reference.frequency_hz = [1.0] * 29
    scenario.reference.offset_deg = [0.0] * 29
    scenario.initial_q_deg = [0.0] * 29
    balance = build_diagram(scenario)
    context = balance.diagram.CreateDefaultContext()
    balance.configure(context, scenario)
    plant, switch = balance.plant, balance.switch
    plant_context = plant.GetMyMutableContextFromRoot(context)
    for _ in range(3):
        plant.SetPositions(plant_context, rng.uniform(-0.5, 0.5, 29))
        plant.SetVelocities(plant_context, rng.uniform(-1.0, 1.0, 29))
        u = rng.uniform(-2.0, 2.0, 29)
        switch.GetMyMutableContextFromRoot(context).SetDiscreteState(0, u)
        qdd = plant.get_generalized_acceleration_output_port().Eval(plant_context)
        np.testing.assert_allclose(qdd, u, rtol=1e-8, atol=1e-8)


def test_g1_runs_from_the_command_line(tmp_path, capsys):
    # Only the published URDF, the stance foot and a posture by joint name.
    path = tmp_path / "g1.yaml"
    path.write_text(
        f"""name: g1_knee
robot: {{name: g1, model_file: {G1}, stance_foot_body: left_ankle_roll_link,
        sole_polygon: [], fall_rule: link_below_ground}}
reference: {{amplitude_deg: {{}}, frequency_hz: {{}}, offset_deg: {{right_knee_joint: 40}}}}
zmp: {{method: wrench}}
initial_q_deg: {{right_knee_joint: 40, right_hip_pitch_joint: -20}}
duration_s: 0.05
"""
    )
    assert main(["run", str(path), "--json", "--output", str(tmp_path / "out")]) == 0
    out = capsys.readouterr().out
    assert '"robot": "g1"' in out and '"zmp_left_sole": false' in out
    import json

    details = json.loads((tmp_path / "out" / "details.json").read_text())
    assert len(details["actuated_joints"]) == 29 and len(details["sole_polygon_F"]) == 4


def _g1_copy(tmp_path, edit, folder_name="robot"):
    """A copy of G1's URDF beside a link to its meshes, edited by ``edit``."""
    folder = tmp_path / folder_name
    (folder / "urdf").mkdir(parents=True)
    (folder / "meshes").symlink_to(G1.parent.parent / "meshes")
    model = folder / "urdf" / "edited.urdf"
    model.write_text(edit(G1.read_text()))
    return model


def test_a_mimic_joint_is_locked_where_its_leader_puts_it(tmp_path):
    """A mimic joint (Drake would make it a coupler constraint, which the
    continuous plant cannot hold) is welded at multiplier·q_leader + offset,
    its leader at its robot.locked_joints angle; the kinematics equal the
    unlocked model's at those angles (Drake's own joints)."""
    marker = '<joint name="left_knee_joint" type="revolute">'

    def edit(text):
        assert text.count(marker) == 1
        return text.replace(
            marker, marker + '<mimic joint="left_hip_pitch_joint" multiplier="2" offset="0.1"/>'
        )

    model = _g1_copy(tmp_path, edit)
    hip_deg = 20.0
    knee = 2 * np.radians(hip_deg) + 0.1
    locked = g1_robot(model_file=str(model), locked_joints={"left_hip_pitch_joint": hip_deg})
    assert locked.locked_joints == {
        "left_hip_pitch_joint": {"angle_deg": hip_deg, "why": "scenario"},
        "left_knee_joint": {"angle_deg": pytest.approx(np.degrees(knee), abs=1e-12),
                            "why": "mimic of left_hip_pitch_joint"},
    }  # fmt: skip
    plant = locked.plant
    assert plant.num_velocities() == 27 and plant.num_actuators() == 27
    assert plant.GetJointByName("left_knee_joint").num_velocities() == 0
    # Their locked effort limits count for nothing (binding would refuse them).
    assert "left_knee_joint" not in locked.effort_limits
    free = g1_robot().plant
    context = free.CreateDefaultContext()
    free.GetJointByName("left_hip_pitch_joint").set_angle(context, np.radians(hip_deg))
    free.GetJointByName("left_knee_joint").set_angle(context, knee)

    def X_FP(plant, context):
        foot = plant.GetBodyByName("left_ankle_roll_link").body_frame()
        return plant.GetBodyByName("pelvis").body_frame().CalcPose(context, foot)

    expected = X_FP(free, context).GetAsMatrix4()
    actual = X_FP(plant, plant.CreateDefaultContext()).GetAsMatrix4()
    np.testing.assert_allclose(actual, expected, atol=1e-12)
    # The same model without the lock on the hip: the knee at the offset alone.
    alone = g1_robot(model_file=str(model))
    assert alone.locked_joints["left_knee_joint"]["angle_deg"] == pytest.approx(np.degrees(0.1))
    assert alone.plant.num_velocities() == 28


def test_a_model_load_error_names_the_users_file_and_line(tmp_path, capsys):
    """The parser reads the cached copy; its message names the user's file
    and the line of the fault there, whole (not cut at 300 characters)."""
    marker = '<joint name="left_knee_joint" type="revolute">'
    lines = G1.read_text().splitlines()
    line = next(i for i, text in enumerate(lines, 1) if marker in text)

    def edit(text):
        # The knee's joint of a type no parser knows.
        assert text.count(marker) == 1
        return text.replace(marker, marker.replace("revolute", "revolutionary"))

    # A long folder name: the message is longer than the 300 characters it was cut at.
    model = _g1_copy(tmp_path, edit, folder_name="a_published_robot_" * 12)
    assert main(["run", "two_dof_sine", "--set", f"robot.model_file={model}",
                 "--set", "robot.stance_foot_body=left_ankle_roll_link"]) == 2  # fmt: skip
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    # Drake's own words, and where: the user's file, the joint's line.
    assert f"{model}:{line}: error: Joint 'left_knee_joint' has unrecognized type" in err[0]
    assert "drake-ivc/meshes" not in err[0]  # never the rewritten copy
    assert len(err[0]) > 300 and err[0].endswith("'revolutionary'")


def test_an_unknown_stance_foot_or_locked_joint_gets_a_did_you_mean(capsys):
    args = ["run", "g1_one_leg_dance", "--set", "robot.stance_foot_body=left_ankle_rol_link"]
    assert main(args) == 2
    args = ["run", "g1_one_leg_dance", "--set", "robot.locked_joints={left_kne_joint: 3}"]
    assert main(args) == 2
    args = ["run", "g1_one_leg_dance", "--set", "initial_q_deg={right_knee_jiont: 3}"]
    assert main(args) == 2
    foot, joint, start = capsys.readouterr().err.strip().splitlines()
    assert "no joint 'right_knee_jiont' (did you mean 'right_knee_joint'" in start
    assert "did you mean 'left_ankle_roll_link'" in foot
    # The candidates: the bodies with collision geometry ending a leg.
    assert "candidate stance feet: left_ankle_roll_link, right_ankle_roll_link" in foot
    assert "did you mean 'left_knee_joint'" in joint


def test_pose_puts_the_com_over_the_sole_and_g1_then_stands(capsys):
    from drake_ivc.robots.pose import balanced_posture
    from drake_ivc.scenario import vary
    from drake_ivc.simulation import simulate

    robot = g1_robot()
    plant = robot.plant
    context = plant.CreateDefaultContext()
    centroid = robot.sole.area_centroid()
    # Negative control: the zero posture stands on both feet, CoM far off.
    assert np.linalg.norm(plant.CalcCenterOfMassPositionInWorld(context)[:2] - centroid) > 0.05
    fixed = {"right_knee_joint": 60.0, "right_hip_pitch_joint": -40.0}
    posture = balanced_posture(robot, guess_q=np.zeros(29), fixed_deg=fixed, tolerance_m=0.001)
    plant.SetPositions(context, posture.q)
    com = plant.CalcCenterOfMassPositionInWorld(context)
    assert np.linalg.norm(com[:2] - centroid) <= 0.001 + 1e-9
    assert posture.by_joint_deg["right_knee_joint"] == pytest.approx(60.0, abs=1e-9)
    lower, upper = plant.GetPositionLowerLimits(), plant.GetPositionUpperLimits()
    assert np.all(posture.q >= lower - 1e-9) and np.all(posture.q <= upper + 1e-9)
    assert posture.lowest_link_z_m > 0.02  # the right foot is off the ground
    # Held there by the nominal controller alone for a second: balanced.
    scenario = Scenario(
        robot=RobotConfig(
            name="g1", model_file=str(G1), stance_foot_body="left_ankle_roll_link", sole_polygon=[]
        )
    )
    scenario = vary(
        scenario,
        {
            "robot.fall_rule": "link_below_ground",
            "zmp.method": "wrench",
            "reference.amplitude_deg": {},
            "reference.frequency_hz": {},
            "reference.offset_deg": posture.by_joint_deg,
            "initial_q_deg": posture.by_joint_deg,
            "controller.mode": "nominal",
            "duration_s": 1.0,
        },
    )
    summary = simulate(scenario).summary
    assert summary["outcome"] == "balanced" and not summary["zmp_left_sole"]


def test_pose_command_errors_are_one_line(capsys):
    assert main(["pose", "two_dof_upright", "--fix", "q1"]) == 2
    assert main(["pose", "two_dof_upright", "--fix", "knee=3"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert (
        len(err) == 2
        and "JOINT=DEG" in err[0]
        and "no one-degree-of-freedom joint 'knee'" in err[1]
    )


def test_torque_limits_saturate_the_applied_torque_and_are_counted():
    """On the 2-DOF robot (always available): an explicit limit on q1."""
    from drake_ivc.scenario import load_scenario
    from drake_ivc.simulation import simulate

    base = ["initial_q_deg=[8, 8]", "duration_s=1.0"]
    free = simulate(load_scenario("two_dof_upright", base))
    limit = 0.5 * float(np.abs(free.logs["tau"][:, 0]).max())
    limited = simulate(
        load_scenario("two_dof_upright", [*base, f"robot.torque_limits_Nm={{q1: {limit}}}"])
    )
    tau, applied = limited.logs["tau"], limited.logs["tau_applied"]
    assert np.all(np.abs(applied[:, 0]) <= limit + 1e-12)
    np.testing.assert_array_equal(applied[:, 1], tau[:, 1])  # q2 has no limit
    assert limited.summary["torque_limited_steps"] > 0
    # Without limits: nothing cut, the applied torque is the commanded one.
    assert free.summary["torque_limited_steps"] == 0
    np.testing.assert_array_equal(free.logs["tau_applied"], free.logs["tau"])
    # The ZMP logged is the applied torque's: it differs where the limit cut.
    assert not np.array_equal(limited.logs["zmp_applied"], free.logs["zmp_applied"])


def test_g1_model_torque_limits_come_from_the_urdf():
    from drake_ivc.diagram import build_diagram

    scenario = Scenario(
        robot=RobotConfig(
            name="g1",
            model_file=str(G1),
            stance_foot_body="left_ankle_roll_link",
            sole_polygon=[],
            torque_limits="model",
        )
    )
    from drake_ivc.scenario import vary

    scenario = vary(
        scenario,
        {
            "reference.amplitude_deg": {},
            "reference.frequency_hz": {},
            "reference.offset_deg": {},
            "initial_q_deg": {},
        },
    )
    balance = build_diagram(scenario)
    knee = balance.plant.GetJointByName("left_knee_joint").velocity_start()
    wrist = balance.plant.GetJointByName("left_wrist_roll_joint").velocity_start()
    assert balance.tau_max[knee] == 139.0 and balance.tau_max[wrist] == 25.0
    assert balance.diagram.HasSubsystemNamed("torque_limits")


def test_g1_one_leg_dance_done_when(capsys):
    """The issue's done-when: invariance keeps the ZMP of the applied torque
    on the sole where nominal control's leaves it by >= 5 mm."""
    import json

    assert main(["run", "g1_one_leg_dance", "--json"]) == 0
    invariance = json.loads(capsys.readouterr().out)
    assert main(["run", "g1_one_leg_dance", "--set", "controller.mode=nominal", "--json"]) == 0
    nominal = json.loads(capsys.readouterr().out)
    assert invariance["outcome"] == "balanced" and invariance["zmp_left_sole"] is False
    assert invariance["corrective_steps"] > 0 and invariance["torque_limited_steps"] == 0
    # Welded, the run goes on, but it would have tipped at the first exit.
    assert nominal["outcome"] == "would_tip" and nominal["zmp_left_sole"] is True
    assert nominal["fall_time_s"] == nominal["first_zmp_exit_s"]
    assert nominal["fall_reason"] == "zmp_left_sole"
    assert nominal["max_zmp_violation_m"] >= 0.005


def test_g1_qp_keeps_the_models_torque_limits_where_invariance_is_cut():
    """g1_push_forward (torque_limits: model): Algorithm 2 cannot see the
    limits and is cut; the QP's torque rows keep every step within them."""
    from drake_ivc.scenario import load_scenario
    from drake_ivc.simulation import simulate

    invariance = simulate(load_scenario("g1_push_forward")).summary
    qp = simulate(load_scenario("g1_push_forward", ["controller.mode=qp"])).summary
    assert invariance["torque_limited_steps"] > 0
    assert qp["torque_limited_steps"] == 0 and qp["qp_infeasible_steps"] == 0
    assert qp["outcome"] == "balanced" and not qp["zmp_left_sole"]


def test_g1_zmp_methods_against_the_plants_reaction_force():
    """On G1's dance: the wrench ZMP is the plant's own reaction-force CoP at
    the foot's weld; the point-mass formula, blind to the links' rotational
    inertia, is off by millimetres."""
    from pydrake.systems.analysis import Simulator

    from drake_ivc.robots.zmp_model import ZmpModel
    from drake_ivc.scenario import load_scenario

    from .oracles import reaction_zmp

    scenario = load_scenario("g1_one_leg_dance", ["robot.torque_limits=none"])
    balance = build_diagram(scenario)
    plant = balance.plant
    simulator = Simulator(balance.diagram)
    context = simulator.get_mutable_context()
    balance.configure(context, scenario)
    plant_context = plant.GetMyMutableContextFromRoot(context)
    switch_context = balance.switch.GetMyContextFromRoot(context)
    foot = plant.GetBodyByName("left_ankle_roll_link")
    (weld,) = [
        plant.get_joint(j)
        for j in plant.GetJointIndices()
        if plant.get_joint(j).child_body() is foot
        and plant.get_joint(j).parent_body() is plant.world_body()
    ]
    models = {
        m: ZmpModel(plant=plant, stance_foot_body=foot.name(), method=m)
        for m in ("point_mass", "wrench")
    }
    wrench_error, point_mass_error = [], []
    for t in np.arange(0.0505, 2.0, 0.1):  # between control updates
        simulator.AdvanceTo(t)
        x = plant.GetPositionsAndVelocities(plant_context)
        u = switch_context.get_discrete_state(0).get_value()
        reaction = reaction_zmp(plant, plant_context, weld)
        wrench_error.append(np.linalg.norm(models["wrench"].calc(x).zmp(u) - reaction))
        point_mass_error.append(np.linalg.norm(models["point_mass"].calc(x).zmp(u) - reaction))
    assert max(wrench_error) < 1e-9
    # Measured: the point-mass formula is off by up to 0.43 mm on this slow
    # dance (the links' I ω̇ + ω × I ω); bounds that fail if the methods merge.
    assert 1e-4 < max(point_mass_error) < 5e-3, max(point_mass_error)


ICUB_URL = "package://example-robot-data/robots/icub_description/robots/icub_reduced.urdf"


def test_a_second_humanoid_icub_runs_as_published(tmp_path, capsys):
    """iCub (32 DOF, COLLADA meshes, its foot under a fixed force-sensor joint,
    a sole frame welded below): only the URL, the stance foot and a posture."""
    from drake_ivc.robots.pose import balanced_posture

    config = RobotConfig(
        name="icub", model_file=ICUB_URL, stance_foot_body="l_sole", sole_polygon=[],
        fall_rule="link_below_ground",
    )  # fmt: skip
    robot = add_robot(DiagramBuilder(), robot=config, gravity=[0.0, 0.0, -9.81])
    # The sole from the COLLADA foot mesh, put z up as its <up_axis>Y_UP</up_axis>
    # says: 157 mm long along the sole frame's x, 61 mm wide.
    sole = np.array(robot.sole_F)
    np.testing.assert_allclose(np.ptp(sole, axis=0), [0.1565, 0.0609], atol=1e-3)
    fixed = {"r_knee": -60.0, "r_hip_pitch": 40.0}
    posture = balanced_posture(
        robot, guess_q=np.zeros(robot.plant.num_positions()), fixed_deg=fixed
    )
    path = tmp_path / "icub.yaml"
    path.write_text(
        f"""name: icub_on_one_foot
robot: {{name: icub, model_file: {ICUB_URL}, stance_foot_body: l_sole, sole_polygon: [],
        fall_rule: link_below_ground}}
reference: {{amplitude_deg: {{}}, frequency_hz: {{}}, offset_deg: {posture.by_joint_deg}}}
zmp: {{method: wrench}}
initial_q_deg: {posture.by_joint_deg}
duration_s: 1.0
"""
    )
    import json

    assert main(["run", str(path), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["outcome"] == "balanced" and not summary["zmp_left_sole"]
    assert summary["joint_limit_steps"] == 0  # the posture is within the limits


def test_g1_ground_clearance_bounds_hold(rng):
    """The per-body skip bound on a re-rooted 29-joint tree (the lifted foot
    is moved by the stance leg, not by the arms)."""
    from tests.test_seven_dof import check_clearance_bounds

    robot = g1_robot()
    clearance, tight = check_clearance_bounds(robot.plant, "left_ankle_roll_link", rng, 100)
    plant = robot.plant
    row = [f.body().name() for f, _ in clearance._frames].index("right_ankle_roll_link")
    arm = plant.GetJointByName("left_shoulder_pitch_joint").position_start()
    knee = plant.GetJointByName("left_knee_joint").position_start()
    assert clearance._D[row, arm] == 0.0 and clearance._D[row, knee] > 0.3
    assert tight > 0.1
