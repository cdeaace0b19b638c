"""The canonical system as the clock of a sequence of movements (the pick-up's stages): one τ and one α_e per
movement, and the movement its phase belongs to."""

import unittest

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.systems.analysis import Simulator

from edmps_drake.systems.edmp.canonical_system import CanonicalSystem

DT = 0.01


class CanonicalMovementsTest(unittest.TestCase):
    def setUp(self):
        # Movement 0: τ 2 s, no coupling; movement 1: τ 0.5 s, α_e 2500 /m².
        self.canonical = CanonicalSystem([2.0, 0.5], DT, error_gain=[0.0, 2500.0])
        self.simulator = Simulator(self.canonical)
        self.context = self.simulator.get_mutable_context()
        self.fix("movement", [0.0])
        self.fix("desired_pose", AbstractValue.Make(RigidTransform([0.5, 0.0, 0.3])))
        self.fix("measured_pose", AbstractValue.Make(RigidTransform([0.5, 0.02, 0.3])))  # 2 cm off

    def fix(self, name, value):
        self.canonical.GetInputPort(name).FixValue(self.context, value)

    def phase(self):
        return self.canonical.get_phase_output_port().Eval(self.context)[0]

    def test_each_movement_runs_on_its_own_tau_and_gain(self):
        self.assertEqual(self.canonical.GetOutputPort("movement").Eval(self.context)[0], -1.0)
        self.simulator.AdvanceTo(0.5 + 0.5 * DT)  # updates at 0, ..., 0.5: the phase of t = 0.51
        self.assertEqual(self.canonical.GetOutputPort("movement").Eval(self.context)[0], 0.0)
        # Movement 0 ignores the 2 cm error (α_e = 0).
        self.assertAlmostEqual(self.phase(), np.exp(-4.0 * 0.51 / 2.0), places=12)
        self.fix("movement", [1.0])
        start = self.context.get_time()
        self.simulator.AdvanceTo(start + 0.3)
        self.assertEqual(self.canonical.GetOutputPort("movement").Eval(self.context)[0], 1.0)
        # Movement 1 restarts at s = 1 (its first step without coupling), then runs at half speed
        # (2500 /m² x (2 cm)² = 1) on its own τ of 0.5 s.
        steps = 30
        expected = np.exp(-4.0 / 0.5 * DT * (1 + (steps - 1) / 2.0))
        self.assertAlmostEqual(self.phase(), expected, places=9)
        self.assertEqual(self.canonical.error_gain_of(1), 2500.0)
        self.assertEqual(self.canonical.tau_of(5), 0.5)  # the last one after the list

    def test_rejects_a_negative_gain_in_the_list(self):
        with self.assertRaisesRegex(ValueError, "error_gain"):
            CanonicalSystem([1.0, 1.0], DT, error_gain=[0.0, -1.0])


if __name__ == "__main__":
    unittest.main()
