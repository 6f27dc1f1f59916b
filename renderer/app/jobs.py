"""Batch jobs: what one render of ``shade batch`` is, read from a job file (TOML or JSON Lines) or expanded
from the command-line shorthand, with every key checked and every output path resolved up front.

A job is plain data (paths, numbers, strings) so it pickles to any Dask worker; its ``digest`` hashes
the job's options and shade's version, and the worker that renders it records the SHA-256 of every
file the job read (``paths.recording``), so the manifest's "done" means: same options, same bytes in
every file read, outputs present. Nothing here reads an input: a bad input fails its own job, on the
worker, with the same one-line error as ``shade render``.

Limits are checked before anything is built: the number of jobs a table expands to is counted from the
lengths of its lists, a name pattern's field widths are bounded, and every output name must stay inside
the output folder.
"""

import contextlib
import hashlib
import json
import os
import re
import string
import tomllib
from dataclasses import asdict, dataclass, field
from pathlib import Path

from renderer import __version__
from renderer.errors import ShadeError
from renderer.io import outputs as output_kinds
from renderer.io import request as rules
from renderer.scene import checks

# Output kinds a job can ask for, and the end of each one's default file name (after the job's name):
# the display PNG, the linear float32 colour (H, W, 4), then the output table's extra kinds.
OUTPUTS = {
    "color": ".png",
    "float": ".npy",
    **{k.name: f".{k.name}{k.suffixes[0]}" for k in output_kinds.EXTRA},
}
# The suffixes each kind may be written as (the float colour is the colour kind's .npy/.exr).
SUFFIXES = {
    "color": (".png",),
    "float": output_kinds.FLOAT_SUFFIXES,
    **{k.name: k.suffixes for k in output_kinds.EXTRA},
}
KEYS = {
    "input",
    "model",
    "interpolation",
    "rasterizer",
    "scanline_mode",
    "size",
    "msaa",
    "view",
    "views",
    "eye",
    "target",
    "up",
    "fov",
    "transparent",
    "png_bits",
    "depth_scale",
    "normals",
    "crease",
    "background",
    "linear_png",
    "outputs",
    "name",
    *OUTPUTS,
}
FIELDS = ("stem", "model", "view", "az", "el", "w", "h", "index")
# The keys that name one of a few choices, and their choices (the rules of renderer/io/request.py).
_CHOICES = {
    "interpolation": rules.INTERPOLATIONS,
    "rasterizer": rules.RASTERIZERS,
    "scanline_mode": rules.SCANLINE_MODES,
    "normals": rules.NORMALS,
}
MAX_JOBS = 1_000_000  # about 3 KiB of memory each while the list is built
MAX_FIELD_WIDTH = 64  # {index:08d} is fine; {index:99999999} would be a 100 MB name
MAX_JOB_FILE_BYTES = 64 * 2**20
OPTION_KEYS = (
    *("background", "linear_png", "transparent", "png_bits", "depth_scale"),
    *("eye", "target", "up", "fov"),
)


@dataclass(frozen=True)
class Job:
    """One render: INPUT (None: the built-in default scene) under the given options, to ``outputs``."""

    index: int
    input: str | None = None  # absolute path, or a sample or built-in scene name (``spot``)
    model: str | None = None
    interpolation: str | None = None
    rasterizer: str | None = None  # None: the scene's (hardware unless its file says otherwise)
    scanline_mode: str | None = None
    size: tuple[int, int] | None = None
    msaa: int = 1
    view: tuple[float, float] | None = None  # (azimuth, elevation) in degrees, framed (as render --view)
    eye: tuple[float, float, float] | None = None
    target: tuple[float, float, float] | None = None
    up: tuple[float, float, float] | None = None
    fov: float | None = None
    normals: str = "auto"
    crease: float | None = None
    background: tuple[float, float, float] | None = None
    linear_png: bool = False
    transparent: bool = False
    png_bits: int = 8
    depth_scale: float = 1000.0
    outputs: dict[str, str] = field(default_factory=dict)  # kind -> absolute path
    confine: str | None = None  # every file the input names must resolve inside (batch --confine)

    def request(self):
        """The job as a render request (renderer/io/request.py), its values checked when the job was
        expanded."""
        from renderer.io.request import CameraOptions, Request

        camera = CameraOptions(fov=self.fov, view=self.view, eye=self.eye, target=self.target, up=self.up)
        kinds = tuple(k for k in self.outputs if k in output_kinds.KINDS and k != "color")
        return Request(
            size=self.size,
            model=self.model,
            interpolation=self.interpolation,
            msaa=self.msaa,
            camera=camera,
            rasterizer=self.rasterizer,
            scanline_mode=self.scanline_mode,
            background=self.background,
            outputs=("color", *kinds),
        )

    @property
    def key(self) -> str:
        """The job's identity in the manifest: the files it writes."""
        return "|".join(self.outputs[k] for k in sorted(self.outputs))

    def spec(self) -> dict:
        """Everything that decides the output, as JSON-able data (index excluded: order does not matter)."""
        d = asdict(self)
        d.pop("index")
        for key in ("rasterizer", "scanline_mode"):  # unset: the digest of a job from before these keys
            if d[key] is None:
                d.pop(key)
        return d


