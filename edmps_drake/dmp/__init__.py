"""Dynamic movement primitives: canonical system, transformation systems, EDMP."""
from .axis import AXIS_SYSTEMS, make_axis_system
from .axis_polar import PolarAxisSystem
from .axis_tangent import TangentAxisSystem
from .edmp import EDMP
from .fit_diagnostics import FitDiagnostics
from .quality import GeneralizationQuality, GeneralizationWarning
from .timing import TimingWarning
from .stepper import AxisStepper, CartesianStepper, EDMPStepper, GoalGeometry, StepOutput
from .transformation import TransformationSystem

__all__ = ["AXIS_SYSTEMS", "AxisStepper", "CartesianStepper", "EDMP", "EDMPStepper", "FitDiagnostics", "GeneralizationQuality",
           "GeneralizationWarning", "GoalGeometry", "PolarAxisSystem", "StepOutput", "TangentAxisSystem",
           "TimingWarning", "TransformationSystem", "make_axis_system"]
