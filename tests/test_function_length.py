"""No function in renderer/ over 60 lines (the project's rule, docs/contributing.md), counted from its
``def`` to its last line less its docstring (a docstring is documentation, not logic: ``shade.render``'s
is the API's reference). The commands' argparse declarations are tables of options, one call each, and
are allowed longer. No GPU: the source is parsed, not run."""

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
LIMIT = 60
# argparse declarations: one add_argument per option, nothing else.
ALLOWED = {
    ("renderer/app/cli/bench.py", "add_parser"),
    ("renderer/app/cli/render.py", "add_parser"),
    ("renderer/app/cli/batch.py", "add_parser"),
}


def code_lines(node: ast.FunctionDef | ast.AsyncFunctionDef) -> int:
    """Lines from ``def`` to the end, less the docstring's."""
    span = node.end_lineno - node.lineno + 1
    first = node.body[0]
    if (
        isinstance(first, ast.Expr)
        and isinstance(first.value, ast.Constant)
        and isinstance(first.value.value, str)
    ):
        span -= first.end_lineno - first.lineno + 1
    return span


def long_functions(source: str, limit: int = LIMIT) -> list[tuple[str, int, int]]:
    """(name, line, code lines) of every function over ``limit``, nested ones included."""
    return [
        (node.name, node.lineno, code_lines(node))
        for node in ast.walk(ast.parse(source))
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef) and code_lines(node) > limit
    ]


def test_no_function_is_over_60_lines():
    found = []
    for path in sorted((ROOT / "renderer").rglob("*.py")):
        where = path.relative_to(ROOT).as_posix()
        for name, line, n in long_functions(path.read_text(encoding="utf-8")):
            if (where, name) not in ALLOWED:
                found.append(f"{where}:{line} {name}: {n} lines")
    assert not found, "functions over 60 lines (split them): " + "; ".join(found)


def test_the_allow_list_names_only_long_argparse_tables():
    for where, name in ALLOWED:
        tree = ast.parse((ROOT / where).read_text(encoding="utf-8"))
        node = next(n for n in ast.walk(tree) if isinstance(n, ast.FunctionDef) and n.name == name)
        assert code_lines(node) > LIMIT, f"{where} {name} is short now: take it off the list"
        calls = [c for c in ast.walk(node) if isinstance(c, ast.Call) and isinstance(c.func, ast.Attribute)]
        assert sum(c.func.attr == "add_argument" for c in calls) >= 10, (
            f"{where} {name}: not an argparse table"
        )


def test_the_count_finds_a_long_function_and_ignores_its_docstring():
    body = "".join(f"    x{i} = {i}\n" for i in range(LIMIT - 1))  # with the def line: 60
    doc = '    """' + "\n" * 30 + '    """\n'
    assert long_functions(f"def f():\n{doc}{body}") == []
    assert long_functions(f"def f():\n{doc}{body}    x = 0\n") == [("f", 1, LIMIT + 1)]
    nested = "class A:\n    def g(self):\n" + body.replace("    x", "        x") + "        x = 0\n"
    assert long_functions(nested) == [("g", 2, LIMIT + 1)]
