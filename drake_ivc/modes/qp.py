"""``qp``: every edge at once, an exact active-set QP (docs/method.md §6)."""

from dataclasses import dataclass

from drake_ivc.modes import ControllerMode, ModeStyle


@dataclass
class FilterOptions:
    """The QP filters' options (``controller.options`` of qp and capture)."""

    # 1: the foot's measured contact wrench, against the model's prediction
    # for the last applied u, fed back into the ZMP and wrench rows
    # (docs/method.md §15); 0: the model alone (the runs as before, bit for bit).
    wrench_feedback: float = 0


MODE = ControllerMode(
    name="qp",
    description="the QP filter: every edge, the load, the torque and friction rows at once",
    filter="qp",
    options=FilterOptions,
    style=ModeStyle(colour="tab:purple", label="qp"),
)
