"""The CPU half of the WGSL contract: uniform structs declared once (WGSL text and NumPy packing
derived from one declaration) and the override-constant specialisation of the pipelines."""
