# SPDX-License-Identifier: Apache-2.0
"""Assembles the report's single HTML file (inline CSS, images as data: URIs, no scripts)."""
import html
import math

CSS = """
body { font-family: sans-serif; margin: 1.5em; color: #222; max-width: 1200px; }
h1 { margin-bottom: 0.2em; } h2 { border-bottom: 1px solid #ccc; margin-top: 1.6em; }
.verdict { padding: 0.8em 1em; border-radius: 6px; font-size: 1.1em; }
.verdict.ok { background: #e3f4e1; border: 1px solid #7bbf72; }
.verdict.warn { background: #fff4d6; border: 1px solid #e0b040; }
.verdict.fail { background: #fbe0e0; border: 1px solid #d06060; }
table { border-collapse: collapse; margin: 0.5em 0; font-size: 0.9em; }
td, th { border: 1px solid #ccc; padding: 2px 8px; text-align: right; }
th { background: #f4f4f4; } td.text { text-align: left; }
.camera { border: 1px solid #ddd; border-radius: 6px; padding: 0.5em 1em; margin: 1em 0; }
.figures img { margin: 4px; vertical-align: top; max-width: 100%; }
.note { color: #555; font-size: 0.9em; }
li.warning { margin: 0.2em 0; }
"""


def Esc(text):
    return html.escape(str(text), quote=True)


def Num(value, key, fmt="%.4g"):
    """A number of CALIB.json: shown formatted, its exact value in data-value (for checks)."""
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return '<span class="num" data-key="%s" data-value="null">n/a</span>' % Esc(key)
    return '<span class="num" data-key="%s" data-value="%s">%s</span>' % (
        Esc(key), Esc(repr(value)), Esc(fmt % value))


def Derived(value, name, fmt="%.4g"):
    """A number the report computed (not in CALIB.json)."""
    if value is None or not math.isfinite(value):
        return '<span class="derived" data-name="%s">n/a</span>' % Esc(name)
    exact = repr(int(value)) if float(value).is_integer() and "d" in fmt else repr(float(value))
    return '<span class="derived" data-name="%s" data-value="%s">%s</span>' % (
        Esc(name), exact, Esc(fmt % value))


def Img(uri, alt, cls, element_id):
    return '<img class="%s" id="%s" alt="%s" src="%s">' % (Esc(cls), Esc(element_id), Esc(alt), uri)


def Table(header, rows):
    out = ["<table>"]
    if header:
        out += ["<tr>"] + ["<th>%s</th>" % Esc(h) for h in header] + ["</tr>"]
    for row in rows:
        out.append("<tr>")
        for cell in row:
            if isinstance(cell, tuple):  # (html, css class)
                out.append('<td class="%s">%s</td>' % (cell[1], cell[0]))
            else:
                out.append("<td>%s</td>" % cell)
        out.append("</tr>")
    out.append("</table>")
    return "".join(out)


def Document(title, body):
    return (
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
        "<title>%s</title>\n<style>%s</style>\n</head>\n<body>\n%s\n</body>\n</html>\n"
        % (Esc(title), CSS, body)
    )
