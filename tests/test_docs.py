"""The documentation builds with warnings as errors and renders in a real browser.

Slow tier (``python -m pytest -q tests/test_docs.py -m "slow or not slow"``): one Sphinx build
into a temporary folder (about a minute), then the built index page and the page of `rne.rnea`
opened in headless Chromium through Selenium.  Skipped, with the reason, when Sphinx or the
browser stack is missing: ``pip install ".[docs]"`` and, on Debian,
``apt-get install chromium chromium-driver`` (and ``libjs-mathjax`` for equations offline).
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

# the slow tier; one worker of pytest -n (--dist loadgroup) builds the site once for all these tests (Sphinx
# writes its generated pages into docs/)
pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("docs")]

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
CHROMIUM = os.environ.get("RNE_CHROMIUM", "/usr/bin/chromium")
CHROMEDRIVER = os.environ.get("RNE_CHROMEDRIVER", "/usr/bin/chromedriver")


def _missing_docs_tools() -> str | None:
    import importlib.util

    for module, package in [("sphinx", "sphinx"), ("numpydoc", "numpydoc"), ("myst_nb", "myst-nb"),
                            ("pydata_sphinx_theme", "pydata-sphinx-theme")]:
        if importlib.util.find_spec(module) is None:
            return f"{package} is not installed (pip install '.[docs]')"
    return None


@pytest.fixture(scope="module")
def built(tmp_path_factory) -> Path:
    """The HTML site, built from docs/ with ``-W --keep-going`` into a temporary folder."""
    missing = _missing_docs_tools()
    if missing:
        pytest.skip(missing)
    out = tmp_path_factory.mktemp("docs")
    html = out / "html"
    cmd = [sys.executable, "-m", "sphinx", "-W", "--keep-going", "-q", "-b", "html",
           "-d", str(out / "doctrees"), str(DOCS), str(html)]
    run = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=1800,
                         env={**os.environ, "MPLBACKEND": "Agg"})
    assert run.returncode == 0, f"the docs build failed:\n{run.stdout[-5000:]}\n{run.stderr[-10000:]}"
    return html


def test_build_has_every_page(built):
    import rne

    for page in ["index.html", "concepts.html", "coming_from.html", "craig.html", "guide/index.html",
                 "guide/simulation.html", "notebooks/index.html", "notebooks/06_matlab_6c.html",
                 "benchmarks.html", "guide/inside.html", "benchmarks/index.html", "benchmarks/latency.html",
                 "api/index.html", "api/rne.html",
                 "api/rne.models.html", "search.html"]:
        assert (built / page).is_file(), page
    # one API page for every public name of rne: a module's page of its own, one page per other object
    import inspect

    for name in rne.__all__:
        if name == "__version__":
            continue
        page = f"rne.{name}.html" if inspect.ismodule(getattr(rne, name)) else f"generated/rne.{name}.html"
        assert (built / "api" / page).is_file(), name
    # the notebooks keep their stored outputs (figures), not re-run
    assert "<img" in (built / "notebooks" / "06_matlab_6c.html").read_text(encoding="utf-8")
    # every benchmark page states the machine and the date it was measured on; so does each section of the
    # page of quoted figures, which links to the full tables
    figures = (built / "benchmarks.html").read_text(encoding="utf-8")
    assert figures.count("Measured on") >= 9 and 'href="benchmarks/latency.html"' in figures
    for page in (built / "benchmarks").glob("*.html"):
        if page.name != "index.html":
            text = page.read_text(encoding="utf-8")
            assert "Measured on" in text and "machine:" in text and "date:" in text, page.name


@pytest.fixture(scope="module")
def browser():
    if not (Path(CHROMIUM).exists() and Path(CHROMEDRIVER).exists()):
        pytest.skip(f"no headless browser: {CHROMIUM} or {CHROMEDRIVER} is missing "
                    "(apt-get install chromium chromium-driver)")
    try:
        from selenium import webdriver
        from selenium.webdriver.chrome.service import Service
    except ImportError:
        pytest.skip("selenium is not installed (pip install '.[docs]')")
    options = webdriver.ChromeOptions()
    options.binary_location = CHROMIUM
    for arg in ["--headless=new", "--no-sandbox", "--disable-dev-shm-usage", "--disable-gpu",
                "--window-size=1400,1000", "--allow-file-access-from-files"]:
        options.add_argument(arg)
    driver = webdriver.Chrome(service=Service(CHROMEDRIVER), options=options)
    driver.set_page_load_timeout(60)
    yield driver
    driver.quit()


def _wait(driver, condition, timeout=30.0):
    from selenium.webdriver.support.ui import WebDriverWait

    return WebDriverWait(driver, timeout).until(condition)


def _shot(driver, path: Path, capsys) -> None:
    driver.save_screenshot(str(path))
    assert path.stat().st_size > 10_000, "the screenshot is (nearly) empty"
    with capsys.disabled():
        print(f"\nscreenshot: {path}")


def test_internal_links_resolve(built):
    """Every relative link of the site reaches a built file, and its #anchor an id on that page."""
    import html.parser
    from urllib.parse import unquote, urlsplit

    class Page(html.parser.HTMLParser):
        def __init__(self):
            super().__init__()
            self.links, self.ids = [], set()

        def handle_starttag(self, tag, attrs):
            attrs = dict(attrs)
            if attrs.get("id"):
                self.ids.add(attrs["id"])
            if tag == "a" and attrs.get("href"):
                self.links.append(attrs["href"])

    pages = {}
    for path in built.rglob("*.html"):
        page = Page()
        page.feed(path.read_text(encoding="utf-8"))
        pages[path.resolve()] = page
    checked, broken = 0, []
    for path, page in pages.items():
        for href in page.links:
            parts = urlsplit(href)
            if parts.scheme or parts.netloc or href.startswith(("mailto:", "javascript:")):
                continue
            target = (path.parent / unquote(parts.path)).resolve() if parts.path else path
            if target.is_dir():
                target = target / "index.html"
            checked += 1
            if not target.exists():
                broken.append(f"{path.relative_to(built.resolve())}: {href}")
            elif parts.fragment and target in pages and unquote(parts.fragment) not in pages[target].ids:
                broken.append(f"{path.relative_to(built.resolve())}: {href} (no such anchor)")
    assert checked > 1000 and not broken, broken[:20]


