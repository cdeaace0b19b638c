"""The EDMP's point-attractor transformation systems (position and rotation angle θ) as a Drake system."""

from __future__ import annotations

import numpy as np

from pydrake.systems.framework import BasicVector

from edmps_drake.systems.edmp.edmp_component import EdmpComponentSystem


class CartesianTransformationSystem(EdmpComponentSystem):
    """Steps the position and θ attractors of a fitted EDMP (``EDMPStepper.cartesian``) at the received phase.

    .. pydrake_system::

        name: CartesianTransformationSystem
        input_ports:
        - phase
        - phase_rate
        - goal_geometry
        - start_geometry
        - movement (optional)
        output_ports:
        - position
        - velocity
        - acceleration
        - angle
        - angle_rate
        - angle_acceleration
        - sample_time
        - movement

    - ``position`` (3) m, ``velocity`` (3) m/s, ``acceleration`` (3) m/s²:
      the desired grasp-frame position, world frame.
    - ``angle`` (1) rad, ``angle_rate`` (1) rad/s, ``angle_acceleration``
      (1) rad/s²: θ of the rotation relative to the skill's reference
      orientation (q = q_ref ⊗ [cos θ/2, sin θ/2 v]).

    Ports, state and timing as :class:`EdmpComponentSystem`: the values are
    those of the state at the sample time; a :class:`PoseAssembler` takes
    them to the context time.
    """

    def __init__(self, steppers, start, goal):
        """``steppers``: one ``EDMPStepper`` per movement (``edmp_steppers(edmp, dt, duration)``); ``start``,
        ``goal``: the geometry vectors (7), (13) of the default state (see :class:`EdmpComponentSystem`)."""
        EdmpComponentSystem.__init__(self, steppers, start, goal)
        depends = {self._output_cache.ticket()}
        for name, size, field in (
            ("position", 3, "position"),
            ("velocity", 3, "velocity"),
            ("acceleration", 3, "acceleration"),
            ("angle", 1, "theta"),
            ("angle_rate", 1, "theta_rate"),
            ("angle_acceleration", 1, "theta_acceleration"),
        ):
            self.DeclareVectorOutputPort(name, size, self._calc(field), prerequisites_of_calc=depends)

    @staticmethod
    def _component(stepper):
        return stepper.cartesian

    def _initial_state(self, stepper, start: np.ndarray, goal) -> np.ndarray:
        return stepper.cartesian.initial_state(start[0:3], float(start[3]), goal)

    def _calc(self, field: str):
        def calc(context, output: BasicVector) -> None:
            output.SetFromVector(np.atleast_1d(getattr(self.output_value(context), field)))

        return calc
