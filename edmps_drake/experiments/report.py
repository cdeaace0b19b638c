"""``DIR/index.html``: every section's tables, figures, text and files on one self-contained page.

The page opens with the first stage's tables (Tables 2 and 3 beside the
paper's values); in every section the measured tables and figures come first
and the paragraphs generated from them follow; the stage times close the page.

No network and no absolute paths: the page links its figures and data by
paths relative to the output folder, so the folder can be moved or served as
it is. Tables arrive as Markdown pipe tables and are converted here (the
Markdown libraries do not ship with the project's dependencies, and a pipe
table is all the stages write).
"""

from __future__ import annotations

import html
import re
import time
from pathlib import Path
from typing import Optional, Sequence
from urllib.parse import quote

from .._atomic import write_text
from .section import Section

INDEX = "index.html"

_STYLE = """
body { font-family: system-ui, -apple-system, "Segoe UI", Roboto, "DejaVu Sans", sans-serif; line-height: 1.5;
       color: #1d1d1f; background: #fff; max-width: 72rem; margin: 2rem auto; padding: 0 1.5rem; }
h1 { font-size: 1.8rem; margin-bottom: 0.2rem; } h2 { font-size: 1.35rem; margin-top: 2.5rem;
     border-bottom: 1px solid #d0d0d7; padding-bottom: 0.2rem; }
.meta { color: #555; } nav a { margin-right: 1rem; } code { font-size: 0.92em; }
figure { margin: 1.2rem 0; } figure img { max-width: 100%; height: auto; border: 1px solid #e3e3e8; }
figcaption { font-size: 0.9rem; color: #555; }
table { border-collapse: collapse; margin: 0.6rem 0 1.4rem; font-size: 0.88rem; font-variant-numeric: tabular-nums; }
caption { text-align: left; font-weight: 600; padding-bottom: 0.3rem; white-space: nowrap; }
th, td { border: 1px solid #d0d0d7; padding: 0.25rem 0.55rem; } th { background: #f3f3f6; }
tbody tr:nth-child(even) { background: #fafafc; }
.failed { background: #fff1f0; border-left: 4px solid #c62828; padding: 0.6rem 1rem; }
.recording { font-size: 1.05rem; font-weight: 600; }
"""


class MarkdownTableError(ValueError):
    """A table that is not a Markdown pipe table (header, ``---`` rule, rows)."""


def _cells(line: str) -> list[str]:
    line = line.strip()
    if line.startswith("|"):
        line = line[1:]
    if line.endswith("|") and not line.endswith("\\|"):
        line = line[:-1]
    # An escaped pipe (\|) belongs to the cell.
    return [cell.strip().replace("\\|", "|") for cell in re.split(r"(?<!\\)\|", line)]


_RULE = re.compile(r"^\s*:?-{1,}:?\s*$")


def markdown_table_to_html(markdown: str, caption: str = "") -> str:
    """A Markdown pipe table (``| a | b |`` / ``|---|--:|`` / rows) as an HTML ``<table>``.

    Alignment follows the rule row's colons; cells are escaped text (``**x**``
    becomes bold, nothing else is interpreted). ``MarkdownTableError`` if the
    second line is not a rule of as many columns as the header.
    """
    lines = [line for line in markdown.strip().splitlines() if line.strip()]
    if len(lines) < 2:
        raise MarkdownTableError(f"table {caption!r}: a Markdown table needs a header and a rule line")
    header, rule, rows = _cells(lines[0]), _cells(lines[1]), [_cells(line) for line in lines[2:]]
    if len(rule) != len(header) or not all(_RULE.match(cell) for cell in rule):
        raise MarkdownTableError(
            f"table {caption!r}: the second line {lines[1]!r} is not a |---| rule of {len(header)} columns"
        )
    align = [
        "center" if c.startswith(":") and c.endswith(":") else "right" if c.endswith(":") else "left" for c in rule
    ]

    def cell(tag: str, text: str, column: int) -> str:
        body = re.sub(r"\*\*(.+?)\*\*", r"<strong>\1</strong>", html.escape(text))
        style = f' style="text-align:{align[column]}"' if column < len(align) else ""
        return f"<{tag}{style}>{body}</{tag}>"

    parts = ["<table>"]
    if caption:
        parts.append(f"<caption>{html.escape(caption)}</caption>")
    parts.append("<thead><tr>" + "".join(cell("th", text, k) for k, text in enumerate(header)) + "</tr></thead>")
    parts.append("<tbody>")
    for row in rows:
        row = row + [""] * (len(header) - len(row))
        parts.append("<tr>" + "".join(cell("td", text, k) for k, text in enumerate(row)) + "</tr>")
    parts.append("</tbody></table>")
    return "\n".join(parts)


def _href(relative: str) -> str:
    """A relative link (``/`` separators, each part URL-quoted); ``ValueError`` for an absolute path."""
    path = Path(relative)
    if path.is_absolute() or ".." in path.parts:
        raise ValueError(f"report link {relative!r}: files must be given relative to the output folder, inside it")
    return "/".join(quote(part) for part in path.parts)


def _inside(out: Path, given) -> str:
    """``given`` relative to ``out`` (an absolute path inside ``out`` is made relative); ``ValueError`` if it
    points outside."""
    path = Path(given)
    if path.is_absolute():
        try:
            path = path.resolve().relative_to(out.resolve())
        except ValueError:
            raise ValueError(
                f"report link {str(given)!r}: files must be given relative to the output folder, inside it"
            ) from None
    return path.as_posix()


