"""What a mesh file says about its surfaces: material constants and the diffuse / base colour texture.

Each geometry gets a *partial* material, a dict of ``Material`` fields the file sets; the node's own
material fills the rest, and a scene file's explicit keys override both (renderer/scene/scene.py).

OBJ: the MTL's ``Kd Ka Ks Ns Ke`` and ``map_Kd`` (parsed here: trimesh silently drops a texture it
cannot open). glTF: read from the file's JSON, since trimesh rounds factors to 8 bits and drops the
samplers — ``baseColorFactor``, ``emissiveFactor``, the base colour texture with its sampler's wrap
modes, and metallic-roughness mapped to the course's model (``metallic_roughness``). A texture that
cannot be read is a note and the geometry renders untextured.
"""

import json
import os
import struct
from pathlib import Path

import numpy as np

from renderer.errors import ShadeError
from renderer.io import paths
from renderer.io.textures import load_texture, texture_from_image
from renderer.scene.textures import Texture

GL_WRAP = {10497: "repeat", 33071: "clamp-to-edge", 33648: "mirror-repeat"}


def metallic_roughness(base: np.ndarray, metallic: float, roughness: float) -> dict:
    """glTF's metallic-roughness as ke/ka/kd/ks/n of the course's (non-PBR) Blinn-Phong model.

    - kd = ka = base · (1 − metallic): metals have no diffuse body colour;
    - ks = 0.04 · (1 − metallic) + base · metallic: the Fresnel reflectance at normal incidence (F0)
      that glTF's own BRDF uses — 4 % for dielectrics, the base colour for metals;
    - n = 2 / α² − 2 with α = roughness² (glTF's α), the Blinn-Phong exponent whose lobe matches a
      Beckmann distribution of that α (Walter et al. 2007), clamped to [1, 10⁴] (roughness 1 would give 0,
      a constant; roughness 0 a mirror).
    The texture multiplies kd and ka, as glTF's base colour texture multiplies the base colour.
    """
    base = np.asarray(base, dtype=np.float64)
    m = float(np.clip(metallic, 0.0, 1.0))
    alpha = max(float(np.clip(roughness, 0.0, 1.0)) ** 2, 1e-4)
    kd = base * (1.0 - m)
    ks = 0.04 * (1.0 - m) + base * m
    n = float(np.clip(2.0 / alpha**2 - 2.0, 1.0, 1e4))
    return {"diffuse": _rgb(kd), "ambient": _rgb(kd), "specular": _rgb(ks), "shininess": n}


def _rgb(v) -> tuple[float, float, float]:
    return tuple(float(x) for x in np.asarray(v, dtype=np.float64)[:3])


def _finite_color(values, what: str, source: str, notes: list[str]):
    """A colour from a file: three finite numbers in [0, 1e6], else None and a note."""
    try:
        v = [float(x) for x in values][:3]
    except (TypeError, ValueError):
        v = []
    if len(v) == 1:
        v = v * 3
    if len(v) != 3 or not all(np.isfinite(v)) or min(v) < 0 or max(v) > 1e6:
        notes.append(f"{source}: ignored {what} {list(values)!r} (not three finite values in [0, 1e6])")
        return None
    return tuple(v)


# --- OBJ / MTL ------------------------------------------------------------------------------------------


def parse_mtl_files(obj_path: Path, obj_bytes: bytes, notes: list[str]) -> dict[str, dict]:
    """name → raw MTL statements (lower-case key → list of tokens) of every ``mtllib`` the OBJ (whose
    bytes are given) names, each library read through ``paths.read_input``."""
    libs = []
    for raw in obj_bytes.splitlines():
        if raw.startswith(b"mtllib"):
            libs += raw.decode("utf-8", "replace").split()[1:]
    materials: dict[str, dict] = {}
    for lib in libs:
        mtl = paths.named_file(obj_path.parent, lib)
        try:
            text = paths.read_input(mtl, what="material library").decode("utf-8", errors="replace")
        except paths.OutsideConfinement:
            raise
        except ShadeError as exc:
            missing = not os.path.lexists(mtl) if "\0" not in str(mtl) else False
            reason = "not found" if missing else str(exc).removeprefix(f"{paths.short(mtl)}: ")
            notes.append(f"{obj_path}: material library {lib} {reason}; its materials are not used")
            continue
        current = None
        for line in text.splitlines():
            parts = line.strip().split()
            if len(parts) < 2 or parts[0].startswith("#"):
                continue
            key = parts[0].lower()
            if key == "newmtl":
                current = materials.setdefault(" ".join(parts[1:]), {"_dir": mtl.parent, "_lib": lib})
            elif current is not None:
                current[key] = parts[1:]
    return materials


