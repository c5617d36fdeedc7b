"""Math typeset at build time as MathML (latex2mathml), so the pages need no MathJax.

Every inline and display formula (``$...$``, ``$$...$$``, ``{math}``, the docstrings'
``:math:``) becomes MathML Core markup in the HTML, which Chromium (109 and later), Firefox
and Safari render natively: the documentation reads offline, with no CDN and no script. A
formula latex2mathml cannot convert is shown as its TeX source in a ``<code>`` element and
reported as a Sphinx warning (an error under ``-W``).
"""

from __future__ import annotations

import html

from docutils import nodes
from sphinx.util import logging

logger = logging.getLogger(__name__)


def to_mathml(latex: str, display: str) -> str | None:
    """``latex`` as a ``<math>`` element (``display`` "inline" or "block"), None if it fails."""
    from latex2mathml.converter import convert

    try:
        return convert(latex.strip(), display=display)
    except Exception:                # latex2mathml raises its own errors and a few built-ins
        return None


def _render(self, node: nodes.Element, display: str) -> None:
    latex = node.astext()
    markup = to_mathml(latex, display)
    if markup is None:
        logger.warning("mathml: cannot convert %r", latex, location=node)
        markup = f"<code class='math-tex'>{html.escape(latex)}</code>"
    if display == "block":
        number = node.get("number")
        label = f"<span class='eqno'>({number})</span>" if number else ""
        ident = f" id='{node['ids'][0]}'" if node.get("ids") else ""
        self.body.append(f"<div class='math-display'{ident}>{markup}{label}</div>")
    else:
        self.body.append(markup)
    raise nodes.SkipNode


def visit_inline(self, node: nodes.Element) -> None:
    _render(self, node, "inline")


def visit_block(self, node: nodes.Element) -> None:
    _render(self, node, "block")


def setup(app):
    app.add_html_math_renderer("mathml", (visit_inline, None), (visit_block, None))
    app.add_css_file("mathml.css")
    return {"parallel_read_safe": True, "parallel_write_safe": True}
