"""DIR/index.html: self-contained, every figure renders in headless Chromium, tables are real tables."""

from __future__ import annotations

import html.parser
import json
import re
import subprocess
import tempfile
import unittest
from pathlib import Path

import numpy as np

from meshcat_browser import FLAGS, chromium_or_skip

from edmps_drake.experiments.report import MarkdownTableError, markdown_table_to_html, write_index
from edmps_drake.experiments.run import FailedStage
from edmps_drake.experiments.section import Section

try:
    import matplotlib
except ImportError:
    matplotlib = None
else:
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

# Once everything has loaded, write what the browser made of every <img> into the DOM.
_PROBE = """<script>
window.addEventListener("load", function () {
  var images = Array.prototype.map.call(document.images, function (img) {
    var r = img.getBoundingClientRect();
    return {src: img.getAttribute("src"), complete: img.complete, naturalWidth: img.naturalWidth,
            naturalHeight: img.naturalHeight, x: r.left + window.scrollX, y: r.top + window.scrollY,
            width: r.width, height: r.height};
  });
  var pre = document.createElement("pre");
  pre.id = "edmps-images";
  pre.textContent = JSON.stringify({images: images, height: document.documentElement.scrollHeight});
  document.body.appendChild(pre);
});
</script>
"""
WIDTH = 1280
#: Height of the probing window (the layout does not depend on it) and the tallest screenshot taken.
WINDOW_HEIGHT = 1000
MAX_HEIGHT = 20000


class Links(html.parser.HTMLParser):
    """Every src and href of a page."""

    def __init__(self):
        super().__init__()
        self.links = []

    def handle_starttag(self, tag, attrs):
        self.links += [value for name, value in attrs if name in ("src", "href")]


def page_links(page: Path) -> list[str]:
    parser = Links()
    parser.feed(page.read_text())
    return parser.links


def probe_images(page: Path, chromium: str) -> dict:
    """What Chromium loaded of the page's images: {"images": [...], "height": px}. The probed copy sits
    beside the page, so its relative links resolve as the page's do."""
    probed = page.with_name(".probed-" + page.name)
    text = page.read_text()
    end = text.rfind("</body>")
    probed.write_text(text[:end] + _PROBE + text[end:])
    try:
        with tempfile.TemporaryDirectory() as profile:
            # Laid out at the screenshot's width, so the image positions are those of the screenshot.
            result = subprocess.run(
                [
                    chromium,
                    *FLAGS,
                    f"--user-data-dir={profile}",
                    "--virtual-time-budget=5000",
                    "--hide-scrollbars",
                    f"--window-size={WIDTH},{WINDOW_HEIGHT}",
                    "--dump-dom",
                    probed.as_uri(),
                ],
                capture_output=True,
                text=True,
                timeout=120,
            )
    finally:
        probed.unlink()
    match = re.search(r'<pre id="edmps-images">(.*?)</pre>', result.stdout, re.S)
    if match is None:
        raise AssertionError(f"Chromium did not run the probe on {page}: {result.stderr[-500:]}")
    return json.loads(match.group(1).replace("&quot;", '"').replace("&amp;", "&"))


def screenshot(page: Path, chromium: str, height: int) -> np.ndarray:
    """The page rendered at WIDTH x height as an (H, W, 3) float array in [0, 1]."""
    from PIL import Image

    with tempfile.TemporaryDirectory() as folder:
        shot = Path(folder) / "shot.png"
        subprocess.run(
            [
                chromium,
                *FLAGS,
                f"--user-data-dir={folder}/profile",
                "--virtual-time-budget=5000",
                "--hide-scrollbars",
                f"--window-size={WIDTH},{height}",
                f"--screenshot={shot}",
                page.as_uri(),
            ],
            capture_output=True,
            timeout=120,
        )
        if not shot.is_file():
            raise AssertionError(f"Chromium wrote no screenshot of {page}")
        return np.asarray(Image.open(shot).convert("RGB"), dtype=float) / 255.0


