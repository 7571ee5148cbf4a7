"""``basic``: the thesis's Algorithm 1 (kept to show its chattering)."""

from drake_ivc.modes import ControllerMode, ModeStyle

MODE = ControllerMode(
    name="basic",
    description="Algorithm 1: the line of the edge the ZMP crossed (chatters at corners)",
    filter="basic",
    style=ModeStyle(colour="tab:orange", label="Algorithm 1"),
)
