"""The docs agree with the code: commands, defaults, layout, links and paths they quote.

Everything is read from the checkout (README.md, docs/*.md, the result folders' READMEs,
firmware/esp32/README.md; not docs/history/, a record of what was run then) and
compared with the real parser of the ``snake`` command (``snake.cli.build_parser``), the
``--help`` text of each sub-command and the files on disk, so a renamed option, a moved
module or a new subpackage that the docs do not follow fails here.
"""

from __future__ import annotations

import argparse
import re
import shlex
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest

from snake.cli import build_parser

REPO = Path(__file__).resolve().parents[2]
DOCS = sorted([REPO / "README.md", *(REPO / "docs").glob("*.md"),
               *(REPO / "docs" / "results").glob("*/README.md"),
               REPO / "firmware" / "esp32" / "README.md"])
#: Top-level folders a repository path in the docs starts with.
REPO_DIRS = ("cpp", "python", "firmware", "tests", "tools", "examples", "docs")


def _rel(path: Path) -> str:
    return str(path.relative_to(REPO))


def _code_blocks(text: str) -> list[str]:
    return re.findall(r"^```[^\n]*\n(.*?)^```", text, flags=re.S | re.M)


def _inline_code(text: str) -> list[str]:
    prose = re.sub(r"^```[^\n]*\n.*?^```", "", text, flags=re.S | re.M)
    return re.findall(r"`([^`\n]+)`", prose)


def _commands(text: str, program: str) -> list[str]:
    """Command lines starting with ``program`` in code blocks and inline code."""
    found = []
    for block in _code_blocks(text):
        for line in block.replace("\\\n", " ").splitlines():
            for part in line.split("&&"):
                part = part.strip()
                if part.startswith(program + " "):
                    found.append(part)
    found += [c.strip() for c in _inline_code(text) if c.startswith(program + " ")]
    return found


def _is_placeholder(tok: str) -> bool:
    """``M``, ``PATH``, ``METHOD=DIR``, ``<name>``, ``...``, ``a|b``: not a literal argument."""
    return ("..." in tok or "|" in tok or "…" in tok or tok.startswith("<")
            or re.fullmatch(r"[A-Z][A-Z0-9_]*(=[A-Z][A-Z0-9_]*)?", tok) is not None)


def _argv(cmd: str) -> list[str] | None:
    """Arguments of a documented command, or None when it is a template, not a command."""
    try:
        argv = shlex.split(cmd, comments=True)[1:]
    except ValueError:  # an unbalanced quote: a fragment of prose
        return None
    if any(_is_placeholder(t) for t in argv):
        return None
    # <N> inside a path (ckpt_<N>.zip) is a value the user fills in, not an argument
    return [re.sub(r"<[^>]+>", "0", t) for t in argv if t not in ("--help", "-h")]


def _documented(program: str) -> list[tuple[str, str, list[str]]]:
    rows = []
    for doc in DOCS:
        for cmd in _commands(doc.read_text(), program):
            argv = _argv(cmd)
            if argv is not None:
                rows.append((_rel(doc), cmd, argv))
    return rows


def _touch_input_files(argv: list[str], root: Path) -> None:
    """Create the files a documented command reads, under ``root`` (the cwd of the parse).

    The parser checks that input files exist (snake.argtypes.input_file); the docs name
    files a user would have (data.csv, camera.json, a checkpoint), so each path-like word is
    made an empty file first. Outputs named the same way are harmless: they are not written.
    """
    for word in argv:
        if word.startswith("-") or "://" in word or not ("/" in word or "." in word):
            continue
        if word.endswith("/"):
            (root / word).mkdir(parents=True, exist_ok=True)
            continue
        path = root / word
        if path.suffix and not path.exists():
            path.parent.mkdir(parents=True, exist_ok=True)
            path.touch()


