"""Baselines behind the EDMP API: the unit-quaternion DMPs of Ude et al. 2014 and Koutras & Doulgeri."""
from .model import KoutrasQuaternionDMP, UdeQuaternionDMP
from .orientation import KoutrasOrientation, UdeOrientation

__all__ = ["KoutrasOrientation", "KoutrasQuaternionDMP", "UdeOrientation", "UdeQuaternionDMP"]
