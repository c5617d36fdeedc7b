"""The reports and the built docs in a real browser: headless Chromium over DevTools.

For a report of each lecture (fast mode): the page loads without a JavaScript error in the
console, the figures render (the screenshot of one is not blank), moving the first step
slider changes the step the figure shows (for the recovery episodes, the image shown), and
no raw TeX is left in the text. The same, slider aside, for the built documentation
(``PROBROB_DOCS_HTML``: a built docs folder; else the session's one build, the ``docs_build``
fixture). Skipped, with the reason, where no Chromium is installed.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest
from chromium_cdp import Chromium, chromium_path
from conftest import LECTURES

CHROMIUM = chromium_path()
pytestmark = pytest.mark.skipif(
    CHROMIUM is None, reason="no Chromium: install Debian's chromium package "
    "(apt-get install chromium; .ci/run does) or set PROBROB_CHROMIUM")
ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def browser():
    pytest.importorskip("websocket", reason="websocket-client (the test extra) drives Chromium")
    with Chromium(CHROMIUM) as b:
        yield b


def _not_blank(image) -> float:
    """Standard deviation of the grey levels: about 0 for an empty (one-colour) picture."""
    return float(np.asarray(image.convert("L"), dtype=np.float64).std())


def _figure_shot(browser, fig_id: str):
    box = browser.evaluate(f"""(() => {{const e = document.getElementById('{fig_id}');
        e.scrollIntoView({{block: 'start'}}); const r = e.getBoundingClientRect();
        return [r.x, r.y, r.width, r.height];}})()""")
    browser.evaluate("new Promise(r => requestAnimationFrame(() => setTimeout(r, 300)))")
    img = browser.screenshot()
    x, y, w, h = (int(v) for v in box)
    return img.crop((max(x, 0), max(y, 0), min(x + w, img.width), min(y + h, img.height)))


SLIDER_STATE = """(() => {const gd = document.getElementById('%s');
    const t = gd.querySelector('.gtitle'); return [gd._fullLayout.sliders[0].active,
    t ? t.textContent : '', gd.layout.title.text];})()"""


SHOWN_IMAGE = """(() => {const im = document.getElementById('%s')._fullLayout.images;
    return im && im.length ? im[0].source : '';})()"""


@pytest.mark.parametrize("lecture", LECTURES)
def test_report_in_chromium(lecture, lecture_doc, tmp_path, browser):
    from probrob.report import add_report

    page = add_report(dict(lecture_doc(lecture)), tmp_path)
    browser.errors.clear()
    browser.open(page.as_uri(), ready="window.probrobReady !== undefined", timeout=90)
    assert browser.evaluate("window.probrobReady") is True, browser.evaluate(
        "document.getElementById('status').textContent")
    assert browser.errors == [], f"{lecture}: console errors {browser.errors}"
    n_figs = browser.evaluate("document.querySelectorAll('.pr-fig').length")
    assert n_figs >= 2
    assert _not_blank(_figure_shot(browser, "fig0")) > 5.0, f"{lecture}: the first figure is blank"
    slider = browser.evaluate("""(() => {for (const e of document.querySelectorAll('.pr-fig'))
        if (e._fullLayout && e._fullLayout.sliders && e._fullLayout.sliders.length) return e.id;
        return null;})()""")
    assert slider is not None, f"{lecture}: no figure with a step slider"
    shot = _figure_shot(browser, slider)
    assert _not_blank(shot) > 5.0, f"{lecture}: the belief viewer is blank"
    before = browser.evaluate(SLIDER_STATE % slider)
    image_before = browser.evaluate(SHOWN_IMAGE % slider)
    rail = browser.evaluate(f"""(() => {{const r = document.getElementById('{slider}')
        .querySelector('.slider-rail-rect').getBoundingClientRect();
        return [r.x, r.y, r.width, r.height];}})()""")
    browser.click(rail[0] + 0.97 * rail[2], rail[1] + rail[3] / 2)
    browser.evaluate("new Promise(r => setTimeout(r, 500))")
    after = browser.evaluate(SLIDER_STATE % slider)
    assert after[0] != before[0], f"{lecture}: the slider did not move ({before} -> {after})"
    assert after[1] != before[1] and "step" in after[1], f"{lecture}: the shown step did not change"
    if lecture == "recovery":          # the episodes' images, step by step
        image_after = browser.evaluate(SHOWN_IMAGE % slider)
        assert image_before.startswith("data:image/jpeg") and image_after.startswith("data:image/jpeg")
        assert image_after != image_before, "recovery: the slider did not change the shown image"
        img = browser.evaluate(f"""(() => {{const i = document.getElementById('{slider}')
            .querySelector('.layer-above image, image'); return i ? (i.getAttribute('href') || i.getAttributeNS('http://www.w3.org/1999/xlink', 'href')) : '';}})()""")
        assert img == image_after, "recovery: the drawn image is not the step's"
    text = browser.evaluate("document.body.innerText")
    assert "\\(" not in text and "\\[" not in text
    assert browser.errors == [], f"{lecture}: console errors after the slider {browser.errors}"


def _docs_html(request) -> Path:
    """``PROBROB_DOCS_HTML`` if set, else the session's one docs build (``docs_build``)."""
    given = os.environ.get("PROBROB_DOCS_HTML")
    if given:
        return Path(given)
    build = request.getfixturevalue("docs_build")
    assert build.returncode == 0, build.output
    return build.html


@pytest.mark.slow
def test_docs_in_chromium(request, browser):
    html = _docs_html(request)
    for page in ("index.html", "corridor.html", "notation.html", "localization.html", "tracking.html",
                 "report.html"):
        path = html / page
        if not path.is_file():
            continue
        browser.errors.clear()
        browser.open(path.as_uri(), timeout=60)
        browser.evaluate("new Promise(r => setTimeout(r, 1000))")
        text = browser.evaluate("document.body.innerText")
        assert "\\(" not in text and "\\[" not in text, f"{page}: raw TeX in the rendered text"
        assert "$$" not in text, f"{page}: raw display math"
        errors = [e for e in browser.errors if "favicon" not in e]
        assert errors == [], f"{page}: console errors {errors}"
        assert _not_blank(browser.screenshot()) > 5.0, f"{page}: blank page"
        if page == "corridor.html":
            assert browser.evaluate("document.querySelectorAll('math').length") > 10, \
                "the corridor chapter has no MathML formulas"
            browser.evaluate("document.querySelector('iframe').scrollIntoView()")
            browser.open(path.as_uri(), ready="(() => {const f = document.querySelector('iframe');"
                         " if (f) f.scrollIntoView(); return !!f && f.contentWindow.probrobReady === true;})()",
                         timeout=90)
            assert browser.errors == [], f"{page}: console errors of the embedded report"