def test_every_documented_snake_command_parses(capsys, tmp_path, monkeypatch):
    rows = _documented("snake")
    parser = build_parser()
    monkeypatch.chdir(tmp_path)
    bad, full = [], 0
    for doc, cmd, argv in rows:
        try:
            _subparser(parser, argv)  # only names a command (`snake train`): it exists
            continue
        except (StopIteration, KeyError):
            pass
        full += 1
        _touch_input_files(argv, tmp_path)
        try:
            parser.parse_args(argv)
        except SystemExit:
            bad.append(f"{doc}: {cmd!r}: {capsys.readouterr().err.strip().splitlines()[-1]}")
    assert not bad, "\n".join(bad)
    # the docs quote about 30 complete commands; far fewer means the extraction broke
    assert full >= 25, rows


def test_every_documented_python_module_command_exists():
    """``python -m MODULE --flag ...`` in the docs: the module runs and has those flags."""
    flags: dict[str, set[str]] = {}
    for doc in DOCS:
        for cmd in _commands(doc.read_text(), "python -m"):
            argv = shlex.split(cmd, comments=True)
            flags.setdefault(argv[2], set()).update(t.split("=")[0] for t in argv[3:]
                                                     if t.startswith("--"))
    assert flags, "no python -m command found in the docs"
    for module, used in flags.items():
        res = subprocess.run([sys.executable, "-m", module, "--help"], capture_output=True,
                             text=True, timeout=120)
        assert res.returncode == 0, f"python -m {module} --help: {res.stderr}"
        missing = {f for f in used if f not in res.stdout}
        assert not missing, f"python -m {module} has no {sorted(missing)}"


def _subparser(parser: argparse.ArgumentParser, words: list[str]) -> argparse.ArgumentParser:
    for word in words:
        sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
        parser = sub.choices[word]
    return parser


def _walk(parser: argparse.ArgumentParser, prefix: str = "snake"):
    """Every (command, parser) of the CLI tree."""
    yield prefix, parser
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                yield from _walk(sub, f"{prefix} {name}")


def _norm(text: str) -> str:
    return " ".join(text.replace("`", "").replace("'", "").replace('"', "").split())


def _defaults_table() -> list[tuple[str, str, str]]:
    text = (REPO / "docs" / "controllers.md").read_text()
    section = text.split("## Options and their defaults", 1)[1].split("\n## ", 1)[0]
    rows = re.findall(r"^\| `(snake [^`]+)` \| `(--[\w-]+)` \| ([^|]+) \|$", section, re.M)
    return [(c, o, d.strip()) for c, o, d in rows]


def _option_help(help_text: str, option: str) -> str:
    """The help of one option in ``--help`` output (its line up to the next option)."""
    m = re.search(rf"^  {re.escape(option)}\b(.*?)(?=^  -|\Z)", help_text, re.S | re.M)
    assert m, f"{option} not in the help"
    return _norm(m.group(1))


def test_defaults_in_controllers_md_match_help():
    rows = _defaults_table()
    assert len(rows) >= 15, rows
    parser = build_parser()
    for command, option, documented in rows:
        sub = _subparser(parser, command.split()[1:])
        help_of = _option_help(sub.format_help(), option)
        action = next(a for a in sub._actions if option in a.option_strings)
        where = f"{command} {option}: docs say {documented!r}"
        if action.default in (None, argparse.SUPPRESS):
            # computed later (recipe, env, shipped file; SUPPRESS: an experiment setting from
            # its YAML file): the help must say the same words
            assert re.search(rf"default:? {re.escape(_norm(documented))}", help_of), \
                f"{where}, --help says {help_of!r}"
        elif action.default is False:
            assert documented.split()[0] == "off", f"{where}, default is off"
        else:
            assert documented == str(action.default), f"{where}, default {action.default!r}"


def test_no_default_points_at_the_temp_dir():
    """Outputs and runs default to folders under the working directory (runs/, out/)."""
    tmp = {"/tmp", tempfile.gettempdir()}
    for command, parser in _walk(build_parser()):
        for action in parser._actions:
            d = action.default
            if isinstance(d, (str, Path)) and any(str(d).startswith(t) for t in tmp):
                pytest.fail(f"{command} {action.option_strings}: default {d}")
    text = "\n".join(doc.read_text() for doc in DOCS)
    assert "/tmp/" not in text


