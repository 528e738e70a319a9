"""The HTML shell of every page the workbench writes: one style sheet, the page, tables, figures and notes.

Pages are self-contained: the style is inline, pictures are referenced by
relative paths inside the page's folder, nothing is fetched from the network,
so a results folder opens offline and can be zipped or copied whole.
"""

from __future__ import annotations

import html
import json
import shlex
import tomllib
from pathlib import Path
from urllib.parse import quote

from PIL import Image

STYLE = """
body{font-family:system-ui,-apple-system,'Segoe UI',sans-serif;margin:0 auto;max-width:1500px;padding:0 1.5em 3em;
color:#222;line-height:1.45}
h1{margin-bottom:.2em} h2{border-bottom:2px solid #ccc;padding-bottom:.2em;margin-top:2em}
nav a{margin-right:1em} table{border-collapse:collapse;margin:.8em 0;font-size:.9em;max-width:100%}
th,td{border:1px solid #ccc;padding:.3em .6em;text-align:left;vertical-align:top;overflow-wrap:break-word;max-width:36em}
th{background:#f2f2f2} ul.files{columns:3;font-size:.9em}
td.num{text-align:right;white-space:nowrap} .matches{color:#18691e} .differs{color:#a33}
.row{display:flex;gap:1em;flex-wrap:wrap;align-items:flex-start} figure{margin:.5em 0;flex:1 1 0;min-width:300px}
figure img{width:100%;height:auto;border:1px solid #ddd} figcaption{font-size:.85em;color:#555}
.missing{background:#fff6e0;border-left:4px solid #e0a800;padding:.5em 1em} .meta{color:#666;font-size:.9em}
.verdict{font-size:1.1em;padding:.5em;background:#f4f4f4;border-left:4px solid #888} .verdict.diagnosed{border-color:#c33}
.headline{display:flex;gap:1em;flex-wrap:wrap} .headline div{flex:1 1 12em;border:1px solid #ccc;padding:.6em}
.headline b{display:block;font-size:1.4em}
code{background:#f4f4f4;padding:0 .2em} body>img,section>img{max-width:100%}
"""


def escape(text) -> str:
    """``text`` as HTML text.

    Parameters
    ----------
    text : object
        Anything; its ``str`` is escaped.

    Returns
    -------
    str
        The escaped text.
    """
    return html.escape(str(text))


def href(rel: str) -> str:
    """A relative path as an attribute value: URL-encoded (#, ?, % and spaces in names), then HTML-escaped.

    Parameters
    ----------
    rel : str
        A path relative to the page's folder.

    Returns
    -------
    str
        The attribute value.
    """
    return escape(quote(rel))


def command(*words) -> str:
    """A shell command line of ``words``, quoted where needed.

    Parameters
    ----------
    *words : object
        The program and its arguments; each is converted with ``str``.

    Returns
    -------
    str
        The command line.
    """
    return shlex.join(str(w) for w in words)


def read_json(path: Path) -> dict | None:
    """The JSON file at ``path``, or None where it does not exist.

    Parameters
    ----------
    path : Path
        The file.

    Returns
    -------
    dict or None
        The parsed data.
    """
    return json.loads(path.read_text()) if path.exists() else None


def read_toml(path: Path) -> dict:
    """The TOML file at ``path``, or {} where it does not exist.

    Parameters
    ----------
    path : Path
        The file.

    Returns
    -------
    dict
        The parsed tables.
    """
    return tomllib.loads(path.read_text()) if path.exists() else {}


def missing(what: str, command_line: str) -> str:
    """A note that ``what`` is not in the folder and the command that makes it.

    Parameters
    ----------
    what : str
        What is missing.
    command_line : str
        The command that makes it.

    Returns
    -------
    str
        The HTML paragraph.
    """
    return f'<p class="missing">{escape(what)} not found in this folder: run <code>{escape(command_line)}</code>.</p>'


def note(text: str) -> str:
    """A highlighted note.

    Parameters
    ----------
    text : str
        Plain text (escaped here).

    Returns
    -------
    str
        The HTML paragraph.
    """
    return f'<p class="missing">{escape(text)}</p>'


