"""The report's section "Recovery" (experiments/recovery.py): the replay's
stored CoP trace checked against the plant's own contact results, step by
step through the thesis's lateral pulse, by code that shares nothing with
the foot sensor (a sum over the contact points, and a polygon test of its
own)."""

import numpy as np
import pytest
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator

from drake_ivc.diagram import build_diagram
from drake_ivc.experiments import recovery
from drake_ivc.simulation import simulate

# Just past the pulse (3.000 to 3.010 s): the dance and the first push before it.
END_S = 3.012


def _inside_convex(polygon: np.ndarray, p: np.ndarray) -> float:
    """The largest signed distance of p past an edge line of the convex
    polygon (either orientation): <= 0 inside."""
    area = 0.5 * np.sum(polygon[:, 0] * np.roll(polygon[:, 1], -1)
                        - np.roll(polygon[:, 0], -1) * polygon[:, 1])  # fmt: skip
    worst = -np.inf
    for a, b in zip(polygon, np.roll(polygon, -1, axis=0), strict=True):
        edge = (b - a) / np.linalg.norm(b - a)
        # Outward normal: to the right of a counter-clockwise edge.
        normal = np.array([edge[1], -edge[0]]) * np.sign(area)
        worst = max(worst, float(normal @ (p - a)))
    return worst


def _contact_cop(scenario, times):
    """The CoP of the plant's point contacts (Σ p f_z / Σ f_z) after
    advancing to each of ``times``: the forces of the step about to be taken,
    as the logs hold them at that time."""
    balance = build_diagram(scenario)
    simulator = Simulator(balance.diagram)
    ApplySimulatorConfig(scenario.simulator_config, simulator)
    context = simulator.get_mutable_context()
    balance.configure(context, scenario)
    simulator.Initialize()
    plant = balance.sim_plant
    plant_context = plant.GetMyContextFromRoot(context)
    cops = []
    for t in times:
        simulator.AdvanceTo(t)
        results = plant.get_contact_results_output_port().Eval(plant_context)
        points, forces = [], []
        for i in range(results.num_point_pair_contacts()):
            info = results.point_pair_contact_info(i)
            points.append(info.contact_point()[:2])
            forces.append(abs(info.contact_force()[2]))
        assert forces and sum(forces) > 1.0, (t, forces)
        forces = np.array(forces)
        cops.append(forces @ np.array(points) / forces.sum())
    return np.array(cops)


@pytest.fixture(scope="module")
def replay():
    return recovery.replay_of(simulate(recovery.replay_scenario(END_S)))


def test_the_stored_cop_is_the_contacts_own_and_on_the_sole_through_the_pulse(replay):
    t = np.asarray(replay.t)
    pulse = np.flatnonzero((t >= replay.pulse_start_s - 1e-9) & (t < replay.pulse_end_s - 1e-9))
    assert len(pulse) >= 9, t[-5:]
    scenario = recovery.replay_scenario(END_S)
    independent = _contact_cop(scenario, t[pulse])
    stored = np.column_stack([replay.cop_x, replay.cop_y])[pulse]
    gap = np.linalg.norm(independent - stored, axis=1)
    assert gap.max() < 5e-4, gap
    polygon = np.asarray(scenario.robot.sole_polygon, float)
    beyond = [_inside_convex(polygon, p) for p in independent]
    assert max(beyond) <= 1e-6, beyond
    # The stored summary says the same of its own trace, and the foot is flat.
    assert replay.cop_beyond_sole_in_pulse_m <= 1e-6
    assert replay.max_tilt_in_pulse_deg < recovery.FLAT_DEG


def test_the_ground_failure_in_words_names_the_cop_excursion_and_a_failure_before_the_push():
    asked = {
        ("qp", "ground", 0, 0.0): {
            "recoverable": False, "outcome": "balanced", "cop_inside": False, "flat": False,
            "max_foot_tilt_deg": 0.84, "at_rest": True, "failed_before_push": True,
            "max_cop_beyond_sole_m": 4.35e-4,
        },
        ("qp", "ground", 0, 1.0): {"recoverable": True},
    }  # fmt: skip
    text = recovery._failed(asked, "qp", 0)
    assert text.startswith("0.000 N·s: balanced") and "failed before the push" in text
    assert "435.0 µm past an edge" in text and "largest tilt 0.84°" in text
    assert recovery._smallest_failed(asked, "qp", 0) == 0.0
    assert recovery._failed(asked, "capture", 0) == "none failed"
    # The criterion in words says what the run is.
    assert "reference.hold_from_s" in recovery.GROUND_RUN and "43.7 µm" in recovery.GROUND_RUN


def _direction(recover_ground, recover_failed, flat, welded_kernel):
    none = dict.fromkeys(recovery.MODES)
    return recovery.Direction(
        angle_deg=recovery.LATERAL_DEG,
        limit=recovery.LimitAt(
            kernel_Ns=welded_kernel, kernel_finder="optimizer", outer_Ns=None,
            tolerance_Ns=0.1, thesis_push_in=None,
        ),  # fmt: skip
        welded_Ns=none, ground_Ns={**none, "recover": recover_ground},
        capped=dict.fromkeys(recovery.MODES, False),
        ground_failed=dict.fromkeys(recovery.MODES, ""),
        ground_failed_Ns={**none, "recover": recover_failed},
        flat_foot_Ns=flat, flat_foot_unknown_Ns=None if flat is None else flat + 0.07,
    )  # fmt: skip


def test_recover_is_scored_against_both_kernels_and_the_target_against_the_welded_one():
    """The claim scores recover's ground threshold against the welded kernel
    (the issue's target) and against the kernel for a real foot, each its
    own ratio, and never fills in the second when it was not computed."""

    def claim(*directions):
        th = recovery.Thresholds(
            scenario=recovery.SCENARIO, push=recovery.PUSH, upper_Ns=4.6, tolerance_Ns=0.1,
            recover_ground="", recover_welded="", directions=list(directions), wall_s=0.0,
        )  # fmt: skip
        return recovery._thresholds_claim(th)

    scored = claim(_direction(1.76, 1.80, 2.0, 2.73))
    text = scored.numbers[
        "recover's ground threshold / the kernel for a real foot (both certified)"
    ]
    assert text["90°"] == "[1.76, 1.80) / 2.00 N·s: 88.0 % or more"  # 1.76 / 2.0
    welded = scored.numbers["recover's ground threshold (passed, failed) / the welded kernel"]
    assert welded["90°"] == "[1.76, 1.80) N·s: 64.5 % to 65.9 %"  # 1.76 and 1.80 / 2.73
    assert "90 % of the welded kernel in each direction): NOT met" in scored.how
    assert "reaches 88.0 % or more" in scored.how
    unscored = claim(_direction(1.76, 1.80, None, 2.73))
    assert (
        unscored.numbers["recover's ground threshold / the kernel for a real foot (both certified)"]
        == "no kernel for a real foot in this preset"
    )
    assert "real foot" not in unscored.how