def check_figures_render(page: Path, chromium: str) -> np.ndarray:
    """AssertionError unless every image of ``page`` was decoded and painted: each has pixels, is laid out
    at least 200 px wide, and its region of the screenshot is not blank (pixel spread). Returns the shot."""
    probe = probe_images(page, chromium)
    if not probe["images"]:
        raise AssertionError(f"{page} has no images")
    shot = screenshot(page, chromium, min(int(probe["height"]), MAX_HEIGHT))
    if shot.std() < 0.02:
        raise AssertionError("the screenshot is blank")
    problems = []
    for image in probe["images"]:
        if not image["complete"] or image["naturalWidth"] == 0:
            problems.append(f"{image['src']} did not load")
            continue
        if image["width"] < 200:
            problems.append(f"{image['src']} is laid out {image['width']:.0f} px wide")
            continue
        x, y = int(image["x"]), int(image["y"])
        if y + image["height"] > shot.shape[0]:
            problems.append(f"{image['src']} lies below the {shot.shape[0]} px the screenshot covers")
            continue
        region = shot[y : y + int(image["height"]), x : x + int(image["width"])]
        if region.size == 0 or region.std() < 0.05:
            problems.append(f"{image['src']}: its region of the screenshot is blank")
    if problems:
        raise AssertionError("; ".join(problems))
    return shot


def draw_figure(path: Path, colour: str) -> None:
    """A real matplotlib figure (PNG + SVG twin) with a large block of ``colour``."""
    fig, ax = plt.subplots(figsize=(6, 3.5))
    t = np.linspace(0.0, 2.0, 200)
    ax.fill_between(t, 0.0, 1.0 + 0.3 * np.sin(3 * t), color=colour, label="filled")
    ax.plot(t, 0.5 * np.cos(5 * t), "k", label="cos")
    ax.set(xlabel="t (s)", ylabel="x (m)", title=path.stem)
    ax.legend()
    fig.tight_layout()
    for suffix in (".png", ".svg"):
        fig.savefig(path.with_suffix(suffix), dpi=90)
    plt.close(fig)


TABLE = """| model | APE x (mm) | verdict |
|:------|-----------:|:-------:|
| EDMP (polar) | 0.125 | **best** |
| Ude <2014> | 3.500 | a \\| b |
"""


def sections_with_figures(out: Path) -> list[Section]:
    draw_figure(out / "fig_red.png", "#ff0000")
    draw_figure(out / "fig_blue.png", "#0000ff")
    (out / "rows.csv").write_text("a,b\n1,2\n")
    (out / "pickup").mkdir()
    (out / "pickup" / "meshcat.html").write_text("<html><body>recording</body></html>")
    return [
        Section(
            "tables",
            "Tables 2 and 3",
            text=["APE of EDMP: 0.125 mm."],
            tables=[("Table 2", TABLE)],
            files=["rows.csv"],
            seconds=1.5,
        ),
        Section("figures", "Figures", text=["Two figures."], figures=["fig_red.png", "fig_blue.png"], seconds=2.25),
        Section("pickup", "Pick-up", text=["4 of 4 lifted."], files=["pickup/meshcat.html"], seconds=17.0),
        FailedStage("region", "region (failed)", error="RuntimeError: grid too small", seconds=0.5),
    ]


class MarkdownTableTest(unittest.TestCase):
    def test_alignment_escaping_and_bold(self):
        table = markdown_table_to_html(TABLE, "Table 2")
        self.assertEqual(table.count("<tr>"), 3)
        self.assertIn('<th style="text-align:right">APE x (mm)</th>', table)
        self.assertIn('<td style="text-align:center"><strong>best</strong></td>', table)
        self.assertIn("Ude &lt;2014&gt;", table)  # escaped, not markup
        self.assertIn(">a | b<", table)  # an escaped pipe stays in its cell
        self.assertNotIn("<2014>", table)

    def test_a_table_without_a_rule_is_refused(self):
        with self.assertRaisesRegex(MarkdownTableError, "not a \\|---\\| rule of 2 columns"):
            markdown_table_to_html("| a | b |\n| 1 | 2 |\n", "bad")
        with self.assertRaisesRegex(MarkdownTableError, "needs a header and a rule"):
            markdown_table_to_html("| a | b |", "bad")


