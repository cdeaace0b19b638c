"""Opens an exported Meshcat page in headless Chromium and lists the objects in its scene."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import tempfile
import unittest
from pathlib import Path

# After the page has loaded its embedded scene, write every object's name into the DOM,
# where Chromium's --dump-dom can read it.
_PROBE = """<script>
window.setTimeout(function () {
  var names = [];
  viewer.scene.traverse(function (object) { if (object.name) { names.push(object.name); } });
  var pre = document.createElement("pre");
  pre.id = "edmps-scene-names";
  pre.textContent = names.join("\\n");
  document.body.appendChild(pre);
}, 3000);
</script>
"""

FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]


def chromium_or_skip() -> str:
    """Path of Chromium; skips outside CI when it is absent (CI installs it and must not skip)."""
    path = shutil.which("chromium") or shutil.which("chromium-browser")
    if path is None:
        if os.environ.get("CI"):
            raise AssertionError("CI must provide Chromium (.ci/run installs Debian's chromium)")
        raise unittest.SkipTest("headless Chromium not found: apt-get install chromium to run the browser test")
    return path


def scene_object_names(html: Path, chromium: str, timeout: float = 240.0) -> list[str]:
    """Names of the three.js objects in the scene of the Meshcat page ``html``."""
    with tempfile.TemporaryDirectory() as folder:
        page = Path(folder) / "probed.html"
        text = html.read_text()
        end = text.rfind("</body>")
        page.write_text(text[:end] + _PROBE + text[end:])
        result = subprocess.run(
            [
                chromium,
                *FLAGS,
                f"--user-data-dir={folder}/profile",
                "--virtual-time-budget=10000",
                "--dump-dom",
                page.as_uri(),
            ],
            capture_output=True,
            text=True,
            timeout=timeout,
        )
    match = re.search(r'<pre id="edmps-scene-names">(.*?)</pre>', result.stdout, re.S)
    return match.group(1).split("\n") if match else []
