"""Axis transformation systems on S²: one interface, three variants."""
from __future__ import annotations

from .._validation import AXIS_SYSTEMS
from .axis_polar import PolarAxisSystem
from .axis_tangent import TangentAxisSystem


def make_axis_system(kind: str, **params):
    """The axis system ``"tangent"`` (default), ``"polar"`` or ``"paper"`` with the given parameters."""
    if kind == "tangent":
        return TangentAxisSystem(**params)
    # Only the tangent system takes the end-velocity choice (the polar one keeps its radial default).
    params.pop("end_velocity", None)
    params.pop("shift_profile", None)
    if kind == "polar":
        return PolarAxisSystem(**params)
    if kind == "paper":
        from .axis_paper import PaperAxisSystem
        return PaperAxisSystem(**params)
    raise ValueError(f"axis_system must be one of {AXIS_SYSTEMS}; got {kind!r}")