@unittest.skipIf(matplotlib is None, "matplotlib is not installed (pip install -e '.[plot]')")
class IndexPageTest(unittest.TestCase):
    def setUp(self):
        self._tmp = tempfile.TemporaryDirectory()
        self.out = Path(self._tmp.name)

    def tearDown(self):
        self._tmp.cleanup()

    def test_links_are_relative_and_resolve(self):
        page = write_index(self.out, sections_with_figures(self.out), total_seconds=21.25, quick=True)
        links = [link for link in page_links(page) if not link.startswith("#")]
        self.assertIn("pickup/meshcat.html", links)
        self.assertIn("fig_red.svg", links)
        for link in links:
            self.assertNotRegex(link, r"^(/|[a-z]+:)", "links must be relative (no network, no absolute paths)")
            self.assertTrue((self.out / link).is_file(), f"{link} does not resolve inside the output folder")
        text = page.read_text()
        self.assertIn("RuntimeError: grid too small", text)
        self.assertIn("21.2", text)  # the total time
        self.assertNotRegex(text, r"<(script|link)\b", "the page must load nothing")

    def test_the_page_opens_with_the_tables_and_the_paragraphs_follow_them(self):
        text = write_index(self.out, sections_with_figures(self.out), total_seconds=21.25, quick=True).read_text()
        body = text[text.index("</nav>") :]
        # The first table after the navigation is the tables stage's Table 2, not the stage times.
        first = body.index("<table>")
        self.assertEqual(body.index("<caption>Table 2</caption>"), body.index("<caption>", first))
        self.assertLess(body.index("<caption>Table 2</caption>"), body.index("APE of EDMP: 0.125 mm."))
        self.assertLess(body.index('alt="fig_red.png"'), body.index("Two figures."))
        self.assertLess(body.index("4 of 4 lifted."), body.index("Stage times"))

    def test_paths_given_as_path_objects_or_absolute_inside_the_folder(self):
        draw_figure(self.out / "fig_red.png", "#ff0000")
        (self.out / "rows.csv").write_text("a\n1\n")
        text = write_index(
            self.out, [Section("a", "A", figures=[self.out / "fig_red.png"], files=[Path("rows.csv")])]
        ).read_text()
        self.assertIn('src="fig_red.png"', text)
        self.assertIn('href="fig_red.svg"', text)
        self.assertIn('href="rows.csv"', text)

    def test_a_malformed_table_or_an_outside_link_does_not_lose_the_page(self):
        sections = [
            Section("a", "A", tables=[("broken", "| x |\n| 1 |")]),
            Section("b", "B", files=["/etc/passwd"]),
            Section("c", "C", text=["still here"]),
        ]
        text = write_index(self.out, sections).read_text()
        self.assertIn("<pre>| x |", text)
        self.assertIn("relative to the output folder", text)
        self.assertIn("still here", text)
        self.assertNotIn('href="/etc/passwd"', text)

    def test_figures_render_in_chromium(self):
        chromium = chromium_or_skip()
        page = write_index(self.out, sections_with_figures(self.out), total_seconds=21.25, quick=False)
        shot = check_figures_render(page, chromium)
        # The figures' own pixels were painted: pure red and pure blue appear nowhere else on the page.
        red = (shot[..., 0] > 0.9) & (shot[..., 1] < 0.1) & (shot[..., 2] < 0.1)
        blue = (shot[..., 2] > 0.9) & (shot[..., 0] < 0.1) & (shot[..., 1] < 0.1)
        self.assertGreater(red.sum(), 20000)
        self.assertGreater(blue.sum(), 20000)

    def test_the_check_fails_on_a_broken_image(self):
        chromium = chromium_or_skip()
        sections = sections_with_figures(self.out)
        sections[1].figures.append("no_such_figure.png")
        page = write_index(self.out, sections)
        with self.assertRaisesRegex(AssertionError, "no_such_figure.png did not load"):
            check_figures_render(page, chromium)
        # And a figure that exists but is blank (one colour) is caught by the screenshot.
        fig = plt.figure(figsize=(6, 3.5))
        fig.savefig(self.out / "blank.png", dpi=90)
        plt.close(fig)
        page = write_index(self.out, [Section("blank", "Blank", figures=["blank.png"])])
        with self.assertRaisesRegex(AssertionError, "blank.png: its region of the screenshot is blank"):
            check_figures_render(page, chromium)


if __name__ == "__main__":
    unittest.main()
