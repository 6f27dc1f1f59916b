"""Textures on the GPU: an rgba8unorm-srgb texture with the CPU-built mip chain, a trilinear sampler with
the texture's wrap modes, and the bind group (group 2) textured pipelines read them through.

One upload per set of texels and wrap modes (the truck's body and wheels share one; so do copies of a
loaded texture), released when those texels are garbage-collected, like the renderer's other caches.
"""

import wgpu

from renderer.errors import ShadeError
from renderer.gpu.watched import Watched
from renderer.scene.textures import Texture


class GpuTextures:
    def __init__(self, device, layout):
        self.device, self.layout = device, layout
        # By the texels' Content and the wrap modes (the sampler's): copies of a loaded texture share one
        # upload; new texels or another wrap mode are uploaded again.
        self._entries: dict[tuple, tuple[object, object]] = {}  # (id(content), wrap) → (texture, group)
        self._watched = Watched(self._release)
        self.bytes_uploaded = 0

    @property
    def held(self) -> int:
        return len(self._entries)

    def bind_group(self, texture: Texture):
        key = (id(texture.content), tuple(texture.wrap))
        if key not in self._entries:
            self._entries[key] = self._upload(texture)
            self._watched.add(texture.content)
        return self._entries[key][1]

    def _release(self, content_id: int) -> None:
        for key in [k for k in self._entries if k[0] == content_id]:
            self._entries.pop(key)[0].destroy()

    def _upload(self, texture: Texture):
        w, h = texture.size
        limit = self.device.limits["max-texture-dimension-2d"]
        if max(w, h) > limit:
            raise ShadeError(
                f"{texture.source}: texture {w}x{h} exceeds this device's limit of {limit} per side"
            )
        mips = texture.mips
        name = texture.source.rsplit("/", 1)[-1]
        gpu = self.device.create_texture(
            label=f"texture {name} {w}x{h}",
            size=(w, h, 1),
            format=wgpu.TextureFormat.rgba8unorm_srgb,
            usage=wgpu.TextureUsage.TEXTURE_BINDING | wgpu.TextureUsage.COPY_DST,
            mip_level_count=len(mips),
        )
        for level, texels in enumerate(mips):
            lh, lw = texels.shape[:2]
            self.device.queue.write_texture(
                {"texture": gpu, "mip_level": level, "origin": (0, 0, 0)},
                texels,
                {"offset": 0, "bytes_per_row": lw * 4, "rows_per_image": lh},
                (lw, lh, 1),
            )
            self.bytes_uploaded += texels.nbytes
        sampler = self.device.create_sampler(
            label=f"sampler {name} {texture.wrap[0]}/{texture.wrap[1]} trilinear",
            address_mode_u=texture.wrap[0],
            address_mode_v=texture.wrap[1],
            mag_filter=wgpu.FilterMode.linear,
            min_filter=wgpu.FilterMode.linear,
            mipmap_filter=wgpu.MipmapFilterMode.linear,
        )
        group = self.device.create_bind_group(
            label=f"texture {name} bind group",
            layout=self.layout,
            entries=[
                {"binding": 0, "resource": gpu.create_view(label=f"texture {name} view")},
                {"binding": 1, "resource": sampler},
            ],
        )
        return gpu, group
