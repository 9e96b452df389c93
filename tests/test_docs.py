"""The documentation site builds with MkDocs in strict mode (mkdocs.yml, docs/).

Strict mode turns every warning into an error: a broken link or anchor between pages, a page
missing from the navigation, a cross-reference the API reference cannot resolve, a docstring
griffe cannot parse. One build for the module: about 5 s here (the whole file runs in about 6 s).
"""

from __future__ import annotations

import html
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("mkdocs")
pytest.importorskip("material")
pytest.importorskip("mkdocstrings_handlers.python")

import cohydra  # noqa: E402
from cohydra.result import SimResult  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def site(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The site built by ``mkdocs build --strict`` into a temporary folder."""
    out = tmp_path_factory.mktemp("site")
    env = {**os.environ, "NO_MKDOCS_2_WARNING": "1"}
    proc = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(out)],
                          cwd=ROOT, env=env, capture_output=True, text=True, timeout=300)
    if proc.returncode != 0:
        print(proc.stdout)
        print(proc.stderr)
    assert proc.returncode == 0, f"mkdocs build --strict failed:\n{proc.stderr[-4000:]}"
    return out


def _text(page: Path) -> str:
    """The page's text without tags, entities decoded, whitespace collapsed."""
    raw = re.sub(r"<[^>]+>", " ", page.read_text(encoding="utf-8"))
    return " ".join(html.unescape(raw).split())


def test_api_reference_shows_the_docstrings(site: Path) -> None:
    """The page of cohydra.result carries SimResult's docstring, and the Sphinx roles became links."""
    assert SimResult.__doc__ is not None
    first = SimResult.__doc__.strip().splitlines()[0]
    page = site / "api" / "result" / "index.html"
    assert first in _text(page)
    assert ":class:" not in _text(page) and ":mod:" not in _text(page)


def test_api_reference_covers_the_top_level_package(site: Path) -> None:
    """Every name of cohydra.__all__ has an entry on the page of the top-level package, or, for the
    functions named like their modules (``cohydra.simulate``), a link to the entry on the module's page."""
    page = (site / "api" / "cohydra" / "index.html").read_text(encoding="utf-8")
    missing = [name for name in cohydra.__all__
               if f'id="cohydra.{name}"' not in page and f'#cohydra.{name}.{name}"' not in page]
    assert not missing, f"not in the API reference of `cohydra`: {missing}"
