"""Tests of the report pages, their first screen and their PDF print (lvsim.output.report).

One quick paper study (``--quick --pdf --svg``) is run for the module through
the command line; the tests read what it wrote. The analysis report is made
from a few synthetic records (no simulation). The browser tests need headless
Chromium (found as ``--pdf`` finds it, :func:`lvsim.output.report.find_chromium`).

How "no figure cut across pages" is checked: the PDF is read object by object
(:func:`pdf_images`), each page's content stream is followed (``q``/``Q``,
``cm``, ``Do``, into form XObjects) and the rectangle every image is drawn
into is computed in page coordinates. A figure printed whole is drawn exactly
once, on one page, inside that page's box; a figure split by a page break is
drawn twice (once per page), each time reaching past the page edge (clipped).
The negative control prints a figure taller than a page and sees the check fail.
"""

from __future__ import annotations

import html as html_mod
import json
import re
import shutil
import subprocess
import zlib
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from lvsim import __version__
from lvsim.cli import app
from lvsim.output.report import (
    CHROMIUM_MISSING,
    RawHtml,
    ReportFigure,
    figure_png,
    find_chromium,
    img_tag,
    render_report,
    repr_html,
    summary_table,
    verdict_class,
    write_pdf,
)

runner = CliRunner()
CHROMIUM = find_chromium()
needs_chromium = pytest.mark.skipif(
    CHROMIUM is None,
    reason="chromium is not installed here (apt-get install chromium; .ci/run installs it)",
)
PAPER_FIGURES = 5  # fig4, fig5, Monte Carlo, fig8, fig8 rates
A4_PT = (595.0, 842.0)  # A4 in PDF points (210 x 297 mm)
# A PDF box and a drawn rectangle agree to within 1 pt (0.35 mm): Skia writes the
# media box as 594.96 x 841.92 and positions to 1/100 pt.
TOL_PT = 1.0


