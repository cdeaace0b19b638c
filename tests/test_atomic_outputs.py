"""Atomic outputs (issue 18, item 1): a write that fails part-way leaves the previous file readable and
unchanged, and a run folder's files are swapped in together."""

import errno
import os
import subprocess
import sys
import tempfile
import textwrap
import unittest
from pathlib import Path
from unittest import mock

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

import hypothesis_profile  # noqa: F401 - the seeded, bounded profile
from edmps_drake import _atomic, _npz
from edmps_drake._npz import read_npz, write_npz
from edmps_drake.pickup.run import PickupReport, write_outputs

ROOT = Path(__file__).resolve().parents[1]


def _disk_full_after(n_bytes):
    """A stand-in for np.savez that writes ``n_bytes`` of an archive, then fails as a full disk does."""

    def savez(stream, **arrays):
        stream.write(b"PK\x03\x04" + b"\0" * n_bytes)
        raise OSError(errno.ENOSPC, "No space left on device")

    return savez


class AtomicNpzTest(unittest.TestCase):
    def setUp(self):
        self._tmp = tempfile.TemporaryDirectory()
        self.folder = Path(self._tmp.name)
        self.path = self.folder / "skill.npz"
        write_npz(self.path, {"a": np.arange(5.0)})
        self.before = self.path.read_bytes()

    def tearDown(self):
        self._tmp.cleanup()

    def assertPreviousIntact(self):
        self.assertEqual(self.path.read_bytes(), self.before)
        np.testing.assert_array_equal(read_npz(self.path, "test", "write_npz")["a"], np.arange(5.0))
        self.assertEqual(sorted(p.name for p in self.folder.iterdir()), ["skill.npz"], "a temporary file was left")

    def test_a_write_failing_part_way_leaves_the_previous_file(self):
        with mock.patch.object(_npz.np, "savez", _disk_full_after(4096)):
            with self.assertRaises(OSError):
                write_npz(self.path, {"a": np.zeros(10)})
        self.assertPreviousIntact()

    def test_ctrl_c_during_the_write_leaves_the_previous_file(self):
        def interrupted(stream, **arrays):
            stream.write(b"PK partial")
            raise KeyboardInterrupt

        with mock.patch.object(_npz.np, "savez", interrupted):
            with self.assertRaises(KeyboardInterrupt):
                write_npz(self.path, {"a": np.zeros(10)})
        self.assertPreviousIntact()

    def test_a_file_size_limit_in_a_subprocess_leaves_the_previous_file(self):
        # ulimit -f: the kernel refuses the write past the limit (EFBIG, SIGXFSZ ignored), as a full disk would.
        script = textwrap.dedent(f"""
            import resource, signal
            import numpy as np
            from edmps_drake._npz import write_npz
            signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
            resource.setrlimit(resource.RLIMIT_FSIZE, (64 * 1024, 64 * 1024))
            write_npz({str(self.path)!r}, {{"a": np.random.default_rng(0).random(100_000)}})
        """)
        result = subprocess.run(
            [sys.executable, "-c", script], capture_output=True, text=True, env={**os.environ, "PYTHONPATH": str(ROOT)}
        )
        self.assertNotEqual(result.returncode, 0, "the write past the limit should have failed")
        self.assertIn("File too large", result.stderr)
        self.assertPreviousIntact()

    def test_a_successful_write_replaces_the_file_and_keeps_its_mode(self):
        os.chmod(self.path, 0o640)
        write_npz(self.path, {"a": np.ones(3)})
        np.testing.assert_array_equal(read_npz(self.path, "test", "write_npz")["a"], np.ones(3))
        self.assertEqual(self.path.stat().st_mode & 0o777, 0o640)

    def test_a_new_file_gets_the_umask_mode_not_mkstemps_0600(self):
        umask = os.umask(0o022)
        try:
            _atomic.write_text(self.folder / "new.txt", "x")
        finally:
            os.umask(umask)
        self.assertEqual((self.folder / "new.txt").stat().st_mode & 0o777, 0o644)


