"""Manifold math: unit quaternions, the sphere S², frames from noisy axes."""

from . import frames, quaternion, sphere
from .frames import gram_schmidt

__all__ = ["frames", "quaternion", "sphere", "gram_schmidt"]
