"""Self-contained HTML for reports: every figure embedded as a base64 PNG, every text escaped.

The page needs no network and no other file: styles are inline in the
``<head>``, images are ``data:image/png;base64,...`` URIs.  All text that
comes from a design (names, descriptions, notes, netlist lines, check
explanations) passes through :func:`html.escape`, so a netlist comment such
as ``<script>`` is shown, never run.

Building blocks return HTML fragments (strings); :func:`render_page` wraps
them in a document.
"""

from __future__ import annotations

import base64
import html
from collections.abc import Iterable, Sequence
from typing import Any

__all__ = [
    "SEVERITY_CLASSES",
    "escape",
    "heading",
    "paragraph",
    "preformatted",
    "table",
    "figure",
    "severity_badge",
    "raw",
    "definition_list",
    "render_page",
]

#: CSS class of each check severity.
SEVERITY_CLASSES = {"pass": "sev-pass", "info": "sev-info", "warning": "sev-warning", "fail": "sev-fail"}

_STYLE = """
body { font-family: -apple-system, "Segoe UI", Helvetica, Arial, sans-serif; margin: 2em auto;
       max-width: 1100px; padding: 0 1em; color: #1c2833; line-height: 1.45; }
h1 { border-bottom: 2px solid #2e86c1; padding-bottom: .2em; }
h2 { margin-top: 2em; border-bottom: 1px solid #d5d8dc; padding-bottom: .15em; }
table { border-collapse: collapse; margin: .8em 0; font-size: .92em; }
th, td { border: 1px solid #d5d8dc; padding: .3em .6em; text-align: left; vertical-align: top; }
th { background: #eaf2f8; }
td.num { text-align: right; font-variant-numeric: tabular-nums; white-space: nowrap; }
pre { background: #f8f9f9; border: 1px solid #e5e8e8; padding: .8em; overflow-x: auto; font-size: .85em; }
figure { margin: 1em 0; }
figure img { max-width: 100%; border: 1px solid #e5e8e8; }
figure.schematic svg { max-width: 100%; height: auto; border: 1px solid #e5e8e8; }
figcaption { font-size: .9em; color: #566573; }
.badge { display: inline-block; padding: .05em .5em; border-radius: .7em; font-weight: 600; font-size: .85em; }
.sev-pass { background: #d5f5e3; color: #196f3d; }
.sev-info { background: #d6eaf8; color: #1b4f72; }
.sev-warning { background: #fdebd0; color: #9c640c; }
.sev-fail { background: #fadbd8; color: #922b21; }
.ok { color: #196f3d; font-weight: 600; }
.missed { color: #922b21; font-weight: 600; }
.note { color: #566573; font-size: .9em; }
dl { display: grid; grid-template-columns: max-content auto; gap: .2em 1em; }
dt { font-weight: 600; }
dd { margin: 0; }
"""


def escape(text: Any) -> str:
    """``html.escape(str(text))``, quotes too; ``None`` gives ``""``.

    Parameters
    ----------
    text
        Any value.

    Examples
    --------
    >>> escape('R1 < 2k & "x"')
    'R1 &lt; 2k &amp; &quot;x&quot;'
    """
    return html.escape("" if text is None else str(text), quote=True)


def heading(text: str, *, level: int = 2, anchor: str | None = None) -> str:
    """An escaped heading, level clamped to 1-6.

    Parameters
    ----------
    text
        Heading text.
    level
        Heading level.
    anchor
        ``id`` attribute for links into the page.

    Examples
    --------
    >>> heading("Checks", anchor="checks")
    '<h2 id="checks">Checks</h2>'
    """
    level = min(max(int(level), 1), 6)
    ident = f' id="{escape(anchor)}"' if anchor else ""
    return f"<h{level}{ident}>{escape(text)}</h{level}>"


def paragraph(text: str, *, css_class: str | None = None) -> str:
    """An escaped paragraph.

    Parameters
    ----------
    text
        Paragraph text.
    css_class
        Optional ``class`` attribute (e.g. ``"note"``).

    Examples
    --------
    >>> paragraph("Vout < 5 V", css_class="note")
    '<p class="note">Vout &lt; 5 V</p>'
    """
    cls = f' class="{escape(css_class)}"' if css_class else ""
    return f"<p{cls}>{escape(text)}</p>"


def preformatted(text: str) -> str:
    """An escaped ``<pre>`` block (netlists, tables).

    Parameters
    ----------
    text
        Preformatted text.

    Examples
    --------
    >>> preformatted("V1 in 0 ac 1 <input>")
    '<pre>V1 in 0 ac 1 &lt;input&gt;</pre>'
    """
    return f"<pre>{escape(text)}</pre>"


def severity_badge(severity: str) -> str:
    """A coloured badge for a check severity (unknown severities look like ``info``).

    Parameters
    ----------
    severity
        ``"pass"``, ``"info"``, ``"warning"`` or ``"fail"``.

    Examples
    --------
    >>> severity_badge("fail")
    '<span class="badge sev-fail">fail</span>'
    """
    cls = SEVERITY_CLASSES.get(severity, "sev-info")
    return f'<span class="badge {cls}">{escape(severity)}</span>'


