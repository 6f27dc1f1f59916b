"""One spelling of colour in code (docs/contributing.md, "Options, outputs, spelling"): no Python identifier
in renderer/ contains ``colour``; strings, comments and docstrings keep the British prose. The source is
parsed (the syntax tree, which also holds the names inside f-strings), not run: no GPU."""

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def identifiers(source: str) -> list[tuple[int, str]]:
    """(line, name) of every name the code itself spells: variables, attributes, parameters, keyword
    arguments, functions, classes, imports (also inside f-strings); not strings, comments or docstrings."""
    out = []
    for node in ast.walk(ast.parse(source)):
        match node:
            case ast.Name(id=name) | ast.Attribute(attr=name) | ast.arg(arg=name):
                out.append((node.lineno, name))
            case ast.FunctionDef(name=name) | ast.AsyncFunctionDef(name=name) | ast.ClassDef(name=name):
                out.append((node.lineno, name))
            case ast.keyword(arg=str(name)):
                out.append((node.lineno, name))
            case ast.alias(name=name, asname=asname):
                out += [(node.lineno, n) for n in (name, asname) if n]
            case ast.Global(names=names) | ast.Nonlocal(names=names):
                out += [(node.lineno, n) for n in names]
    return out


def british(source: str) -> list[tuple[int, str]]:
    return [(line, name) for line, name in identifiers(source) if "colour" in name.lower()]


def test_the_check_finds_a_british_name_wherever_code_spells_one():
    source = (
        '"""A colour, in prose."""\n'
        "import numpy as colours_np  # colour in a comment\n"
        "def mix(colour, *, base_color=None):\n"
        "    label = f'{colour.Colour_name} colour'\n"
        "    return dict(colour_out=label)\n"
    )
    assert sorted(british(source)) == [
        (2, "colours_np"), (3, "colour"), (4, "Colour_name"), (4, "colour"), (5, "colour_out"),
    ]  # fmt: skip


def test_renderer_identifiers_are_spelled_color():
    found = [
        f"{path.relative_to(ROOT)}:{line}: {name}"
        for path in sorted((ROOT / "renderer").rglob("*.py"))
        for line, name in british(path.read_text(encoding="utf-8"))
    ]
    assert not found, "identifiers are spelled color (docs/contributing.md):\n" + "\n".join(found)