def test_train_default_run_dir_is_where_experiment_training_looks(tmp_path, monkeypatch):
    """``snake train r2`` without --run-dir writes runs/r2_af, which ``snake experiment
    training`` finds with its default --runs-root."""
    from snake.commands.train import default_run_dir
    from snake.experiments.config import shipped_config
    from snake.experiments.training import find_runs

    monkeypatch.chdir(tmp_path)
    parser = build_parser()
    runs_root = shipped_config("training")[0]["runs_root"]
    for task, feedback, method in (("r2", "af", "af-learning"), ("r2", "mpf", "mpf-learning"),
                                   ("c1+", "af", "c1+")):
        args = parser.parse_args(["train", task, "--feedback", feedback])
        assert args.run_dir is None
        run = default_run_dir(task, feedback)
        assert not run.is_absolute()
        (run / "logs" / "run_1").mkdir(parents=True)
        (run / "logs" / "run_1" / "progress.csv").write_text("time/total_timesteps\n0\n")
        assert find_runs(runs_root)[method] == [run]


def _layout_block() -> str:
    readme = (REPO / "README.md").read_text()
    section = readme.split("\n## Layout\n", 1)[1].split("\n## ", 1)[0]
    return _code_blocks(section)[0]


def _layout_entries() -> tuple[dict[str, str], dict[str, dict[str, str]]]:
    """Top-level entries ``path/ -> description`` (column 0), their children (indented by
    two) and continuation lines of a description (indented further)."""
    top: dict[str, str] = {}
    children: dict[str, dict[str, str]] = {}
    parent = ""
    for line in _layout_block().splitlines():
        indent = len(line) - len(line.lstrip())
        name, _, desc = line.strip().partition(" ")
        if indent == 0:
            parent = name
            top[name] = desc.strip()
        elif indent == 2:
            children.setdefault(parent, {})[name] = desc.strip()
        else:
            top[parent] += " " + line.strip()
    return top, children


def _subdirs(path: Path) -> set[str]:
    return {p.name + "/" for p in path.iterdir()
            if p.is_dir() and not p.name.startswith((".", "__")) and p.name != "build"}


def test_readme_layout_names_every_folder():
    top, children = _layout_entries()
    tracked = {p.name + "/" for p in REPO.iterdir()
               if p.is_dir() and p.name in REPO_DIRS}
    assert {e.split('/')[0] + '/' for e in top} == tracked
    for parent, kids in children.items():
        for kid in kids:
            assert (REPO / parent / kid).is_dir(), f"README layout: {parent}{kid} missing"
    # python/snake/: every subpackage and every top-level module, nothing that is gone
    pkg = REPO / "python" / "snake"
    assert set(children["python/snake/"]) == _subdirs(pkg)
    modules = {p.name for p in pkg.iterdir()
               if p.is_file() and p.suffix in (".py", ".pyi", ".typed")}
    assert set(top["python/snake/"].split()) == modules
    # cpp/: its three folders and every public header
    assert set(children["cpp/"]) == {"include/snake/", "src/", "bindings/"}
    headers = {p.stem for p in (REPO / "cpp" / "include" / "snake").glob("*.hpp")}
    listed = children["cpp/"]["include/snake/"].split()
    assert listed[-1] == ".hpp" and set(listed[:-1]) == headers
    # firmware/ and tests/: the folder names in the first line of the description
    for parent in ("firmware/", "tests/"):
        named = {t for t in top[parent].split("(")[0].split() if t.endswith("/")}
        assert named == _subdirs(REPO / parent), parent
    # the hw/ line names hw's subpackages
    hw = children["python/snake/"]["hw/"]
    assert all(d in hw for d in _subdirs(pkg / "hw")), hw


def _links(text: str) -> list[str]:
    return [t for t in re.findall(r"\]\(([^)\s]+)\)", text)
            if not re.match(r"[a-z]+:", t) and not t.startswith("#")]


def test_links_and_quoted_paths_exist():
    bad = []
    for doc in DOCS:
        text = doc.read_text()
        for link in _links(text):
            if not (doc.parent / link.split("#")[0]).exists():
                bad.append(f"{_rel(doc)}: link {link}")
        for code in _inline_code(text) + [w for b in _code_blocks(text) for w in b.split()]:
            path = code.strip().rstrip(".,:;")
            if (re.fullmatch(r"[\w./-]+", path) and path.split("/")[0] in REPO_DIRS
                    and "/" in path and not (REPO / path).exists()):
                bad.append(f"{_rel(doc)}: path {path}")
    assert not bad, "\n".join(bad)


