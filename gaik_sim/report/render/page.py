"""The report page as a list of blocks, rendered to HTML and to Markdown (so both always say the same)."""

from __future__ import annotations

from dataclasses import dataclass
from html import escape

__all__ = ["Block", "render_html", "render_markdown"]


@dataclass(frozen=True)
class Block:
    """One element of the page: kind is 'h1', 'h2', 'h3', 'p', 'verdict', 'table', 'figure' or 'note'."""

    kind: str
    text: str = ""
    header: tuple[str, ...] = ()
    rows: tuple[tuple[str, ...], ...] = ()
    image: str = ""
    items: tuple[str, ...] = ()
    text_cols: int = 1  # leading table columns holding text (left-aligned); the rest are numbers


_HTML_STYLE = """
body { font-family: "DejaVu Sans", Helvetica, Arial, sans-serif; max-width: 1120px; margin: 2em auto; color: #222;
       line-height: 1.45; }
h1 { font-size: 1.6em; margin-bottom: 0.2em; } \
h2 { font-size: 1.25em; margin-top: 1.8em; border-bottom: 1px solid #ddd; }
h3 { font-size: 1.05em; margin: 1.2em 0 0.3em; }
.verdict { background: #f4f6fa; border-left: 4px solid #4c72b0; padding: 0.6em 1.2em; }
.verdict li { margin: 0.35em 0; }
table { border-collapse: collapse; margin: 0.8em 0; font-size: 0.92em; }
th, td { padding: 0.25em 0.7em; border-bottom: 1px solid #e4e4e4; text-align: right; }
th.text, td.text { text-align: left; white-space: nowrap; }
th { background: #fafafa; }
figure { margin: 1em 0; } figure img { max-width: 100%; }
figcaption { font-size: 0.9em; color: #444; margin-top: 0.3em; }
.note { font-size: 0.85em; color: #555; }
"""


def render_html(blocks: list[Block]) -> str:
    """A self-contained HTML page (figures by relative file name)."""
    out = ["<!DOCTYPE html>", '<html lang="en"><head><meta charset="utf-8">']
    title = next((b.text for b in blocks if b.kind == "h1"), "Energy report")
    out += [f"<title>{escape(title)}</title>", f"<style>{_HTML_STYLE}</style>", "</head><body>"]
    for b in blocks:
        if b.kind in ("h1", "h2", "h3"):
            out.append(f"<{b.kind}>{escape(b.text)}</{b.kind}>")
        elif b.kind == "p":
            out.append(f"<p>{escape(b.text)}</p>")
        elif b.kind == "note":
            out.append(f'<p class="note">{escape(b.text)}</p>')
        elif b.kind == "verdict":
            items = "".join(f"<li>{escape(i)}</li>" for i in b.items)
            out.append(
                f'<div class="verdict"><strong>{escape(b.text)}</strong><ul>{items}</ul></div>'
            )
        elif b.kind == "table":
            left = ' class="text"'
            head = "".join(
                f"<th{left if i < b.text_cols else ''}>{escape(h)}</th>"
                for i, h in enumerate(b.header)
            )
            body = "".join(
                "<tr>"
                + "".join(
                    f"<td{left if i < b.text_cols else ''}>{escape(c)}</td>"
                    for i, c in enumerate(row)
                )
                + "</tr>"
                for row in b.rows
            )
            out.append(f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>")
        elif b.kind == "figure":
            out.append(
                f'<figure><img src="{escape(b.image)}" alt="{escape(b.text)}">'
                f"<figcaption>{escape(b.text)}</figcaption></figure>"
            )
        else:
            raise ValueError(f"block kind {b.kind!r}")
    out.append("</body></html>")
    return "\n".join(out) + "\n"


def _md_cell(text: str) -> str:
    return text.replace("|", "\\|")


def render_markdown(blocks: list[Block]) -> str:
    """The same page as Markdown (GitHub flavour: pipe tables, images by relative file name)."""
    out: list[str] = []
    for b in blocks:
        if b.kind == "h1":
            out.append(f"# {b.text}")
        elif b.kind == "h2":
            out.append(f"## {b.text}")
        elif b.kind == "h3":
            out.append(f"### {b.text}")
        elif b.kind in ("p", "note"):
            out.append(b.text if b.kind == "p" else f"*{b.text}*")
        elif b.kind == "verdict":
            out.append(f"**{b.text}**\n\n" + "\n".join(f"- {i}" for i in b.items))
        elif b.kind == "table":
            rule = (
                "|"
                + "|".join(["---"] * b.text_cols + ["---:"] * (len(b.header) - b.text_cols))
                + "|"
            )
            lines = ["| " + " | ".join(map(_md_cell, b.header)) + " |", rule]
            lines += ["| " + " | ".join(map(_md_cell, row)) + " |" for row in b.rows]
            out.append("\n".join(lines))
        elif b.kind == "figure":
            out.append(f"![{b.text}]({b.image})\n\n*{b.text}*")
        else:
            raise ValueError(f"block kind {b.kind!r}")
    return "\n\n".join(out) + "\n"
