"""The one window builder shared by the dataset and the robot runtime (DESIGN.md section 7).

``layout`` fixes the arrays, ``observations`` the time-stamped inputs, ``assembler`` the 10 Hz tick
assembly (online, message by message, and batch over parsed arrays: equal by construction and by
test), ``builder`` the field update and window emission. See docs/windows.md.
"""

from acousticdiffusion.windows.layout import LAYOUT_VERSION, LayoutError, check_layout_version

__all__ = ["LAYOUT_VERSION", "LayoutError", "check_layout_version"]
