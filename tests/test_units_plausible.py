"""Millimetres labelled as metres are caught on load, with the unit that fits (issue 18, item 7)."""

import tempfile
import unittest
from pathlib import Path

import numpy as np

from cli_runner import run
from edmps_drake.mocap import MarkerTrajectories, load_c3d, load_pose_file, load_vicon_csv, save_c3d, save_pose_file
from edmps_drake.mocap.files import load_demonstration_file
from edmps_drake.reference import reference_demonstration
from edmps_drake.trajectory import PoseTrajectory
from mocap_shared_data import vicon_file


class PoseFileUnitsTest(unittest.TestCase):
    def setUp(self):
        self._tmp = tempfile.TemporaryDirectory()
        self.dir = Path(self._tmp.name)
        self.demo = reference_demonstration()

    def tearDown(self):
        self._tmp.cleanup()

    def saved(self, name, factor=1.0, time_factor=1.0):
        path = self.dir / name
        save_pose_file(
            path, PoseTrajectory(self.demo.t * time_factor, self.demo.position * factor, self.demo.quaternion)
        )
        return path

    def test_millimetres_labelled_as_metres_are_named(self):
        for suffix in (".csv", ".npz"):
            with self.subTest(suffix=suffix):
                path = self.saved(f"mm{suffix}", 1000.0)
                with self.assertRaisesRegex(
                    ValueError,
                    rf"mm{suffix}: the positions span 450 m .*look like "
                    r"millimetres; pass units='mm'",
                ):
                    load_pose_file(path)
                np.testing.assert_allclose(
                    load_pose_file(path, units="mm").position, self.demo.position, rtol=1e-12, atol=1e-15
                )

    def test_centimetres_are_told_apart_from_millimetres(self):
        with self.assertRaisesRegex(ValueError, "look like centimetres; pass units='cm'"):
            load_pose_file(self.saved("cm.csv", 100.0))

    def test_times_in_milliseconds_are_named_by_the_speed(self):
        with self.assertRaisesRegex(ValueError, r"move at .* m/s .*or the times are not in seconds"):
            load_pose_file(self.saved("fast.csv", time_factor=1e-3))

    def test_metres_load_unchanged_and_a_bad_unit_is_named(self):
        np.testing.assert_array_equal(load_pose_file(self.saved("m.csv")).position, self.demo.position)
        with self.assertRaisesRegex(ValueError, r"units must be one of \['cm', 'm', 'mm'\]; got 'inch'"):
            load_pose_file(self.saved("m2.csv"), units="inch")

    def test_the_cli_gives_the_hint_in_one_line_before_learning(self):
        code, _, err = run("learn", str(self.saved("mm.csv", 1000.0)), "--out", str(self.dir / "s.npz"))
        self.assertEqual(code, 2, err)
        self.assertEqual(len(err.strip().splitlines()), 1, err)
        self.assertIn("--units mm", err)
        self.assertFalse((self.dir / "s.npz").exists())


class MarkerFileUnitsTest(unittest.TestCase):
    def setUp(self):
        self._tmp = tempfile.TemporaryDirectory()
        self.dir = Path(self._tmp.name)

    def tearDown(self):
        self._tmp.cleanup()

    def test_a_vicon_units_line_saying_m_for_millimetres(self):
        source = vicon_file("ADL001DR1.csv")
        lines = source.read_text(encoding="utf-8-sig").split("\n")
        lines[4] = lines[4].replace("mm", "m")
        edited = self.dir / "ADL001DR1_m.csv"
        edited.write_text("\n".join(lines))
        with self.assertRaisesRegex(
            ValueError,
            r"ADL001DR1_m.csv: the positions span .* m when read as 'm'.*"
            r"millimetres; pass units='mm'",
        ):
            load_demonstration_file(edited)
        original = load_vicon_csv(source)
        np.testing.assert_array_equal(load_demonstration_file(edited, units="mm").data, original.data)

    def test_a_c3d_in_millimetres_labelled_m(self):
        t = np.arange(200) / 100.0
        path_m = np.stack([0.3 * np.sin(t), 0.2 * t, 0.1 + 0 * t], axis=1)[:, None, :]  # a plausible reach, m
        markers = MarkerTrajectories(t, ["S:A"], path_m * 1000.0, first_frame=1)
        save_c3d(self.dir / "mm.c3d", markers)
        with self.assertRaisesRegex(ValueError, "mm.c3d: .*millimetres; pass units='mm'"):
            load_c3d(self.dir / "mm.c3d")
        np.testing.assert_allclose(load_c3d(self.dir / "mm.c3d", units="mm").data, path_m, atol=1e-6)


if __name__ == "__main__":
    unittest.main()
