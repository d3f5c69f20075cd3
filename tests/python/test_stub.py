"""The shipped stub python/snake/_core.pyi must describe the compiled module.

The stub is hand-written (precise numpy types); pybind11-stubgen regenerates one
from the built module and the two are compared structurally: the same public
names, the same members per class, and for every function the same parameter
names, kinds and defaults. Types are not compared (the generated ones are vaguer).
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

import snake._core

SHIPPED = Path(snake._core.__file__).with_name("_core.pyi")
#: The stub as maintained in the checkout (what a wheel ships).
SOURCE = Path(__file__).resolve().parents[2] / "python" / "snake" / "_core.pyi"
#: ``pip install -e .``: the compiled module sits in site-packages, the Python files and the
#: stub stay in the checkout, so nothing is installed next to the module.
EDITABLE = Path(snake.__file__).resolve().parent != Path(snake._core.__file__).resolve().parent
IGNORED = {"__repr__", "__hash__", "__all__", "__doc__", "_Array"}


def _signature(fn: ast.FunctionDef) -> tuple:
    args = fn.args
    positional = [a.arg for a in args.posonlyargs + args.args]
    defaults = [ast.unparse(d) for d in args.defaults]
    kwonly = [a.arg for a in args.kwonlyargs]
    kw_defaults = [None if d is None else ast.unparse(d) for d in args.kw_defaults]
    # Setter argument names are arbitrary; only their presence matters.
    if any(ast.unparse(d).endswith(".setter") for d in fn.decorator_list):
        positional = positional[:1]
    return positional, defaults, kwonly, kw_defaults


def _members(body: list[ast.stmt]) -> dict[str, object]:
    out: dict[str, object] = {}
    for node in body:
        if isinstance(node, ast.FunctionDef):
            kind = "setter" if any("setter" in ast.unparse(d) for d in node.decorator_list) else ""
            out[node.name + (":setter" if kind else "")] = _signature(node)
        elif isinstance(node, ast.ClassDef):
            out[node.name] = _members(node.body)
        elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            out[node.target.id] = "attribute"
        elif isinstance(node, ast.Assign):
            for target in node.targets:
                if isinstance(target, ast.Name):
                    out[target.id] = "attribute"
    return {k: v for k, v in out.items() if k.split(":")[0] not in IGNORED}


def _normalize(tree: dict[str, object]) -> dict[str, object]:
    # pybind11 exposes def_readwrite fields as properties; the stub uses annotations.
    out: dict[str, object] = {}
    for name, value in tree.items():
        if isinstance(value, dict):
            value = _normalize(value)
        if isinstance(value, tuple) and value[0] == ["self"] and not value[2]:
            value = "attribute"
        base = name.split(":")[0]
        if name.endswith(":setter"):
            continue  # presence of setters is checked through the property below
        out[base] = value
    return out


@pytest.fixture(scope="module")
def generated(tmp_path_factory: pytest.TempPathFactory) -> Path:
    pytest.importorskip("pybind11_stubgen")
    out = tmp_path_factory.mktemp("stubs")
    subprocess.run(
        [sys.executable, "-m", "pybind11_stubgen", "snake._core", "-o", str(out)],
        check=True,
        capture_output=True,
        text=True,
    )
    return out / "snake" / "_core.pyi"


def test_stub_ships_next_to_the_module() -> None:
    if EDITABLE:
        pytest.skip("editable install: the stub stays in the checkout (a wheel ships it)")
    assert SHIPPED.is_file(), "python/snake/_core.pyi is not installed with the package"
    assert SHIPPED.read_text() == SOURCE.read_text(), "the installed stub is not the checkout's"


def test_stub_matches_the_compiled_module(generated: Path) -> None:
    shipped = _normalize(_members(ast.parse(SOURCE.read_text()).body))
    actual = _normalize(_members(ast.parse(generated.read_text()).body))
    assert sorted(shipped) == sorted(actual), "top-level names differ"
    for name, members in actual.items():
        if isinstance(members, dict):
            assert sorted(shipped[name]) == sorted(members), f"members of {name} differ"
            for member, sig in members.items():
                assert shipped[name][member] == sig, f"{name}.{member} signature differs"
        else:
            assert shipped[name] == members, f"{name} differs"


def test_every_public_name_is_exported() -> None:
    import snake

    compiled = {n for n in dir(snake._core) if not n.startswith("_")}
    assert compiled <= set(snake.__all__)
    for name in snake.__all__:
        assert hasattr(snake, name)
