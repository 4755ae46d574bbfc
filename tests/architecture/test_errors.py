"""Every error the packages raise is a project error type (README "Errors").

A walk over the source: ``raise ValueError(...)`` and the other built-in
exceptions are refused outside the tests; each package raises its own types
(which may also derive from the built-in they replace, so callers can catch
either).  Re-raising a caught exception (``raise``) and raising an instance
held in a variable are fine.
"""

from __future__ import annotations

import ast
import builtins

from tests.architecture.imports import source_files

BUILTIN_EXCEPTIONS = {
    name for name, obj in vars(builtins).items()
    if isinstance(obj, type) and issubclass(obj, BaseException)
} - {"StopIteration", "KeyboardInterrupt", "SystemExit", "GeneratorExit", "NotImplementedError"}
"""Names that may not follow ``raise``; iteration protocol and exit are not errors, and
``NotImplementedError`` marks an abstract method."""


def _raises(tree: ast.AST):
    """The ``raise`` statements, leaving out those of a module's ``__getattr__`` (PEP 562
    requires it to raise :class:`AttributeError`)."""
    for node in ast.iter_child_nodes(tree):
        if isinstance(node, ast.FunctionDef) and node.name == "__getattr__":
            continue
        if isinstance(node, ast.Raise):
            yield node
        yield from _raises(node)


def bare_raises(source: str, filename: str) -> list[str]:
    out = []
    for node in _raises(ast.parse(source, filename)):
        if node.exc is not None:
            exc = node.exc.func if isinstance(node.exc, ast.Call) else node.exc
            if isinstance(exc, ast.Name) and exc.id in BUILTIN_EXCEPTIONS:
                out.append(f"{filename}:{node.lineno}: raise {exc.id}")
    return out


def test_no_builtin_exception_is_raised_by_the_packages():
    found = []
    for path in source_files().values():
        found += bare_raises(path.read_text(encoding="utf-8"), str(path))
    assert found == []


def test_the_walker_finds_a_bare_raise():
    src = (
        "def f(x):\n    if x:\n        raise ValueError('no')\n    raise MyError('ok')\n"
        "def __getattr__(name):\n    raise AttributeError(name)\n"
    )
    assert bare_raises(src, "m.py") == ["m.py:3: raise ValueError"]