@pytest.fixture(scope="module")
def study_dir(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("paper-report")
    args = ["paper", "--out", str(out), "--quick", "--quiet", "--workers", "2", "--svg"]
    if CHROMIUM is not None:
        args.append("--pdf")
    r = runner.invoke(app, args)
    assert r.exit_code == 0, r.output
    return out


@pytest.fixture(scope="module")
def page(study_dir) -> str:
    return (study_dir / "report.html").read_text(encoding="utf-8")


# ----------------------------------------------------------------------------- the page
def test_paper_report_follows_the_template(page):
    # title block -> summary -> figures -> detail sections -> parameters (collapsed, last)
    order = [
        page.index('<header class="title-block">'),
        page.index('<section id="summary"'),
        page.index('<section id="figures"'),
        page.index("<h2>Comparison with the paper</h2>"),
        page.index('<details id="parameters"'),
    ]
    assert order == sorted(order)
    meta = page[order[0] : order[1]]
    for word in ("run", "vehicle", "lvsim", "date", "quick study", __version__):
        assert word in meta, word
    assert "seed (the paper's model" in html_mod.unescape(meta)  # both vehicles named
    assert "default (the car as built" in html_mod.unescape(meta)
    summary = page[order[1] : order[2]]
    assert summary.count("<tr>") == 1 + 7  # header + the seven findings
    assert '<td class="verdict ok">reproduced</td>' in summary
    figures = page[order[2] : order[3]]
    assert figures.count("<figure") == PAPER_FIGURES
    assert figures.count('src="data:image/png;base64,') == PAPER_FIGURES
    # the parameter table is inside <details>, which is closed on screen
    details = page[order[4] : page.index("</details>")]
    assert "leveling_valve.dead_time" in details and "value_table3" in details
    assert "<details open" not in page
    # the print stylesheet: A4, page numbers, figures kept whole
    for rule in ("@page", "size: A4", "counter(page)", "counter(pages)", "break-inside: avoid"):
        assert rule in page, rule
    assert not re.search(r'(src|href)="(https?:|//)', page)  # nothing fetched from outside


def test_svg_figures_beside_the_pngs(study_dir):
    for name in ("fig4_loops", "fig5_indicators", "fig_montecarlo", "fig8_peak_force"):
        svg = (study_dir / f"{name}.svg").read_text(encoding="utf-8")
        assert svg.lstrip().startswith("<?xml") and "<svg" in svg
    png = (study_dir / "fig5_indicators.png").read_bytes()
    dpi = _png_dpi(png)
    assert dpi == pytest.approx(200, abs=1)  # printable resolution (report.PRINT_DPI)


def _png_dpi(png: bytes) -> float:
    """Resolution from the PNG's pHYs chunk [dots per inch]."""
    i = png.index(b"pHYs")
    ppm = int.from_bytes(png[i + 4 : i + 8], "big")
    return ppm * 0.0254


def test_summary_table_and_verdicts():
    rows = [
        {"quantity": "imbalance", "value": 0.05, "verdict": "OK"},
        {"quantity": "dQ/Q0", "value": 0.7, "verdict": "EXCEEDS limit 0.6"},
        {"quantity": "<script>", "value": "x", "verdict": "partly reproduced"},
    ]
    t = summary_table(rows)
    assert '<td class="num">0.05</td>' in t
    assert '<td class="verdict bad">EXCEEDS limit 0.6</td>' in t
    assert "&lt;script&gt;" in t and "<script>" not in t
    assert [verdict_class(v) for v in ("reproduced", "not reproduced", "not checked", "")] == [
        "ok",
        "bad",
        "partial",
        "",
    ]
    out = repr_html("lvsim X", rows, note="more")
    assert out.startswith('<div class="lvsim-repr">') and "lvsim X" in out and "more" in out


def test_analysis_report_uses_the_template(tmp_path):
    from tests.test_measured import make_study

    paths, _ = make_study(tmp_path, n=3)
    out = tmp_path / "an"
    r = runner.invoke(app, ["analyze", *map(str, paths), "--out", str(out), "--svg", "--quiet"])
    assert r.exit_code == 0, r.output
    text = (out / "analysis.html").read_text(encoding="utf-8")
    assert text.index('<section id="summary"') < text.index('<section id="figures"')
    assert "records analysed" in text and "3 of 3" in text
    assert text.count("data:image/png;base64,") == 2 + 3  # Fig. 7, Fig. 8, three loops
    assert '<details id="parameters"' in text and "lever_length" in text
    assert (out / "variation_vs_indicators.svg").is_file()
    assert (out / "loops" / "case00.svg").is_file()


# ----------------------------------------------------------------------------- --pdf
def test_pdf_without_chromium_is_one_line_and_exit_2(tmp_path, monkeypatch):
    monkeypatch.setenv("PATH", str(tmp_path / "empty"))  # no browser on PATH
    for args in (
        ["paper", "--out", str(tmp_path / "p"), "--quick", "--pdf"],
        ["analyze", str(tmp_path / "absent.csv"), "--out", str(tmp_path / "a"), "--pdf"],
        ["fit", str(tmp_path / "absent.csv"), "--params", "alpha_in", "--out",
         str(tmp_path / "f"), "--pdf"],
    ):  # fmt: skip
        r = runner.invoke(app, args)
        assert r.exit_code == 2, r.output
        lines = r.output.strip().splitlines()
        assert lines == [f"lvsim: error: {CHROMIUM_MISSING}"]
        assert "install the 'chromium' package" in lines[0]
    for name in ("p", "a", "f"):
        assert not (tmp_path / name).exists()  # refused before any work


# ----------------------------------------------------------------------------- browser
def _chromium(url: str, profile: Path, *extra: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu",
         "--disable-background-networking", "--disable-component-update", "--disable-sync",
         "--no-first-run", f"--user-data-dir={profile}", *extra, url],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip


# Injected into a copy of the page: on `load`, the viewport and where the summary table
# and the first figure are, written into <pre id="lvsim-layout"> for --dump-dom.
_LAYOUT_PROBE = """<script>
window.addEventListener('load', function () {
  function box(el) {
    if (!el) { return null; }
    var r = el.getBoundingClientRect();
    return {top: r.top, bottom: r.bottom, left: r.left, right: r.right, height: r.height};
  }
  var img = document.querySelector('#figures figure img');
  var report = {
    width: window.innerWidth, height: window.innerHeight,
    summary: box(document.querySelector('#summary table.summary')),
    figure: box(img),
    figure_loaded: !!(img && img.complete && img.naturalWidth > 0)
  };
  var pre = document.createElement('pre');
  pre.id = 'lvsim-layout';
  pre.textContent = JSON.stringify(report);
  document.body.appendChild(pre);
});
</script>"""


def first_screen(page: Path, work: Path, size=(1280, 800)) -> dict:
    """Open ``page`` in headless Chromium with a ``size`` viewport: its first screen's layout.

    Headless Chromium's ``--dump-dom`` lays the page out in a viewport smaller
    than ``--window-size`` (it keeps room for a window frame: 800 gives 657 px
    here), so a first run measures that difference and a second one opens the
    page with the window grown by it, which gives the asked viewport exactly.
    """
    work.mkdir(parents=True, exist_ok=True)
    probed = work / page.name
    probed.write_text(
        page.read_text(encoding="utf-8").replace("<head>", "<head>" + _LAYOUT_PROBE, 1),
        encoding="utf-8",
    )

    def layout(height: int, run: int) -> dict:
        dom = _chromium(
            probed.resolve().as_uri(), work / f"profile{run}", "--dump-dom",
            "--virtual-time-budget=10000", f"--window-size={size[0]},{height}",
        )  # fmt: skip
        found = re.search(r'<pre id="lvsim-layout">(.*?)</pre>', dom.stdout, re.S)
        assert found, f"the probe did not report; chromium said: {dom.stderr[-2000:]}"
        return json.loads(html_mod.unescape(found.group(1)))

    first = layout(size[1], 1)
    if first["height"] == size[1]:
        return first
    return layout(2 * size[1] - first["height"], 2)


@needs_chromium
def test_first_screen_shows_the_summary_and_a_figure(study_dir, tmp_path):
    layout = first_screen(study_dir / "report.html", tmp_path)
    assert (layout["width"], layout["height"]) == (1280, 800), layout
    height = layout["height"]
    summary, figure = layout["summary"], layout["figure"]
    # the whole summary table and the whole first figure lie within the first screen
    assert summary is not None and 0 <= summary["top"] and summary["bottom"] <= height, layout
    assert figure is not None and layout["figure_loaded"], layout
    assert summary["bottom"] <= figure["top"] and figure["bottom"] <= height, layout
    assert figure["height"] >= 200, layout  # a figure one can read, not a thumbnail
    # and a screenshot of that screen is not blank
    shot = tmp_path / "first.png"
    _chromium(
        (study_dir / "report.html").resolve().as_uri(), tmp_path / "profile-shot",
        f"--screenshot={shot}", "--window-size=1280,800",
    )  # fmt: skip
    from matplotlib.image import imread

    pixels = imread(shot)
    assert pixels.shape[:2] == (800, 1280)
    assert pixels[..., :3].std() > 0.05


# ----------------------------------------------------------------------------- PDF reading
def _objects(data: bytes) -> dict[int, bytes]:
    """The PDF's objects by number, sliced at the offsets of the cross-reference table."""
    start = int(re.findall(rb"startxref\s+(\d+)", data)[-1])
    m = re.match(rb"xref\s+(\d+)\s+(\d+)\s+", data[start:])
    assert m, "no classic xref table (a cross-reference stream is not read here)"
    first, count = int(m.group(1)), int(m.group(2))
    pos = start + m.end()
    offsets = {}
    for k in range(count):
        entry = data[pos + 20 * k : pos + 20 * k + 20]
        off, _gen, kind = entry.split()[:3]
        if kind == b"n":
            offsets[first + k] = int(off)
    bounds = sorted(offsets.values()) + [start]
    out = {}
    for num, off in offsets.items():
        end = bounds[bounds.index(off) + 1]
        out[num] = data[off:end]
    return out


def _dict_part(obj: bytes) -> bytes:
    return obj.split(b"stream", 1)[0]


def _stream(obj: bytes) -> bytes:
    head, rest = obj.split(b"stream", 1)
    rest = rest[2:] if rest.startswith(b"\r\n") else rest[1:]
    length = int(re.search(rb"/Length\s+(\d+)", head).group(1))
    raw = rest[:length]
    return zlib.decompress(raw) if b"/FlateDecode" in head else raw


def _ref(text: bytes, key: bytes) -> int | None:
    m = re.search(rb"/" + key + rb"\s+(\d+)\s+0\s+R", text)
    return int(m.group(1)) if m else None


def _xobjects(resources: bytes, objs: dict[int, bytes]) -> dict[bytes, int]:
    ref = _ref(resources, b"Resources")
    if ref is not None:
        resources = _dict_part(objs[ref])
    m = re.search(rb"/XObject\s*<<(.*?)>>", resources, re.S)
    if not m:
        return {}
    return {n: int(r) for n, r in re.findall(rb"/(\w+)\s+(\d+)\s+0\s+R", m.group(1))}


_TOKEN = re.compile(
    rb"/[^\s/\[\]<>()%]+|[-+]?(?:\d+\.?\d*|\.\d+)|<[0-9A-Fa-f\s]*>|\((?:\\.|[^\\)])*\)"
    rb"|[A-Za-z'\"*]+|\[|\]"
)


def _mul(m, n):
    """PDF matrix product m x n ([a b c d e f], row vectors: m applied first)."""
    a, b, c, d, e, f = m
    A, B, C, D, E, F = n
    return [a * A + b * C, a * B + b * D, c * A + d * C, c * B + d * D,
            e * A + f * C + E, e * B + f * D + F]  # fmt: skip


def _draws(content: bytes, xobjs, objs, ctm, out):
    """Follow a content stream: each image drawn -> (object number, bbox) in ``out``."""
    stack, operands = [], []
    for tok in _TOKEN.findall(content):
        if tok[:1] in b"+-.0123456789":
            operands.append(float(tok))
        elif tok[:1] == b"/":
            operands.append(tok[1:])
        elif tok == b"q":
            stack.append(ctm)
            operands = []
        elif tok == b"Q":
            ctm = stack.pop() if stack else ctm
            operands = []
        elif tok == b"cm":
            ctm = _mul([float(x) for x in operands[-6:]], ctm)
            operands = []
        elif tok == b"Do":
            num = xobjs.get(operands[-1])
            operands = []
            if num is None:
                continue
            head = _dict_part(objs[num])
            if b"/Subtype /Image" in head:
                corners = [(0, 0), (1, 0), (0, 1), (1, 1)]
                xs = [ctm[0] * x + ctm[2] * y + ctm[4] for x, y in corners]
                ys = [ctm[1] * x + ctm[3] * y + ctm[5] for x, y in corners]
                out.append((num, (min(xs), min(ys), max(xs), max(ys))))
            elif b"/Subtype /Form" in head:
                m = re.search(rb"/Matrix\s*\[([^\]]*)\]", head)
                form = [float(x) for x in m.group(1).split()] if m else [1, 0, 0, 1, 0, 0]
                _draws(_stream(objs[num]), _xobjects(head, objs) or xobjs, objs,
                       _mul(form, ctm), out)  # fmt: skip
        elif tok in (b"[", b"]") or tok[:1] in b"<(":
            continue
        else:
            operands = []


def pdf_images(path: Path) -> list[dict]:
    """Every page of a PDF: its box and the images drawn on it, with where.

    Returns one dict per page, in page order: ``box`` (x0, y0, x1, y1) [pt] and
    ``images``, a list of (image object number, drawn bbox [pt]).
    """
    objs = _objects(path.read_bytes())
    root = _ref(objs[_ref(path.read_bytes().rsplit(b"trailer", 1)[-1], b"Root")], b"Pages")
    kids = re.search(rb"/Kids\s*\[([^\]]*)\]", _dict_part(objs[root])).group(1)
    order = [int(n) for n in re.findall(rb"(\d+)\s+0\s+R", kids)]
    pages = []
    for num in order:
        head = _dict_part(objs[num])
        if b"/Type /Pages" in head:  # a nested page tree: not written by Chromium
            raise AssertionError("nested page tree")
        box = [float(x) for x in re.search(rb"/MediaBox\s*\[([^\]]*)\]", head).group(1).split()]
        contents = re.search(rb"/Contents\s+(?:(\d+)\s+0\s+R|\[([^\]]*)\])", head)
        refs = [contents.group(1)] if contents.group(1) else re.findall(
            rb"(\d+)\s+0\s+R", contents.group(2))  # fmt: skip
        content = b"\n".join(_stream(objs[int(r)]) for r in refs)
        drawn: list = []
        _draws(content, _xobjects(head, objs), objs, [1, 0, 0, 1, 0, 0], drawn)
        pages.append({"box": box, "images": drawn})
    return pages


def figures_cut(pages: list[dict]) -> list[str]:
    """What is wrong with the figures of a printed PDF (empty if every one is whole)."""
    problems = []
    seen: dict[int, int] = {}
    for p, page in enumerate(pages, start=1):
        x0, y0, x1, y1 = page["box"]
        for num, (bx0, by0, bx1, by1) in page["images"]:
            if num in seen and seen[num] != p:
                problems.append(f"image {num} drawn on pages {seen[num]} and {p}")
            seen[num] = p
            if bx0 < x0 - TOL_PT or by0 < y0 - TOL_PT or bx1 > x1 + TOL_PT or by1 > y1 + TOL_PT:
                problems.append(
                    f"image {num} on page {p} reaches past the page: "
                    f"({bx0:.0f}, {by0:.0f}, {bx1:.0f}, {by1:.0f}) in ({x0}, {y0}, {x1}, {y1})"
                )
    return problems


@needs_chromium
def test_pdf_prints_a4_with_every_figure_whole(study_dir):
    pdf = study_dir / "report.pdf"
    assert pdf.read_bytes()[:5] == b"%PDF-"
    pages = pdf_images(pdf)
    assert len(pages) >= 3  # summary and figures, tables, parameters
    for page in pages:
        w, h = page["box"][2] - page["box"][0], page["box"][3] - page["box"][1]
        assert (w, h) == pytest.approx(A4_PT, abs=TOL_PT)
    drawn = {num for page in pages for num, _ in page["images"]}
    assert len(drawn) == PAPER_FIGURES
    assert figures_cut(pages) == []
    # every figure fills a good part of the page width (not shrunk to a stamp)
    widths = [bx1 - bx0 for page in pages for _, (bx0, _b, bx1, _t) in page["images"]]
    assert min(widths) > 0.5 * A4_PT[0]
    if shutil.which("pdftotext"):  # poppler-utils, where installed: the page numbers
        text = subprocess.run(
            ["pdftotext", str(pdf), "-"], capture_output=True, text=True, check=True
        ).stdout
        assert f"page 1 of {len(pages)}" in text and f"page {len(pages)} of {len(pages)}" in text
        assert "leveling_valve.dead_time" in text  # the parameters are printed (opened)


@needs_chromium
def test_pdf_check_catches_a_split_figure(tmp_path):
    """Negative control: a figure taller than a page is split, and the check says so."""
    from matplotlib.figure import Figure

    def figure(color: str) -> Figure:
        fig = Figure(figsize=(4, 3))
        ax = fig.add_subplot()
        ax.plot(np.arange(10), np.arange(10) ** 2, color=color)
        ax.set_xlabel("x [-]")
        ax.set_ylabel("y [-]")
        return fig

    tall = img_tag(figure_png(figure("tab:red"), dpi=50), alt="taller than a page")
    tall = RawHtml(tall.replace("<img ", '<img style="width: 100mm; height: 330mm; '
                                'max-height: none" ', 1))  # fmt: skip
    page = render_report(
        "split",
        what="a negative control",
        figures=[ReportFigure(figure("tab:blue"), "a normal figure, whole")],
        sections=[("tall", [RawHtml("<figure>"), tall, RawHtml("</figure>")])],
    )
    src = tmp_path / "split.html"
    src.write_text(page, encoding="utf-8")
    pages = pdf_images(write_pdf(src))
    problems = figures_cut(pages)
    assert any("reaches past the page" in p for p in problems), pages
    assert any("drawn on pages" in p for p in problems), pages  # sliced: drawn on two pages
