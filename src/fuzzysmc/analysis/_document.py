"""A small document model rendered to Markdown and to self-contained HTML from the same blocks,
so the two reports always carry the same numbers (those of results.json)."""

from __future__ import annotations

import base64
import html
from pathlib import Path

__all__ = ["Document", "format_number"]


def format_number(x, digits: int = 4) -> str:
    """A number for a report: ``digits`` significant digits, "n/a" for None or non-finite,
    "0" rather than "-0", "yes"/"no" for booleans, strings as they are."""
    import math

    if x is None:
        return "n/a"
    if isinstance(x, str):
        return x
    if isinstance(x, bool):
        return "yes" if x else "no"
    if not math.isfinite(x):
        return "n/a"
    text = f"{x:.{digits}g}"
    return "0" if text == "-0" else text


class Document:
    """Blocks: headings, paragraphs, bullet lists, tables and figures."""

    def __init__(self, title: str):
        self.title = title
        self.blocks: list[tuple] = []

    def heading(self, text: str, level: int = 2):
        self.blocks.append(("h", level, text))

    def para(self, text: str):
        self.blocks.append(("p", text))

    def bullets(self, items: list[str]):
        self.blocks.append(("ul", list(items)))

    def table(self, header: list[str], rows: list[list]):
        self.blocks.append(("table", header, [[str(c) for c in r] for r in rows]))

    def figure(self, filename: str, caption: str):
        self.blocks.append(("fig", filename, caption))

    def markdown(self) -> str:
        out = [f"# {self.title}", ""]
        for b in self.blocks:
            if b[0] == "h":
                out += ["#" * b[1] + " " + b[2], ""]
            elif b[0] == "p":
                out += [b[1], ""]
            elif b[0] == "ul":
                out += [f"- {item}" for item in b[1]] + [""]
            elif b[0] == "table":
                out.append("| " + " | ".join(h.replace("|", "\\|") for h in b[1]) + " |")
                out.append("| " + " | ".join("---" for _ in b[1]) + " |")
                out += ["| " + " | ".join(c.replace("|", "\\|") for c in row) + " |" for row in b[2]]
                out.append("")
            elif b[0] == "fig":
                out += [f"![{b[2]}]({b[1]})", "", f"*{b[2]}*", ""]
        return "\n".join(out)

    def html(self, folder: Path) -> str:
        esc = html.escape
        out = ["<!DOCTYPE html>", "<html lang='en'><head><meta charset='utf-8'>",
               f"<title>{esc(self.title)}</title>",
               "<style>body{font-family:system-ui,sans-serif;max-width:60em;margin:2em auto;"
               "padding:0 1em;line-height:1.45}table{border-collapse:collapse;margin:1em 0}"
               "td,th{border:1px solid #bbb;padding:.3em .6em;text-align:left;vertical-align:top}"
               "th{background:#f0f0f0}img{max-width:100%}figcaption{font-style:italic}"
               "code{background:#f4f4f4}</style></head><body>", f"<h1>{esc(self.title)}</h1>"]
        for b in self.blocks:
            if b[0] == "h":
                out.append(f"<h{b[1]}>{esc(b[2])}</h{b[1]}>")
            elif b[0] == "p":
                out.append(f"<p>{esc(b[1])}</p>")
            elif b[0] == "ul":
                out.append("<ul>" + "".join(f"<li>{esc(i)}</li>" for i in b[1]) + "</ul>")
            elif b[0] == "table":
                head = "".join(f"<th>{esc(h)}</th>" for h in b[1])
                body = "".join("<tr>" + "".join(f"<td>{esc(c)}</td>" for c in r) + "</tr>"
                               for r in b[2])
                out.append(f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>")
            elif b[0] == "fig":
                data = base64.b64encode((folder / b[1]).read_bytes()).decode()
                out.append(f"<figure><img alt='{esc(b[2])}' src='data:image/png;base64,{data}'>"
                           f"<figcaption>{esc(b[2])}</figcaption></figure>")
        out.append("</body></html>")
        return "\n".join(out)
