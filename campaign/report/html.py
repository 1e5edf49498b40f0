"""The report as one self-contained HTML file: inline CSS, figures as base64 PNG data
URIs, no scripts and no external assets, so it can be mailed or archived as it is.
Every text is escaped here; callers pass plain text."""

from __future__ import annotations

import base64
from collections.abc import Sequence
from dataclasses import dataclass, field
from html import escape

from campaign.report.plotting import ReportFigure

CSS = """
body { font-family: -apple-system, "Segoe UI", Helvetica, Arial, sans-serif; color: #1d2329; margin: 0;
       background: #f4f5f7; line-height: 1.45; }
main { max-width: 1100px; margin: 0 auto; padding: 24px 32px 48px; background: #fff; }
h1 { font-size: 1.6em; margin: 0.2em 0 0.1em; }
h2 { font-size: 1.25em; border-bottom: 2px solid #1f4e79; padding-bottom: 3px; margin-top: 2em; }
h3 { font-size: 1.05em; margin-top: 1.5em; }
p.lead { color: #4a5560; margin-top: 0; }
nav ol { columns: 2; font-size: 0.92em; }
figure { margin: 1.2em 0 1.8em; }
figure img { max-width: 100%; height: auto; border: 1px solid #e3e6ea; }
figcaption { font-size: 0.9em; color: #333; margin-top: 6px; }
figcaption b { color: #1f4e79; }
.skipped { background: #fff8e5; border-left: 4px solid #d08a1a; padding: 6px 12px; font-size: 0.93em; }
table { border-collapse: collapse; font-size: 0.84em; margin: 0.6em 0 0.3em; }
th, td { border: 1px solid #d5d9de; padding: 3px 7px; text-align: right; white-space: nowrap; }
th { background: #eef1f5; }
td.text, th.text { text-align: left; white-space: normal; }
td.good { background: #e3f1df; } td.fair { background: #fdf1d8; } td.poor { background: #f7dcdc; }
td.pass { color: #1d6b2c; font-weight: 600; } td.fail { color: #a51d1d; font-weight: 600; }
caption { caption-side: top; text-align: left; font-weight: 600; padding-bottom: 4px; }
.wide { overflow-x: auto; }
.note { font-size: 0.86em; color: #4a5560; }
dl.meta { display: grid; grid-template-columns: max-content auto; gap: 2px 16px; font-size: 0.92em; }
dl.meta dt { color: #4a5560; } dl.meta dd { margin: 0; }
"""


@dataclass(frozen=True)
class Cell:
    text: str
    shade: str = ""
    """'', 'good', 'fair' or 'poor' (the NRMSE shading), 'pass' or 'fail' (a verdict)."""


@dataclass(frozen=True)
class Table:
    caption: str
    header: Sequence[str]
    rows: Sequence[Sequence[str | Cell]]
    text_columns: int = 1
    """The leading columns holding text (left-aligned)."""
    note: str = ""


@dataclass
class Section:
    anchor: str
    heading: str
    paragraphs: list[str] = field(default_factory=list)
    blocks: Sequence[ReportFigure | Table | str] = field(default_factory=list)
    """Figures, tables, and (as str) a sentence saying why a figure is not there."""
    level: int = 2


def document(title: str, lead: str, meta: list[tuple[str, str]], sections: list[Section]) -> str:
    _check_unique_ids(sections)
    numbers = _figure_numbers(sections)
    parts = [
        "<!DOCTYPE html>", '<html lang="en">', "<head>", '<meta charset="utf-8">',
        '<meta name="viewport" content="width=device-width, initial-scale=1">',
        f"<title>{escape(title)}</title>", f"<style>{CSS}</style>", "</head>", "<body>", "<main>",
        f"<h1>{escape(title)}</h1>", f'<p class="lead">{escape(lead)}</p>', _meta(meta), _contents(sections),
    ]
    parts += [_section(s, numbers) for s in sections]
    parts += ["</main>", "</body>", "</html>"]
    return "\n".join(parts) + "\n"


def _check_unique_ids(sections: list[Section]) -> None:
    """Section anchors and figure names are the page's element ids: a link must find one."""
    ids = [s.anchor for s in sections] + [b.name for s in sections for b in s.blocks if isinstance(b, ReportFigure)]
    repeated = sorted({i for i in ids if ids.count(i) > 1})
    if repeated:
        raise ValueError(f"element ids used twice on the page: {', '.join(repeated)}")


def _figure_numbers(sections: list[Section]) -> dict[str, int]:
    figures = [b for s in sections for b in s.blocks if isinstance(b, ReportFigure)]
    return {f.name: i + 1 for i, f in enumerate(figures)}


def _meta(meta: list[tuple[str, str]]) -> str:
    rows = "".join(f"<dt>{escape(k)}</dt><dd>{escape(v)}</dd>" for k, v in meta)
    return f'<dl class="meta">{rows}</dl>'


def _contents(sections: list[Section]) -> str:
    items = "".join(f'<li><a href="#{s.anchor}">{escape(s.heading)}</a></li>' for s in sections if s.level == 2)
    return f"<nav><h2>Contents</h2><ol>{items}</ol></nav>"


def _section(s: Section, numbers: dict[str, int]) -> str:
    h = f"h{s.level}"
    out = [f'<section id="{escape(s.anchor)}">', f"<{h}>{escape(s.heading)}</{h}>"]
    out += [f"<p>{escape(p)}</p>" for p in s.paragraphs]
    for block in s.blocks:
        if isinstance(block, ReportFigure):
            out.append(_figure(block, numbers[block.name]))
        elif isinstance(block, Table):
            out.append(_table(block))
        else:
            out.append(f'<p class="skipped">{escape(block)}</p>')
    out.append("</section>")
    return "\n".join(out)


def _figure(f: ReportFigure, number: int) -> str:
    data = base64.b64encode(f.png).decode("ascii")
    paper = f"mirrors the paper's {f.paper}" if f.paper.startswith("Fig") else f.paper
    return (
        f'<figure id="{escape(f.name)}"><img src="data:image/png;base64,{data}" alt="{escape(f.title)}">'
        f"<figcaption><b>Figure {number} ({escape(paper)}). {escape(f.title)}.</b> {escape(f.caption)} "
        f'<span class="note">[{escape(f.name)}.png]</span></figcaption></figure>'
    )


def _table(t: Table) -> str:
    head = "".join(f'<th class="text">{escape(h)}</th>' if i < t.text_columns else f"<th>{escape(h)}</th>"
                   for i, h in enumerate(t.header))
    body = "".join("<tr>" + "".join(_cell(c, i < t.text_columns) for i, c in enumerate(row)) + "</tr>" for row in t.rows)
    note = f'<p class="note">{escape(t.note)}</p>' if t.note else ""
    return (f'<div class="wide"><table><caption>{escape(t.caption)}</caption><thead><tr>{head}</tr></thead>'
            f"<tbody>{body}</tbody></table></div>{note}")


def _cell(c: str | Cell, text: bool) -> str:
    cell = c if isinstance(c, Cell) else Cell(c)
    classes = " ".join(x for x in ("text" if text else "", cell.shade) if x)
    attr = f' class="{classes}"' if classes else ""
    return f"<td{attr}>{escape(cell.text)}</td>"
