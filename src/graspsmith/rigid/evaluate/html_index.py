"""The static HTML index of an evaluation report: headline table and linked pictures."""

from __future__ import annotations

import html
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from graspsmith.data.atomic import atomic_write_bytes
from graspsmith.errors import ConfigError


@dataclass(frozen=True)
class ReportSection:
    """One section of the HTML index.

    Attributes:
        title: heading.
        images: image paths, relative to the report directory (or absolute inside it).
        text: a paragraph below the heading (plain text, escaped).
        table: optional metrics table, ``{row name: {column: value}}``; floats are shown
            with 3 decimals, None as an en dash.
    """

    title: str
    images: tuple[str, ...] = ()
    text: str = ""
    table: Mapping[str, Mapping[str, Any]] | None = None


def headline_table(metrics: Mapping[str, Mapping[str, Any]]) -> dict[str, dict[str, Any]]:
    """Headline rows ``"protocol / hand"`` -> grasps, success rate, UGR, D [mm] from
    ``{protocol: summarize(...) output}`` (the overall block as hand ``all``)."""
    rows: dict[str, dict[str, Any]] = {}
    for proto, s in metrics.items():
        blocks = {"all": s.get("overall", {}), **s.get("per_hand", {})}
        for hand, b in blocks.items():
            rows[f"{proto} / {hand}"] = {"grasps": b.get("n_grasps"), "success rate": b.get("success_rate"),
                                         "UGR": b.get("ugr"), "D [mm]": b.get("penetration_mm")}
    return rows


def _cell(v: Any) -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "&ndash;"
    if isinstance(v, float | np.floating):
        return f"{float(v):.3f}"
    return html.escape(str(v))


_CSS = """body{font-family:sans-serif;margin:1.5em;color:#222;max-width:1200px}
h1{font-size:1.5em}h2{font-size:1.2em;margin-top:1.5em;border-bottom:1px solid #ccc}
table{border-collapse:collapse;margin:.5em 0}td,th{border:1px solid #bbb;padding:.2em .6em;
text-align:right}th:first-child,td:first-child{text-align:left}img{max-width:100%;
margin:.3em 0;border:1px solid #ddd;display:block}"""


def write_index_html(report_dir: str | Path, sections: Sequence[ReportSection], *,
                     title: str = "graspsmith report") -> Path:
    """Write ``report_dir/index.html``: one section per entry, images linked relatively.

    Args:
        report_dir: the report folder; every image must lie inside it.
        sections: the sections, in order.
        title: page title.
    Returns:
        The written ``index.html``.
    Raises:
        ConfigError: an image outside ``report_dir``.
        AssetNotFoundError: an image that does not exist.
    """
    from graspsmith.errors import AssetNotFoundError

    root = Path(report_dir).resolve()
    parts = ["<!DOCTYPE html>", '<html lang="en"><head><meta charset="utf-8">',
             f"<title>{html.escape(title)}</title><style>{_CSS}</style></head><body>",
             f"<h1>{html.escape(title)}</h1>"]
    for sec in sections:
        parts.append(f"<h2>{html.escape(sec.title)}</h2>")
        if sec.text:
            parts.append(f"<p>{html.escape(sec.text)}</p>")
        if sec.table:
            cols: list[str] = []
            for row in sec.table.values():
                cols += [c for c in row if c not in cols]
            parts.append("<table><tr><th></th>" + "".join(f"<th>{html.escape(c)}</th>" for c in cols) + "</tr>")
            for name, row in sec.table.items():
                parts.append(f"<tr><td>{html.escape(name)}</td>"
                             + "".join(f"<td>{_cell(row.get(c))}</td>" for c in cols) + "</tr>")
            parts.append("</table>")
        for img in sec.images:
            p = Path(img)
            full = (p if p.is_absolute() else root / p).resolve()
            if not full.is_relative_to(root):
                raise ConfigError(f"image {img} lies outside the report directory {root}")
            if not full.is_file():
                raise AssetNotFoundError(f"image {full} does not exist")
            rel = full.relative_to(root).as_posix()
            parts.append(f'<img src="{html.escape(rel)}" alt="{html.escape(rel)}">')
    parts.append("</body></html>\n")
    out = root / "index.html"
    atomic_write_bytes(out, "\n".join(parts).encode())
    return out


__all__ = ["ReportSection", "headline_table", "write_index_html"]
