"""The demo's keys and mouse, as its help overlay and ``shade demo --help`` both show them: a module of its
own so the command line can print it without importing the demo (a window, a GPU)."""

DEMO_KEYS = """keys: 1 2 3 flat / Gouraud / Phong · C side by side · L animate the light · + - tessellation
      I Gouraud perspective/linear · W wireframe · P profile view · S screenshot · H this help · Esc quit
      T scanline stepping view: one triangle magnified, walked by the scanline rasterizer;
        there N/B next/previous scanline · M next pixel · A animate · [ ] other triangle
mouse: drag to orbit · scroll to zoom · right-drag or shift-drag to pan
       in the profile view (P): drag a line across the image; the plot under it shows the linear
       luminance along it, the mesh edges it crosses (grey) and the C0 and C1 jump at each"""
