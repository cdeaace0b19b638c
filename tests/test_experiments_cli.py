"""``edmps-drake experiments``: stages in order, failures recorded and reported, user errors before any work."""

from __future__ import annotations

import json
import socket
import sys
import tempfile
import types
import unittest
from pathlib import Path
from unittest import mock

from cli_runner import run
from meshcat_browser import chromium_or_skip

from edmps_drake.experiments.run import STAGES, run_experiments
from edmps_drake.experiments.section import Section

try:
    import dask.distributed  # noqa: F401
except ImportError:
    dask = None

PACKAGE = "edmps_drake.experiments"
MODULES = {
    "tables": "tables",
    "figures": "figures",
    "region": "region",
    "library": "library_region",
    "sensitivity": "sensitivity",
    "montecarlo": "montecarlo",
    "pickup": "recording",
}


class FakeEngine:
    closed = False

    def close(self):
        self.closed = True


def fake_stage(key, calls, behaviour=None):
    """A stage module whose run(ctx) writes KEY.csv, records the call and returns a Section (or misbehaves)."""

    def run_stage(ctx):
        calls.append(key)
        if behaviour is not None:
            behaviour(ctx)
        (Path(ctx.out) / f"{key}.csv").write_text("x\n1\n")
        return Section(key, key.title(), text=[f"{key} measured {len(calls)}"], files=[f"{key}.csv"])

    return types.SimpleNamespace(__name__=f"{PACKAGE}.{MODULES[key]}", run=run_stage)


def fake_modules(calls, **behaviours):
    return {f"{PACKAGE}.{MODULES[key]}": fake_stage(key, calls, behaviours.get(key)) for key in STAGES}


def raise_(error):
    def behaviour(ctx):
        raise error

    return behaviour


def refused_address() -> str:
    """A local port where nothing listens."""
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return f"tcp://127.0.0.1:{probe.getsockname()[1]}"


class OrchestratorTest(unittest.TestCase):
    def setUp(self):
        self._tmp = tempfile.TemporaryDirectory()
        self.out = Path(self._tmp.name) / "out"

    def tearDown(self):
        self._tmp.cleanup()

    def summary(self):
        return json.loads((self.out / "summary.json").read_text())

    def test_stages_run_in_the_fixed_order_and_are_summarized(self):
        calls = []
        with mock.patch.dict(sys.modules, fake_modules(calls)):
            code, out, err = run("experiments", "--out", str(self.out), "--stages", "pickup,tables,region")
        self.assertEqual(code, 0, err)
        self.assertEqual(calls, ["tables", "region", "pickup"])
        summary = self.summary()
        self.assertEqual([s["key"] for s in summary["stages"]], ["tables", "region", "pickup"])
        self.assertEqual(summary["stages"][1]["text"], ["region measured 2"])
        self.assertEqual(summary["stages"][2]["files"], ["pickup.csv"])
        self.assertGreaterEqual(summary["total_seconds"], sum(s["seconds"] for s in summary["stages"]))
        page = (self.out / "index.html").read_text()
        self.assertIn('href="region.csv"', page)
        self.assertRegex(out, r"experiments: 3 of 3 stages in \d+\.\d s")

    def test_a_failing_stage_is_reported_and_the_others_keep_their_outputs(self):
        calls = []
        with mock.patch.dict(sys.modules, fake_modules(calls, figures=raise_(RuntimeError("no\nGMM fitted")))):
            code, out, err = run("experiments", "--out", str(self.out))
        self.assertEqual(code, 1, err)
        self.assertEqual(calls, list(STAGES))  # the stages after the failure still ran
        self.assertEqual(err.strip(), "edmps-drake experiments: stage figures failed: RuntimeError: no GMM fitted")
        self.assertTrue((self.out / "tables.csv").is_file())
        failed = [s for s in self.summary()["stages"] if s["failed"]]
        self.assertEqual([(s["key"], s["error"]) for s in failed], [("figures", "RuntimeError: no GMM fitted")])
        self.assertIn("RuntimeError: no GMM fitted", (self.out / "index.html").read_text())

    def test_the_page_is_written_after_every_stage(self):
        seen = {}

        def read_page(ctx):
            seen["page"] = (Path(ctx.out) / "index.html").read_text()
            seen["summary"] = json.loads((Path(ctx.out) / "summary.json").read_text())

        with mock.patch.dict(sys.modules, fake_modules([], figures=read_page)):
            run_experiments(self.out, stages=["tables", "figures", "pickup"], progress=lambda m: None)
        self.assertIn("tables measured 1", seen["page"])
        self.assertIn("to come: figures, pickup", seen["page"])
        self.assertEqual(seen["summary"]["pending"], ["figures", "pickup"])
        self.assertEqual(self.summary()["pending"], [])
        self.assertNotIn("to come", (self.out / "index.html").read_text())

    def test_a_missing_stage_module_fails_loudly(self):
        calls = []
        modules = fake_modules(calls)
        modules[f"{PACKAGE}.sensitivity"] = None  # as if sensitivity.py did not exist
        with mock.patch.dict(sys.modules, modules):
            code, _, err = run("experiments", "--out", str(self.out), "--stages", "tables,sensitivity")
        self.assertEqual(code, 1)
        self.assertIn("stage sensitivity failed: ModuleNotFoundError", err)
        self.assertEqual(calls, ["tables"])

    def test_the_engine_is_closed_after_an_error_and_after_ctrl_c(self):
        for error, expected in ((RuntimeError("boom"), None), (KeyboardInterrupt(), KeyboardInterrupt)):
            with self.subTest(error=type(error).__name__):
                engine, calls = FakeEngine(), []

                def start_then_fail(ctx, error=error, engine=engine):
                    ctx._engine = engine  # what ctx.engine would hold after a sweep started
                    raise error

                with mock.patch.dict(sys.modules, fake_modules(calls, region=start_then_fail)):
                    if expected is None:
                        sections = run_experiments(self.out, progress=lambda m: None)
                        self.assertEqual(len(sections), len(STAGES))
                    else:
                        with self.assertRaises(expected):
                            run_experiments(self.out, progress=lambda m: None)
                self.assertTrue(engine.closed)
                summary = self.summary()
                self.assertEqual(summary["interrupted"], expected is not None)
                if expected is not None:
                    # Ctrl-C stops the run; the page holds what finished before it.
                    self.assertEqual([s["key"] for s in summary["stages"]], ["tables", "figures"])
                    self.assertEqual(summary["pending"], ["region", "library", "sensitivity", "montecarlo", "pickup"])
                    self.assertIn("interrupted", (self.out / "index.html").read_text())

    def test_ctrl_c_on_the_command_line_is_one_line_and_exit_130(self):
        with mock.patch.dict(sys.modules, fake_modules([], tables=raise_(KeyboardInterrupt()))):
            code, _, err = run("experiments", "--out", str(self.out))
        self.assertEqual(code, 130)
        self.assertEqual(len(err.strip().splitlines()), 1, err)
        self.assertTrue((self.out / "index.html").is_file())


