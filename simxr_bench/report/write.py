"""Write the report: ``report.md``, a self-contained ``report.html`` (plots embedded as
PNG data, the video as MP4 and GIF data), one CSV per table, the plots as PNG files
and the video files (:mod:`.media`: error over time, contact sheet, video of one sequence).

Numbers appear as the evaluation files hold them, rounded in md and html (one
decimal; acc and vel two), at full precision in the CSVs, whose ``source``
column says ``measured`` or ``paper``.
"""

from __future__ import annotations

import base64
import csv
import html
import io
import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from simxr_data.atomic import atomic_write_bytes

from ..metrics import table_metrics
from . import paper
from .intervals import Estimate
from .media import Media, MediaOptions, build_media
from .realism import realism_section
from .tables import JOINTS, Result, Table, build_tables

STYLE = (
    "<style>body{font-family:sans-serif;margin:2em;max-width:80em}table{border-collapse:collapse;"
    "margin:.5em 0}td,th{border:1px solid #bbb;padding:2px 6px;text-align:right}th{background:#eee}"
    "td:first-child,th:first-child{text-align:left}.note{color:#555}img,video{max-width:100%;height:auto}</style></head><body>"
)


def cell(value, column: str) -> str:
    if isinstance(value, Estimate):
        shown = cell(value.value, column)
        if value.low is None or value.high is None:
            return shown
        return f"{shown} [{cell(value.low, column)}, {cell(value.high, column)}]"
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "-"
    if isinstance(value, float):
        return f"{value:.{_digits(column)}f}"
    return str(value)


def _digits(column: str) -> int:
    """Decimals of a column's numbers: a metric's own (acc and vel two), else one."""
    return next((m.digits for m in table_metrics() if m.column == column), 1)


def _md_table(columns: list[str], rows: list[list]) -> list[str]:
    out = ["| " + " | ".join(columns) + " |", "|" + "---|" * len(columns)]
    out += ["| " + " | ".join(cell(v, c) for v, c in zip(r, columns)) + " |" for r in rows]
    return out


SEQUENCE_PLOTS = ("error_over_time", "contact_sheet")
EMBED_MP4_BYTES = 4 << 20  # larger MP4s stay beside the page (the GIF is always embedded)


def markdown(tables: list[Table], sources: list[Result], plots: dict[str, str], media: Media | None = None) -> str:
    """The report as markdown; ``plots``: name -> PNG file name (beside report.md)."""
    media = media or Media()
    lines = ["# SimXR benchmark report", "", "Made from saved evaluation files only:", ""]
    lines += [
        f"- `{r.path}` ({r.kind}: {r.data.get('method', r.data.get('imitator'))}"
        f"{', ' + r.variant if r.kind == 'method' else ''})"
        for r in sources
    ]
    if media.notes:
        lines += ["", "Notes:", ""] + [f"- {n}" for n in media.notes]
    for t in tables:
        lines += ["", f"## {t.title}", "", "Measured:", ""]
        lines += _md_table(t.columns, t.rows) if t.rows else ["(no evaluation of this kind given)"]
        lines += ["", "The paper's (published, at the paper's scale):", ""] + _md_table(t.paper_columns, t.paper_rows)
        if t.note:
            lines += ["", t.note]
    general = {k: v for k, v in plots.items() if k not in SEQUENCE_PLOTS}
    if general:
        lines += ["", "## Plots", ""] + [f"![{name}]({file})" for name, file in general.items()]
    if media.sequence and (media.images or media.video):
        lines += ["", f"## Sequence {media.sequence}", "", f"Dataset: `{media.dataset}`", ""]
        lines += [f"![{name}]({plots[name]})" for name in SEQUENCE_PLOTS if name in plots]
        if media.video:
            gif = next(p for p in media.video if p.suffix == ".gif")
            lines += ["", media.video_caption + ":", "", f"![video]({gif.name})"]
            lines += [f"[{p.name}]({p.name})" for p in media.video if p.suffix == ".mp4"]
    return "\n".join(lines) + "\n"


def _html_table(columns: list[str], rows: list[list]) -> str:
    head = "".join(f"<th>{html.escape(c)}</th>" for c in columns)
    body = "".join(
        "<tr>" + "".join(f"<td>{html.escape(cell(v, c))}</td>" for v, c in zip(r, columns)) + "</tr>" for r in rows
    )
    return f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


