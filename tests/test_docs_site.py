"""The documentation site builds with no warning, every page of its navigation renders, and a browser shows it.

``mkdocs build --strict`` (mkdocs.yml: Material, mkdocstrings) into a temporary folder, then each page
of the navigation is read back: it exists, its main content is not empty and holds no unprocessed
mkdocstrings block; the front page and three others are opened in headless Chromium, whose DOM must
hold the page's title and the site's navigation. Needs the ``docs`` extra (skipped without it) and,
for the browser part, /usr/bin/chromium (skipped without it).
"""

from __future__ import annotations

import html
import os
import pathlib
import re
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
CHROMIUM = pathlib.Path("/usr/bin/chromium")
#: The front page and three others opened in the browser (one of them generated from docstrings).
BROWSER_PAGES = ("index.md", "getting-started.md", "env.md", "api/controllers.md")
#: Text that an API page shows when mkdocstrings failed to render a block, or a build step leaked.
ERROR_MARKERS = ("::: flexarm_env", "::: controllers", "Could not collect", "mkdocstrings:", "Traceback",
                 "--8&lt;--", '--8<--')

pytestmark = pytest.mark.slow  # one site build (about 5 s) and a browser per page


def nav_pages(nav) -> list[tuple[str, str]]:
    """(title, Markdown path) of every page of mkdocs.yml's ``nav``, in order."""
    pages = []
    for entry in nav:
        for title, value in entry.items():
            if isinstance(value, list):
                pages += nav_pages(value)
            else:
                pages.append((title, value))
    return pages


def html_path(site: pathlib.Path, page: str) -> pathlib.Path:
    """The built file of a page (mkdocs.yml sets ``use_directory_urls: false``: a.md -> a.html)."""
    return site / (page[: -len(".md")] + ".html")


def main_content(text: str) -> str:
    """The text of the page's article (Material's main content), tags stripped."""
    match = re.search(r'<article class="md-content__inner[^"]*">(.*?)</article>', text, re.S)
    assert match, "no main content (<article class='md-content__inner'>)"
    return html.unescape(re.sub(r"<[^>]+>", " ", match[1]))


@pytest.fixture(scope="module")
def config() -> dict:
    yaml = pytest.importorskip("yaml")
    return yaml.safe_load((ROOT / "mkdocs.yml").read_text())


@pytest.fixture(scope="module")
def site(tmp_path_factory) -> pathlib.Path:
    pytest.importorskip("mkdocs", reason="the docs extra is not installed: pip install -e '.[docs]'")
    for module in ("material", "mkdocstrings", "mkdocstrings_handlers.python"):
        pytest.importorskip(module, reason=f"{module} is missing: pip install -e '.[docs]'")
    out = tmp_path_factory.mktemp("site")
    env = {**os.environ, "NO_MKDOCS_2_WARNING": "1"}
    command = [sys.executable, "-m", "mkdocs", "build", "--strict", "--config-file", str(ROOT / "mkdocs.yml"),
               "--site-dir", str(out)]
    run = subprocess.run(command, cwd=ROOT, capture_output=True, text=True, timeout=600, env=env)
    assert run.returncode == 0, run.stdout + run.stderr
    assert "WARNING" not in run.stderr, run.stderr
    return out


def test_every_page_of_the_navigation_is_built_with_content(site, config):
    pages = nav_pages(config["nav"])
    assert len(pages) >= 20 and pages[0] == ("Home", "index.md")
    for title, page in pages:
        built = html_path(site, page)
        assert built.is_file(), f"{page} ({title}) was not built"
        text = built.read_text()
        content = main_content(text)
        assert len(content.split()) >= 40, f"{page}: almost empty main content"
        for marker in ERROR_MARKERS:
            assert marker not in text, f"{page}: {marker!r} in the built page"