class UserErrorTest(unittest.TestCase):
    def setUp(self):
        self._tmp = tempfile.TemporaryDirectory()
        self.dir = Path(self._tmp.name)

    def tearDown(self):
        self._tmp.cleanup()

    def assertUserError(self, argv, message):
        with mock.patch("edmps_drake.experiments.run._run_stage", side_effect=AssertionError("work started")):
            code, out, err = run(*argv)
        self.assertEqual(code, 2, err)
        self.assertRegex(err, message)
        self.assertEqual(len(err.strip().splitlines()), 1, err)
        self.assertNotIn("Traceback", err)

    def test_bad_stages_and_out(self):
        out = str(self.dir / "out")
        self.assertUserError(
            ["experiments", "--out", out, "--stages", "tables,plots"],
            r"^edmps-drake experiments: error: --stages 'tables,plots': unknown stage 'plots'; "
            "choose from tables,figures,region,library,sensitivity,montecarlo,pickup",
        )
        self.assertUserError(["experiments", "--out", out, "--stages", ","], "no stage named")
        self.assertFalse((self.dir / "out").exists(), "a bad --stages must be refused before --out is created")
        (self.dir / "file").write_text("x")
        self.assertUserError(["experiments", "--out", str(self.dir / "file")], "is an existing file")
        (self.dir / "out2" / "index.html").mkdir(parents=True)
        self.assertUserError(["experiments", "--out", str(self.dir / "out2")], "index.html is a folder")

    @unittest.skipIf(dask is None, "dask.distributed is not installed (pip install -e '.[experiments]')")
    def test_a_scheduler_that_does_not_answer(self):
        address = refused_address()
        self.assertUserError(
            ["experiments", "--out", str(self.dir / "out"), "--scheduler", address],
            f"--scheduler '{address}': no Dask scheduler answers there",
        )
        self.assertUserError(
            ["experiments", "--out", str(self.dir / "out"), "--scheduler", "localhost"],
            "no Dask scheduler answers there",
        )


class PickupStageTest(unittest.TestCase):
    """The real pick-up stage, run once through the command line."""

    @classmethod
    def setUpClass(cls):
        cls._tmp = tempfile.TemporaryDirectory()
        cls.out = Path(cls._tmp.name)
        cls.code, cls.stdout, cls.err = run("experiments", "--out", str(cls.out), "--stages", "pickup")

    @classmethod
    def tearDownClass(cls):
        cls._tmp.cleanup()

    def test_the_recorded_pickup_is_written_and_summarized(self):
        out = self.out
        self.assertEqual(self.code, 0, self.err)
        self.assertGreater((out / "pickup" / "meshcat.html").stat().st_size, 100_000)
        report = json.loads((out / "pickup" / "report.json").read_text())
        self.assertTrue(all(t["success"] for t in report["targets"]), "a bottle of the recorded run was dropped")
        self.assertEqual(report["perturbations"]["push"]["target"], "blue")
        (section,) = json.loads((out / "summary.json").read_text())["stages"]
        self.assertIn("pickup/meshcat.html", section["files"])
        self.assertTrue(section["text"][0].startswith("4 of 4 bottles lifted"), section["text"][0])
        # The pushed reach handed over later than the undisturbed ones (phase stopping held the phase).
        delays = {t["name"]: t["phase_delay_s"] for t in report["targets"]}
        self.assertGreater(delays["blue"], 0.2)
        self.assertLess(max(v for k, v in delays.items() if k != "blue"), 0.1)
        self.assertTrue((out / "pickup_telemetry.svg").is_file())

    def test_the_page_links_the_recording_and_its_figure_renders(self):
        from test_report_html import check_figures_render, page_links

        page = self.out / "index.html"
        links = page_links(page)
        self.assertIn("pickup/meshcat.html", links)
        self.assertIn("pickup_telemetry.png", links)
        check_figures_render(page, chromium_or_skip())


if __name__ == "__main__":
    unittest.main()