# MTL texture-map options and how many arguments each takes (-o, -s, -t take one to three numbers).
_MAP_OPTIONS = {"-blendu": 1, "-blendv": 1, "-bm": 1, "-boost": 1, "-cc": 1, "-clamp": 1, "-imfchan": 1,
                "-mm": 2, "-texres": 1, "-type": 1, "-o": 3, "-s": 3, "-t": 3}  # fmt: skip


def split_map_statement(tokens: list[str]) -> tuple[dict[str, list[str]], str]:
    """``map_Kd [options] file name`` → ({option: its arguments}, the file name). What follows the options
    is the name, spaces included; backslashes (Windows exporters) are folder separators."""
    options: dict[str, list[str]] = {}
    i = 0
    while i < len(tokens) and tokens[i].lower() in _MAP_OPTIONS:
        option, most = tokens[i].lower(), _MAP_OPTIONS[tokens[i].lower()]
        args = []
        i += 1
        while (
            i < len(tokens)
            and len(args) < most
            and (option not in ("-o", "-s", "-t") or _is_number(tokens[i]))
        ):
            args.append(tokens[i])
            i += 1
        options[option] = args
    return options, " ".join(tokens[i:]).replace("\\", "/")


def _is_number(token: str) -> bool:
    try:
        float(token)
    except ValueError:
        return False
    return True


def obj_material(statements: dict, source: str, textures: dict, notes: list[str]) -> dict:
    out: dict = {}
    for key, field in (("kd", "diffuse"), ("ka", "ambient"), ("ks", "specular"), ("ke", "emissive")):
        if key in statements:
            c = _finite_color(statements[key], key.capitalize(), source, notes)
            if c is not None:
                out[field] = c
    if "ns" in statements:
        try:
            n = float(statements["ns"][0])
        except ValueError:
            n = float("nan")
        if np.isfinite(n) and 0.0 <= n <= 1e6:
            out["shininess"] = n
        else:
            notes.append(f"{source}: ignored Ns {statements['ns']!r} (not a finite number in [0, 1e6])")
    if "map_kd" in statements:
        options, name = split_map_statement(statements["map_kd"])
        if not name:
            notes.append(f"{source}: map_Kd names no file; the material is untextured")
            return out
        clamp = (options.get("-clamp") or ["off"])[0].lower() == "on"
        wrap = ("clamp-to-edge",) * 2 if clamp else ("repeat", "repeat")
        for option, default in (("-s", 1.0), ("-o", 0.0)):
            values = [float(v) for v in options.get(option, [])]
            if any(v != default for v in values):
                given = " ".join(options[option])
                notes.append(f"{source}: map_Kd {option} {given} (UV scale/offset) is not applied; the "
                             "texture is sampled at the file's own UVs")  # fmt: skip
        path = paths.named_file(statements["_dir"], name)  # read (and confined) by load_texture
        texture = cached_texture(
            textures, ("file", str(path), wrap), lambda: load_texture(path, wrap), source, notes
        )
        if texture is not None:
            out["texture"] = texture
    return out


def cached_texture(textures: dict, key, load, source: str, notes: list[str]) -> Texture | None:
    """One Texture per image and wrap mode in a file (the truck's body and wheels share one image)."""
    if key not in textures:
        try:
            textures[key] = load()
            notes += textures[key].notes
        except paths.OutsideConfinement:
            raise  # not a note: nothing from outside --confine is used
        except ShadeError as exc:
            notes.append(f"{source}: {exc}; rendering it untextured")
            textures[key] = None
    return textures[key]


# --- glTF -----------------------------------------------------------------------------------------------


def gltf_json(data: bytes) -> dict:
    """The glTF JSON of a .gltf or .glb file's bytes (trimesh has already validated the file)."""
    try:
        if data[:4] == b"glTF":
            length, kind = struct.unpack("<II", data[12:20])
            if kind != 0x4E4F534A:
                return {}
            return json.loads(data[20 : 20 + length])
        return json.loads(data)
    except (ValueError, struct.error, RecursionError):
        return {}


