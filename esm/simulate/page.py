"""The simulator's page as one HTML document: the template, its style and its script module
inlined, and the page's data (the diagram, the first view, the embedded product of --html) as a
JSON block that the script reads. One document serves both the server and the --html file."""
from __future__ import annotations

import json
from importlib.resources import files
from typing import Any

__all__ = ["render_page"]


def _static(name: str) -> str:
    return files(__package__).joinpath("static", name).read_text(encoding="utf-8")


# In the JSON of the data block, the characters by which HTML would end or bend the script
# element it sits in (`</script`, and `<!--` followed by `<script`, which makes the parser skip
# the element's end), written as JSON escapes: the same string for JSON.parse, nothing for HTML.
_HTML_SAFE = str.maketrans({"<": "\\u003c", ">": "\\u003e", "&": "\\u0026"})


def render_page(data: dict[str, Any]) -> str:
    """The page with `data` embedded. No string in the data (a spec's comment, a file name)
    can end or bend the script element it sits in: `<`, `>` and `&` are JSON escapes there."""
    blob = json.dumps(data, separators=(",", ":")).translate(_HTML_SAFE)
    title = f"esm simulate — {data.get('view', {}).get('system', '')}"
    return (_static("page.html")
            .replace("{{title}}", _escape(title))
            .replace("{{style}}", _static("style.css"))
            .replace("{{script}}", _static("app.js"))
            .replace("{{data}}", blob))


def _escape(text: str) -> str:
    return text.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")