def test_no_reference_to_files_outside_the_repository():
    """Docs, code comments and docstrings state what they take from elsewhere, with a
    citation of the paper (docs/references.md), not a pointer to a file users lack."""
    # assembled, so that this file does not match itself
    needles = ["prior" + "_work", "paper" + ".tex", "../" + "shared", "/work" + "/"]
    files = list(DOCS) + [p for d in ("python", "cpp", "firmware", "tools", "tests", "examples")
                          for p in (REPO / d).rglob("*")
                          if p.suffix in (".py", ".pyi", ".md", ".hpp", ".cpp", ".h", ".c",
                                          ".sh", ".txt", ".json")]
    files += [REPO / "pyproject.toml", REPO / "CMakeLists.txt"]
    hits = [f"{_rel(f)}: {n}" for f in files if "build" not in f.parts
            for n in needles if n in f.read_text(errors="replace")]
    assert not hits, hits


def test_public_api_table_is_the_package_namespace():
    """Every name in docs/api.md's table exists in ``snake``, and every export is listed."""
    import snake

    section = (REPO / "docs" / "api.md").read_text()
    names = {re.match(r"[A-Za-z_]\w*", code).group(0)
             for row in re.findall(r"^\| (.+?) \| ", section, re.M)
             for code in re.findall(r"`([^`]+)`", row)}
    names.discard("name")  # the header row
    assert names <= set(dir(snake)), names - set(dir(snake))
    assert set(snake.__all__) - {"__version__"} <= names


def test_results_md_is_what_the_summary_command_generates():
    """docs/results.md is generated from the result files (``snake experiment summary``):
    a hand edit, a new result file or a changed spec that was not regenerated fails here."""
    from snake.experiments.summary import generate

    spec = REPO / "docs" / "results" / "claims.yml"
    assert (REPO / "docs" / "results.md").read_text() == generate(spec), \
        "docs/results.md is stale: run `snake experiment summary`"


def test_every_result_folder_has_a_readme_with_command_settings_figure_verdict():
    for folder in sorted(p for p in (REPO / "docs" / "results").iterdir() if p.is_dir()):
        readme = folder / "README.md"
        assert readme.is_file(), f"{_rel(folder)} has no README.md"
        text = readme.read_text()
        headings = re.findall(r"^## (.+)$", text, re.M)
        assert headings == ["Command", "Settings", "Figure", "Verdict"], (_rel(readme), headings)
        assert _code_blocks(text.split("## Command", 1)[1]), f"{_rel(readme)}: no command"
        verdict = text.split("## Verdict", 1)[1].strip().splitlines()
        assert len(verdict) == 3, f"{_rel(readme)}: the verdict is {len(verdict)} lines, not 3"
        for png in folder.glob("*.png"):
            assert f"]({png.name})" in text, f"{_rel(readme)} does not show {png.name}"
        if (folder / "config.yml").is_file():
            assert "](config.yml)" in text, f"{_rel(readme)} does not link its config.yml"


def test_readme_claims_table_is_generated_and_the_readme_short():
    from snake.experiments.summary import load_spec, render_readme_table, replace_readme_table

    readme = (REPO / "README.md").read_text()
    table = render_readme_table(load_spec(REPO / "docs" / "results" / "claims.yml"))
    assert replace_readme_table(readme, table) == readme, \
        "README's claims table is stale: run `snake experiment summary`"
    # near the top: before the install instructions
    assert readme.index("## Paper claims") < readme.index("## Prerequisites")
    assert len(readme.splitlines()) < 250


def test_docs_index_lists_every_page():
    index = (REPO / "docs" / "README.md").read_text()
    linked = set(_links(index))
    pages = {p.relative_to(REPO / "docs").as_posix()
             for p in [*(REPO / "docs").glob("*.md"), *(REPO / "docs" / "history").glob("*.md")]
             if p.name != "README.md"}
    assert pages <= linked, f"docs/README.md does not list {sorted(pages - linked)}"
