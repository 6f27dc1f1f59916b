"""``shade batch``'s engine: run a list of jobs here or on Dask workers, resumably.

The client skips the jobs the manifest records as done with the same job digest and whose recorded
input files (every file the job read when it ran) still hold the same bytes; it reads no input itself
otherwise, so a bad input fails its own job on the worker. The rest go to ``renderer.app.cluster``
(this process, a LocalCluster, or a scheduler address), where each worker renders with its warm
renderer and writes the outputs itself, each through a temporary name in the destination folder and
a rename (with ``gather``, the bytes come back and the client writes them: for workers that do not
share the output folder). Results are recorded as they arrive; a failed job is recorded with its
one-line error and the others go on. At the end, temporary files a killed worker left beside the
outputs are removed — only those no live writer holds, so two batches writing into one folder never
remove each other's work in progress — and the folder holds whole outputs only. No output may be a
file a job reads (an INPUT, or a file a recorded job read).
"""

import contextlib
import functools
import os
import sys
import time
import uuid
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from renderer.app import cluster
from renderer.app.jobs import InputStates, Job, job_digest
from renderer.app.manifest import Manifest
from renderer.app.render_job import JobResult, group_jobs, noting_written, run_group
from renderer.errors import ShadeError
from renderer.io.writer import holding_signals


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
    ignored_lines: int = 0  # manifest lines that were torn or unreadable (those jobs run again)

    @property
    def rate(self) -> float:
        return self.done / self.seconds if self.seconds > 0 else 0.0


def _remove_temporaries(jobs: list[Job]) -> int:
    """Remove what a killed writer left beside these jobs' outputs (temporary names no live writer holds,
    never outputs)."""
    from renderer.io.writer import remove_abandoned

    return sum(remove_abandoned(path) for job in jobs for path in job.outputs.values())


def _identity(path: str) -> tuple:
    try:
        st = os.stat(path)
        return ("inode", st.st_dev, st.st_ino)
    except (OSError, ValueError):
        return ("name", os.path.abspath(path))


def check_no_output_is_an_input(jobs: list[Job], recorded: set[str]) -> None:
    """Refuse before any work when an output names a job's INPUT or a file a recorded job read."""
    inputs: dict[tuple, str] = {}
    for job in jobs:
        if job.input is not None:
            inputs.setdefault(_identity(job.input), f"the input of job {job.index}")
    for path in recorded:
        inputs.setdefault(_identity(path), "read by a job the manifest records")
    for job in jobs:
        for kind, path in job.outputs.items():
            what = inputs.get(_identity(path)) or inputs.get(("name", path))
            if what is not None:
                raise ShadeError(
                    f"{path}: job {job.index}'s {kind} output is {what}; an output never replaces an input"
                )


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


