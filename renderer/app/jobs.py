"""Batch jobs: what one render of ``shade batch`` is, read from a job file (TOML or JSON Lines) or expanded
from the command-line shorthand, with every key checked and every output path resolved up front.

A job is plain data (paths, numbers, strings) so it pickles to any Dask worker; its ``digest`` hashes
the job and the bytes of the files it reads, which is what the manifest compares to decide "done".
"""

import contextlib
import hashlib
import json
import string
import tomllib
from dataclasses import asdict, dataclass, field
from pathlib import Path

from renderer import __version__
from renderer.errors import ShadeError

MODELS = ("flat", "gouraud", "phong")
INTERPOLATIONS = ("perspective", "linear")
NORMALS = ("auto", "file", "averaged", "area", "angle", "flat")
# Output kinds a job can ask for, and the end of each one's default file name (after the job's name).
OUTPUTS = {
    "color": ".png",  # the display PNG
    "float": ".npy",  # the linear float32 colour (H, W, 4)
    "depth": ".depth.npy",
    "normal": ".normal.npy",
    "id": ".id.npy",
}
# The suffixes each kind may be written as (the float colour is the colour kind's .npy/.exr).
SUFFIXES = {"color": (".png",), "float": (".npy", ".exr")}
KEYS = {
    "input",
    "model",
    "interpolation",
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
MAX_JOBS = 10_000_000
OPTION_KEYS = (
    *("background", "linear_png", "transparent", "png_bits", "depth_scale"),
    *("eye", "target", "up", "fov"),
)


@dataclass(frozen=True)
class Job:
    """One render: INPUT (None: the built-in default scene) under the given options, to ``outputs``."""

    index: int
    input: str | None = None  # absolute path
    model: str | None = None
    interpolation: str | None = None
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

    @property
    def key(self) -> str:
        """The job's identity in the manifest: the files it writes."""
        return "|".join(self.outputs[k] for k in sorted(self.outputs))

    def spec(self) -> dict:
        """Everything that decides the output, as JSON-able data (index excluded: order does not matter)."""
        d = asdict(self)
        d.pop("index")
        return d


def _hash_file(h, path: Path) -> None:
    h.update(str(path).encode() + b"\0")
    try:
        with open(path, "rb") as f:
            while chunk := f.read(1 << 20):
                h.update(chunk)
    except OSError as exc:  # the job fails on its worker with the real message; hash what is known
        h.update(f"unreadable: {exc.strerror}".encode())


def referenced_files(path: Path) -> list[Path]:
    """The files a scene or mesh file reads besides itself: a scene's mesh files, a glTF's buffers."""
    out = []
    try:
        if path.suffix.lower() == ".toml":
            data = tomllib.loads(path.read_text(encoding="utf-8"))

            def walk(value):
                if isinstance(value, dict):
                    mesh = value.get("mesh")
                    if isinstance(mesh, str):
                        out.append((path.parent / mesh).resolve())
                    for v in value.values():
                        walk(v)
                elif isinstance(value, list):
                    for v in value:
                        walk(v)

            walk(data)
        elif path.suffix.lower() == ".gltf":
            data = json.loads(path.read_text(encoding="utf-8"))
            for item in data.get("buffers", []) + data.get("images", []):
                uri = item.get("uri", "") if isinstance(item, dict) else ""
                if uri and not uri.startswith("data:"):
                    out.append((path.parent / uri).resolve())
    except (OSError, ValueError, UnicodeDecodeError, AttributeError, TypeError):
        pass  # a corrupt file fails on the worker with its own message; its bytes are hashed anyway
    for p in list(out):
        if p.suffix.lower() == ".gltf":
            out += referenced_files(p)
    return out


class Hasher:
    """Input digests, each file read once per run however many jobs use it."""

    def __init__(self):
        self._files: dict[str, str] = {}

    def file_digest(self, path: str) -> str:
        if path not in self._files:
            h = hashlib.sha256()
            p = Path(path)
            for f in [p, *referenced_files(p)]:
                _hash_file(h, f)
            self._files[path] = h.hexdigest()
        return self._files[path]

    def digest(self, job: Job) -> str:
        h = hashlib.sha256(f"shade {__version__}\0".encode())
        h.update(json.dumps(job.spec(), sort_keys=True).encode())
        if job.input is not None:
            h.update(self.file_digest(job.input).encode())
        return h.hexdigest()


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
    if value not in allowed:
        raise ShadeError(f"{_where(origin, key)}: {value!r}: choose from {', '.join(allowed)}")
    return value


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


def expand(raw: dict, origin: str, base: Path) -> list[dict]:
    """One job table (whose ``input``, ``model``, ``size`` and ``view`` may be lists, and ``views`` a count
    of evenly spaced azimuths) as the product of its lists, each a flat dict of checked values."""
    unknown = sorted(set(raw) - KEYS)
    if unknown:
        raise ShadeError(f"{origin}: {unknown[0]}: unknown key (known: {', '.join(sorted(KEYS))})")
    if "view" in raw and "views" in raw:
        raise ShadeError(f"{origin}: give view or views, not both")
    inputs = [None] if raw.get("input") is None else _listed(raw["input"])
    for i in inputs:
        if i is not None and not isinstance(i, str):
            raise ShadeError(f"{origin}: input: expected a file name, got {i!r}")
    models = [None]
    if "model" in raw:
        models = [_choice(m, MODELS, origin, "model") for m in _listed(raw["model"])]
    sizes = [None]
    if "size" in raw:
        v = raw["size"]
        many = isinstance(v, list) and v and isinstance(v[0], list | str)
        sizes = [_size(s, origin) for s in (v if many else [v])]
    views: list = [None]
    if "views" in raw:
        n = raw["views"]
        if isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= 3600:
            raise ShadeError(f"{origin}: views: expected a count 1..3600, got {n!r}")
        views = [(360.0 * k / n, 0.0) for k in range(n)]
    elif "view" in raw:
        v = raw["view"]
        many = isinstance(v, list) and v and isinstance(v[0], list | str)
        views = [_view(x, origin) for x in (v if many else [v])]
    common = {}
    if "interpolation" in raw:
        common["interpolation"] = _choice(raw["interpolation"], INTERPOLATIONS, origin, "interpolation")
    if "msaa" in raw:
        if raw["msaa"] not in (1, 4) or isinstance(raw["msaa"], bool):
            raise ShadeError(f"{origin}: msaa: must be 1 or 4, got {raw['msaa']!r}")
        common["msaa"] = int(raw["msaa"])
    if "normals" in raw:
        common["normals"] = _choice(raw["normals"], NORMALS, origin, "normals")
    if "crease" in raw:
        c = _number(raw["crease"], origin, "crease")
        if not 0 < c <= 180:
            raise ShadeError(f"{origin}: crease: must be in (0, 180] degrees, got {c:g}")
        common["crease"] = c
    if "background" in raw:
        b = raw["background"]
        if not isinstance(b, list | tuple) or len(b) != 3:
            raise ShadeError(f"{origin}: background: expected [R, G, B], got {b!r}")
        common["background"] = tuple(_number(x, origin, "background") for x in b)
        if any(abs(x) == float("inf") for x in common["background"]):
            raise ShadeError(f"{origin}: background: must be finite")
    for key in ("linear_png", "transparent"):
        if key in raw:
            if not isinstance(raw[key], bool):
                raise ShadeError(f"{origin}: {key}: expected true or false")
            common[key] = raw[key]
    for key in ("eye", "target", "up"):
        if key in raw:
            v = raw[key]
            if not isinstance(v, list | tuple) or len(v) != 3:
                raise ShadeError(f"{origin}: {key}: expected [x, y, z], got {v!r}")
            common[key] = tuple(_number(x, origin, key) for x in v)
            if any(abs(x) == float("inf") for x in common[key]):
                raise ShadeError(f"{origin}: {key}: must be finite")
    if "fov" in raw:
        common["fov"] = _number(raw["fov"], origin, "fov")
        if not 0.01 <= common["fov"] <= 179.0:
            raise ShadeError(f"{origin}: fov: must be in [0.01, 179] degrees, got {common['fov']:g}")
    if "png_bits" in raw:
        if raw["png_bits"] not in (8, 16) or isinstance(raw["png_bits"], bool):
            raise ShadeError(f"{origin}: png_bits: must be 8 or 16, got {raw['png_bits']!r}")
        common["png_bits"] = int(raw["png_bits"])
    if "depth_scale" in raw:
        common["depth_scale"] = _number(raw["depth_scale"], origin, "depth_scale")
        if not 0 < common["depth_scale"] < float("inf"):
            raise ShadeError(f"{origin}: depth_scale: must be a positive number")
    outputs = raw.get("outputs", ["color"])
    outputs = _listed(outputs)
    if not outputs:
        raise ShadeError(f"{origin}: outputs: empty; choose from {', '.join(OUTPUTS)}")
    kinds = [_choice(o, tuple(OUTPUTS), origin, "outputs") for o in outputs]
    explicit = {k: raw[k] for k in OUTPUTS if k in raw}
    for k, v in explicit.items():
        if not isinstance(v, str):
            raise ShadeError(f"{origin}: {k}: expected a file name (pattern), got {v!r}")
        if k not in kinds:
            kinds.append(k)
    extra = [k for k in kinds if k in ("depth", "normal", "id")]
    if extra and common.get("msaa", 1) != 1:
        raise ShadeError(f"{origin}: {', '.join(extra)}: values at pixel centres, rendered with msaa 1 only")
    name = raw.get("name")
    if name is not None and not isinstance(name, str):
        raise ShadeError(f"{origin}: name: expected a file name pattern, got {name!r}")
    jobs = []
    for i in inputs:
        path = None if i is None else str((base / i).resolve())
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


def _fill(pattern: str, values: dict, origin: str) -> str:
    try:
        for _, fieldname, _, _ in string.Formatter().parse(pattern):
            if fieldname is not None and fieldname not in values:
                raise ShadeError(
                    f"{origin}: {pattern!r}: unknown field {{{fieldname}}} (known: {', '.join(FIELDS)})"
                )
        return pattern.format(**values)
    except (ValueError, IndexError) as exc:
        raise ShadeError(f"{origin}: {pattern!r}: bad pattern ({exc})") from None


def finish(expanded: list[tuple[dict, str]], out_dir: Path) -> list[Job]:
    """Number the jobs, resolve their output names under ``out_dir``, and refuse two jobs writing one file."""
    from renderer.io import image_io

    jobs, owners = [], {}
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
            path = (out_dir / name).resolve()
            allowed = SUFFIXES.get(kind) or image_io.OUTPUT_SUFFIXES[kind]
            if path.suffix.lower() not in allowed:
                raise ShadeError(f"{origin}: {kind} output {name!r} must end in {', '.join(allowed)}")
            if path.suffix.lower() == ".exr":
                image_io.check_exr_available(path)
            if str(path) in owners:
                raise ShadeError(
                    f"{origin}: job {index} and job {owners[str(path)]} both write {path}; "
                    "give the jobs distinct names (name = '...{model}...{view}...')"
                )
            owners[str(path)] = index
            outputs[kind] = str(path)
        job_fields = {k: d[k] for k in ("input", "model", "size", "view") if d[k] is not None}
        job_fields.update({k: d[k] for k in ("interpolation", "msaa", "normals", "crease") if k in d})
        job_fields.update({k: d[k] for k in OPTION_KEYS if k in d})
        jobs.append(Job(index=index, outputs=outputs, **job_fields))
        if len(jobs) > MAX_JOBS:
            raise ShadeError(f"more than {MAX_JOBS:,} jobs")
    return jobs


def read_job_file(path: Path, defaults: dict) -> tuple[list[tuple[dict, str]], str | None]:
    """The expanded job tables of a TOML (``[defaults]`` + ``[[jobs]]``) or JSON Lines job file, each on
    top of ``defaults`` (the command line's options) and the file's own defaults; and its ``output_dir``."""
    path = Path(path)
    if not path.is_file():
        raise ShadeError(f"{path}: no such file")
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise ShadeError(f"{path}: not a UTF-8 text file") from None
    base = path.resolve().parent
    out: list[tuple[dict, str]] = []
    output_dir = None
    if path.suffix.lower() == ".toml":
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise ShadeError(f"{path}: TOML syntax error: {exc}") from None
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
            out += [(d, origin) for d in expand(layered(defaults, file_defaults, t), origin, base)]
    elif path.suffix.lower() in (".jsonl", ".ndjson", ".json"):
        for n, line in enumerate(text.splitlines(), 1):
            if not line.strip():
                continue
            origin = f"{path}:{n}"
            try:
                t = json.loads(line)
            except json.JSONDecodeError as exc:
                raise ShadeError(f"{origin}: not JSON ({exc.msg}); one job object per line") from None
            if not isinstance(t, dict):
                raise ShadeError(f"{origin}: expected a JSON object (one job per line)")
            out += [(d, origin) for d in expand(layered(defaults, t), origin, base)]
    else:
        raise ShadeError(f"{path}: a job file is .toml or .jsonl")
    if not out:
        raise ShadeError(f"{path}: no jobs")
    return out, output_dir
