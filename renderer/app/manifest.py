"""The batch manifest: one JSON line per finished job (done or failed), appended as results arrive.

A job is skipped when its latest record says done, with the same job digest (the job's options and
shade's version), its files exist, and every file the job read when it ran (``inputs``: each one's
SHA-256, as ``paths.read_input`` recorded it on the worker) still has those bytes; a changed input, job or
missing file runs it again, and a failed job is tried again. The file is only ever appended to, one
``write`` per line, through the writer's ``AppendLog`` (a regular file only, never through a symbolic
link, never one of the batch's inputs or outputs), so a killed client loses at most the line it was
writing: a torn or unreadable line is skipped on reading and counted (``ignored``). A lock stops two
batches from writing one manifest at once.
"""

import json
import os
import time
from pathlib import Path

from renderer.errors import ShadeError

NAME = "shade-batch.jsonl"
_PREFIX = b'{"job": "'  # how every record begins (json.dumps of a dict whose first key is "job")
MAX_BYTES = 1 << 30  # a million records is about 500 MiB


class Manifest:
    def __init__(self, path: Path, what: str = "manifest"):
        self.path = Path(path)
        self.what = what
        self.records: dict[str, dict] = {}
        self.ignored = 0  # lines that were torn, not UTF-8 or not a record
        self._log = None

    def __enter__(self) -> "Manifest":
        from renderer.io.writer import AppendLog

        self._log = AppendLog(self.path, self.what, limit=MAX_BYTES)
        try:
            content = self._log.open()
            self._parse(content)
        except BaseException:
            self._log.close()
            raise
        return self

    def _parse(self, content: bytes) -> None:
        head = content[: len(_PREFIX)]
        if content and not _PREFIX.startswith(head):  # a mesh, an image, a summary: never appended to
            raise ShadeError(
                f"{self.path}: not a shade batch manifest (it does not begin with a job record); not "
                "appended to: name another --manifest"
            )
        for raw in content.split(b"\n"):
            if not raw.strip():
                continue
            try:
                record = json.loads(raw.decode("utf-8"))
                if not isinstance(record, dict) or not isinstance(record.get("job"), str):
                    raise ValueError("not a record")
            except (ValueError, RecursionError):  # torn by a killed run, or not ours: that job runs again
                self.ignored += 1
                continue
            self.records[record["job"]] = record

    def __exit__(self, *exc) -> None:
        if self._log is not None:
            self._log.close()  # releases the lock
            self._log = None

    def is_done(self, key: str, digest: str, outputs: list[str], state) -> bool:
        """Done, unchanged, and whole: ``state(path)`` is a file's current SHA-256 (None: missing)."""
        r = self.records.get(key)
        if r is None or r.get("status") != "done" or r.get("digest") != digest:
            return False
        inputs = r.get("inputs")
        if not isinstance(inputs, dict) or not all(os.path.isfile(p) for p in outputs):
            return False
        return all(state(path) == value for path, value in inputs.items())

    def inputs(self) -> set[str]:
        """Every file a recorded job read (a later output must not replace one)."""
        out: set[str] = set()
        for r in self.records.values():
            if isinstance(r.get("inputs"), dict):
                out.update(p for p in r["inputs"] if isinstance(p, str))
        return out

    def record(self, key: str, digest: str, status: str, **fields) -> None:
        record = {"job": key, "digest": digest, "status": status, "time": time.time(), **fields}
        self.records[key] = record
        self._log.append((json.dumps(record) + "\n").encode())