def drawn_by(path: Path) -> str | None:
    """Which program drew a PNG, from its Software field: 'VTK', 'matplotlib', the field as written, or None.

    Parameters
    ----------
    path : Path
        The PNG file.

    Returns
    -------
    str or None
        The program's name; None where the field is empty or the file cannot be opened.
    """
    try:
        with Image.open(path) as image:
            software = str(image.info.get("Software", "")).strip()
    except OSError:
        return None
    for name in ("VTK", "matplotlib"):
        if software.lower().startswith(name.lower()):
            return name
    return software or None


def figure(folder: Path, rel: str, caption: str) -> str:
    """An image inside ``folder`` by its relative path, captioned with what drew it, or a note that it is missing.

    Parameters
    ----------
    folder : Path
        The page's folder.
    rel : str
        The image's path relative to ``folder``.
    caption : str
        Plain text (escaped here).

    Returns
    -------
    str
        The HTML ``figure`` element.
    """
    if not (folder / rel).exists():
        return f'<figure><p class="missing">{escape(rel)} is missing</p><figcaption>{escape(caption)}</figcaption></figure>'
    renderer = drawn_by(folder / rel)
    caption += f" (drawn by {renderer})" if renderer else ""
    return (f'<figure><a href="{href(rel)}"><img src="{href(rel)}" alt="{escape(caption)}" loading="eager"></a>'
            f"<figcaption>{escape(caption)}</figcaption></figure>")


def figure_rows(figures: list[str], per_row: int) -> str:
    """Figures in rows of ``per_row`` equal columns (a short last row keeps the column width).

    Parameters
    ----------
    figures : list of str
        HTML ``figure`` elements.
    per_row : int
        Columns per row.

    Returns
    -------
    str
        The HTML rows.
    """
    figures = figures + ["<figure></figure>"] * (-len(figures) % per_row)
    return "".join("<div class='row'>" + "".join(figures[i:i + per_row]) + "</div>"
                   for i in range(0, len(figures), per_row))


def table(header: list[str], rows: list[list[str]], numeric: set[int] = frozenset()) -> str:
    """A table of HTML cells (already escaped); the columns in ``numeric`` right-aligned.

    Parameters
    ----------
    header : list of str
        Column titles (plain text, escaped here).
    rows : list of list of str
        HTML cells, one list per row.
    numeric : set of int
        Indices of the right-aligned columns.

    Returns
    -------
    str
        The HTML table.
    """
    head = "".join(f"<th>{escape(h)}</th>" for h in header)
    body = "".join(
        "<tr>" + "".join(f'<td class="num">{c}</td>' if i in numeric else f"<td>{c}</td>" for i, c in enumerate(r))
        + "</tr>" for r in rows)
    return f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


def si(value, unit: str, scale: float = 1.0, digits: int = 4) -> str:
    """``value`` (SI) divided by ``scale`` with ``digits`` significant digits and ``unit``; '-' for None.

    Parameters
    ----------
    value : float or None
        The value in SI units.
    unit : str
        The shown unit, e.g. ``MPa``.
    scale : float
        The shown unit in SI units, e.g. 1e6 for MPa.
    digits : int
        Significant digits.

    Returns
    -------
    str
        The text, e.g. ``31.2 MPa``.
    """
    if value is None:
        return "-"
    return f"{value / scale:.{digits}g} {unit}"


def number(value, unit: str = "") -> str:
    """A value as a table cell: 4 significant digits and ``unit`` for numbers, yes / no, '-' for None.

    Parameters
    ----------
    value : float, int, bool, str or None
        The value; other types are escaped as text.
    unit : str
        Appended to numbers.

    Returns
    -------
    str
        The HTML cell content.
    """
    if value is None:
        return "-"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, (int, float)):
        return f"{value:.4g}{' ' + unit if unit else ''}"
    return escape(value)


def page(title: str, body: str, meta: str = "") -> str:
    """A whole HTML document: ``title`` as its title and heading, an optional ``meta`` line, then ``body``.

    Parameters
    ----------
    title : str
        Plain text (escaped here).
    body : str
        HTML.
    meta : str
        HTML of the line under the heading ('' for none).

    Returns
    -------
    str
        The document.
    """
    return (f"<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'><title>{escape(title)}</title>"
            f"<meta name='viewport' content='width=device-width, initial-scale=1'>"
            f"<link rel='icon' href='data:,'><style>{STYLE}</style></head><body><h1>{escape(title)}</h1>"
            + (f"<p class='meta'>{meta}</p>" if meta else "") + f"{body}</body></html>\n")