class AtomicProperties(unittest.TestCase):
    @given(
        old=st.binary(max_size=4096),
        new=st.binary(max_size=4096),
        fail_at=st.integers(0, 4096),
        error=st.sampled_from([OSError(errno.ENOSPC, "No space left on device"), KeyboardInterrupt(), MemoryError()]),
    )
    def test_a_write_is_all_or_nothing(self, old, new, fail_at, error):
        """Whatever was written before the failure, the file holds exactly the old bytes, or (no failure)
        exactly the new ones, and no temporary file stays."""
        with tempfile.TemporaryDirectory() as folder:
            path = Path(folder) / "out.bin"
            path.write_bytes(old)
            fails = fail_at < len(new)
            try:
                with _atomic.atomic_open(path, binary=True) as stream:
                    stream.write(new[:fail_at])
                    if fails:
                        raise error
                    stream.write(new[fail_at:])
            except (OSError, KeyboardInterrupt, MemoryError):
                self.assertTrue(fails)
            self.assertEqual(path.read_bytes(), old if fails else new)
            self.assertEqual([p.name for p in Path(folder).iterdir()], ["out.bin"])


class ReplaceTogetherTest(unittest.TestCase):
    def setUp(self):
        self._tmp = tempfile.TemporaryDirectory()
        self.folder = Path(self._tmp.name)
        for name in ("report.json", "trajectory.npz", "meshcat.html"):
            (self.folder / name).write_text(f"old {name}")

    def tearDown(self):
        self._tmp.cleanup()

    def contents(self):
        return {p.name: p.read_text() for p in self.folder.iterdir()}

    def test_a_failing_member_leaves_every_old_file(self):
        def fails(stream):
            stream.write("half a page")
            raise OSError(errno.ENOSPC, "No space left on device")

        with self.assertRaises(OSError):
            _atomic.replace_together(
                self.folder,
                {
                    "report.json": lambda s: s.write("new"),
                    "trajectory.npz": lambda s: s.write("new"),
                    "meshcat.html": fails,
                },
            )
        self.assertEqual(self.contents(), {n: f"old {n}" for n in ("report.json", "trajectory.npz", "meshcat.html")})

    def test_a_member_not_produced_is_removed_so_no_old_page_stays(self):
        _atomic.replace_together(
            self.folder,
            {"report.json": lambda s: s.write("new"), "trajectory.npz": lambda s: s.write("new"), "meshcat.html": None},
        )
        self.assertEqual(self.contents(), {"report.json": "new", "trajectory.npz": "new"})


class _Meshcat:
    """What write_outputs uses of a recording Meshcat; ``StaticHtml`` may fail."""

    def __init__(self, html=None, error=None):
        self.html, self.error = html, error

    def StopRecording(self):
        pass

    def PublishRecording(self):
        pass

    def StaticHtml(self):
        if self.error:
            raise self.error
        return self.html


class PickupOutputsTest(unittest.TestCase):
    def setUp(self):
        self._tmp = tempfile.TemporaryDirectory()
        self.folder = Path(self._tmp.name)
        self.report = PickupReport(
            seed=0, demos="synthetic", realtime_factor=1.0, sim_time_s=1.0, wall_time_s=1.0, run={"error": None}
        )

    def tearDown(self):
        self._tmp.cleanup()

    def test_a_failed_page_keeps_the_previous_run_whole(self):
        write_outputs(self.report, self.folder, _Meshcat("<html>first</html>"))
        first = {p.name: p.read_bytes() for p in self.folder.iterdir()}
        self.report.seed = 1
        with self.assertRaises(MemoryError):
            write_outputs(self.report, self.folder, _Meshcat(error=MemoryError()))
        self.assertEqual({p.name: p.read_bytes() for p in self.folder.iterdir()}, first)

    def test_a_run_without_meshcat_removes_the_old_page(self):
        write_outputs(self.report, self.folder, _Meshcat("<html>first</html>"))
        write_outputs(self.report, self.folder, None)
        self.assertEqual(sorted(p.name for p in self.folder.iterdir()), ["report.json"])


if __name__ == "__main__":
    unittest.main()
