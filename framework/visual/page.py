"""The static page of ``view --html``: meshcat's export with a title and a legend.

meshcat's static export is one HTML file (its viewer script and every drawing command
inline) titled "MeshCat"; its scene holds 3D objects only. The title and the legend are
written into that file: the legend is a plain HTML overlay at the top left (the control
panel is at the top right), one colour swatch and label per robot, styled inline, so the
page still fetches nothing.
"""

from __future__ import annotations

import html
import re

from biped_adrc.report.palette import hex_color

LEGEND_ID = "legend"
LEGEND_STYLE = ("position:fixed;top:10px;left:10px;z-index:10;pointer-events:none;padding:6px 10px;"
                "background:rgba(255,255,255,0.85);border-radius:4px;font:13px/1.6 sans-serif;color:#222")
SWATCH_STYLE = "display:inline-block;width:12px;height:12px;margin-right:6px;vertical-align:-1px;border-radius:2px"


def page_title(labels: list[str]) -> str:
    """'biped-adrc view: gpi+adrc, st+pid'."""
    return "biped-adrc view: " + ", ".join(labels)


def legend_html(entries: list[tuple[str, tuple]]) -> str:
    """A div listing ``entries`` ((label, rgba)); a translucent entry's swatch is too."""
    rows = []
    for label, rgba in entries:
        alpha = float(rgba[3]) if len(rgba) > 3 else 1.0
        swatch = f'<span style="{SWATCH_STYLE};background:{hex_color(rgba)};opacity:{alpha:g}"></span>'
        rows.append(f'<div class="entry">{swatch}<span class="label">{html.escape(label)}</span></div>')
    return f'<div id="{LEGEND_ID}" style="{LEGEND_STYLE}">' + "".join(rows) + "</div>"


def static_page(exported: str, title: str, entries: list[tuple[str, tuple]]) -> str:
    """meshcat's exported page with ``title`` and the legend of ``entries``. The page's own
    <title> and <body> tags come before its inline script, so the first of each is theirs."""
    text, n = re.subn(r"<title>[^<]*</title>", f"<title>{html.escape(title)}</title>", exported, count=1)
    if n == 0:
        text = text.replace("<head>", f"<head><title>{html.escape(title)}</title>", 1)
    return re.sub(r"<body[^>]*>", lambda m: m.group(0) + legend_html(entries), text, count=1)