def gltf_material(doc: dict, geom, source: str, textures: dict, notes: list[str]) -> dict:
    """The partial material of a glTF geometry, found by its material's name in the JSON."""
    trimesh_material = getattr(getattr(geom, "visual", None), "material", None)
    name = getattr(trimesh_material, "name", None)
    candidates = [m for m in doc.get("materials", []) if m.get("name") == name]
    if not candidates or any(c != candidates[0] for c in candidates):
        return {}  # no named material (glTF's default is what the node already has), or ambiguous
    material = candidates[0]
    pbr = material.get("pbrMetallicRoughness", {})
    base = np.asarray(pbr.get("baseColorFactor", [1.0, 1.0, 1.0, 1.0]), dtype=np.float64)
    if base.shape != (4,) or not np.isfinite(base).all():
        notes.append(f"{source}: ignored baseColorFactor {base.tolist()}")
        base = np.ones(4)
    out = metallic_roughness(base[:3], pbr.get("metallicFactor", 1.0), pbr.get("roughnessFactor", 1.0))
    emissive = material.get("emissiveFactor")
    if emissive is not None:
        c = _finite_color(emissive, "emissiveFactor", source, notes)
        if c is not None:
            out["emissive"] = c
    unused = [k for k in ("emissiveTexture", "normalTexture", "occlusionTexture") if k in material]
    unused += ["metallicRoughnessTexture"] if "metallicRoughnessTexture" in pbr else []
    if material.get("alphaMode", "OPAQUE") != "OPAQUE" or base[3] < 1.0:
        unused.append("alpha (drawn opaque)")
    if unused:
        notes.append(f"{source}: not used: {', '.join(unused)}")
    tex_ref = pbr.get("baseColorTexture")
    if tex_ref is not None:
        if tex_ref.get("texCoord", 0) != 0:
            notes.append(
                f"{source}: baseColorTexture uses TEXCOORD_{tex_ref['texCoord']}; only TEXCOORD_0 is read"
            )
        index = tex_ref.get("index", -1)
        gltf_textures = doc.get("textures", [])
        tex = gltf_textures[index] if 0 <= index < len(gltf_textures) else {}
        samplers = doc.get("samplers", [])
        sampler = samplers[tex["sampler"]] if 0 <= tex.get("sampler", -1) < len(samplers) else {}
        wrap = tuple(GL_WRAP.get(sampler.get(k, 10497), "repeat") for k in ("wrapS", "wrapT"))
        image = getattr(trimesh_material, "baseColorTexture", None)
        if image is None:
            notes.append(f"{source}: its baseColorTexture could not be read; rendering it untextured")
        else:
            key = ("gltf", tex.get("source", id(image)), wrap)
            texture = cached_texture(
                textures, key, lambda: texture_from_image(image, f"{source} baseColorTexture", wrap), source,
                notes,
            )  # fmt: skip
            if texture is not None:
                out["texture"] = texture
    return out


# --- trimesh objects made in memory ---------------------------------------------------------------------


def _eight_bit(color, default: float) -> np.ndarray:
    """A trimesh material colour (uint8 RGBA, or None) as three floats in [0, 1]."""
    if color is None:
        return np.full(3, default)
    c = np.asarray(color, dtype=np.float64).reshape(-1)[:3]
    return c / 255.0 if c.shape == (3,) and np.isfinite(c).all() else np.full(3, default)


def trimesh_material(geom, source: str, textures: dict, notes: list[str]) -> dict:
    """The partial material of a ``trimesh`` object made in memory (``trimesh.load(...)`` in a script),
    from its visual: a SimpleMaterial's colours, glossiness and image (what trimesh read from an MTL), or
    a PBRMaterial's base colour, metallic and roughness factors and base colour texture (a glTF's). The
    colours are trimesh's 8-bit copies of the file's (Ks 0.3 arrives as 76/255), and samplers are gone
    (textures repeat); loading the file by path reads them at full precision."""
    from trimesh.visual.material import PBRMaterial, SimpleMaterial

    material = getattr(getattr(geom, "visual", None), "material", None)
    out: dict = {}
    if isinstance(material, SimpleMaterial):
        for name in ("diffuse", "ambient", "specular"):
            out[name] = _rgb(_eight_bit(getattr(material, name, None), 1.0))
        gloss = getattr(material, "glossiness", None)
        if gloss is not None and np.isfinite(gloss) and 0.0 <= gloss <= 1e6:
            out["shininess"] = float(gloss)
        image = getattr(material, "image", None)
    elif isinstance(material, PBRMaterial):
        base = _eight_bit(material.baseColorFactor, 1.0)
        metallic = 1.0 if material.metallicFactor is None else float(material.metallicFactor)
        roughness = 1.0 if material.roughnessFactor is None else float(material.roughnessFactor)
        out = metallic_roughness(base, metallic, roughness)
        if material.emissiveFactor is not None:
            c = _finite_color(material.emissiveFactor, "emissiveFactor", source, notes)
            if c is not None:
                out["emissive"] = c
        image = material.baseColorTexture
    else:
        return out
    if image is not None:
        texture = cached_texture(
            textures,
            ("memory", id(image)),
            lambda: texture_from_image(image, f"{source} texture"),
            source,
            notes,
        )
        if texture is not None:
            out["texture"] = texture
    return out
