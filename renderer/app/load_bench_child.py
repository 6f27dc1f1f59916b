"""One row of ``shade bench nodes --load``, in a process of its own (renderer/measure/load_bench.py starts
it): ``load_bench.child`` with the API's ``load`` and ``render``, its result printed as one JSON line."""

import json
import sys
from pathlib import Path

import renderer as shade
from renderer.measure import load_bench

if __name__ == "__main__":
    count, source, size, out = sys.argv[1:5]
    w, h = (int(v) for v in size.split("x"))
    print(json.dumps(load_bench.child(int(count), source, (w, h), Path(out), shade.load, shade.render)))
