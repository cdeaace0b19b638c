"""Dynamic movement primitives: canonical system, transformation systems, EDMP."""

from .axis import AXIS_SYSTEMS, make_axis_system
from .axis_polar import PolarAxisSystem
from .axis_tangent import TangentAxisSystem
from .edmp import EDMP
from .fit_diagnostics import FitDiagnostics
from .parameters import DMPParameters
from .quality import ExcessiveSpeedWarning, GeneralizationQuality, GeneralizationWarning, MissedGoalWarning
from .stepper import AxisStepper, CartesianStepper, EDMPStepper, GoalGeometry, StepOutput
from .timing import TimingWarning
from .transformation import TransformationSystem

__all__ = [
    "AXIS_SYSTEMS",
    "AxisStepper",
    "CartesianStepper",
    "DMPParameters",
    "EDMP",
    "EDMPStepper",
    "ExcessiveSpeedWarning",
    "FitDiagnostics",
    "GeneralizationQuality",
    "GeneralizationWarning",
    "GoalGeometry",
    "MissedGoalWarning",
    "PolarAxisSystem",
    "StepOutput",
    "TangentAxisSystem",
    "TimingWarning",
    "TransformationSystem",
    "make_axis_system",
]
