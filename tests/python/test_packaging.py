"""The installed distribution: its name, and that nothing else provides ``snake``.

PyPI's ``snake`` (an unrelated Make-like tool) installs a top-level ``snake`` package and a
``snake`` script too; README "Prerequisites" explains why this project's distribution is
``soft-snake-cpg`` and why the two must not share an environment.
"""

from __future__ import annotations

import re
import sys
from importlib import metadata
from pathlib import Path

import snake

REPO = Path(__file__).resolve().parents[2]
DIST = "soft-snake-cpg"

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    tomllib = None


def _project_name() -> str:
    text = (REPO / "pyproject.toml").read_text()
    if tomllib is not None:
        return tomllib.loads(text)["project"]["name"]
    return re.search(r'^name = "([^"]+)"', text, re.M).group(1)


def test_distribution_name_and_version():
    assert _project_name() == DIST
    assert metadata.version(DIST) == snake.__version__


def test_snake_script_and_package_come_from_this_distribution_only():
    scripts = [ep for ep in metadata.entry_points(group="console_scripts") if ep.name == "snake"]
    assert [ep.value for ep in scripts] == ["snake.cli:main"]
    assert [ep.dist.name for ep in scripts] == [DIST]
    # no other installed distribution declares a top-level `snake` (e.g. PyPI's Snake 0.2)
    def provides_snake(d: metadata.Distribution) -> bool:
        files = {str(f) for f in d.files or ()}
        return ("snake/__init__.py" in files
                or "snake" in (d.read_text("top_level.txt") or "").split())

    others = [d.metadata["Name"] for d in metadata.distributions()
              if d.metadata["Name"] != DIST and provides_snake(d)]
    assert not others, others


def test_readme_names_the_distribution():
    readme = (REPO / "README.md").read_text()
    assert f"`{DIST}`" in readme
    # the commands install from the checkout, never `pip install snake` (someone else's)
    blocks = "\n".join(re.findall(r"^```[^\n]*\n(.*?)^```", readme, flags=re.S | re.M))
    assert "pip install ." in blocks
    assert not re.search(r"pip install (-\S+ )*snake\b(?![-_.])", blocks)
