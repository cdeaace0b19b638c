"""Dynamic movement primitives: canonical system, transformation systems, EDMP."""
from .axis import AXIS_SYSTEMS, make_axis_system
from .axis_polar import PolarAxisSystem
from .axis_tangent import TangentAxisSystem
from .edmp import EDMP
from .quality import GeneralizationQuality, GeneralizationWarning
from .stepper import AxisStepper, CartesianStepper, EDMPStepper, GoalGeometry, StepOutput
from .transformation import TransformationSystem

__all__ = ["AXIS_SYSTEMS", "AxisStepper", "CartesianStepper", "EDMP", "EDMPStepper", "GeneralizationQuality",
           "GeneralizationWarning", "GoalGeometry", "PolarAxisSystem", "StepOutput", "TangentAxisSystem",
           "TransformationSystem", "make_axis_system"]
