"""A batch job's request is the whole request also when jobs are grouped into one multi-view submit:
``rasterizer = "scanline"`` (a job's key, or the scene file's own) draws with the scanline rasterizer,
job by job, the same bytes as the job alone; the grouped path used to draw such jobs with the hardware
rasterizer (a silently different image) or fail with the API's "use render()"."""

from pathlib import Path

import pytest

from renderer.app import jobs, render_job

ROOT = Path(__file__).resolve().parent.parent
TORUS_CUBE = ROOT / "tests" / "scenes" / "torus_cube.toml"


def _jobs(table: dict, out: Path) -> list[jobs.Job]:
    expanded = [(d, "test") for d in jobs.expand(table, "test", out)]
    return jobs.finish(expanded, out)


@pytest.mark.parametrize("where", ["job", "scene file"])
def test_grouped_scanline_jobs_draw_what_each_job_draws_alone(tmp_path, where):
    if where == "job":
        table = {"input": str(TORUS_CUBE), "rasterizer": "scanline"}
    else:  # the same scene, its file saying scanline
        (tmp_path / "scan.toml").write_text('rasterizer = "scanline"\n' + TORUS_CUBE.read_text())
        table = {"input": str(tmp_path / "scan.toml")}
    group = _jobs({**table, "views": 2, "size": [48, 32]}, tmp_path)
    hardware = _jobs({**table, "views": 2, "size": [48, 32], "rasterizer": "hardware"}, tmp_path / "hw")
    grouped = render_job.run_group(group, write=False)
    assert all(r.ok for r in grouped), [r.error for r in grouped]
    alone = [render_job.run_job(job, write=False) for job in group]
    drawn_by_hardware = render_job.run_group(hardware, write=False)
    for g, a, h in zip(grouped, alone, drawn_by_hardware, strict=True):
        assert g.data["color"] == a.data["color"]
        assert g.data["color"] != h.data["color"]  # the scanline picture differs from the hardware one