#: records on load, in <body> data attributes, what the browser could not show (the report's own check)
ASSET_CHECK = (
    "<script>window.addEventListener('load',function(){var b=document.body,"
    "imgs=[].filter.call(document.images,function(i){return !i.closest('video')}),"
    "vids=[].slice.call(document.querySelectorAll('video')),left=vids.length;"
    "b.dataset.images=imgs.length;b.dataset.videoFallbacks=b.dataset.videoFallbacks||0;b.dataset.brokenImages=imgs.filter(function(i){"
    "return !i.complete||i.naturalWidth===0}).length;b.dataset.videos=vids.length;"
    "var bad=0;function done(ok){if(!ok)bad++;if(--left<=0){b.dataset.brokenVideos=bad;"
    "b.dataset.check='done'}}if(!left){b.dataset.brokenVideos=0;b.dataset.check='done'}"
    "vids.forEach(function(v){if(v.readyState>=1&&v.videoWidth>0){done(true)}else{"
    "v.addEventListener('loadeddata',function(){done(v.videoWidth>0)},{once:true});"
    "v.addEventListener('error',function(){done(false)},{once:true,capture:true})}})})</script>"
)
#: a <source> that cannot be played swaps its <video> for the GIF inside it (and counts it in <body>)
GIF_FALLBACK = (
    "var v=this.parentNode,g=v.querySelector('img'),b=document.body;"
    "b.dataset.videoFallbacks=(+b.dataset.videoFallbacks||0)+1;if(g)v.replaceWith(g)"
)


def _data_uri(mime: str, data: bytes) -> str:
    return f"data:{mime};base64,{base64.b64encode(data).decode()}"


def _video_html(media: Media) -> str:
    gif = next(p for p in media.video if p.suffix == ".gif")
    img = f"<img alt='video (GIF)' src='{_data_uri('image/gif', gif.read_bytes())}'>"
    mp4 = next((p for p in media.video if p.suffix == ".mp4"), None)
    if mp4 is None:
        return f"<p>{html.escape(media.video_caption)}</p>{img}"
    data = mp4.read_bytes()
    src = _data_uri("video/mp4", data) if len(data) <= EMBED_MP4_BYTES else html.escape(mp4.name)
    return (
        f"<p>{html.escape(media.video_caption)}</p><video controls loop muted autoplay playsinline>"
        f"<source type='video/mp4' src='{src}' onerror=\"{GIF_FALLBACK}\">{img}</video>"
    )


def html_page(
    tables: list[Table], sources: list[Result], plots: dict[str, bytes], media: Media | None = None, extra: str = ""
) -> str:
    """The self-contained page: every image (and the MP4 up to :data:`EMBED_MP4_BYTES`) as data;
    ``extra``: HTML sections added at the end (the synthetic-versus-real section)."""
    media = media or Media()
    parts = [
        "<!doctype html><html><head><meta charset='utf-8'><title>SimXR benchmark report</title>",
        STYLE,
        "<h1>SimXR benchmark report</h1><p>Made from saved evaluation files only:</p><ul>",
    ]
    parts += [f"<li><code>{html.escape(str(r.path))}</code> ({r.kind})</li>" for r in sources]
    parts.append("</ul>")
    if media.notes:
        parts.append(
            "<section id='notes'><h2>Notes</h2><ul>"
            + "".join(f"<li class='note'>{html.escape(n)}</li>" for n in media.notes)
            + "</ul></section>"
        )
    for t in tables:
        parts.append(f"<section id='{t.key}'><h2>{html.escape(t.title)}</h2><h3>Measured</h3>")
        parts.append(_html_table(t.columns, t.rows) if t.rows else "<p>(no evaluation of this kind given)</p>")
        parts.append(
            "<h3>The paper's (published, at the paper's scale)</h3>" + _html_table(t.paper_columns, t.paper_rows)
        )
        if t.note:
            parts.append(f"<p class='note'>{html.escape(t.note)}</p>")
        parts.append("</section>")
    for name, png in plots.items():
        if name not in SEQUENCE_PLOTS:
            parts.append(
                f"<h2>{html.escape(name)}</h2><img alt='{html.escape(name)}' src='{_data_uri('image/png', png)}'>"
            )
    if media.sequence and (media.images or media.video):
        parts.append(
            f"<section id='sequence'><h2>Sequence {html.escape(media.sequence)}</h2>"
            f"<p class='note'>Dataset: <code>{html.escape(str(media.dataset))}</code></p>"
        )
        for name in SEQUENCE_PLOTS:
            if name in plots:
                parts.append(
                    f"<h3>{html.escape(name)}</h3><img alt='{name}' src='{_data_uri('image/png', plots[name])}'>"
                )
        if media.video:
            parts.append("<h3>video</h3>" + _video_html(media))
        parts.append("</section>")
    parts.append(extra + ASSET_CHECK + "</body></html>")
    return "\n".join(parts)