def test_index_renders(built, browser, capsys):
    from selenium.webdriver.common.by import By

    browser.get((built / "index.html").as_uri())
    assert browser.title.startswith("rne"), browser.title
    assert browser.find_element(By.TAG_NAME, "h1").text.strip().startswith("rne")
    # the navigation: the header's top-level sections
    nav = [a.text.strip() for a in browser.find_elements(By.CSS_SELECTOR, ".bd-header a.nav-link") if a.text.strip()]
    assert {"Concepts", "User guide", "API reference"} <= set(nav), nav
    # the search box, in view
    box = browser.find_element(By.CSS_SELECTOR, ".bd-header input[name='q']")
    assert box.is_displayed() and box.is_enabled()
    # an equation, typeset by MathJax (the local copy: no network); without a local MathJax the site uses the
    # CDN's, so a rendered figure is checked instead
    if (built / "_static" / "mathjax" / "MathJax.js").is_file():
        _wait(browser, lambda d: d.execute_script(
            "return document.querySelectorAll('.math .MathJax_CHTML, .math mjx-container').length"))
        assert not browser.find_elements(By.CSS_SELECTOR, ".MathJax_Error, mjx-merror")
        eq = browser.find_element(By.CSS_SELECTOR, "div.math .MathJax_CHTML")
        assert eq.is_displayed() and eq.size["width"] > 100, eq.size
        browser.execute_script("arguments[0].scrollIntoView({block: 'center'});", eq)
    else:
        browser.get((built / "guide" / "simulation.html").as_uri())
        img = browser.find_element(By.CSS_SELECTOR, "figure img")
        assert browser.execute_script("return arguments[0].complete && arguments[0].naturalWidth", img) > 100
    _shot(browser, built.parent / "index.png", capsys)


def test_api_page_renders(built, browser, capsys):
    from selenium.webdriver.common.by import By

    browser.get((built / "api" / "generated" / "rne.rnea.html").as_uri())
    assert "rnea" in browser.title, browser.title
    signature = browser.find_element(By.ID, "rne.rnea")
    assert signature.is_displayed() and "rnea" in signature.text
    body = browser.find_element(By.CSS_SELECTOR, "article").text
    for section in ["Parameters", "Returns", "Examples", "f_tool", "f_ext"]:
        assert section in body, section
    # the section navigation of the API reference and the search box
    sidebar = [a.text.strip() for a in browser.find_elements(By.CSS_SELECTOR, ".bd-sidebar-primary a")]
    assert any("rne.models" in s for s in sidebar), sidebar
    assert browser.find_element(By.CSS_SELECTOR, ".bd-header input[name='q']").is_displayed()
    _shot(browser, built.parent / "rnea.png", capsys)


def test_search_finds_rnea(built, browser):
    from selenium.webdriver.common.by import By

    browser.get((built / "search.html").as_uri() + "?q=forward_dynamics")
    _wait(browser, lambda d: d.find_elements(By.CSS_SELECTOR, "#search-results ul.search li"), timeout=60)
    hits = [li.text for li in browser.find_elements(By.CSS_SELECTOR, "#search-results ul.search li")]
    assert any("forward_dynamics" in h for h in hits), hits[:5]


def test_no_stray_build_output():
    # the build writes only its generated sources into docs/, all of them ignored by git
    if shutil.which("git") is None or not (ROOT / ".git").exists():
        pytest.skip("not a git checkout")
    status = subprocess.run(["git", "status", "--porcelain", "--ignored=no", "--", "docs"], cwd=ROOT,
                            capture_output=True, text=True).stdout.splitlines()
    generated = [line for line in status if any(part in line for part in ("docs/api/", "docs/notebooks/",
                                                                             "docs/benchmarks/", "docs/_build/"))]
    assert not generated, generated
