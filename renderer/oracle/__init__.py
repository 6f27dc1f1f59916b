"""Independent float64 references the tests and measurements compare against: the lighting
equation, a rasterizer, and exact ray-cast images of analytic surfaces. No GPU."""
