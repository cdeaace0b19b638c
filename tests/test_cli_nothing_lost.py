"""The CLI checks every argument before work and keeps what was done on Ctrl-C (issue 18, items 2, 4, 5)."""

import json
import os
import signal
import socket
import socketserver
import struct
import subprocess
import sys
import tempfile
import threading
import unittest
from http.server import SimpleHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path
from unittest import mock

import msgpack

from cli_runner import run
from edmps_drake._npz import read_npz
from edmps_drake.experiments import scheduler_check

ROOT = Path(__file__).resolve().parents[1]
NO_WORK = (
    "edmps_drake.demo.run_reference_demo",
    "edmps_drake.pickup.run_pickup_scenario",
    "edmps_drake.learning.learn_from_demonstrations",
    "edmps_drake.experiments.run.run_experiments",
)


def run_without_work(*argv):
    """``run(*argv)`` with every command's work patched to fail loudly if it starts."""
    patches = [mock.patch(target, side_effect=AssertionError("work started")) for target in NO_WORK]
    for patch in patches:
        patch.start()
    try:
        return run(*argv)
    finally:
        for patch in patches:
            patch.stop()


class ArgumentsTest(unittest.TestCase):
    def assertOneLineError(self, argv, *needles):
        code, out, err = run_without_work(*argv)
        self.assertEqual(code, 2, err)
        self.assertEqual(len(err.strip().splitlines()), 1, err)
        self.assertNotIn("usage:", err)
        for needle in needles:
            self.assertIn(needle, err)

    def test_duration_must_be_positive_finite_and_bounded(self):
        for value in ("0", "-1", "nan", "inf", "1e4", "abc"):
            with self.subTest(value=value):
                self.assertOneLineError(["pickup", "--duration", value], "--duration", repr(value))
        with self.assertRaisesRegex(AssertionError, "work started"):  # accepted: the work is reached
            run_without_work("pickup", "--duration", "2.5", "--no-meshcat", "--out", tempfile.mkdtemp())

    def test_every_numeric_option_names_itself(self):
        cases = [
            (["pickup", "--seed", "-1"], "--seed"),
            (["learn", "synthetic", "--out", "s.npz", "--seed", "-1"], "--seed"),
            (["pickup", "--push", "abc"], "--push"),
            (["pickup", "--push", "5000@1"], "--push"),
            (["pickup", "--push", "30@-1"], "--push"),
            (["pickup", "--move-target", "3@1"], "--move-target"),
            (["pickup", "--phase-stopping", "-1"], "--phase-stopping"),
            (["learn", "synthetic", "--out", "s.npz", "--n-basis", "1"], "--n-basis"),
            (["learn", "synthetic", "--out", "s.npz", "--n-components", "0"], "--n-components"),
            (["learn", "synthetic", "--out", "s.npz", "--n-synthetic", "1.5"], "--n-synthetic"),
        ]
        for argv, flag in cases:
            with self.subTest(argv=argv):
                self.assertOneLineError(argv, flag)

    def test_argparse_errors_are_one_line_without_the_banner(self):
        self.assertOneLineError(["pickup", "--stiffness", "soft"], "--stiffness")
        self.assertOneLineError(["learn"], "DEMOS")

    def test_a_read_only_output_is_refused_before_work(self):
        with tempfile.TemporaryDirectory() as folder:
            report = Path(folder) / "report.json"
            report.write_text("{}")
            report.chmod(0o444)
            self.assertOneLineError(["pickup", "--out", folder], "report.json is read-only")
            skill = Path(folder) / "skill.npz"
            skill.write_bytes(b"")
            skill.chmod(0o444)
            self.assertOneLineError(["learn", "synthetic", "--out", str(skill)], "skill.npz is read-only")


def _free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


class _Server:
    """A TCP server on 127.0.0.1 in a thread; ``greeting`` bytes are sent on accepting (None: nothing)."""

    def __init__(self, greeting=None, http=False):
        if http:
            self.server = ThreadingHTTPServer(("127.0.0.1", 0), SimpleHTTPRequestHandler)
        else:

            class Greeter(socketserver.BaseRequestHandler):
                def handle(self):
                    if greeting is not None:
                        self.request.sendall(greeting)
                    self.request.recv(1)  # hold the connection until the client closes it

            self.server = socketserver.ThreadingTCPServer(("127.0.0.1", 0), Greeter)
        self.server.daemon_threads = True
        self.address = f"tcp://127.0.0.1:{self.server.server_address[1]}"
        self.thread = threading.Thread(target=self.server.serve_forever, daemon=True)

    def __enter__(self):
        self.thread.start()
        return self

    def __exit__(self, *exc):
        self.server.shutdown()
        self.server.server_close()


def dask_handshake(info=None) -> bytes:
    """Dask's TCP framing of its handshake (distributed.comm.tcp): n | k | sizes | frames."""
    frame = msgpack.packb(info or {"compression": None, "python": [3, 11, 7], "pickle-protocol": 5})
    body = struct.pack("<QQ", 1, len(frame)) + frame
    return struct.pack("<Q", len(body)) + body


