"""The EDMP's rotation-axis system (v on S², stepped in the tangent plane at the goal axis) as a Drake system."""

from __future__ import annotations

import numpy as np

from pydrake.systems.framework import BasicVector

from edmps_drake.systems.edmp.edmp_component import EdmpComponentSystem


class AxisTransformationSystem(EdmpComponentSystem):
    """Steps the axis system of a fitted EDMP (``EDMPStepper.axis``) at the received phase.

    .. pydrake_system::

        name: AxisTransformationSystem
        input_ports:
        - phase
        - phase_rate
        - goal_geometry
        - start_geometry
        - movement (optional)
        output_ports:
        - axis
        - axis_rate
        - axis_acceleration
        - sample_time
        - movement

    - ``axis`` (3): the unit rotation axis v relative to the skill's reference
      orientation; ``axis_rate`` (3) 1/s, tangent to S² at v;
      ``axis_acceleration`` (3) 1/s².

    The core steps the axis as coordinates in the tangent plane at the goal
    axis (exp map back to S², so v never leaves the sphere); a moved goal
    re-expresses the frozen start axis in the new goal's plane. Ports, state
    and timing as :class:`EdmpComponentSystem`.
    """

    def __init__(self, steppers, start, goal):
        """``steppers``: one ``EDMPStepper`` per movement (``edmp_steppers(edmp, dt, duration)``); ``start``,
        ``goal``: the geometry vectors (7), (13) of the default state (see :class:`EdmpComponentSystem`)."""
        EdmpComponentSystem.__init__(self, steppers, start, goal)
        depends = {self._output_cache.ticket()}
        for name, field in (("axis", "axis"), ("axis_rate", "axis_rate"), ("axis_acceleration", "axis_acceleration")):
            self.DeclareVectorOutputPort(name, 3, self._calc(field), prerequisites_of_calc=depends)

    @staticmethod
    def _component(stepper):
        return stepper.axis

    def _initial_state(self, stepper, start: np.ndarray, goal) -> np.ndarray:
        return stepper.axis.initial_state(start[4:7].copy(), goal)

    def _calc(self, field: str):
        def calc(context, output: BasicVector) -> None:
            output.SetFromVector(getattr(self.output_value(context), field))

        return calc
