"""``shade stress``: the numerical-stability catalogue."""

from renderer.app.cli import common
from renderer.errors import ShadeError


def add_parser(sub) -> None:
    s = sub.add_parser(
        "stress",
        help="run the numerical-stability catalogue on this GPU",
        description="Render each hostile case (NaN normals, degenerate triangles, 1e7 coordinates, extreme "
        "near/far, ...) in rgba32float and print its worst error, NaN count and pass/fail. 'before' is the "
        "same measurement with the fix switched off (naive float32 world space, standard depth, uniform "
        "normal averaging), for the cases that have such a switch. Exit status 1 if any case fails.",
    )
    s.add_argument("--case", action="append", metavar="NAME", help="run only this case (repeatable)")


def run(args) -> int:
    from renderer.measure import stress

    names = [name for name, _ in stress.CASES]
    for name in args.case or []:
        if name not in names:
            raise ShadeError(f"unknown stress case {name!r}; cases: {', '.join(names)}")
    chosen = [(n, fn) for n, fn in stress.CASES if not args.case or n in args.case]
    rows = []
    for i, (name, fn) in enumerate(chosen):
        common.progress(f"[{i + 1}/{len(chosen)}] {name}...")
        rows.append((name, fn()))
    common.progress("")
    print("\n".join(stress.format_table(rows)))
    return 0 if all(r.passed for _, r in rows) else 1
