"""One report, two formats: a list of blocks rendered as Markdown and as self-contained HTML.

Blocks are tuples: ``("h1"|"h2"|"h3", text)``, ``("p", text)``,
``("table", DataFrame)``, ``("figure", relative_path, caption)``,
``("links", [(text, relative_path), ...])``.  Paths are relative to the
report's folder, so both files open from disk with the images beside them.
"""
from __future__ import annotations

import html
from pathlib import Path
import re

import numpy as np
import pandas as pd

CSS = """
body { font-family: system-ui, sans-serif; margin: 2em auto; max-width: 72em; color: #222; line-height: 1.4; }
table { border-collapse: collapse; font-size: 0.85em; margin: 0.5em 0 1.5em; }
th, td { border: 1px solid #ccc; padding: 0.2em 0.5em; text-align: right; }
th { background: #f0f0f0; } td:first-child, th:first-child { text-align: left; }
td.fail { color: #b00; font-weight: bold; } td.pass { color: #070; }
figure { display: inline-block; margin: 0.5em 1em 1em 0; vertical-align: top; max-width: 100%; }
figure img { max-width: 100%; border: 1px solid #eee; } figcaption { font-size: 0.85em; max-width: 46em; }
nav a { margin-right: 1em; } div.scroll { overflow-x: auto; }
"""


def _cell(v) -> str:
    if isinstance(v, (float, np.floating)):
        return "" if np.isnan(v) else f"{v:.4g}"
    return str(v)


def slug(text: str) -> str:
    return re.sub(r"[^a-z0-9]+", "-", text.lower()).strip("-")


def to_markdown(blocks: list[tuple]) -> str:
    out = []
    for b in blocks:
        kind = b[0]
        if kind in ("h1", "h2", "h3"):
            out += ["#" * int(kind[1]) + " " + b[1], ""]
        elif kind == "p":
            out += [b[1], ""]
        elif kind == "table":
            df: pd.DataFrame = b[1]
            cols = list(df.columns)
            out.append("| " + " | ".join(cols) + " |")
            out.append("|" + "---|" * len(cols))
            for _, r in df.iterrows():
                out.append("| " + " | ".join(_cell(r[c]).replace("|", "/") for c in cols) + " |")
            out.append("")
        elif kind == "figure":
            out += [f"![{Path(b[1]).stem}]({b[1]})", "", f"*{b[2]}*", ""]
        elif kind == "links":
            out += [" · ".join(f"[{t}]({p})" for t, p in b[1]), ""]
    return "\n".join(out)


def to_html(blocks: list[tuple], title: str) -> str:
    e = html.escape
    heads = [b[1] for b in blocks if b[0] == "h2"]
    nav = "".join(f'<a href="#{slug(h)}">{e(h)}</a>' for h in heads)
    body = [f"<nav>{nav}</nav>"]
    for b in blocks:
        kind = b[0]
        if kind == "h1":
            body.append(f"<h1>{e(b[1])}</h1>")
        elif kind in ("h2", "h3"):
            body.append(f'<{kind} id="{slug(b[1])}">{e(b[1])}</{kind}>')
        elif kind == "p":
            text = e(b[1])
            text = re.sub(r"`([^`]+)`", r"<code>\1</code>", text)
            body.append(f"<p>{text}</p>")
        elif kind == "table":
            df = b[1]
            rows = ["<tr>" + "".join(f"<th>{e(str(c))}</th>" for c in df.columns) + "</tr>"]
            for _, r in df.iterrows():
                cells = []
                for c in df.columns:
                    v = _cell(r[c])
                    cls = ' class="fail"' if ("FAIL" in v or v in ("blew-up", "failed", "metrics-failed")) else (
                        ' class="pass"' if v in ("pass", "ok") else "")
                    cells.append(f"<td{cls}>{e(v)}</td>")
                rows.append("<tr>" + "".join(cells) + "</tr>")
            body.append('<div class="scroll"><table>' + "".join(rows) + "</table></div>")
        elif kind == "figure":
            body.append(f'<figure><img src="{e(b[1])}" alt="{e(b[2])}"><figcaption>{e(b[2])}</figcaption></figure>')
        elif kind == "links":
            body.append("<p>" + " · ".join(f'<a href="{e(p)}">{e(t)}</a>' for t, p in b[1]) + "</p>")
    return (f"<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>{e(title)}</title>"
            f"<style>{CSS}</style></head><body>\n" + "\n".join(body) + "\n</body></html>\n")


def phase_profile(info: dict) -> str:
    """'correction 45 %, neighbour_search 27 %, ...' from a run's ``phase_<name>_s`` info
    (a backend's per-phase wall time), largest first; '' when the backend reports none."""
    phases = {k[len("phase_"):-len("_s")]: float(v) for k, v in info.items()
              if k.startswith("phase_") and k.endswith("_s")}
    total = sum(phases.values())
    if not total > 0:
        return ""
    return ", ".join(f"{name} {100 * v / total:.0f} %" for name, v in sorted(phases.items(), key=lambda kv: -kv[1])
                     if v >= 0.005 * total)
