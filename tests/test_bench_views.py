"""``shade bench views --png-threads``'s CPU split of a PNG: its zlib line compresses exactly the stream the
encoder writes (so encode_png minus zlib is the rest of the encoder), and the line is printed."""

import zlib

import numpy as np
import pytest

from renderer.io import image_io
from renderer.measure import bench_views as bv


@pytest.mark.parametrize("shape", [(9, 13, 4), (1, 1, 4), (40, 7, 4)])
def test_the_split_recompresses_the_encoders_own_rows(shape):
    frame = np.random.default_rng(sum(shape)).integers(0, 256, shape, dtype=np.uint8)
    png = image_io.encode_png(frame[..., :3])
    rows = zlib.decompress(bv._idat(png))
    h, w = shape[:2]
    want = np.concatenate([np.zeros((h, 1), np.uint8), frame[..., :3].reshape(h, w * 3)], axis=1)
    assert rows == want.tobytes()  # filter byte 0, then the RGB samples, row by row
    assert zlib.compress(rows, image_io.PNG_COMPRESS_LEVEL) == bv._idat(png)
    with pytest.raises(ValueError, match="IDAT"):
        bv._idat(png[:37] + b"XXXX" + png[41:])  # the type of the chunk after IHDR


def test_the_split_is_printed_beside_the_files_per_second():
    split = {"encode_png": 1.9, "zlib": 1.7, "encoder_rest": 0.2, "writer": 0.4, "writer_wall": 1.2}
    lines = bv.format_png_threads({"views": 64, "size": [256, 256], "files_per_s": {1: [50.0]},
                                   "cpu_ms_a_file": split})  # fmt: skip
    assert lines[-1].startswith("CPU ms a file, one thread alone: encode_png 1.90 (zlib 1.70, rows")
    assert "the writer 0.40" in lines[-1] and "1.20 ms wall" in lines[-1]
