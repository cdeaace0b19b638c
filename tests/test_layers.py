"""No import runs back up the package tree (scripts/check_layers.py)."""

import importlib.util
import tempfile
import unittest
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location("check_layers", ROOT / "scripts" / "check_layers.py")
check_layers = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(check_layers)


class LayersTest(unittest.TestCase):
    def test_the_package_imports_only_downward(self):
        self.assertEqual(check_layers.upward_imports(ROOT / "edmps_drake"), [])

    def test_an_upward_import_is_found_relative_absolute_or_lazy(self):
        with tempfile.TemporaryDirectory() as tmp:
            package = Path(tmp) / "edmps_drake"
            (package / "math").mkdir(parents=True)
            (package / "dmp").mkdir()
            (package / "__init__.py").write_text("")
            (package / "math" / "__init__.py").write_text("from ..dmp import edmp\n")
            (package / "math" / "frames.py").write_text("def f():\n    from edmps_drake.pickup import run\n")
            (package / "dmp" / "edmp.py").write_text("from ..math import frames\nfrom . import canonical\n")
            problems = check_layers.upward_imports(package)
        self.assertEqual(len(problems), 2, problems)
        self.assertIn("math (layer 1) imports edmps_drake.dmp", problems[0])
        self.assertIn("frames.py:2: math (layer 1) imports edmps_drake.pickup", problems[1])


if __name__ == "__main__":
    unittest.main()
