"""The house's size limits: no file in ``auvbench/`` over 800 lines, no function over 80 lines
of code (a file is one idea you can name; a function one step you can read)."""

from __future__ import annotations

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "auvbench"
MAX_FILE_LINES = 800
MAX_FUNCTION_LINES = 80


def code_lines(lines: list[str], node: ast.FunctionDef | ast.AsyncFunctionDef) -> int:
    """Lines of code of a function: its signature and body, less blank lines, comment lines and
    its docstring (nested functions count in the function that holds them)."""
    skip: set[int] = set()
    first = node.body[0]
    if ast.get_docstring(node) is not None and isinstance(first, ast.Expr):
        skip = set(range(first.lineno, (first.end_lineno or first.lineno) + 1))
    start = min([node.lineno, *(d.lineno for d in node.decorator_list)])
    count = 0
    for number in range(start, (node.end_lineno or node.lineno) + 1):
        text = lines[number - 1].strip()
        if number not in skip and text and not text.startswith("#"):
            count += 1
    return count


def long_functions(source: str, limit: int = MAX_FUNCTION_LINES) -> list[tuple[str, int]]:
    """``(name, lines of code)`` of each function in ``source`` over ``limit``."""
    lines = source.splitlines()
    out = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
            n = code_lines(lines, node)
            if n > limit:
                out.append((node.name, n))
    return out


def test_no_file_over_800_lines() -> None:
    long = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        n = len(path.read_text().splitlines())
        if n > MAX_FILE_LINES:
            long[str(path.relative_to(PACKAGE))] = n
    assert long == {}


def test_no_function_over_80_lines_of_code() -> None:
    long = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        for name, n in long_functions(path.read_text()):
            long[f"{path.relative_to(PACKAGE)}:{name}"] = n
    assert long == {}


def test_the_counter_counts_code_not_docstrings_comments_or_blanks() -> None:
    body = "".join(f"    x{i} = {i}\n" for i in range(79))
    padding = '    """A docstring\n    of two lines."""\n\n    # a comment\n'
    exactly = f"def f() -> None:\n{padding}{body}"  # the signature + 79 lines: 80
    assert long_functions(exactly) == []
    over = f"@decorator\ndef f() -> None:\n{padding}{body}"
    assert long_functions(over) == [("f", 81)]
    inner = "".join(f"        y{i} = {i}\n" for i in range(80))
    nested = f"def outer() -> None:\n    def f() -> None:\n{inner}"
    assert long_functions(nested) == [("outer", 82), ("f", 81)]
