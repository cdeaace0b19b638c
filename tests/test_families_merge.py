"""The leave-one-out benchmark's scoring (benchmarks/families_merge.py), on hand-made trajectories and folds."""

import sys
import unittest
from pathlib import Path

import numpy as np

from edmps_drake.math import quaternion as quat
from edmps_drake.trajectory import PoseTrajectory

BENCH = Path(__file__).resolve().parents[1] / "benchmarks"


def _families_merge():
    if str(BENCH) not in sys.path:
        sys.path.insert(0, str(BENCH))
    import families_merge

    return families_merge


def line(n: int = 41, duration: float = 2.0, shift=(0.0, 0.0, 0.0), turn: float = 0.0) -> PoseTrajectory:
    t = np.linspace(0.0, duration, n)
    position = np.column_stack([t / duration, np.zeros(n), np.zeros(n)]) + shift
    q = quat.multiply(
        quat.from_rotation_vector(np.array([turn, 0.0, 0.0])),
        quat.from_rotation_vector(np.outer(np.linspace(0.0, 1.0, n), [0.0, 0.0, 1.0])),
    )
    return PoseTrajectory(t, position, q)


class RmsFromTest(unittest.TestCase):
    def test_known_offsets(self):
        fm = _families_merge()
        truth = line()
        (mm, deg), first, second = fm.rms_from(truth, line(shift=(0.0, 0.01, 0.0), turn=np.radians(2.0)))
        self.assertAlmostEqual(mm, 10.0, places=6)
        self.assertAlmostEqual(deg, 2.0, places=4)
        self.assertAlmostEqual(first[0], 10.0, places=6)
        self.assertAlmostEqual(second[1], 2.0, places=4)

    def test_compares_at_equal_time_on_a_finer_rollout(self):
        # A rollout on another grid of the same motion is no error; it is read at the truth's sample times.
        fm = _families_merge()
        (mm, deg), _, _ = fm.rms_from(line(), line(n=401))
        self.assertLess(mm, 1e-9)
        self.assertLess(deg, 1e-6)


class BarsTest(unittest.TestCase):
    def fold(self, skill, mp, tau=(0.0, 0.0), error=""):
        fm = _families_merge()
        f = fm.Fold("f", 0.3, 40.0, tau=tau, error=error)
        if not error:
            f.rms = {"skill": (skill, skill, skill), "mp": (mp, mp, mp)}
        return f

    def test_bars_judge_medians_tau_and_failures(self):
        fm = _families_merge()
        good = [
            self.fold((50.0, 5.0), (100.0, 20.0)),
            self.fold((60.0, 6.0), (40.0, 30.0)),
            self.fold((70.0, 7.0), (90.0, 10.0)),
        ]
        self.assertTrue(all(ok for _, ok, _ in fm.bars(good)))
        # One fold that did not learn, one off the goal at τ, and position medians the other way round.
        bad = good[:2] + [
            self.fold(None, None, error="ValueError: refused"),
            self.fold((200.0, 7.0), (10.0, 10.0), tau=(0.5, 0.0)),
        ]
        verdict = {bar: ok for bar, ok, _ in fm.bars(bad)}
        self.assertFalse(verdict["learns in every fold"])
        self.assertFalse(verdict["at τ <= 0.1 mm, 0.05°"])
        self.assertFalse(verdict["median position RMS <= mp's"])
        self.assertTrue(verdict["median orientation RMS <= mp's"])


if __name__ == "__main__":
    unittest.main()
