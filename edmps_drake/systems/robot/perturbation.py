"""A push on the hand: a horizontal force applied to a body for a while (ExternallyAppliedSpatialForce)."""

from __future__ import annotations

import numpy as np

from pydrake.common.value import AbstractValue
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import ExternallyAppliedSpatialForce
from pydrake.systems.framework import LeafSystem

from edmps_drake._validation import as_float_array, check_positive


class BodyPush(LeafSystem):
    """Applies the force ``force`` (N, world frame) at a point of a body during [start, start + duration).

    .. pydrake_system::

        name: BodyPush
        output_ports:
        - spatial_forces

    ``spatial_forces`` (AbstractValue[list[ExternallyAppliedSpatialForce]]):
    connect to ``plant.get_applied_spatial_force_input_port()``. Outside the
    interval the list is empty. The force depends on time only.
    """

    def __init__(self, body_index, point_in_body, force, start: float, duration: float = 0.2):
        """Args:
        body_index: BodyIndex of the pushed body.
        point_in_body: p_BoBq_B (3,) m, where the force acts (e.g. the grasp frame origin).
        force: f (3,) N, in world.
        start: when the push begins (s, simulation time), >= 0.
        duration: how long it lasts (s), > 0.
        """
        LeafSystem.__init__(self)
        self._body = body_index
        self._point = as_float_array("point_in_body", point_in_body, (3,), ndim=1).copy()
        self._force = as_float_array("force", force, (3,), ndim=1).copy()
        if not (np.isfinite(start) and start >= 0.0):
            raise ValueError(f"start must be a time >= 0 s; got {start!r}")
        self._start = float(start)
        self._end = self._start + check_positive("duration", duration)
        self.DeclareAbstractOutputPort(
            "spatial_forces",
            lambda: AbstractValue.Make([ExternallyAppliedSpatialForce()]),
            self._calc,
            prerequisites_of_calc={self.time_ticket()},
        )

    @property
    def interval(self) -> tuple[float, float]:
        """(start, end) of the push, s."""
        return self._start, self._end

    def get_spatial_forces_output_port(self):
        return self.GetOutputPort("spatial_forces")

    def _calc(self, context, output) -> None:
        if not self._start <= context.get_time() < self._end:
            output.set_value([])
            return
        push = ExternallyAppliedSpatialForce()
        push.body_index = self._body
        push.p_BoBq_B = self._point
        push.F_Bq_W = SpatialForce(np.zeros(3), self._force)
        output.set_value([push])
