"""The missing-extra message names a command that works for this installation."""

from __future__ import annotations

import json

import pytest

from snake import install_hint


class _Dist:
    def __init__(self, direct_url):
        self.direct_url = direct_url

    def read_text(self, name):
        assert name == "direct_url.json"
        return self.direct_url


@pytest.mark.parametrize(("record", "expected"), [
    # pip install -e . / pip install . from a checkout (PEP 610 dir_info)
    ({"url": "file:///srv/snake%20src", "dir_info": {"editable": True}},
     'pip install "/srv/snake src[ray]"'),
    ({"url": "file:///home/me/snake", "dir_info": {}}, 'pip install "/home/me/snake[ray]"'),
    # a wheel or sdist URL, a VCS URL, no record at all (an index install)
    ({"url": "https://example.org/soft_snake_cpg-0.1.0.whl", "archive_info": {}},
     'pip install "soft-snake-cpg[ray]"'),
    ({"url": "git+https://example.org/snake.git", "vcs_info": {"vcs": "git"}},
     'pip install "soft-snake-cpg[ray]"'),
    (None, 'pip install "soft-snake-cpg[ray]"'),
])
def test_the_command_follows_where_the_install_came_from(monkeypatch, record, expected):
    text = None if record is None else json.dumps(record)
    monkeypatch.setattr(install_hint.importlib.metadata, "distribution",
                        lambda name: _Dist(text))
    assert install_hint.extra_install_command("ray") == expected


def test_a_broken_record_falls_back_to_the_index(monkeypatch):
    monkeypatch.setattr(install_hint.importlib.metadata, "distribution",
                        lambda name: _Dist("{not json"))
    assert install_hint.extra_install_command("rerun") == 'pip install "soft-snake-cpg[rerun]"'


def test_this_installations_message_names_a_source_that_exists():
    """Editable or from a directory (the README's commands): the checkout it came from."""
    import pathlib
    import re

    message = install_hint.missing_extra_message("snake sweep", "Ray", "ray")
    target = re.fullmatch(r'snake sweep needs Ray: pip install "(.*)\[ray\]"', message)[1]
    if target != install_hint.DISTRIBUTION:
        pyproject = (pathlib.Path(target) / "pyproject.toml").read_text()
        assert 'name = "soft-snake-cpg"' in pyproject
