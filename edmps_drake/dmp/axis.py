"""Axis transformation systems on S²: one interface, three variants."""

from __future__ import annotations

from .axis_polar import PolarAxisSystem
from .axis_tangent import TangentAxisSystem
from .parameters import AXIS_SYSTEMS, DMPParameters


def make_axis_system(kind: str, params: DMPParameters | None = None):
    """The axis system ``"tangent"`` (default), ``"polar"`` or ``"paper"`` with the hyper-parameters ``params``.

    Each system reads from ``params`` what it uses (its class says which); None gives α_v = 5 and the defaults.
    """
    if kind == "tangent":
        return TangentAxisSystem(params)
    if kind == "polar":
        return PolarAxisSystem(params)
    if kind == "paper":
        from .axis_paper import PaperAxisSystem

        return PaperAxisSystem(params)
    raise ValueError(f"axis_system must be one of {AXIS_SYSTEMS}; got {kind!r}")
