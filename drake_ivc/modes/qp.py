"""``qp``: every edge at once, an exact active-set QP (docs/method.md §6)."""

from drake_ivc.modes import ControllerMode, ModeStyle

MODE = ControllerMode(
    name="qp",
    description="the QP filter: every edge, the load, the torque and friction rows at once",
    filter="qp",
    style=ModeStyle(colour="tab:purple", label="qp"),
)
