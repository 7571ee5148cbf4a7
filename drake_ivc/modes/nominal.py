"""``nominal``: u_nom always, no ZMP logic (the negative control)."""

from drake_ivc.modes import ControllerMode, ModeStyle

MODE = ControllerMode(
    name="nominal",
    description="u_nom always: computed torque, blind to the ZMP",
    filter="nominal",
    compared_with_kernel=True,
    style=ModeStyle(colour="tab:gray", label="nominal"),
)
