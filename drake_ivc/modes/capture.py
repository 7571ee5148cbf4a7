"""``capture``: the QP filter plus a soft capture-point barrier row per
sole edge (docs/method.md §12)."""

from drake_ivc.modes import ControllerMode, ModeStyle
from drake_ivc.modes.qp import FilterOptions

MODE = ControllerMode(
    name="capture",
    description="the QP filter plus soft capture-point barrier rows",
    filter="capture",
    options=FilterOptions,
    compared_with_kernel=True,
    warm_start_rank=0,
    style=ModeStyle(colour="tab:green", label="capture"),
)
