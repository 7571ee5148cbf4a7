"""``invariance``: the thesis's Algorithm 2, the default (docs/method.md §5)."""

from drake_ivc.modes import ControllerMode, ModeStyle

MODE = ControllerMode(
    name="invariance",
    description="Algorithm 2: line, second line, then corner (the thesis's method)",
    filter="invariance",
    compared_with_kernel=True,
    warm_start_rank=1,
    style=ModeStyle(colour="tab:blue", label="Algorithm 2"),
)
