"""Baselines behind the EDMP API: the unit-quaternion DMPs of Ude et al. 2014 and Koutras & Doulgeri, and EDMP
as published (the paper's equations as written, :mod:`edmps_drake.baselines.published`)."""

from .model import KoutrasQuaternionDMP, UdeQuaternionDMP
from .orientation import KoutrasOrientation, UdeOrientation
from .published import PublishedEDMP

__all__ = ["KoutrasOrientation", "KoutrasQuaternionDMP", "PublishedEDMP", "UdeOrientation", "UdeQuaternionDMP"]