class SchedulerTest(unittest.TestCase):
    """Only servers this test starts on the loopback address."""

    def test_a_plain_http_server_is_refused_within_the_timeout(self):
        with _Server(http=True) as server, mock.patch.object(scheduler_check, "DEFAULT_TIMEOUT", 0.5):
            code, _, err = run_without_work("experiments", "--out", tempfile.mkdtemp(), "--scheduler", server.address)
        self.assertEqual(code, 2, err)
        self.assertEqual(len(err.strip().splitlines()), 1, err)
        self.assertIn("sent no Dask handshake", err)

    def test_other_bytes_are_not_read_as_a_frame_length(self):
        for greeting in (b"SSH-2.0-OpenSSH_9.6\r\n", b"\xff" * 8 + b"x" * 32, dask_handshake({"hello": 1})):
            with self.subTest(greeting=greeting[:12]), _Server(greeting) as server:
                with self.assertRaisesRegex(
                    ValueError, "--scheduler .*: no Dask scheduler answers there: .*not a Dask scheduler"
                ):
                    scheduler_check.check_scheduler(server.address, timeout=5.0)

    def test_a_closed_port_is_one_line(self):
        code, _, err = run_without_work(
            "experiments", "--out", tempfile.mkdtemp(), "--scheduler", f"tcp://127.0.0.1:{_free_port()}"
        )
        self.assertEqual(code, 2, err)
        self.assertIn("cannot connect", err)

    def test_a_dask_handshake_passes(self):
        with _Server(dask_handshake()) as server:
            scheduler_check.check_scheduler(server.address, timeout=5.0)

    def test_a_malformed_address_is_refused(self):
        with self.assertRaisesRegex(ValueError, "--scheduler 'tcp://:8786' is not an address"):
            scheduler_check.check_scheduler("tcp://:8786")


class InterruptInProcessTest(unittest.TestCase):
    def test_learn_interrupted_is_one_line_130_and_keeps_the_old_skill(self):
        with tempfile.TemporaryDirectory() as folder:
            skill = Path(folder) / "skill.npz"
            skill.write_bytes(b"previous")
            with mock.patch("edmps_drake.learning.learn_from_demonstrations", side_effect=KeyboardInterrupt):
                code, _, err = run("learn", "synthetic", "--n-synthetic", "2", "--out", str(skill))
            self.assertEqual(code, 130)
            self.assertEqual(len(err.strip().splitlines()), 1, err)
            self.assertIn("interrupted", err)
            self.assertEqual(skill.read_bytes(), b"previous")


class LearnSigintTest(unittest.TestCase):
    """A real SIGINT to ``learn`` while it learns: the child's learning step says so and then waits (on its
    stdin), so the signal is sure to arrive in the middle of the work, without a sleep."""

    CHILD = """
import sys
from unittest import mock
from edmps_drake.cli import main

def learning(*args, **kwargs):
    print("learning", flush=True)
    sys.stdin.readline()          # blocks until the SIGINT arrives
    raise AssertionError("no SIGINT")

with mock.patch("edmps_drake.learning.learn_from_demonstrations", learning):
    sys.exit(main(sys.argv[1:]))
"""

    def test_one_line_130_and_the_old_skill_file_kept(self):
        with tempfile.TemporaryDirectory() as folder:
            skill = Path(folder) / "skill.npz"
            skill.write_bytes(b"the skill of an earlier run")
            child = subprocess.Popen(
                [sys.executable, "-c", self.CHILD, "learn", "synthetic", "--n-synthetic", "2", "--out", str(skill)],
                stdin=subprocess.PIPE,
                stdout=subprocess.PIPE,
                stderr=subprocess.PIPE,
                text=True,
                env={**os.environ, "PYTHONPATH": str(ROOT)},
            )
            try:
                for line in child.stdout:
                    if line.startswith("learning"):
                        child.send_signal(signal.SIGINT)
                        break
                _, err = child.communicate(timeout=120)
            finally:
                if child.poll() is None:
                    child.kill()
            self.assertEqual(child.returncode, 130, err)
            self.assertEqual(len(err.strip().splitlines()), 1, err)
            self.assertIn("edmps-drake learn: interrupted", err)
            self.assertEqual(skill.read_bytes(), b"the skill of an earlier run")


class PickupSigintTest(unittest.TestCase):
    """A real SIGINT to a pick-up subprocess once the first bottle is done (no sleeps: its progress line)."""

    def test_report_and_trajectory_are_kept(self):
        with tempfile.TemporaryDirectory() as folder:
            (Path(folder) / "meshcat.html").write_text("a page of an earlier run")
            child = subprocess.Popen(
                [sys.executable, "-m", "edmps_drake.cli", "pickup", "--no-meshcat", "--out", folder],
                stdout=subprocess.PIPE,
                stderr=subprocess.PIPE,
                text=True,
                env={**os.environ, "PYTHONPATH": str(ROOT)},
            )
            try:
                for line in child.stdout:
                    if " done at " in line:
                        child.send_signal(signal.SIGINT)
                        break
                else:
                    self.fail("no bottle was done: " + child.stderr.read())
                _, err = child.communicate(timeout=300)
            finally:
                if child.poll() is None:
                    child.kill()
            self.assertEqual(child.returncode, 130, err)
            self.assertEqual(len(err.strip().splitlines()), 1, err)
            self.assertNotIn("Traceback", err)
            report = json.loads((Path(folder) / "report.json").read_text())
            self.assertRegex(report["run"]["error"], r"^interrupted at \d+\.\d s simulated")
            self.assertTrue(report["targets"][0]["completed"])
            self.assertFalse(report["targets"][-1]["completed"])
            log = read_npz(Path(folder) / "trajectory.npz", "trajectory", "write_outputs")
            t = log["t"]
            self.assertGreater(t[-1], 1.0)
            self.assertLessEqual(t[-1], report["sim_time_s"] + 1e-9)
            self.assertFalse((Path(folder) / "meshcat.html").exists(), "an old page stayed beside the new report")


if __name__ == "__main__":
    unittest.main()
