"""The documentation: numpydoc docstrings on every public callable, the tutorial's code runs.

The API reference (docs/api/) is generated from these docstrings, so a callable without one, or
whose Parameters or Returns are missing, is a hole in the published reference. The checks are
numpydoc's own (``numpydoc.validate``): on the imported objects of the Python package, and, for
the compiled ``antenna._engine``, on its stubs (``_engine.pyi``) read with ``ast``, the way
numpydoc's pre-commit hook validates a file it does not import.
"""

from __future__ import annotations

import ast
import importlib
import inspect
import pkgutil
import re
from pathlib import Path
from types import ModuleType
from typing import Any

import pytest
from numpydoc.hooks.validate_docstrings import AstValidator
from numpydoc.validate import validate

import antenna

ROOT = Path(__file__).resolve().parents[1]
STUB = ROOT / "python" / "antenna" / "_engine.pyi"
DOCS = ROOT / "docs"

# What the reference needs of a docstring: that it exists, documents every parameter (and no
# parameter that is not there) with a description, and says what it returns. numpydoc's other
# checks (summary punctuation, See Also, Examples) are matters of style, not of holes.
REQUIRED = {"GL08", "PR01", "PR02", "PR07", "RT01", "RT03"}


def public_modules() -> list[str]:
    """The package and every module of it whose dotted path has no private part."""
    names = ["antenna"]
    for info in pkgutil.walk_packages(antenna.__path__, prefix="antenna."):
        if not any(part.startswith("_") for part in info.name.split(".")):
            names.append(info.name)
    return sorted(names)


def public_names(module: ModuleType) -> list[str]:
    """The module's ``__all__``, else every name without a leading underscore."""
    names = getattr(module, "__all__", None)
    if names is None:
        names = [n for n in vars(module) if not n.startswith("_")]
    return list(names)


def defined_callables(module: ModuleType) -> list[tuple[str, Any]]:
    """(dotted name, object) of the public functions and classes the module itself defines,
    and the public methods and properties each of those classes defines."""
    found: list[tuple[str, Any]] = []
    for name in public_names(module):
        obj = getattr(module, name, None)
        if not (inspect.isfunction(obj) or inspect.isclass(obj)):
            continue
        if getattr(obj, "__module__", None) != module.__name__:
            continue  # a re-export: checked where it is defined
        found.append((f"{module.__name__}.{name}", obj))
        if inspect.isclass(obj):
            for member, value in vars(obj).items():
                if member.startswith("_"):
                    continue
                if isinstance(value, staticmethod | classmethod):
                    value = value.__func__
                if inspect.isfunction(value) or isinstance(value, property):
                    found.append((f"{module.__name__}.{name}.{member}", value))
    return found


def describe(name: str, errors: list[tuple[str, str]]) -> list[str]:
    return [f"{name}: {code} {message}" for code, message in errors if code in REQUIRED]


def offenders_of_module(module_name: str) -> list[str]:
    module = importlib.import_module(module_name)
    problems: list[str] = []
    for name, _ in defined_callables(module):
        problems += describe(name, validate(name)["errors"])
    return problems


class StubValidator(AstValidator):
    """numpydoc's AST validator, taught two things about stubs: a stub's body is ``...``, so it
    returns something when its annotation says so, and a compiled class's constructor is
    ``__new__``, whose parameters the class's docstring documents."""

    @property
    def signature_parameters(self) -> tuple[str, ...]:
        if self.is_class:
            for child in self.node.body:  # type: ignore[attr-defined]
                if isinstance(child, ast.FunctionDef) and child.name == "__new__":
                    args = child.args
                    names = [a.arg for a in args.posonlyargs + args.args + args.kwonlyargs]
                    return tuple(names[1:])  # cls
            return ()
        return tuple(super().signature_parameters)

    @property
    def method_returns_something(self) -> bool:
        node = self.node
        if not isinstance(node, ast.FunctionDef) or node.returns is None:
            return False
        if any(ast.unparse(d) == "property" or ast.unparse(d).endswith(".setter") for d in node.decorator_list):
            return False  # an attribute: its docstring says what it is
        return not (isinstance(node.returns, ast.Constant) and node.returns.value is None)