class _Raw(str):
    """A cell that is already HTML (built by this module from escaped parts)."""


def raw(fragment: str) -> _Raw:
    """Mark a fragment built with this module's functions as safe HTML for :func:`table`.

    Parameters
    ----------
    fragment
        HTML already escaped where needed (never user text as is).

    Examples
    --------
    >>> table(["part"], [["<b>"], [raw("<b>R1</b>")]]).splitlines()[3:5]
    ['<tr><td>&lt;b&gt;</td></tr>', '<tr><td><b>R1</b></td></tr>']
    """
    return _Raw(fragment)


def table(headers: Sequence[str], rows: Iterable[Sequence[Any]], *, numeric: Sequence[int] = (),
          css_class: str | None = None) -> str:
    """An HTML table; cells are escaped unless made with :func:`raw`.

    Parameters
    ----------
    headers
        Column titles.
    rows
        Cell values (converted with ``str``).
    numeric
        Indices of right-aligned numeric columns.
    css_class
        Optional ``class`` attribute of the table.

    Examples
    --------
    >>> print(table(["part", "value"], [["R1", "1k"], [raw("<b>C1</b>"), "100n"]], numeric=[1]))
    <table>
    <thead><tr><th>part</th><th>value</th></tr></thead>
    <tbody>
    <tr><td>R1</td><td class="num">1k</td></tr>
    <tr><td><b>C1</b></td><td class="num">100n</td></tr>
    </tbody></table>
    """
    numeric_set = set(numeric)
    cls = f' class="{escape(css_class)}"' if css_class else ""
    parts = [f"<table{cls}>", "<thead><tr>" + "".join(f"<th>{escape(h)}</th>" for h in headers) + "</tr></thead>",
             "<tbody>"]
    for row in rows:
        cells = []
        for index, cell in enumerate(row):
            content = cell if isinstance(cell, _Raw) else escape(cell)
            attribute = ' class="num"' if index in numeric_set else ""
            cells.append(f"<td{attribute}>{content}</td>")
        parts.append("<tr>" + "".join(cells) + "</tr>")
    parts.append("</tbody></table>")
    return "\n".join(parts)


def figure(png: bytes, caption: str, *, alt: str | None = None, links: Sequence[tuple[str, str]] = ()) -> str:
    """A ``<figure>`` with the PNG embedded as base64 and an escaped caption.

    Parameters
    ----------
    png, caption
        PNG bytes (see :func:`circuitlab.figures.figure_bytes`), and the caption text.
    alt
        Alternative text (default the caption).
    links
        ``(text, relative href)`` pairs shown after the caption (e.g. the SVG).

    Examples
    --------
    >>> figure(b"PNG", "V(out) < 1 V", links=[("SVG", "gain.svg")])  # doctest: +NORMALIZE_WHITESPACE
    '<figure><img src="data:image/png;base64,UE5H" alt="V(out) &lt; 1 V"><figcaption>V(out) &lt; 1 V
    <a href="gain.svg">SVG</a></figcaption></figure>'
    """
    data = base64.b64encode(png).decode("ascii")
    link_html = "".join(f' <a href="{escape(href)}">{escape(text)}</a>' for text, href in links)
    return (f'<figure><img src="data:image/png;base64,{data}" alt="{escape(alt or caption)}">'
            f"<figcaption>{escape(caption)}{link_html}</figcaption></figure>")


def definition_list(items: Iterable[tuple[str, Any]]) -> str:
    """``<dl>`` of escaped term/definition pairs (definitions converted with ``str``).

    Parameters
    ----------
    items
        ``(term, definition)`` pairs.

    Examples
    --------
    >>> definition_list([("fs", "2 kHz")])
    '<dl><dt>fs</dt><dd>2 kHz</dd></dl>'
    """
    body = "".join(f"<dt>{escape(term)}</dt><dd>{escape(value)}</dd>" for term, value in items)
    return f"<dl>{body}</dl>"


def render_page(title: str, body: Iterable[str], *, generator: str = "circuitlab") -> str:
    """A self-contained HTML5 page (styles inline, figures embedded) around the ``body`` fragments.

    Parameters
    ----------
    title, generator
        Page title, and the content of the ``generator`` meta tag.
    body
        HTML fragments made with this module, joined by newlines.

    Examples
    --------
    >>> render_page("Slip stage", ["<p>ok</p>"]).splitlines()[0]
    '<!DOCTYPE html>'
    """
    content = "\n".join(body)
    return (
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
        f"<meta name=\"generator\" content=\"{escape(generator)}\">\n"
        "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n"
        f"<title>{escape(title)}</title>\n<style>{_STYLE}</style>\n</head>\n<body>\n"
        f"{content}\n</body>\n</html>\n"
    )
