"""Dynamic movement primitives: canonical system, transformation systems, EDMP."""
from .axis import AXIS_SYSTEMS, make_axis_system
from .axis_polar import PolarAxisSystem
from .axis_tangent import TangentAxisSystem
from .edmp import EDMP
from .quality import ExcessiveSpeedWarning, GeneralizationQuality, GeneralizationWarning, MissedGoalWarning
from .stepper import AxisStepper, CartesianStepper, EDMPStepper, GoalGeometry, StepOutput
from .transformation import TransformationSystem

__all__ = ["AXIS_SYSTEMS", "AxisStepper", "CartesianStepper", "EDMP", "EDMPStepper", "ExcessiveSpeedWarning",
           "GeneralizationQuality", "GeneralizationWarning", "GoalGeometry", "MissedGoalWarning", "PolarAxisSystem",
           "StepOutput", "TangentAxisSystem", "TransformationSystem", "make_axis_system"]
