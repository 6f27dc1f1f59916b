"""The GPU side: turns a ``Scene`` into buffers, pipelines and draws. The only package importing wgpu."""