def test_the_api_pages_hold_the_documented_objects(site):
    expected = {
        "api/envs.md": ("flexarm_env.envs.flexarm.FlexArmEnv", "flexarm_env.envs.chain.ChainEnv"),
        "api/config.md": ("flexarm_env.envs.config.FlexArmConfig", "flexarm_env.envs.chain_config.ChainConfig"),
        "api/vector.md": ("flexarm_env.envs.vector.FlexArmVectorEnv", "flexarm_env.envs.sb3.FlexArmSB3VecEnv"),
        "api/controllers.md": ("controllers.base.Controller", "controllers.one_link.OneLinkController",
                               "controllers.chain.ChainComposite", "controllers.registry.make_controller"),
    }
    for page, objects in expected.items():
        text = html_path(site, page).read_text()
        for obj in objects:
            assert f'id="{obj}"' in text, f"{page}: no rendered {obj}"
        assert not re.search(r":(class|func|meth|mod|data|attr|math):`", text), f"{page}: a Sphinx role left as is"


def test_the_generated_reports_are_in_the_site(site):
    optimal = main_content(html_path(site, "optimal-control.md").read_text())
    assert "Minimum-time slew of the nominal arm" in optimal  # benchmarks/optimal_control.py's report, included
    assert (site / "optimal_front.png").is_file() and (site / "flexarm_frame.png").is_file()
    assert html_path(site, "guide.md").is_file()  # the old guide's map of where each section went


def _chromium(*args: str, tmp: pathlib.Path) -> subprocess.CompletedProcess:
    return subprocess.run([str(CHROMIUM), "--headless", "--disable-gpu", "--no-sandbox", "--hide-scrollbars",
                           f"--user-data-dir={tmp / 'profile'}", "--window-size=1280,900", *args],
                          capture_output=True, text=True, timeout=120)


def test_a_browser_renders_the_pages_with_their_title_and_navigation(site, config, tmp_path):
    if not CHROMIUM.exists():
        pytest.skip(f"no headless browser: {CHROMIUM} is not installed (apt-get install chromium)")
    titles = dict((page, title) for title, page in nav_pages(config["nav"]))
    for page in BROWSER_PAGES:
        url = html_path(site, page).as_uri()
        run = _chromium("--dump-dom", url, tmp=tmp_path)
        assert run.returncode == 0, run.stderr
        dom = html.unescape(run.stdout)
        title = re.search(r"<title>(.*?)</title>", dom, re.S)
        assert title and config["site_name"] in title[1], f"{page}: no site title in the DOM"
        if page != "index.md":
            assert titles[page] in title[1], (page, title[1])
        assert 'class="md-nav md-nav--primary"' in dom, f"{page}: no navigation in the rendered DOM"
        for label in ("Getting started", "Reinforcement learning", "Developer guide"):
            assert label in dom, f"{page}: the navigation lacks {label!r}"
        assert len(main_content(dom).split()) >= 40
    shot = tmp_path / "front.png"
    run = _chromium(f"--screenshot={shot}", html_path(site, "index.md").as_uri(), tmp=tmp_path)
    assert run.returncode == 0 and shot.is_file(), run.stderr
    header = shot.read_bytes()[:24]
    assert header[:8] == b"\x89PNG\r\n\x1a\n"
    assert (int.from_bytes(header[16:20], "big"), int.from_bytes(header[20:24], "big")) == (1280, 900)



def test_the_math_is_typeset_offline(site, tmp_path):
    """The docstrings' math (arithmatex) is typeset by the MathJax shipped with the docs, with no network."""
    if not CHROMIUM.exists():
        pytest.skip(f"no headless browser: {CHROMIUM} is not installed (apt-get install chromium)")
    assert (site / "javascripts" / "mathjax" / "tex-svg.js").is_file()
    page = html_path(site, "api/controllers.md")
    assert 'class="arithmatex"' in page.read_text()
    run = _chromium("--virtual-time-budget=5000", "--dump-dom", page.as_uri(), tmp=tmp_path)
    assert run.returncode == 0, run.stderr
    assert run.stdout.count("<mjx-container") >= 10, "MathJax typeset no formula"
