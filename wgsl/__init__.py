"""The one WGSL loader: reads ``*.wgsl`` from this folder and resolves ``#include <name>`` lines.

``name`` is either a file ``name.wgsl`` here or a generated source (``uniforms``, derived from
``renderer/uniforms.py``). An unknown name is an error naming it and the file that asked; each include
is pasted once, so diamond includes are fine. There is no other templating: variants are WGSL
``override`` constants or separate entry points.
"""

import re
from functools import cache
from importlib import resources

_INCLUDE = re.compile(r"^\s*#include\s+<([A-Za-z0-9_]+)>\s*$")


def _generated() -> dict:
    from renderer.shading import uniforms

    return {"uniforms": uniforms.wgsl_source}


class WgslIncludeError(LookupError):
    pass


def _read(name: str, included_from: str) -> str:
    gen = _generated()
    if name in gen:
        return gen[name]()
    path = resources.files(__name__).joinpath(f"{name}.wgsl")
    if not path.is_file():
        raise WgslIncludeError(f"{included_from}: unknown WGSL include <{name}>")
    return path.read_text(encoding="utf-8")


@cache
def load_wgsl(name: str) -> str:
    """The full source of ``name.wgsl`` with every include resolved."""
    done: set[str] = set()

    def expand(unit: str, included_from: str) -> str:
        if unit in done:
            return ""
        done.add(unit)
        out = []
        for line in _read(unit, included_from).splitlines():
            m = _INCLUDE.match(line)
            if m:
                out.append(expand(m.group(1), f"{unit}.wgsl"))
            elif line.lstrip().startswith("#include"):
                raise WgslIncludeError(f"{unit}.wgsl: malformed include line {line.strip()!r}")
            else:
                out.append(line)
        return "\n".join(out) + "\n"

    return expand(name, "load_wgsl")
