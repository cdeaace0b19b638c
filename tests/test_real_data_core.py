"""The core on real data: LASA shapes on S² and Riemannian-LASA unit quaternions."""

import unittest
import warnings

import numpy as np

from edmps_drake.datasets import LASA_S2_SHAPES, RLASA_UQ_SHAPES, load_lasa_s2, load_rlasa_uq
from edmps_drake.dmp import EDMP, GeneralizationWarning, make_axis_system
from edmps_drake.math import quaternion as quat
from edmps_drake.math import sphere
from edmps_drake.metrics import pearson


def _or_skip(loader, *args):
    try:
        return loader(*args)
    except FileNotFoundError as error:
        raise unittest.SkipTest(str(error))


class LasaSphereTest(unittest.TestCase):
    def test_polar_axis_system_reproduces_every_shape(self):
        for shape in LASA_S2_SHAPES:
            t, demos = _or_skip(load_lasa_s2, shape)
            with self.subTest(shape=shape):
                axes = demos[0]
                system = make_axis_system("polar").fit(t, axes)
                out = system.rollout(axes[:1], axes[-1:], t[-1], t[1], len(t))[0]
                error = np.degrees(sphere.geodesic_distance(out, axes))
                self.assertLess(error.max(), 0.5)

    def test_generalizes_to_other_demos_start_and_goal(self):
        t, demos = _or_skip(load_lasa_s2, "CShape")
        system = make_axis_system("polar").fit(t, demos[0])
        other = demos[1]
        out = system.rollout(other[:1], other[-1:], t[-1], t[1], len(t))[0]
        self.assertLess(sphere.geodesic_distance(out[0], other[0]), 1e-9)
        self.assertLess(np.degrees(sphere.geodesic_distance(out[-1], other[-1])), 0.5)
        # Another demonstration of the same letter has the same shape: every coordinate
        # correlates above 0.95 with the generalization (measured 0.965-0.988).
        self.assertGreater(pearson(out, other).min(), 0.95)


class RiemannianLasaTest(unittest.TestCase):
    def test_quaternion_demos_reproduce(self):
        # Every demo ends at the identity (θ = 0 in the world frame, where the axis is
        # undefined), most while still moving: the default reference frame and end velocity
        # handle both (the fit warns about the overshoot after τ, tested synthetically).
        for shape in RLASA_UQ_SHAPES:
            for demo in _or_skip(load_rlasa_uq, shape):
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore", GeneralizationWarning)
                    out = EDMP().fit(demo).generalize()
                with self.subTest(shape=shape):
                    error = np.degrees(quat.angular_distance(out.quaternion, demo.quaternion))
                    self.assertLess(error.max(), 1.0)
                    self.assertLess(error[-1], 0.05)


class DatasetArgumentTest(unittest.TestCase):
    def test_unknown_shapes_and_bad_durations_raise_before_reading(self):
        with self.assertRaisesRegex(ValueError, "shape must be one of"):
            load_rlasa_uq("Line")  # on S² only, no quaternion file
        with self.assertRaisesRegex(ValueError, "shape must be one of"):
            load_lasa_s2("Nope")
        with self.assertRaisesRegex(ValueError, "duration must be a finite positive"):
            load_lasa_s2("CShape", duration=-1.0)


if __name__ == "__main__":
    unittest.main()
