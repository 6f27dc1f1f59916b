"""The scene side: nodes, camera, lights, materials, built-in shapes, normals, transforms. Plain
Python and NumPy; nothing here imports wgpu, the GPU side, the measuring tools or the applications."""
