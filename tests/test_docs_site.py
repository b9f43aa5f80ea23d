"""The docs site as a reader gets it: ``mkdocs build --strict`` passes (no broken link, no
missing API reference), every page loads only files of the site itself, and in headless
Chromium the theory page's equations are typeset by the site's own MathJax, not left as
raw TeX."""

from __future__ import annotations

import functools
import html
import importlib
import re
import shutil
import subprocess
import sys
import threading
from http.server import SimpleHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
# Flags for a closed network: no background requests, no first-run, a fresh profile.
CHROMIUM_FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
                  "--no-first-run", "--disable-background-networking",
                  "--disable-component-update", "--disable-sync",
                  "--virtual-time-budget=20000"]

pytestmark = pytest.mark.slow  # builds the whole site (about 10 s), starts a browser


@pytest.fixture(scope="module")
def site(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("site")
    proc = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir",
                           str(out)], capture_output=True, text=True, timeout=600, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr[-4000:]
    return out


def test_the_api_reference_documents_every_export(site):
    for name in ("exact", "objectives", "optim", "envs", "models", "training"):
        module = importlib.import_module(f"torchrl_mirror.{name}")
        page = (site / "api" / name / "index.html").read_text()
        anchors = set(re.findall(r'id="([\w.]+)"', page))
        missing = [name for name in module.__all__ if f"{module.__name__}.{name}" not in anchors]
        assert missing == [], f"{module.__name__}: not in the API reference: {missing}"


def test_no_page_loads_anything_from_outside_the_site(site):
    for page in site.rglob("*.html"):
        text = page.read_text()
        external = re.findall(r'<(?:script|link|img)[^>]+(?:src|href)="(https?:)?//[^"]+"', text)
        assert external == [], f"{page.relative_to(site)} loads {external}"


@pytest.mark.skipif(CHROMIUM is None, reason="needs Debian's chromium (.ci/run installs it)")
def test_the_theory_page_equations_are_typeset_in_chromium(site):
    built = (site / "theory" / "index.html").read_text()
    n_math = built.count('class="arithmatex"')
    assert n_math >= 20, "the theory page has too few equations written in TeX"
    handler = functools.partial(SimpleHTTPRequestHandler, directory=str(site))
    server = ThreadingHTTPServer(("127.0.0.1", 0), handler)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    try:
        url = f"http://127.0.0.1:{server.server_address[1]}/theory/"
        with_profile = [f"--user-data-dir={site.parent / 'chromium-profile'}"]
        proc = subprocess.run([CHROMIUM, *CHROMIUM_FLAGS, *with_profile, "--dump-dom", url],
                              capture_output=True, text=True, timeout=120)
    finally:
        server.shutdown()
    dom = proc.stdout
    assert "</html>" in dom, proc.stderr[-2000:]
    typeset = dom.count("<mjx-container")
    assert typeset == n_math, f"{typeset} of {n_math} equations typeset"
    errors = re.findall(r'<g [^>]*data-mml-node="merror"[^>]*>', dom)  # not the CSS rule
    assert errors == [], "MathJax reported a TeX error"
    # What is left as text outside MathJax's output holds no TeX delimiters.
    text = html.unescape(re.sub(r"<mjx-container.*?</mjx-container>", "", dom, flags=re.S))
    text = re.sub(r"<(script|style|code|pre)\b.*?</\1>", "", text, flags=re.S)
    assert not re.search(r"\\\(|\\\[|\$\$", text), "raw TeX left on the page"