def write_csv(path: Path, table: Table) -> None:
    """The table at full precision; a column holding intervals gets ``<column> low`` and
    ``<column> high`` beside it."""
    with_interval = {c for r in table.rows for v, c in zip(r, table.columns) if isinstance(v, Estimate)}
    header = [x for c in table.columns for x in ((c, f"{c} low", f"{c} high") if c in with_interval else (c,))]

    def plain(v) -> str | float:
        return "" if v is None else v

    def cells(values: list, columns: list[str]) -> list:
        out = []
        for v, c in zip(values, columns):
            if c not in with_interval:
                out.append(plain(v))
            elif isinstance(v, Estimate):
                out += [v.value, plain(v.low), plain(v.high)]
            else:
                out += [plain(v), "", ""]
        return out

    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow(["source", *header])
    for r in table.rows:
        w.writerow(["measured", *cells(r, table.columns)])
    for r in table.paper_rows:  # the paper's columns, aligned by name
        by_name = dict(zip(table.paper_columns, r))
        w.writerow(["paper", *cells([by_name.get(c) for c in table.columns], table.columns)])
    atomic_write_bytes(path, buf.getvalue().encode())


def _png(fig) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=90)
    return buf.getvalue()


def plots(sources: list[Result]) -> dict[str, bytes]:
    """Per-joint PA-MPJPE bars (measured and the paper's) and training curves of the runs
    whose logs sit beside their checkpoints."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out: dict[str, bytes] = {}
    methods = [r for r in sources if r.kind == "method"]
    if methods:
        fig, ax = plt.subplots(figsize=(11, 3.5))
        series = [(f"{r.data['method']} ({r.variant}, measured)", r.data["per_joint_pa_mpjpe"]) for r in methods]
        series += [(f"{k} (paper)", v) for k, v in paper.TABLE4.items()]
        width = 0.8 / len(series)
        x = np.arange(len(JOINTS))
        for i, (label, values) in enumerate(series):
            ax.bar(x + i * width, [values.get(j) or 0.0 for j in JOINTS], width, label=label)
        ax.set_xticks(x + 0.4 - width / 2, JOINTS, rotation=30)
        ax.set_ylabel("PA-MPJPE (mm)")
        ax.legend(fontsize=7)
        fig.tight_layout()
        out["per_joint_pa_mpjpe"] = _png(fig)
        plt.close(fig)
    curves = []
    for r in methods:
        log = Path(r.data["source"].get("checkpoint", "")).parent / "log.jsonl"
        if log.is_file():
            history = [json.loads(line) for line in log.read_text().splitlines() if line.strip()]
            if any(h.get("train_succ") is not None for h in history):  # runs with closed-loop evaluations
                curves.append((f"{log.parent.name} ({r.variant})", history))
    if curves:
        fig, axes = plt.subplots(1, 2, figsize=(11, 3.5))
        for label, hist in curves:
            evals = [h for h in hist if h.get("train_succ") is not None]
            axes[0].plot([h["samples"] for h in evals], [100 * h["train_succ"] for h in evals], "o-", label=label)
            axes[1].plot([h["samples"] for h in evals], [h["train_g_mpjpe"] for h in evals], "o-", label=label)
        axes[0].set(xlabel="samples", ylabel="Succ (%), training sequences")
        axes[1].set(xlabel="samples", ylabel="G-MPJPE (mm) until the fall")
        axes[0].legend(fontsize=7)
        fig.tight_layout()
        out["training_curves"] = _png(fig)
        plt.close(fig)
    return out


@dataclass(frozen=True)
class ReportFiles:
    """What :func:`write_report` wrote, and the notes on what it could not make here."""

    html: Path
    files: list[Path]
    notes: list[str]
    sequence: str | None


def write_report(
    sources: list[Result], out: str | Path, options: MediaOptions | None = None, realism: list[Path] = ()
) -> ReportFiles:
    """Everything of the module doc into folder ``out``; ``realism``: ``simxr-data realism`` JSON
    files, shown as the synthetic-versus-real section (:mod:`.realism`)."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    tables = build_tables(sources)
    section = realism_section(list(realism)) if realism else None  # checked before the long part
    media = build_media(sources, out, options or MediaOptions())
    images = {**plots(sources), **media.images}
    files = {}
    for name, png in images.items():
        atomic_write_bytes(out / f"{name}.png", png)
        files[name] = f"{name}.png"
    for t in tables:
        write_csv(out / f"{t.key}.csv", t)
    for name, png in (section.images if section else {}).items():
        atomic_write_bytes(out / name, png)
    extra_md, extra_html = (section.markdown, section.html) if section else ("", "")
    atomic_write_bytes(out / "report.md", (markdown(tables, sources, files, media) + extra_md).encode())
    atomic_write_bytes(out / "report.html", html_page(tables, sources, images, media, extra_html).encode())
    written = [
        out / "report.md",
        out / "report.html",
        *(out / f"{t.key}.csv" for t in tables),
        *(out / f for f in files.values()),
        *(out / name for name in (section.images if section else {})),
        *media.video,
    ]
    return ReportFiles(out / "report.html", written, media.notes, media.sequence)