def job_digest(job: Job) -> str:
    """What decides a job's output apart from the bytes it reads: its options and shade's version."""
    h = hashlib.sha256(f"shade {__version__}\0".encode())
    h.update(json.dumps(job.spec(), sort_keys=True).encode())
    return h.hexdigest()


class InputStates:
    """The current state of the files recorded jobs read (``paths.file_state``: SHA-256, None for
    missing, or why it cannot be read), each file looked at once per run however many jobs read it.
    Nothing is opened that is not a regular file, so a FIFO or device named anywhere cannot hang it."""

    def __init__(self):
        self._states: dict[str, str | None] = {}

    def __call__(self, path: str) -> str | None:
        from renderer.io.paths import file_state

        if path not in self._states:
            try:
                self._states[path] = file_state(path)
            except (OSError, ValueError):
                self._states[path] = "unreadable"
        return self._states[path]


# --- parsing -------------------------------------------------------------------------------------------


def _where(origin: str, key: str) -> str:
    return f"{origin}: {key}" if key else origin


def _number(value, origin: str, key: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or value != value:
        raise ShadeError(f"{_where(origin, key)}: expected a number, got {value!r}")
    return float(value)


def _size(value, origin: str) -> tuple[int, int]:
    from renderer.io.scene_file import check_size, parse_size

    if isinstance(value, str):
        try:
            return parse_size(value)
        except ShadeError as exc:
            raise ShadeError(f"{origin}: size: {exc}") from None
    if (
        not isinstance(value, list | tuple)
        or len(value) != 2
        or not all(isinstance(v, int) and not isinstance(v, bool) for v in value)
    ):
        raise ShadeError(f"{origin}: size: expected [width, height] or 'WxH', got {value!r}")
    try:
        check_size(int(value[0]), int(value[1]))
    except ShadeError as exc:
        raise ShadeError(f"{origin}: size: {exc}") from None
    return int(value[0]), int(value[1])


def _view(value, origin: str) -> tuple[float, float]:
    if isinstance(value, str):
        with contextlib.suppress(ValueError):
            value = [float(v) for v in value.split(",")]
    if not isinstance(value, list | tuple) or len(value) != 2:
        raise ShadeError(f"{origin}: view: expected [azimuth, elevation] in degrees, got {value!r}")
    az, el = (_number(v, origin, "view") for v in value)
    if abs(az) == float("inf") or not -90.0 <= el <= 90.0:
        raise ShadeError(f"{origin}: view: azimuth must be finite and elevation in [-90, 90], got {value!r}")
    return az, el


def _choice(value, allowed, origin: str, key: str) -> str:
    return checks.choice(value, _where(origin, key), allowed)


def _listed(value) -> list:
    return list(value) if isinstance(value, list) else [value]


def layered(*tables: dict) -> dict:
    """Later tables override earlier ones; a ``view`` above drops a ``views`` below, and the reverse."""
    out: dict = {}
    for t in tables:
        if "view" in t:
            out.pop("views", None)
        if "views" in t:
            out.pop("view", None)
        out.update(t)
    return out


def _input_path(name: str, base: Path) -> str:
    """A job's INPUT as the worker will read it: a path made absolute against ``base``, except a bare name
    that is no file there (``spot``, ``three_colours``), which stays a name, so the worker resolves it to a
    sample mesh or a built-in scene exactly as ``shade render spot`` does."""
    path = os.path.normpath(os.path.join(os.path.abspath(base), name))
    bare = os.sep not in name and not os.path.splitext(name)[1]
    return name if bare and not os.path.lexists(path) else path


def expand(raw: dict, origin: str, base: Path, budget: int = MAX_JOBS) -> list[dict]:
    """One job table (whose ``input``, ``model``, ``size`` and ``view`` may be lists, and ``views`` a count
    of evenly spaced azimuths) as the product of its lists, each a flat dict of checked values; refused
    before any is built when the product exceeds ``budget`` (what is left of MAX_JOBS)."""
    unknown = sorted(set(raw) - KEYS)
    if unknown:
        raise ShadeError(f"{origin}: {unknown[0]}: unknown key (known: {', '.join(sorted(KEYS))})")
    if "view" in raw and "views" in raw:
        raise ShadeError(f"{origin}: give view or views, not both")
    inputs, models, sizes, views = _axes(raw, origin)
    common = _options(raw, origin)
    kinds, explicit = _kinds(raw, origin)
    rules.check_pixel_centres(kinds, common.get("msaa", 1), origin)
    name = raw.get("name")
    if name is not None and not isinstance(name, str):
        raise ShadeError(f"{origin}: name: expected a file name pattern, got {_show(name)}")
    count = len(inputs) * len(models) * len(sizes) * len(views)
    if count > budget:
        raise ShadeError(
            f"{origin}: expands to {count:,} jobs ({len(inputs)} inputs × {len(models)} models × "
            f"{len(sizes)} sizes × {len(views)} views); at most {MAX_JOBS:,} jobs in all"
        )
    jobs = []
    for i in inputs:
        path = None if i is None else _input_path(i, base)
        for m in models:
            for s in sizes:
                for k, v in enumerate(views):
                    jobs.append(
                        dict(
                            common,
                            input=path,
                            model=m,
                            size=s,
                            view=v,
                            view_index=None if v is None else k,
                            kinds=list(kinds),
                            explicit=explicit,
                            name=name,
                            many_sizes=len(sizes) > 1,
                        )
                    )
    return jobs


def _axes(raw: dict, origin: str) -> tuple[list, list, list, list]:
    """The lists a table expands over: inputs, models, sizes, views ([None]: the scene's own)."""
    inputs = [None] if raw.get("input") is None else _listed(raw["input"])
    for i in inputs:
        if i is not None and not isinstance(i, str):
            raise ShadeError(f"{origin}: input: expected a file name, got {_show(i)}")
        if i is not None and ("\0" in i or not i):
            raise ShadeError(f"{origin}: input: {_show(i)}: not a file name (empty, or a NUL byte)")
    models = [None]
    if "model" in raw:
        models = [_choice(m, rules.MODELS, origin, "model") for m in _listed(raw["model"])]
    sizes = [None]
    if "size" in raw:
        v = raw["size"]
        many = isinstance(v, list) and v and isinstance(v[0], list | str)
        sizes = [_size(s, origin) for s in (v if many else [v])]
    views: list = [None]
    if "views" in raw:
        n = raw["views"]
        low, high = rules.VIEWS
        if isinstance(n, bool) or not isinstance(n, int) or not low <= n <= high:
            raise ShadeError(f"{origin}: views: expected a count {low}..{high}, got {n!r}")
        views = [(360.0 * k / n, 0.0) for k in range(n)]
    elif "view" in raw:
        v = raw["view"]
        many = isinstance(v, list) and v and isinstance(v[0], list | str)
        views = [_view(x, origin) for x in (v if many else [v])]
    return inputs, models, sizes, views


def _options(raw: dict, origin: str) -> dict:
    """The table's options shared by every job it expands to, each checked by its rule."""
    common = {}
    for key, allowed in _CHOICES.items():
        if key in raw:
            common[key] = _choice(raw[key], allowed, origin, key)
    if "msaa" in raw:
        common["msaa"] = rules.check_msaa(raw["msaa"], f"{origin}: msaa")
    if "crease" in raw:
        common["crease"] = rules.check_crease(_number(raw["crease"], origin, "crease"), f"{origin}: crease")
    for key in ("background", "eye", "target", "up"):
        if key in raw:
            common[key] = _triple(raw[key], origin, key)
    for key in ("linear_png", "transparent"):
        if key in raw:
            if not isinstance(raw[key], bool):
                raise ShadeError(f"{origin}: {key}: expected true or false")
            common[key] = raw[key]
    if "fov" in raw:
        common["fov"] = rules.check_fov(_number(raw["fov"], origin, "fov"), f"{origin}: fov")
    if "png_bits" in raw:
        if raw["png_bits"] not in rules.PNG_BITS or isinstance(raw["png_bits"], bool):
            raise ShadeError(
                f"{origin}: png_bits: must be {rules.one_of(rules.PNG_BITS)}, got {raw['png_bits']!r}"
            )
        common["png_bits"] = int(raw["png_bits"])
    if "depth_scale" in raw:
        common["depth_scale"] = _number(raw["depth_scale"], origin, "depth_scale")
        if not 0 < common["depth_scale"] < float("inf"):
            raise ShadeError(f"{origin}: depth_scale: must be a positive number")
    return common


def _triple(value, origin: str, key: str) -> tuple[float, float, float]:
    """A background colour [R, G, B] or a point or direction [x, y, z]: three finite numbers."""
    shape = "[R, G, B]" if key == "background" else "[x, y, z]"
    if not isinstance(value, list | tuple) or len(value) != 3:
        raise ShadeError(f"{origin}: {key}: expected {shape}, got {value!r}")
    out = tuple(_number(x, origin, key) for x in value)
    if any(abs(x) == float("inf") for x in out):
        raise ShadeError(f"{origin}: {key}: must be finite")
    return out


def _kinds(raw: dict, origin: str) -> tuple[list[str], dict[str, str]]:
    """The output kinds a table asks for (``outputs``, and any kind given a file name of its own) and
    those explicit names."""
    outputs = _listed(raw.get("outputs", ["color"]))
    if not outputs:
        raise ShadeError(f"{origin}: outputs: {checks.not_one_of(outputs, OUTPUTS)}")
    kinds = [_choice(o, tuple(OUTPUTS), origin, "outputs") for o in outputs]
    explicit = {k: raw[k] for k in OUTPUTS if k in raw}
    for k, v in explicit.items():
        if not isinstance(v, str):
            raise ShadeError(f"{origin}: {k}: expected a file name (pattern), got {v!r}")
        if k not in kinds:
            kinds.append(k)
    return kinds, explicit


def _fill(pattern: str, values: dict, origin: str) -> str:
    """A name pattern filled in; its fields known and their widths bounded before anything is formatted."""
    try:
        for _, fieldname, spec, _ in string.Formatter().parse(pattern):
            if fieldname is not None and fieldname not in values:
                raise ShadeError(
                    f"{origin}: {_show(pattern)}: unknown field {{{fieldname}}} (known: {', '.join(FIELDS)})"
                )
            if spec and ("{" in spec or any(int(n) > MAX_FIELD_WIDTH for n in re.findall(r"\d+", spec))):
                raise ShadeError(
                    f"{origin}: {_show(pattern)}: field {{{fieldname}:{_show(spec, 20)}}}: widths and "
                    f"precisions are at most {MAX_FIELD_WIDTH}, and cannot be fields"
                )
        return pattern.format(**values)
    except (ValueError, IndexError, KeyError, TypeError) as exc:
        raise ShadeError(f"{origin}: {_show(pattern)}: bad pattern ({_show(str(exc), 80)})") from None


def _show(value, limit: int = 80) -> str:
    from renderer.io.paths import show

    return show(value, limit)


def _output_path(out_dir: Path, name: str, kind: str, origin: str) -> Path:
    """``out_dir / name``, refused unless it stays inside ``out_dir`` (links followed) and is a name the
    file system can hold."""
    what = f"{origin}: {kind} output {_show(name)}"
    if "\0" in name:
        raise ShadeError(f"{what}: a file name cannot contain a NUL byte")
    if os.path.isabs(name):
        raise ShadeError(f"{what}: names are relative to the output folder, not absolute")
    if len(name) > 1024 or any(len(part.encode()) > 255 for part in Path(name).parts):
        raise ShadeError(f"{what}: too long (a name is at most 255 bytes, a path 1024 characters)")
    try:
        path = (out_dir / name).resolve()
    except (OSError, RuntimeError):
        raise ShadeError(f"{what}: symbolic link loop") from None
    if path == out_dir or not path.is_relative_to(out_dir):
        raise ShadeError(f"{what}: leads outside the output folder {out_dir}")
    return path


def finish(expanded: list[tuple[dict, str]], out_dir: Path, confine: str | None = None) -> list[Job]:
    """Number the jobs, resolve their output names under ``out_dir`` (never outside it), and refuse two
    jobs writing one file. ``confine``: the folder every file an input names must resolve inside."""
    from renderer.io import image_io

    jobs, owners = [], {}
    out_dir = Path(out_dir).resolve()
    if len(expanded) > MAX_JOBS:
        raise ShadeError(f"more than {MAX_JOBS:,} jobs")
    for index, (d, origin) in enumerate(expanded):
        view = d["view"]
        size = d["size"]
        values = {
            "stem": Path(d["input"]).stem if d["input"] else "default",
            "model": d["model"] or "scene",
            "view": d["view_index"] if d["view_index"] is not None else 0,
            "az": view[0] if view else 0.0,
            "el": view[1] if view else 0.0,
            "w": size[0] if size else 0,
            "h": size[1] if size else 0,
            "index": index,
        }
        pattern = d["name"]
        if pattern is None:
            pattern = "{stem}-{model}" + ("-{w}x{h}" if d["many_sizes"] else "")
            pattern += "-v{view:02d}" if view is not None else ""
        outputs = {}
        for kind in d["kinds"]:
            if kind in d["explicit"]:
                name = _fill(d["explicit"][kind], values, origin)
            else:
                name = _fill(pattern, values, origin) + OUTPUTS[kind]
            path = _output_path(out_dir, name, kind, origin)
            allowed = SUFFIXES.get(kind) or image_io.OUTPUT_SUFFIXES[kind]
            if path.suffix.lower() not in allowed:
                raise ShadeError(f"{origin}: {kind} output {name!r} must end in {', '.join(allowed)}")
            if path.suffix.lower() == ".exr":
                image_io.check_exr_available(path)
            if str(path) in owners:
                other, other_kind = owners[str(path)]
                if other == index:
                    raise ShadeError(
                        f"{origin}: job {index} writes {path} twice, as {other_kind} and as {kind}; give "
                        "each output its own name"
                    )
                raise ShadeError(
                    f"{origin}: job {index} and job {other} both write {path}; "
                    "give the jobs distinct names (name = '...{model}...{view}...')"
                )
            owners[str(path)] = (index, kind)
            outputs[kind] = str(path)
        job_fields = {k: d[k] for k in ("input", "model", "size", "view") if d[k] is not None}
        listed = ("interpolation", "rasterizer", "scanline_mode", "msaa", "normals", "crease")
        job_fields.update({k: d[k] for k in listed if k in d})
        job_fields.update({k: d[k] for k in OPTION_KEYS if k in d})
        jobs.append(Job(index=index, outputs=outputs, confine=confine, **job_fields))
    return jobs


def read_job_file(path: Path, defaults: dict) -> tuple[list[tuple[dict, str]], str | None]:
    """The expanded job tables of a TOML (``[defaults]`` + ``[[jobs]]``) or JSON Lines job file, each on
    top of ``defaults`` (the command line's options) and the file's own defaults; and its ``output_dir``."""
    from renderer.io.paths import read_text_input

    path = Path(path)
    text = read_text_input(path, what="file", confined=False, limit=MAX_JOB_FILE_BYTES, empty_ok=True)
    base = Path(os.path.abspath(path)).parent
    out: list[tuple[dict, str]] = []
    output_dir = None
    if path.suffix.lower() == ".toml":
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise ShadeError(f"{path}: TOML syntax error: {_show(str(exc), 200)}") from None
        except RecursionError:
            raise ShadeError(f"{path}: TOML nested too deeply") from None
        unknown = sorted(set(data) - {"defaults", "jobs", "output_dir"})
        if unknown:
            raise ShadeError(f"{path}: {unknown[0]}: unknown key (known: defaults, jobs, output_dir)")
        file_defaults = data.get("defaults", {})
        tables = data.get("jobs", [])
        if not isinstance(file_defaults, dict) or not isinstance(tables, list):
            raise ShadeError(f"{path}: expected a [defaults] table and [[jobs]] tables")
        output_dir = data.get("output_dir")
        if output_dir is not None and not isinstance(output_dir, str):
            raise ShadeError(f"{path}: output_dir: expected a folder name")
        if output_dir is not None:
            output_dir = str((base / output_dir).resolve())
        for i, t in enumerate(tables):
            if not isinstance(t, dict):
                raise ShadeError(f"{path}: jobs[{i}]: expected a table")
            origin = f"{path}: jobs[{i}]"
            table = layered(defaults, file_defaults, t)
            out += [(d, origin) for d in expand(table, origin, base, MAX_JOBS - len(out))]
    elif path.suffix.lower() in (".jsonl", ".ndjson", ".json"):
        for n, line in enumerate(text.splitlines(), 1):
            if not line.strip():
                continue
            origin = f"{path}:{n}"
            try:
                t = json.loads(line)
            except json.JSONDecodeError as exc:
                raise ShadeError(f"{origin}: not JSON ({exc.msg}); one job object per line") from None
            except RecursionError:
                raise ShadeError(f"{origin}: JSON nested too deeply") from None
            if not isinstance(t, dict):
                raise ShadeError(f"{origin}: expected a JSON object (one job per line)")
            out += [(d, origin) for d in expand(layered(defaults, t), origin, base, MAX_JOBS - len(out))]
    else:
        raise ShadeError(f"{path}: a job file is .toml or .jsonl")
    if not out:
        raise ShadeError(f"{path}: no jobs")
    return out, output_dir
