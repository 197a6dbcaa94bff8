"""The report's synthetic-versus-real section, from ``simxr-data realism``'s JSON.

Per real source of each file: a table of every image statistic (real and synthetic 5th /
50th / 95th percentiles, the real 5th and 95th percentiles' ranks among the synthetic
images, the verdict) and how many statistics are covered; the file's figure
(``realism.png`` beside it) where present. Numbers as the file holds them, rounded.
"""

from __future__ import annotations

import base64
import html
import json
import math
from dataclasses import dataclass, field
from pathlib import Path

from simxr_data.errors import InputError
from simxr_data.realism.compare import FORMAT, VERSION
from simxr_data.realism.run import PNG_NAME

TITLE = "Synthetic against real: image statistics"
COLUMNS = ["statistic", "real p5 / p50 / p95", "synthetic p5 / p50 / p95", "real p5, p95 rank in synthetic", "verdict"]


@dataclass(frozen=True)
class RealismSection:
    """The section as markdown lines and HTML, and its figures (file name -> PNG bytes)."""

    markdown: str
    html: str
    images: dict[str, bytes] = field(default_factory=dict)


def load_realism(path: str | Path) -> dict:
    """A ``simxr-realism`` JSON file, checked (one-line :class:`InputError` otherwise)."""
    path = Path(path)
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        raise InputError(path, f"cannot read: {exc}") from None
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        got = data.get("format") if isinstance(data, dict) else None
        raise InputError(path, f"not a simxr-data realism file (format {got!r}; expected {FORMAT})")
    if int(data.get("version", 0)) != VERSION:
        raise InputError(path, f"{FORMAT} version {data.get('version')}; this toolkit reads version {VERSION}")
    return data


def _num(v, unit: str) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    return f"{v:.4f}" if unit == "share" else f"{v:.2f}"


def _rows(comparison: dict) -> list[list[str]]:
    return [
        [
            f"{r['label']} ({r['unit']})",
            " / ".join(_num(v, r["unit"]) for v in r["real_p5_p50_p95"]),
            " / ".join(_num(v, r["unit"]) for v in r["synthetic_p5_p50_p95"]),
            ", ".join("-" if v is None else f"{v:.1f} %" for v in r["real_p5_p95_rank_in_synthetic_pct"]),
            r["verdict"],
        ]
        for r in comparison["rows"]
    ]


def _covered(comparison: dict) -> str:
    verdicts = [r["verdict"] for r in comparison["rows"]]
    return f"{verdicts.count('covered')} of {len(verdicts)} statistics covered"


def realism_section(paths: list[Path]) -> RealismSection:
    """The section for the realism files ``paths`` (each checked by :func:`load_realism`)."""
    md = ["", f"## {TITLE}", ""]
    parts = [f"<section id='realism'><h2>{html.escape(TITLE)}</h2>"]
    images: dict[str, bytes] = {}
    note = (
        "Per image statistic: where the real frames' 5th-95th percentiles fall among the synthetic images' "
        "central 95 % (covered, below, above or wider), both at the dataset's output size."
    )
    md += [note]
    parts.append(f"<p class='note'>{html.escape(note)}</p>")
    for i, path in enumerate(paths):
        data = load_realism(path)
        syn = data["synthetic"]
        head = f"Dataset `{data['dataset']}` ({syn['images']} images), from `{path}`"
        md += ["", head]
        parts.append(f"<h3>{html.escape(head.replace('`', ''))}</h3>")
        for c in data["comparisons"]:
            caption = f"Real: `{c['name']}` ({c['kind']}, {c['images']} images): {_covered(c)}"
            rows = _rows(c)
            md += ["", caption, "", "| " + " | ".join(COLUMNS) + " |", "|" + "---|" * len(COLUMNS)]
            md += ["| " + " | ".join(r) + " |" for r in rows]
            body = "".join("<tr>" + "".join(f"<td>{html.escape(v)}</td>" for v in r) + "</tr>" for r in rows)
            heads = "".join(f"<th>{html.escape(col)}</th>" for col in COLUMNS)
            parts.append(
                f"<p>{html.escape(caption.replace('`', ''))}</p>"
                f"<table><thead><tr>{heads}</tr></thead><tbody>{body}</tbody></table>"
            )
        png = Path(path).parent / PNG_NAME
        if png.is_file():
            name = f"realism_{i}.png" if len(paths) > 1 else "realism.png"
            images[name] = png.read_bytes()
            md += ["", f"![realism]({name})"]
            parts.append(f"<img alt='realism' src='data:image/png;base64,{_b64(images[name])}'>")
    parts.append("</section>")
    return RealismSection("\n".join(md) + "\n", "\n".join(parts), images)


def _b64(data: bytes) -> str:
    return base64.b64encode(data).decode()
