"""The HTML of tools/report's pages: one self-contained file (style sheet, script and images
inline, nothing fetched), built from small pieces: facts, static and interactive tables,
figures, the SQL behind each of them."""
import base64
import html
import json
import math
import os

HERE = os.path.dirname(os.path.abspath(__file__))


def esc(text):
    return html.escape("" if text is None else str(text))


def _asset(name):
    with open(os.path.join(HERE, name)) as f:
        return f.read()


def page(title, body):
    return ("<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
            "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n"
            # Nothing from the network, even by mistake (a link's favicon, a stray URL).
            "<meta http-equiv=\"Content-Security-Policy\" content=\"default-src 'none'; "
            "img-src data:; style-src 'unsafe-inline'; script-src 'unsafe-inline'\">\n"
            f"<title>{esc(title)}</title>\n<link rel=\"icon\" href=\"data:,\">\n"
            f"<style>\n{_asset('report.css')}</style>\n</head>\n<body>\n<main>\n{body}\n"
            f"</main>\n<script>\n{_asset('report.js')}</script>\n</body>\n</html>\n")


def compact(v):
    """A stored value for the page: floats to 6 significant digits (the exact ones are in
    the database), non-finite ones as text (JSON has no inf)."""
    if isinstance(v, float):
        return float(f"{v:.6g}") if math.isfinite(v) else str(v)
    if isinstance(v, bytes):
        return f"<{len(v)} bytes>"
    return v


def duration(seconds):
    if seconds is None:
        return ""
    if seconds < 120:
        return f"{seconds:.3g} s"
    if seconds < 7200:
        return f"{seconds / 60:.3g} min"
    return f"{seconds / 3600:.3g} h"


def sql_details(sql, label="SQL"):
    return f"<details class=\"sql\"><summary>{esc(label)}</summary><pre>{esc(sql)}</pre></details>"


def facts(pairs):
    items = "".join(f"<dt>{esc(k)}</dt><dd>{v}</dd>" for k, v in pairs)
    return f"<dl class=\"facts\">{items}</dl>"


def static_table(headers, rows, numeric=(), wrap=()):
    """rows: lists of HTML cell contents (already escaped); numeric, wrap: column indices."""
    def cls(i):
        c = ("num" if i in numeric else "") + (" wrap" if i in wrap else "")
        return f" class=\"{c.strip()}\"" if c.strip() else ""
    head = "".join(f"<th{cls(i)}>{esc(h)}</th>" for i, h in enumerate(headers))
    body = "".join("<tr>" + "".join(f"<td{cls(i)}>{v}</td>" for i, v in enumerate(r)) + "</tr>"
                   for r in rows)
    return f"<div class=\"scroll\"><table><thead><tr>{head}</tr></thead><tbody>{body}</tbody>" \
           "</table></div>"


def data_table(table_id, columns, rows, titles=None, page_size=100):
    """An interactive table (report.js) of rows of stored values."""
    spec = {"columns": columns, "titles": titles or [], "page": page_size,
            "rows": [[compact(v) for v in r] for r in rows]}
    text = json.dumps(spec, separators=(",", ":"), allow_nan=False).replace("</", "<\\/")
    return (f"<div class=\"table\" data-table=\"{esc(table_id)}\" id=\"{esc(table_id)}\">"
            f"<script type=\"application/json\">{text}</script></div>")


def figure(image, mime, alt, caption):
    data = base64.b64encode(image).decode("ascii")
    return (f"<figure><img src=\"data:{mime};base64,{data}\" alt=\"{esc(alt)}\">"
            f"<figcaption>{caption}</figcaption></figure>")
