"""A tiny document model rendered to Markdown and to self-contained HTML (images embedded).

Reports are built once as a list of blocks and rendered twice, so report.md and
report.html always say the same thing.
"""

from __future__ import annotations

import base64
import html
import math
import re
from dataclasses import dataclass, field
from pathlib import Path

__all__ = ["Document", "fmt", "fmt_joints"]


def fmt(v: float, digits: int = 3) -> str:
    """Compact number; NaN (a quantity that does not exist) is shown as an em dash."""
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "—"
    if v == 0:
        return "0"
    a = abs(v)
    if 1e-3 <= a < 1e4:
        return f"{v:.{digits}g}"
    return f"{v:.{max(digits - 1, 1)}e}"


def fmt_joints(values, digits: int = 3) -> str:
    """Per-joint values as ``a / b / c`` with :func:`fmt`."""
    return " / ".join(fmt(float(v), digits) for v in values)

_CSS = """
body{font-family:system-ui,-apple-system,Segoe UI,Roboto,sans-serif;max-width:1100px;margin:2em auto;
padding:0 1em;line-height:1.45;color:#222}
table{border-collapse:collapse;margin:1em 0;font-size:0.9em}
th,td{border:1px solid #ccc;padding:3px 8px;text-align:left;vertical-align:top}
th{background:#f3f3f3}td.num{text-align:right;font-variant-numeric:tabular-nums}
img{max-width:100%;height:auto;border:1px solid #eee}
figure{margin:1.5em 0}figcaption{font-size:0.9em;color:#555}
code{background:#f6f6f6;padding:0 3px}
.bad{color:#b00020}.good{color:#1b7f3b}
"""


@dataclass
class Document:
    title: str
    blocks: list[tuple] = field(default_factory=list)

    def h2(self, text: str) -> None:
        self.blocks.append(("h2", text))

    def p(self, text: str) -> None:
        self.blocks.append(("p", text))

    def ul(self, items: list[str]) -> None:
        self.blocks.append(("ul", items))

    def table(self, header: list[str], rows: list[list[str]]) -> None:
        self.blocks.append(("table", header, rows))

    def image(self, path: Path, rel: str, caption: str) -> None:
        self.blocks.append(("img", path, rel, caption))

    # -- renderers --------------------------------------------------------------------
    def markdown(self) -> str:
        out = [f"# {self.title}", ""]
        for b in self.blocks:
            kind = b[0]
            if kind == "h2":
                out += [f"## {b[1]}", ""]
            elif kind == "p":
                out += [b[1], ""]
            elif kind == "ul":
                out += [f"- {item}" for item in b[1]] + [""]
            elif kind == "table":
                header, rows = b[1], b[2]
                out.append("| " + " | ".join(header) + " |")
                out.append("|" + "|".join("---" for _ in header) + "|")
                out += ["| " + " | ".join(r) + " |" for r in rows]
                out.append("")
            elif kind == "img":
                out += [f"![{b[3]}]({b[2]})", "", f"*{b[3]}*", ""]
        return "\n".join(out)

    def html(self) -> str:
        esc = html.escape
        body = [f"<h1>{esc(self.title)}</h1>"]
        for b in self.blocks:
            kind = b[0]
            if kind == "h2":
                body.append(f"<h2>{esc(b[1])}</h2>")
            elif kind == "p":
                body.append(f"<p>{_inline(b[1])}</p>")
            elif kind == "ul":
                body.append("<ul>" + "".join(f"<li>{_inline(i)}</li>" for i in b[1]) + "</ul>")
            elif kind == "table":
                head = "".join(f"<th>{esc(h)}</th>" for h in b[1])
                rows = "".join("<tr>" + "".join(f"<td{_cls(c)}>{esc(c)}</td>" for c in r)
                               + "</tr>" for r in b[2])
                body.append(f"<table><thead><tr>{head}</tr></thead><tbody>{rows}</tbody></table>")
            elif kind == "img":
                data = base64.b64encode(Path(b[1]).read_bytes()).decode("ascii")
                body.append(f'<figure><img alt="{esc(b[3])}" src="data:image/png;base64,{data}">'
                            f"<figcaption>{esc(b[3])}</figcaption></figure>")
        return ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
                "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">"
                f"<title>{esc(self.title)}</title><style>{_CSS}</style></head><body>\n"
                + "\n".join(body) + "\n</body></html>\n")


_NUMERIC = re.compile(r"^[-+0-9.e/ —\[\],%]+$")


def _cls(cell: str) -> str:
    if "✗" in cell or cell.startswith("does not hold") or cell == "not reached":
        return ' class="bad"'
    if cell == "holds" or (cell and set(cell) <= {"✓", " ", "/"}):
        return ' class="good"'
    if _NUMERIC.match(cell):
        return ' class="num"'
    return ""


def _inline(text: str) -> str:
    """Escape, then render `code`, **bold** and *emphasis* spans."""
    def spans(s: str, mark: str, tag: str) -> str:
        parts = s.split(mark)
        if len(parts) % 2 == 0:  # unbalanced: leave as is
            return s
        return "".join(f"<{tag}>{p}</{tag}>" if i % 2 else p for i, p in enumerate(parts))
    return spans(spans(spans(html.escape(text), "`", "code"), "**", "strong"), "*", "em")