def _figure(out: Path, png: str) -> str:
    png = _inside(out, png)
    svg = Path(png).with_suffix(".svg")
    twin = f' · <a href="{_href(str(svg))}">SVG</a>' if (out / svg).is_file() else ""
    name = html.escape(Path(png).name)
    return (
        f'<figure><a href="{_href(png)}"><img src="{_href(png)}" alt="{name}" loading="eager"></a>'
        f"<figcaption>{name}{twin}</figcaption></figure>"
    )


def _file_link(out: Path, relative: str) -> str:
    relative = _inside(out, relative)
    path = out / relative
    size = f" ({path.stat().st_size / 1024:.0f} kB)" if path.is_file() else " (missing)"
    label = html.escape(relative)
    if relative.endswith(".html"):
        return f'<li class="recording"><a href="{_href(relative)}">{label}</a> — open the recording{size}</li>'
    return f'<li><a href="{_href(relative)}">{label}</a>{size}</li>'


def _section(out: Path, section: Section) -> str:
    parts = [f'<section id="{html.escape(section.key)}"><h2>{html.escape(section.title)}</h2>']
    error = getattr(section, "error", "")
    if error:
        parts.append(
            f'<p class="failed">This stage failed after {section.seconds:.1f} s: <code>{html.escape(error)}</code></p>'
        )
    # The measured results first (tables, then figures), the paragraphs generated from them after.
    for caption, markdown in section.tables:
        try:
            parts.append(markdown_table_to_html(markdown, caption))
        except MarkdownTableError as problem:  # shown as it came, not lost: the page is the run's record
            parts.append(f'<p class="failed">{html.escape(str(problem))}</p><pre>{html.escape(markdown)}</pre>')
    parts += [_figure(out, png) for png in section.figures]
    parts += [f"<p>{html.escape(paragraph)}</p>" for paragraph in section.text]
    if section.files:
        parts.append("<p>Data:</p><ul>" + "".join(_file_link(out, f) for f in section.files) + "</ul>")
    parts.append(f'<p class="meta">{section.seconds:.1f} s</p></section>')
    return "\n".join(parts)


def _rendered(out: Path, section: Section) -> str:
    """The section's HTML, or, when it cannot be rendered (a link outside the folder), a note saying why."""
    try:
        return _section(out, section)
    except ValueError as problem:
        return (
            f'<section id="{html.escape(section.key)}"><h2>{html.escape(section.title)}</h2>'
            f'<p class="failed">This section cannot be shown: {html.escape(str(problem))}</p></section>'
        )


def _times(sections: Sequence[Section], total_seconds: Optional[float]) -> str:
    rows = "".join(
        f'<tr><td><a href="#{html.escape(s.key)}">{html.escape(s.key)}</a></td>'
        f'<td style="text-align:right">{s.seconds:.1f}</td>'
        f"<td>{'failed' if getattr(s, 'error', '') else 'done'}</td></tr>"
        for s in sections
    )
    if total_seconds is not None:
        rows += f'<tr><th>total</th><th style="text-align:right">{total_seconds:.1f}</th><th></th></tr>'
    return (
        "<table><caption>Stage times (wall clock, s)</caption><thead><tr><th>stage</th><th>s</th>"
        f"<th>outcome</th></tr></thead><tbody>{rows}</tbody></table>"
    )


def write_index(
    out,
    sections: Sequence[Section],
    total_seconds: Optional[float] = None,
    quick: Optional[bool] = None,
    interrupted: bool = False,
    pending: Sequence[str] = (),
    skipped: Sequence[str] = (),
) -> Path:
    """Writes ``out/index.html`` for ``sections`` (files relative to ``out``); returns its path.

    ``pending``: stages still to run (the page is rewritten after every stage), or, when
    ``interrupted``, those that never ran. ``skipped``: what the run left out and why (shown at the top)."""
    out = Path(out)
    mode = "" if quick is None else (" — quick run" if quick else " — full run")
    notes = []
    if interrupted:
        notes.append('<p class="failed">The run was interrupted; the stages below are those that finished.</p>')
    if pending:
        notes.append(
            f'<p class="meta">{"Not run" if interrupted else "Still running; to come"}: '
            f'{html.escape(", ".join(pending))}.</p>'
        )
    notes += [f'<p class="failed">{html.escape(line)}</p>' for line in skipped]
    failed = [s.key for s in sections if getattr(s, "error", "")]
    if failed:
        notes.append(f'<p class="failed">Failed stages: {html.escape(", ".join(failed))}.</p>')
    body = "\n".join(_rendered(out, s) for s in sections)
    nav = " ".join(f'<a href="#{html.escape(s.key)}">{html.escape(s.title)}</a>' for s in sections)
    page = f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<title>edmps-drake experiments</title>
<style>{_STYLE}</style></head>
<body>
<h1>edmps-drake experiments{mode}</h1>
<p class="meta">Written {time.strftime("%Y-%m-%d %H:%M:%S %Z")}. Every figure and table below was measured by
this run; the data files beside this page hold the numbers.</p>
{''.join(notes)}
<nav>{nav}</nav>
{body}
{_times(sections, total_seconds)}
</body></html>
"""
    path = out / INDEX
    write_text(path, page)
    return path
