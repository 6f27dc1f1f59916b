"""The GPU side: turns a ``Scene`` into buffers, pipelines and draws. The only package importing wgpu."""

from renderer.gpu import ffi_cache

# Before any module here can import wgpu's backend: wgpu-py then loads its C declarations from a cached
# precompiled module instead of parsing wgpu.h (ffi_cache.py says how, and how it falls back).
ffi_cache.install()
