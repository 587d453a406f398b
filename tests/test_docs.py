"""The README and the documentation site's sources: fast checks (``make docs`` builds the site).

README.md stays short (at most 200 lines) and every link in it to a file of the repository
resolves; every page in ``mkdocs.yml``'s nav exists under ``docs/``, and the API reference names
every public name of ``sine_jax.__all__``.
"""

from __future__ import annotations

import re
from pathlib import Path

import sine_jax
from sine_jax.problem import Problem

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
MKDOCS = ROOT / "mkdocs.yml"
DOCS = ROOT / "docs"

#: ``[text](target)`` and ``![alt](target)``; the target up to a space or the closing parenthesis
LINK = re.compile(r"!?\[[^\]]*\]\(\s*([^)\s]+)(?:\s+\"[^\"]*\")?\s*\)")


def _local_targets(text: str) -> list[str]:
    """Link targets that name a file of the repository (no scheme, no pure anchor)."""
    out = []
    for target in LINK.findall(text):
        if re.match(r"^[a-z][a-z0-9+.-]*:", target, re.I) or target.startswith("#"):
            continue  # http:, https:, mailto: …, or an anchor in the same file
        out.append(target.split("#", 1)[0])
    return out


def _nav_pages(text: str) -> list[str]:
    """Every ``.md`` page the ``nav:`` block of mkdocs.yml names (entries ``- Title: page.md``
    or ``- page.md``), without a YAML parser."""
    nav = text.split("\nnav:", 1)[1]
    pages = []
    for line in nav.splitlines()[1:]:
        if line and not line.startswith((" ", "\t", "-")):
            break  # the next top-level key
        m = re.match(r"\s*-\s*(?:[^:]+:\s*)?(\S+\.md)\s*$", line)
        if m:
            pages.append(m.group(1))
    return pages


def test_readme_is_short():
    n = len(README.read_text(encoding="utf-8").splitlines())
    assert n <= 200, f"README.md has {n} lines; at most 200 (the rest belongs in docs/)"


def test_readme_local_links_exist():
    text = README.read_text(encoding="utf-8")
    targets = _local_targets(text)
    assert targets, "README.md links to no file of the repository"
    missing = [t for t in targets if not (ROOT / t).exists()]
    assert not missing, f"README.md links to missing files: {missing}"


def test_readme_keeps_the_quick_start():
    text = README.read_text(encoding="utf-8")
    assert "make demo" in text and "make test" in text


def test_link_pattern():
    text = '[a](docs/x.md#y) ![i](img/p.png) [w](https://e.org/a) [s](#here) [t](c.md "title")'
    assert _local_targets(text) == ["docs/x.md", "img/p.png", "c.md"]


def test_nav_pages_exist():
    text = MKDOCS.read_text(encoding="utf-8")
    pages = _nav_pages(text)
    assert len(pages) >= 10, f"mkdocs.yml's nav names only {pages}"
    missing = [p for p in pages if not (DOCS / p).is_file()]
    assert not missing, f"mkdocs.yml's nav names pages that do not exist under docs/: {missing}"
    assert len(set(pages)) == len(pages), "a page appears twice in the nav"


def test_api_reference_names_every_public_name():
    names = list(sine_jax.__all__)  # read from the package's TYPE_CHECKING imports (_public_names)
    assert "solve" in names
    api = (DOCS / "api.md").read_text(encoding="utf-8")
    missing = [n for n in names if n != "__version__" and not re.search(rf"\b{re.escape(n)}\b", api)]
    assert not missing, f"docs/api.md does not document {missing} (names of sine_jax.__all__)"


def test_every_public_name_resolves():
    """Every name of ``sine_jax.__all__`` (read from the package's ``if TYPE_CHECKING:``
    imports) resolves on first use to the object its import names; a function named like its
    module stays the function."""
    assert len(sine_jax.__all__) > 40 and "__version__" in sine_jax.__all__
    for name in sine_jax.__all__:
        assert getattr(sine_jax, name) is not None, name
    assert callable(sine_jax.front) and callable(sine_jax.pareto)
    assert sine_jax.priors.__name__ == "sine_jax.priors" and sine_jax.Problem is Problem
    assert sine_jax.MaxRuntime.__module__ == "sine_jax.solver.stop"
