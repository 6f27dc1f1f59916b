"""``shade batch``'s engine: run a list of jobs here or on Dask workers, resumably.

The client hashes each job's inputs and skips those the manifest records as done with the same digest;
the rest go to ``renderer.app.cluster`` (this process, a LocalCluster, or a scheduler address), where each
worker renders with its warm renderer and writes the outputs itself, each through a temporary name in
the destination folder and a rename (with ``gather``, the bytes come back and the client writes them:
for workers that do not share the output folder). Results are recorded as they arrive; a failed job is
recorded with its one-line error and the others go on. At the end, temporary files a killed worker left
beside the outputs are removed, so the folder holds whole outputs only.
"""

import functools
import glob
import os
import sys
import time
import uuid
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from renderer.app import cluster
from renderer.app.jobs import Hasher, Job
from renderer.app.manifest import Manifest
from renderer.app.render_job import JobResult, run_job
from renderer.errors import ShadeError


@dataclass
class Summary:
    total: int = 0
    done: int = 0
    skipped: int = 0
    failed: int = 0
    failures: list[tuple[Job, str]] = field(default_factory=list)
    seconds: float = 0.0  # the jobs, from the cluster being ready to the last result
    start_seconds: float = 0.0  # hashing, the manifest, starting or reaching the cluster, warming up
    where: str = "this process"
    dashboard: str | None = None
    stages: dict[str, float] = field(default_factory=dict)  # summed over the jobs run, seconds
    temp_removed: int = 0

    @property
    def rate(self) -> float:
        return self.done / self.seconds if self.seconds > 0 else 0.0


def _remove_temporaries(jobs: list[Job]) -> int:
    """Remove what a killed writer left beside these jobs' outputs (temporary names, never outputs)."""
    from renderer.io.image_io import temp_pattern

    removed = 0
    for job in jobs:
        for path in job.outputs.values():
            for tmp in glob.glob(os.path.join(glob.escape(os.path.dirname(path)), temp_pattern(path))):
                try:
                    os.unlink(tmp)
                    removed += 1
                except FileNotFoundError:
                    pass
    return removed


def _check_visible(where: cluster.Where, folders: list[str]) -> None:
    """Every worker must see (and be able to write) the output folders; say which one does not."""

    def missing(folders):
        return [f for f in folders if not (os.path.isdir(f) and os.access(f, os.W_OK))]

    answers = where.client.run(missing, folders)
    for worker, bad in answers.items():
        if bad:
            raise ShadeError(
                f"{bad[0]}: not a writable folder on worker {worker}; the output folder must be on a "
                "filesystem every worker sees (or use --gather to write from here)"
            )


def _worker_job(job: Job, gather: bool = False) -> JobResult:
    result = run_job(job, write=not gather)
    try:
        from distributed import get_worker

        result.worker = get_worker().address
    except (ImportError, ValueError):
        result.worker = "local"
    return result


def run_batch(
    jobs: list[Job],
    manifest_path: Path,
    workers: int | None = None,
    scheduler: str | None = None,
    force: bool = False,
    gather: bool = False,
    progress: bool = True,
    on_start: Callable[[cluster.Where, list[Job]], None] = lambda where, todo: None,
    on_result: Callable[[Job, JobResult], None] = lambda job, result: None,
    dashboard: bool = True,
) -> Summary:
    """Run the jobs not already done; ``on_start`` is called once the cluster is up (with what will run),
    ``on_result`` after each job is recorded."""
    from renderer.io import image_io

    t0 = time.perf_counter()
    summary = Summary(total=len(jobs))
    folders = sorted({os.path.dirname(p) for j in jobs for p in j.outputs.values()})
    for f in folders:
        os.makedirs(f, exist_ok=True)
    hasher = Hasher()
    with Manifest(manifest_path) as manifest:
        digests = {j.index: hasher.digest(j) for j in jobs}
        todo = [
            j
            for j in jobs
            if force or not manifest.is_done(j.key, digests[j.index], list(j.outputs.values()))
        ]
        summary.skipped = len(jobs) - len(todo)
        _remove_temporaries(todo)
        with cluster.connect(workers, scheduler, dashboard=dashboard and bool(todo)) as where:
            summary.where, summary.dashboard = where.description, where.dashboard
            if where.client is not None and not gather and todo:
                _check_visible(where, folders)
            if where.client is None and todo:
                from renderer.app.render_job import warm_up

                warm_up()  # as a Dask worker does at its start, so progress and timings start warm
            on_start(where, todo)
            bar = _progress_bar(len(todo), progress)
            start = time.perf_counter()
            summary.start_seconds = start - t0

            def finish(job: Job, result: JobResult) -> None:
                if result.ok and result.data is not None:  # gathered: written here, atomically
                    try:
                        for kind, blob in result.data.items():
                            image_io.write_bytes(job.outputs[kind], blob)
                    except ShadeError as exc:
                        result.ok, result.error = False, str(exc)
                    result.data = None
                outputs = sorted(job.outputs.values())
                if result.ok:
                    summary.done += 1
                    for k, v in result.stages.items():
                        summary.stages[k] = summary.stages.get(k, 0.0) + v
                    manifest.record(
                        job.key,
                        digests[job.index],
                        "done",
                        outputs=outputs,
                        seconds=round(result.seconds, 4),
                        stages={k: round(v, 5) for k, v in result.stages.items()},
                        worker=result.worker,
                    )
                else:
                    summary.failed += 1
                    summary.failures.append((job, result.error))
                    manifest.record(
                        job.key, digests[job.index], "failed", error=result.error, worker=result.worker
                    )
                bar.update(1)
                on_result(job, result)

            run = uuid.uuid4().hex[:8]
            try:
                cluster.run_tasks(
                    where,
                    functools.partial(_worker_job, gather=gather),
                    todo,
                    on_result=lambda i, result: finish(todo[i], result),
                    on_error=lambda i, exc: finish(
                        todo[i], JobResult(todo[i].index, False, _task_error(exc), worker="?")
                    ),
                    keys=lambda i: f"shade-job-{todo[i].index}-{run}",
                )
            finally:
                bar.close()
                summary.seconds = time.perf_counter() - start
        # The workers are gone now: whatever temporary file is left was abandoned by a killed one.
        summary.temp_removed = _remove_temporaries(todo)
    return summary


def _task_error(exc: BaseException) -> str:
    name = type(exc).__name__
    if name == "KilledWorker":
        return "the worker running this job died, again on every retry (a crash in the renderer?)"
    text = str(exc).splitlines()[0] if str(exc) else ""
    return f"{name}: {text}" if text else name


class _NoBar:
    def update(self, n: int) -> None:
        pass

    def close(self) -> None:
        pass


def _progress_bar(total: int, show: bool):
    """Jobs done / total, rate and ETA on the terminal's stderr (tqdm); nothing on a file or pipe."""
    if not show or total == 0:
        return _NoBar()
    from tqdm import tqdm

    return tqdm(total=total, unit="job", file=sys.stderr, disable=None, dynamic_ncols=True, smoothing=0.1)
