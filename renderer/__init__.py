"""shade: flat, Gouraud and Phong shading on wgpu.

Role folders, each importing only those before it (``tests/test_layering.py`` enforces it):
``scene`` (plain Python and NumPy), ``io`` (files), ``shading`` (the CPU half of the WGSL contract),
``oracle`` (float64 references), ``gpu`` (the only one importing wgpu), ``measure`` (metrics and
benchmarks), ``app`` (the command line, the demo, the turntable).
"""

__version__ = "0.2.0"
