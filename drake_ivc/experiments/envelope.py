"""Beyond the thesis, and what it implies: the 7-DOF robot's push envelope,
the largest impulse survived per direction against the LIP ankle bound."""

from __future__ import annotations

from pathlib import Path

from drake_ivc.experiments import robot_registry
from drake_ivc.experiments.experiment import Experiment
from drake_ivc.experiments.sweeps import PushEnvelope, push_envelope
from drake_ivc.report.claims import Claim, median_ratio
from drake_ivc.report.figures import push_envelope_figure

ROBOT = robot_registry.get("seven_dof")


def compute(*, directions: int, tolerance_Ns: float, store, workers=None) -> PushEnvelope:
    return PushEnvelope(
        **push_envelope(
            robot=ROBOT.name, directions=directions, tol=tolerance_Ns, store=store,
            workers=workers,
        )
    )  # fmt: skip


def along(values: list, theta_deg: list, angle: float):
    """The value at direction ``angle`` (deg), None where it was not run."""
    return values[theta_deg.index(angle)] if angle in theta_deg else None


def claims(env: PushEnvelope, needed) -> list[Claim]:
    theta = env.theta_deg
    jx = along(env.invariance_Ns, theta, 0.0)
    consistent = jx is not None and 2.6 <= jx < 3.0
    return [
        Claim(
            "4.2",
            "Implied by the thesis: the largest x-push survived with invariance control lies "
            "in [2.6, 3.0) N·s (2.6 survived, 3.0 collapses).",
            {
                "x: survived, invariance (N·s)": jx,
                "x: ZMP inside, nominal (N·s)": along(env.nominal_zmp_inside_Ns, theta, 0.0),
                "y: survived, invariance (N·s)": along(env.invariance_Ns, theta, 90.0),
                "y: ZMP inside, nominal (N·s)": along(env.nominal_zmp_inside_Ns, theta, 90.0),
                "-x: survived, invariance (N·s)": along(env.invariance_Ns, theta, 180.0),
                "bisection tolerance (N·s)": env.tolerance_Ns,
            },
            ["fig/fig_push_envelope.png"],
            "reproduced" if consistent else "differs",
            "push at the torso point at t = 1 s, 10 ms pulse; bisection over [0, "
            f"{env.upper_limit_Ns}] N·s per direction",
        ),
        Claim(
            "beyond",
            "Push envelope: impulse survived per direction against the linear-inverted-"
            "pendulum ankle bound m·ω·d(θ).",
            {
                "directions": len(theta),
                "invariance / LIP bound, median": median_ratio(env.invariance_Ns, env.lip_bound_Ns),
                "sweep wall time (s)": env.wall_s,
            },
            ["fig/fig_push_envelope.png"],
            "new",
        ),
    ]


def draw(env: PushEnvelope, path) -> None:
    push_envelope_figure(
        env.theta_deg, env.invariance_Ns, env.nominal_zmp_inside_Ns, env.lip_bound_Ns, path
    )


EXPERIMENT = Experiment(
    name="envelope",
    scenarios=("seven_dof_strong_push",),
    settings=lambda preset, needed: {
        "directions": ROBOT.preset(preset).push_directions,
        "tolerance_Ns": ROBOT.preset(preset).push_tolerance_Ns,
    },
    compute=compute,
    result=PushEnvelope,
    claims=claims,
    figures=lambda env, runs, folder: draw(env, Path(folder) / "fig_push_envelope.png"),
    sweeps=True,
)