def stub_nodes() -> list[tuple[str, ast.AST, list[ast.AST]]]:
    """(dotted name, node, ancestry) of every public function, class and method of the stubs."""
    tree = ast.parse(STUB.read_text(), filename=str(STUB))
    found: list[tuple[str, ast.AST, list[ast.AST]]] = []
    for node in tree.body:
        if isinstance(node, ast.FunctionDef | ast.ClassDef) and not node.name.startswith("_"):
            found.append((f"antenna._engine.{node.name}", node, [tree]))
            if isinstance(node, ast.ClassDef):
                for child in node.body:
                    if not isinstance(child, ast.FunctionDef) or child.name.startswith("_"):
                        continue
                    if any(ast.unparse(d).endswith(".setter") for d in child.decorator_list):
                        continue  # the property's getter carries the docstring
                    found.append((f"antenna._engine.{node.name}.{child.name}", child, [tree, node]))
    return found


def offenders_of_stubs() -> list[str]:
    problems: list[str] = []
    for name, node, ancestry in stub_nodes():
        result = validate(name, StubValidator, ast_node=node, filename=STUB, ancestry=ancestry)
        problems += describe(name, result["errors"])
    return problems


@pytest.mark.parametrize("module_name", public_modules())
def test_every_public_callable_of_the_module_has_numpydoc_parameters_and_returns(module_name: str) -> None:
    problems = offenders_of_module(module_name)
    assert not problems, f"{len(problems)} docstring problems in {module_name}:\n" + "\n".join(problems)


def test_every_stub_of_the_compiled_engine_has_numpydoc_parameters_and_returns() -> None:
    problems = offenders_of_stubs()
    assert not problems, f"{len(problems)} docstring problems in _engine.pyi:\n" + "\n".join(problems)


def test_the_stub_check_catches_a_missing_parameter_and_a_missing_returns(tmp_path: Path) -> None:
    source = 'def f(x: float) -> float:\n    """Double it."""\n\nclass C:\n    """A thing."""\n\n'
    source += "    def __new__(cls, size: int) -> C: ...\n"
    path = tmp_path / "stub.pyi"
    path.write_text(source)
    tree = ast.parse(source)
    function, cls = tree.body
    codes = {}
    for name, node in (("f", function), ("C", cls)):
        result = validate(name, StubValidator, ast_node=node, filename=path, ancestry=[tree])
        codes[name] = {code for code, _ in result["errors"]}
    assert {"PR01", "RT01"} <= codes["f"]
    assert "PR01" in codes["C"]


def test_every_name_the_package_exports_is_checked_somewhere() -> None:
    stub_names = {name.rsplit(".", 1)[1] for name, _, ancestry in stub_nodes() if len(ancestry) == 1}
    unchecked = []
    for name in antenna.__all__:
        obj = getattr(antenna, name)
        if name.startswith("__") or inspect.ismodule(obj) or name in stub_names:
            continue
        module = getattr(obj, "__module__", "")
        if module not in public_modules():
            unchecked.append(f"{name} (defined in {module})")
    assert not unchecked, "exported but neither stubbed nor defined in a public module: " + ", ".join(unchecked)


def test_griffe_reads_the_compiled_engine_from_its_stubs() -> None:
    griffe = pytest.importorskip("griffe", reason="griffe comes with the docs' tools: bash scripts/docs.sh")
    package = griffe.load("antenna", search_paths=[str(ROOT / "python")], allow_inspection=False)
    engine = package["_engine"]
    assert Path(engine.filepath).name == "_engine.pyi"
    ours = ast.get_docstring(next(n for n in ast.parse(STUB.read_text()).body if getattr(n, "name", "") == "Twin"))
    assert engine["Twin"].docstring.value == ours


def python_blocks(page: Path) -> list[str]:
    return re.findall(r"^```python\n(.*?)^```", page.read_text(), flags=re.S | re.M)


def test_the_tutorials_code_runs_and_its_checks_hold(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    blocks = python_blocks(DOCS / "tutorial.md")
    assert len(blocks) >= 5, "the tutorial lost its code"
    monkeypatch.chdir(tmp_path)  # the tutorial writes a log in the working directory
    namespace: dict[str, Any] = {"__name__": "tutorial"}
    for number, block in enumerate(blocks, 1):
        try:
            exec(compile(block, f"tutorial.md block {number}", "exec"), namespace)
        except Exception as error:
            raise AssertionError(f"tutorial block {number} failed:\n{block}") from error
