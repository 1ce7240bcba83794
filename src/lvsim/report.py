"""Self-contained HTML pages: headings, text, tables and embedded PNG figures.

One function, :func:`html_page`, turns a title and a list of sections into a
single HTML document with no external files (figures are embedded as base64
PNG), so a page can be mailed or archived as it is. Shared by the measured
record analysis and the simulation reports.
"""

from __future__ import annotations

import base64
import html
import io
from collections.abc import Sequence
from typing import Any

import pandas as pd
from matplotlib.figure import Figure

__all__ = ["RawHtml", "figure_png", "html_page", "img_tag"]

_CSS = """
body { font-family: system-ui, sans-serif; margin: 2em; max-width: 1200px; color: #222; }
h1 { font-size: 1.6em; } h2 { font-size: 1.25em; margin-top: 1.6em; }
table { border-collapse: collapse; font-size: 0.85em; margin: 0.5em 0; }
th, td { border: 1px solid #bbb; padding: 0.2em 0.5em; text-align: right; }
th { background: #eee; }
img { max-width: 100%; height: auto; }
p.note { color: #555; }
"""


class RawHtml(str):
    """A string that :func:`html_page` inserts as HTML, without escaping."""


def figure_png(fig: Figure, dpi: int = 100) -> bytes:
    """Render a matplotlib figure to PNG bytes (Agg renderer, no pyplot state)."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi, bbox_inches="tight")
    return buf.getvalue()


def img_tag(png: bytes, alt: str = "") -> RawHtml:
    """An ``<img>`` element holding ``png`` as a base64 data URI."""
    data = base64.b64encode(png).decode("ascii")
    return RawHtml(f'<img alt="{html.escape(alt)}" src="data:image/png;base64,{data}">')


def _block_html(block: Any) -> str:
    if isinstance(block, RawHtml):
        return str(block)
    if isinstance(block, str):
        return f"<p>{html.escape(block)}</p>"
    if isinstance(block, Figure):
        return img_tag(figure_png(block))
    if isinstance(block, bytes | bytearray):
        return img_tag(bytes(block))
    if isinstance(block, pd.DataFrame):
        return block.to_html(index=False, na_rep="", float_format=lambda x: f"{x:.6g}")
    raise TypeError(
        f"html_page: cannot render a block of type {type(block).__name__}; "
        "allowed: str (text), RawHtml, matplotlib Figure, PNG bytes, pandas DataFrame"
    )


def html_page(title: str, sections: Sequence[tuple[str, Sequence[Any]]]) -> str:
    """Build a self-contained HTML document.

    Parameters
    ----------
    title : str
        Page title (also the top heading).
    sections : sequence of (heading, blocks)
        Each section has a heading (``""`` for none) and a sequence of blocks;
        a block is a ``str`` (text, escaped, one paragraph), a :class:`RawHtml`
        (inserted as is), a matplotlib ``Figure`` or PNG ``bytes`` (embedded
        as base64) or a pandas ``DataFrame`` (an HTML table, values escaped).

    Returns
    -------
    str
        The HTML document.
    """
    parts = [
        "<!DOCTYPE html>",
        '<html lang="en"><head><meta charset="utf-8">',
        f"<title>{html.escape(title)}</title><style>{_CSS}</style></head><body>",
        f"<h1>{html.escape(title)}</h1>",
    ]
    for heading, blocks in sections:
        parts.append("<section>")
        if heading:
            parts.append(f"<h2>{html.escape(heading)}</h2>")
        parts.extend(_block_html(b) for b in blocks)
        parts.append("</section>")
    parts.append("</body></html>")
    return "\n".join(parts) + "\n"
