"""The shared VICON files for the mocap tests, or a skip with a message when they are absent."""

from __future__ import annotations

import unittest
from pathlib import Path

from edmps_drake.datasets import shared_file


def vicon_file(name: str) -> Path:
    """Path of a file in vicon_ue_adl/, or a unittest skip when the shared data is absent."""
    try:
        return shared_file("vicon_ue_adl", name)
    except FileNotFoundError as error:
        raise unittest.SkipTest(str(error)) from None
