"""``shade wgsl``: the shader variants the renderer builds, and the final WGSL of any of them."""

import argparse

from renderer.io import request
from renderer.scene.materials import Interpolation, ShadingModel

WGSL_HELP = """\
Every pipeline compiles the WGSL of one shader variant: a shading model with its interpolation, textured
or not, with the depth/normal/id outputs or not. The variant's interface (vertex input, varyings with
their @location and @interpolate, entry points) is generated from the declaration in
renderer/shading/variants.py; the model's own stage functions come from wgsl/<model>.wgsl.

Without --dump: the list of variants, each with its vertex layout and the override constants it fixes.
With --dump: the complete module of one variant (includes resolved), exactly the text the pipeline
compiles, after a comment block naming its entry points, vertex buffer layout and fixed constants
(--display: as drawn into an 8-bit display target, which also fixes FINITE_ALPHA).
"""


def add_parser(sub) -> None:
    w = sub.add_parser(
        "wgsl",
        help="list the shader variants, or print the final WGSL of one",
        description=WGSL_HELP,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    w.add_argument("--dump", action="store_true", help="print the variant's whole WGSL module")
    w.add_argument("--model", choices=request.MODELS, help="the shading model (with --dump)")
    w.add_argument(
        "--interpolation",
        choices=request.INTERPOLATIONS,
        default=Interpolation.PERSPECTIVE.value,
        help="colour interpolation (default perspective; linear exists for Gouraud only)",
    )
    w.add_argument("--textured", action="store_true", help="the textured variant (uv and tint, group 2)")
    w.add_argument("--outputs", action="store_true", help="the variant with depth, normal and id outputs")
    w.add_argument("--display", action="store_true", help="as drawn into an 8-bit display target")
    w.add_argument("--instanced", action="store_true", help="the variant of an instanced draw (many nodes)")
    w.add_argument(
        "--attributes",
        action="store_true",
        help="with --instanced: reading the nodes' blocks as instance attributes (native draws; the web "
        "page's load them from storage)",
    )
    w.add_argument(
        "--shared-material",
        action="store_true",
        help="with --instanced --attributes, Phong: the material read from the group's one block",
    )
    w.add_argument(
        "--no-emissive",
        dest="emissive",
        action="store_false",
        help="with --instanced, Phong: the variant of nodes without ke (HAS_EMISSIVE = 0)",
    )
    w.set_defaults(parser=w)


def run(args) -> int:
    from renderer.errors import ShadeError
    from renderer.shading.variants import ShaderVariant, all_variants

    if not args.dump:
        print(f"{'variant':56} {'vertex layout':16} constants")
        for v in all_variants():
            constants = ", ".join(f"{k}={x:g}" for k, x in v.constants(args.display).items()) or "-"
            print(f"{v.name:56} {v.vertex_layout.name.lower():16} {constants}")
        return 0
    if args.model is None:
        args.parser.error("--dump needs --model")
    try:
        v = ShaderVariant(
            ShadingModel(args.model),
            Interpolation(args.interpolation),
            args.textured,
            args.outputs,
            args.instanced,
            attributes=args.attributes,
            shared_material=args.shared_material,
            emissive=args.emissive,
        )
    except ShadeError as exc:
        args.parser.error(str(exc))
    print(header(v, args.display) + v.source(), end="")
    return 0


def header(variant, display: bool) -> str:
    """Comment lines saying what the pipeline sets beside the module's text."""
    vs, fs = variant.entry_points
    constants = ", ".join(f"{k} = {x:g}" for k, x in variant.constants(display).items()) or "none"
    lines = [f"// shade wgsl --dump: variant {variant.name}; entry points {vs}, {fs}"]
    for slot, buffer in enumerate(variant.vertex_buffers):
        attributes = ", ".join(
            f"@location({a['shader_location']}) {a['format']} at {a['offset']}" for a in buffer["attributes"]
        )
        lines.append(
            f"// vertex buffer {slot} ({buffer['step_mode']}, stride {buffer['array_stride']}): {attributes}"
        )
    lines.append(f"// override constants the variant fixes{' on a display target' * display}: {constants}")
    lines.append(
        "// (per scene: specialize.frame_constants, node_constants, reach_constants, vertex_constants)"
    )
    return "\n".join(lines) + "\n\n"
