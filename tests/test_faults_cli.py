"""Command lines with user errors: one line on stderr, exit code 2, checked before any work (issue 8)."""

import tempfile
import unittest
from pathlib import Path
from unittest import mock

from cli_runner import run


def unwritable_folder() -> str | None:
    """A folder this process cannot write in, or None (as root only a read-only file system is)."""
    for candidate in ("/sys", "/proc"):
        try:
            with tempfile.TemporaryFile(dir=candidate):
                pass
        except OSError:
            return candidate
    return None


class OutPathTest(unittest.TestCase):
    def setUp(self):
        self._tmp = tempfile.TemporaryDirectory()
        self.dir = Path(self._tmp.name)
        self.file = self.dir / "a_file"
        self.file.write_text("x")

    def tearDown(self):
        self._tmp.cleanup()

    def assertUserError(self, argv, message):
        # The work must not start: patch it to fail loudly if it does.
        with (
            mock.patch("edmps_drake.demo.run_reference_demo", side_effect=AssertionError("work started")),
            mock.patch("edmps_drake.pickup.run_pickup_scenario", side_effect=AssertionError("work started")),
            mock.patch("edmps_drake.learning.learn_from_demonstrations", side_effect=AssertionError("work started")),
        ):
            code, out, err = run(*argv)
        self.assertEqual(code, 2, err)
        self.assertRegex(err, message)
        self.assertEqual(len(err.strip().splitlines()), 1, err)
        self.assertNotIn("Traceback", err)

    def test_folder_outputs(self):
        for command in ("demo", "pickup"):
            with self.subTest(command=command, case="existing file"):
                self.assertUserError([command, "--out", str(self.file)], "is an existing file, but a folder is wanted")
            with self.subTest(command=command, case="under a file"):
                self.assertUserError([command, "--out", str(self.file / "sub")], "which is a file, not a folder")
        (self.dir / "report.json").mkdir()
        self.assertUserError(["pickup", "--out", str(self.dir)], "report.json is a folder, but the file")

    def test_file_output_of_learn(self):
        self.assertUserError(["learn", "synthetic", "--out", str(self.dir)], "is a folder, but a file is wanted")
        self.assertUserError(
            ["learn", "synthetic", "--out", str(self.file / "skill.npz")], "is an existing file, but a folder is wanted"
        )

    def test_unwritable_folder(self):
        folder = unwritable_folder()
        if folder is None:
            self.skipTest("no unwritable folder on this machine")
        self.assertUserError(["learn", "synthetic", "--out", f"{folder}/skill.npz"], "cannot (write in|create)")
        self.assertUserError(["demo", "--out", f"{folder}/out"], "cannot (write in|create)")

    def test_a_missing_output_folder_is_created_and_written(self):
        target = self.dir / "new" / "deeper" / "skill.npz"
        code, _, err = run("learn", "synthetic", "--n-synthetic", "2", "--out", str(target))
        self.assertEqual(code, 0, err)
        self.assertTrue(target.is_file())


class InputErrorTest(unittest.TestCase):
    def test_damaged_inputs_and_bad_numbers_are_one_line(self):
        with tempfile.TemporaryDirectory() as folder:
            bad = Path(folder) / "bad.npz"
            bad.write_bytes(b"PK\x03\x04 truncated")
            semicolons = Path(folder) / "semi.csv"
            semicolons.write_text("Trajectories\n100\n;;S:A;;\nFrame;Sub Frame;X;Y;Z\n;;mm;mm;mm\n1;0;1;2;3\n")
            cases = [
                (["learn", str(bad), "--out", f"{folder}/s.npz"], "bad.npz is not a readable pose file"),
                (["learn", str(semicolons), "--out", f"{folder}/s.npz"], "separated by semicolons"),
                (["learn", "synthetic", "--n-basis", "1", "--out", f"{folder}/s.npz"], "--n-basis must be"),
            ]
            for argv, message in cases:
                with self.subTest(argv=argv[1]):
                    code, _, err = run(*argv)
                    self.assertEqual(code, 2, err)
                    self.assertRegex(err, message)
                    self.assertEqual(len(err.strip().splitlines()), 1, err)

    def test_multi_line_messages_are_joined(self):
        with mock.patch("edmps_drake.demo.run_reference_demo", side_effect=ValueError("first\nsecond")):
            code, _, err = run("demo")
        self.assertEqual((code, err.strip()), (2, "edmps-drake demo: error: first second"))

    def test_path_errors_of_the_operating_system_are_user_errors(self):
        with mock.patch(
            "edmps_drake.demo.run_reference_demo", side_effect=IsADirectoryError(21, "Is a directory", "x")
        ):
            code, _, err = run("demo")
        self.assertEqual(code, 2)
        self.assertIn("Is a directory", err)

    def test_a_bug_still_shows_its_traceback(self):
        with mock.patch("edmps_drake.demo.run_reference_demo", side_effect=ZeroDivisionError("bug")):
            with self.assertRaises(ZeroDivisionError):
                run("demo")


if __name__ == "__main__":
    unittest.main()