def _worker_jobs(jobs: list[Job], gather: bool = False) -> list[JobResult]:
    """One task: a group of jobs of one scene and size (many views per submit), or a single job."""
    results = run_group(jobs, write=not gather)
    worker = "local"
    if sys.modules.get("distributed") is not None:  # a Dask worker; in this process Dask stays unimported
        from distributed import get_worker

        with contextlib.suppress(ValueError):  # Dask loaded, but this is not a worker
            worker = get_worker().address
    for result in results:
        result.worker = worker
    return results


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
    t0 = time.perf_counter()
    summary = Summary(total=len(jobs))
    folders = sorted({os.path.dirname(p) for j in jobs for p in j.outputs.values()})
    for f in folders:
        os.makedirs(f, exist_ok=True)
    states = InputStates()
    with Manifest(manifest_path) as manifest:
        check_no_output_is_an_input(jobs, manifest.inputs())
        summary.ignored_lines = manifest.ignored
        digests = {j.index: job_digest(j) for j in jobs}
        todo = [
            j
            for j in jobs
            if force or not manifest.is_done(j.key, digests[j.index], list(j.outputs.values()), states)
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

            def record(job: Job, result: JobResult) -> None:
                _record(job, result, digests[job.index], summary, manifest)

            def finish(job: Job, result: JobResult) -> None:
                _write_gathered(job, result)
                record(job, result)
                bar.update(1)
                on_result(job, result)

            try:
                _run_recorded(where, todo, gather, finish, record)
            finally:
                bar.close()
                summary.seconds = time.perf_counter() - start
        # The workers are gone now: whatever temporary file is left was abandoned by a killed one.
        summary.temp_removed = _remove_temporaries(todo)
    return summary


def _run_tasks(where, todo: list[Job], gather: bool, finish: Callable[[Job, JobResult], None]) -> None:
    """The jobs as tasks on ``where`` (jobs of one scene and size together: one multi-view submit),
    ``finish`` called for each job's result, or its task's failure."""
    run = uuid.uuid4().hex[:8]
    tasks = group_jobs(todo)

    def finish_task(i: int, results: list[JobResult]) -> None:
        for job, result in zip(tasks[i], results, strict=True):
            finish(job, result)

    def fail_task(i: int, exc: BaseException) -> None:
        for job in tasks[i]:
            finish(job, JobResult(job.index, False, _task_error(exc), worker="?"))

    cluster.run_tasks(
        where,
        functools.partial(_worker_jobs, gather=gather),
        tasks,
        on_result=finish_task,
        on_error=fail_task,
        keys=lambda i: f"shade-job-{tasks[i][0].index}-{run}",
    )


def _write_gathered(job: Job, result: JobResult) -> None:
    """A gathered job's files (``result.data``), written here, atomically; a failure fails the job."""
    from renderer.io import image_io

    if not result.ok or result.data is None:
        return
    try:
        read = set(job.outputs.values()) & set(result.inputs)
        if read:
            raise ShadeError(f"{min(read)}: an input of this job; not replaced")
        for kind, blob in result.data.items():
            image_io.write_bytes(job.outputs[kind], blob)
    except ShadeError as exc:
        result.ok, result.error = False, str(exc)
    result.data = None


def _run_recorded(where, todo: list[Job], gather: bool, finish: Callable, record: Callable) -> None:
    """``_run_tasks``, each job's ``finish`` (its gathered files written, its record) held from signals,
    and, leaving early (a signal, an error), every job whose outputs this process put in place but whose
    result never came back ``record``ed before the batch ends: the rest of a group whose PNGs were being
    written, a job written just before the signal. So the manifest says exactly what is done, and a
    resumed batch redoes only the rest."""
    written: dict[int, JobResult] = {}  # in place here but not recorded yet (noting_written)

    def held_finish(job: Job, result: JobResult) -> None:
        with holding_signals():  # a gathered job's files and its record, or neither
            written.pop(job.index, None)
            finish(job, result)

    try:
        with noting_written(lambda result: written.__setitem__(result.index, result)):
            _run_tasks(where, todo, gather, held_finish)
    except BaseException:
        with holding_signals():
            for job in todo:
                if (result := written.pop(job.index, None)) is not None:
                    record(job, result)
        raise


def _record(job: Job, result: JobResult, digest: str, summary: Summary, manifest: Manifest) -> None:
    """One finished job counted in the summary and recorded in the manifest."""
    if result.ok:
        summary.done += 1
        for k, v in result.stages.items():
            summary.stages[k] = summary.stages.get(k, 0.0) + v
        manifest.record(
            job.key,
            digest,
            "done",
            outputs=sorted(job.outputs.values()),
            seconds=round(result.seconds, 4),
            stages={k: round(v, 5) for k, v in result.stages.items()},
            worker=result.worker,
            inputs=result.inputs,
        )
    else:
        summary.failed += 1
        summary.failures.append((job, result.error))
        manifest.record(job.key, digest, "failed", error=result.error, worker=result.worker)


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
    """Jobs done / total, rate and ETA on the terminal's stderr (tqdm, of the batch extra); nothing on a
    file or pipe, or without tqdm."""
    if not show or total == 0:
        return _NoBar()
    try:
        from tqdm import tqdm
    except ImportError:
        return _NoBar()

    return tqdm(total=total, unit="job", file=sys.stderr, disable=None, dynamic_ncols=True, smoothing=0.1)
