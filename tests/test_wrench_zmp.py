"""The exact (wrench) ZMP against the plant's own reaction forces, and the
point-mass formula against it."""

import numpy as np
import pytest
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.analysis import Simulator

from drake_ivc.diagram import build_diagram
from drake_ivc.robots.loading import parse_robot
from drake_ivc.robots.point_masses import CalcPointMassZmpMap, point_masses
from drake_ivc.robots.zmp_model import ZmpModel
from drake_ivc.scenario import load_scenario
from drake_ivc.simulation import simulate
from drake_ivc.systems.switch import MODE_NOMINAL

from .oracles import reaction_zmp

ROD = "package://drake_ivc/two_dof_rod.sdf"


def welded(model_file):
    plant = MultibodyPlant(0.0)
    parse_robot(plant, model_file=model_file, stance_foot_body="foot")
    plant.mutable_gravity_field().set_gravity_vector([0.0, 0.0, -9.80665])
    plant.Finalize()
    return plant


def test_methods_agree_on_the_point_mass_robot(rng):
    model = "package://drake_ivc/two_dof_pendulum.sdf"
    plant = welded(model)
    context = plant.CreateDefaultContext()
    masses = point_masses(plant)
    models = {
        m: ZmpModel(plant=plant, stance_foot_body="foot", method=m)
        for m in ("point_mass", "wrench")
    }
    for _ in range(50):
        x, u = rng.uniform(-1.2, 1.2, 4), rng.uniform(-20, 20, 2)
        plant.SetPositionsAndVelocities(context, x)
        loop = CalcPointMassZmpMap(plant, context, masses).zmp(u)  # the spec's formula, per body
        for zmp_model in models.values():
            np.testing.assert_allclose(zmp_model.calc(x).zmp(u), loop, atol=1e-9)


def weld_reaction_zmp(plant, plant_context):
    return reaction_zmp(plant, plant_context, plant.GetJointByName("stance_weld"))


@pytest.fixture(scope="module")
def rod_run():
    """The sine task on the rod robot, wrench ZMP, stepped to sample times."""
    scenario = load_scenario("two_dof_sine", [f"robot.model_file={ROD}", "zmp.method=wrench"])
    balance = build_diagram(scenario)
    simulator = Simulator(balance.diagram)
    context = simulator.get_mutable_context()
    plant_context = balance.plant.GetMyMutableContextFromRoot(context)
    plant = balance.plant
    zmp_model = {
        m: ZmpModel(plant=plant, stance_foot_body="foot", method=m)
        for m in ("point_mass", "wrench")
    }
    switch_context = balance.switch.GetMyContextFromRoot(context)
    samples = []
    for t in np.arange(0.0505, 3.0, 0.05):  # between control updates
        simulator.AdvanceTo(t)
        x = plant.GetPositionsAndVelocities(plant_context)
        u = switch_context.get_discrete_state(0).get_value()
        samples.append(
            {
                "reaction": weld_reaction_zmp(plant, plant_context),
                "wrench": zmp_model["wrench"].calc(x).zmp(u),
                "point_mass": zmp_model["point_mass"].calc(x).zmp(u),
            }
        )
    return samples


def test_wrench_zmp_equals_the_plants_reaction_force_zmp(rod_run):
    for s in rod_run:
        np.testing.assert_allclose(s["wrench"], s["reaction"], atol=1e-9)


def test_point_mass_formula_misses_the_rods_inertia(rod_run):
    error = max(np.linalg.norm(s["point_mass"] - s["reaction"]) for s in rod_run)
    # Measured: up to 9.1 mm (mean 6.3 mm) over this task, from the rod's
    # 0.267 kg·m² about its CoM; a bound that fails if the two methods merge.
    assert 1e-3 < error < 2e-2


def test_invariance_with_wrench_keeps_the_plants_own_zmp_on_the_sole():
    scenario = load_scenario(
        "two_dof_sine", [f"robot.model_file={ROD}", "zmp.method=wrench", "duration_s=3"]
    )
    result = simulate(scenario)
    assert result.summary["corrective_steps"] > 0
    assert result.summary["max_zmp_violation_m"] <= 1e-9
    # And the plant's own reaction at the update instants (state at t_k, u_k).
    balance = build_diagram(scenario)
    plant = balance.plant
    context = balance.diagram.CreateDefaultContext()
    plant_context = plant.GetMyMutableContextFromRoot(context)
    switch_context = balance.switch.GetMyMutableContextFromRoot(context)
    logs = result.logs
    worst = -np.inf
    for k in np.flatnonzero(logs["mode"] != MODE_NOMINAL):
        plant.SetPositions(plant_context, logs["q"][k])
        plant.SetVelocities(plant_context, logs["qdot"][k])
        switch_context.SetDiscreteState(0, logs["u"][k])
        worst = max(worst, float(np.max(balance.sole.h(weld_reaction_zmp(plant, plant_context)))))
    assert worst <= 1e-9
