"""Beyond the thesis: how close the controllers come to the limit of balance
(docs/method.md §13). The 2-DOF kernel on three slices against nominal
control, Algorithm 2 and the capture mode; per model a push table (the LIP
and LIP-plus-flywheel bounds, the kernel, Algorithm 2, capture); and the
thesis's 2.3 N·s lateral push on the 7-DOF robot revisited."""

from __future__ import annotations

from drake_ivc.batch.runner import run_scenarios, run_tasks
from drake_ivc.experiments import registry, robot_registry
from drake_ivc.limit.jobs import job_task
from drake_ivc.limit.kernel import limit_basin, limit_push
from drake_ivc.scenario import scenario_to_data


def _thesis_push(store, workers) -> dict:
    """The kernel's answer at the thesis's push, and each controller on the
    scenario as it is."""
    spec = registry.LIMIT_THESIS_PUSH
    variant, push = robot_registry.LIMIT_PUSHES[spec["model"]]
    scenario = variant.build()
    job = {"kind": "push", "push": push, "angle_deg": spec["angle_deg"],
           "impulse_Ns": spec["impulse_Ns"]}  # fmt: skip
    (kernel,) = run_tasks(
        [job_task(scenario_to_data(scenario), job)], store=store, workers=1,
        description="kernel at the thesis's push",
    )  # fmt: skip
    runs = run_scenarios(
        [variant.build({"controller.mode": m}) for m in registry.LIMIT_MODES],
        store=store, workers=workers, description="controllers at the thesis's push",
    )  # fmt: skip
    return {
        **spec,
        "scenario": scenario.name,
        "kernel": kernel,
        "controllers": {
            m: {k: s[k] for k in ("outcome", "fall_reason", "fall_time_s")}
            for m, s in zip(registry.LIMIT_MODES, runs, strict=True)
        },
    }


def how_close(*, grid: int, angles_deg: dict, tolerance_Ns: dict, store, workers=None) -> dict:
    """The numbers of the report's section "How close to the limit"."""
    numbers = {
        "basin": limit_basin(
            robot_registry.get("two_dof").limit_basin.build(),
            grid=grid,
            store=store / "basin",
            workers=workers,
        ),  # fmt: skip
        "pushes": {},
    }
    for model, (variant, push) in robot_registry.LIMIT_PUSHES.items():
        angles = angles_deg.get(model) or ()
        if not angles:
            continue
        numbers["pushes"][model] = limit_push(
            variant.build(), angles_deg=angles, push=push, modes=registry.LIMIT_MODES,
            tol=tolerance_Ns[model], store=store / model, workers=workers,
        )  # fmt: skip
    numbers["thesis_push"] = _thesis_push(store / "thesis_push", workers)
    return numbers
