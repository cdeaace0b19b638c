"""Marker samples beyond any hand speed are gaps: filled or refused, with the frames named (issue 8)."""

import unittest
import warnings

import numpy as np

from mocap_shared_data import vicon_file

from edmps_drake.mocap import load_vicon_csv, remove_outliers, synthetic_pickup_demonstrations
from edmps_drake.mocap.outliers import outlier_mask
from edmps_drake.mocap.pipeline import MarkerOutlierWarning, demonstration_from_markers


class OutlierTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        synthetic = synthetic_pickup_demonstrations(n_demos=1, seed=0)
        cls.markers, cls.spec = synthetic.markers[0], synthetic.spec
        with warnings.catch_warnings():
            warnings.simplefilter("error", MarkerOutlierWarning)  # the clean recording has none
            cls.clean = demonstration_from_markers(cls.markers, cls.spec)

    def spiked(self, frames, offset=(1000.0, 0.0, 0.0), marker=0):
        data = np.array(self.markers.data)
        column = self.markers.index(self.spec.marker_labels[marker])
        data[frames, column] += offset
        return self.markers.with_data(data), column

    def test_a_one_kilometre_spike_does_not_change_the_reach(self):
        k = self.markers.n_frames // 2
        spiked, _ = self.spiked([k])
        with self.assertWarnsRegex(
            MarkerOutlierWarning,
            rf"hand speed above 10 m/s were treated as gaps: 'SYN:RHAN1' at frame\(s\) "
            rf"{self.markers.frame_number(k)}; they were filled",
        ):
            reach = demonstration_from_markers(spiked, self.spec)
        self.assertEqual(reach.n_samples, self.clean.n_samples)
        self.assertLess(np.abs(reach.position - self.clean.position).max(), 1e-3)
        self.assertLess(np.ptp(reach.position, axis=0).max(), 0.5)

    def test_a_spike_longer_than_a_fillable_gap_is_refused_naming_the_frames(self):
        k = self.markers.n_frames // 2
        spiked, _ = self.spiked(slice(k, k + 3))
        with self.assertRaisesRegex(
            ValueError,
            r"gap of 3 frames.*treated as gaps: 'SYN:RHAN1' at frame\(s\) "
            rf"{self.markers.frame_number(k)}-{self.markers.frame_number(k + 2)}",
        ):
            demonstration_from_markers(spiked, self.spec, max_gap_s=0.02)

    def test_spikes_at_the_ends_are_found(self):
        for k in (0, self.markers.n_frames - 1):
            spiked, column = self.spiked([k], offset=(0.0, 0.0, 5.0))
            cleaned, found = remove_outliers(spiked, self.spec.marker_labels)
            with self.subTest(frame=k):
                self.assertEqual(found, {spiked.labels[column]: [(spiked.frame_number(k),) * 2]})
                self.assertTrue(np.isnan(cleaned.data[k, column]).all())

    def test_fast_but_human_movement_is_kept(self):
        t = np.arange(200) / 100.0
        x = 0.5 * np.sin(2 * np.pi * 1.5 * t)  # peaks at 4.7 m/s
        positions = np.column_stack([x, 0.0 * t, 0.0 * t])
        positions[50] = np.nan
        self.assertFalse(outlier_mask(t, positions).any())
        self.assertTrue(outlier_mask(t, positions, max_speed=1.0).any())

    def test_the_shared_recordings_have_no_outliers(self):
        for name in ("ADL001DR1.csv", "ADL001DR2.csv"):
            markers = load_vicon_csv(vicon_file(name))
            with self.subTest(name=name):
                self.assertEqual(remove_outliers(markers)[1], {})


if __name__ == "__main__":
    unittest.main()
