"""The batch manifest: one JSON line per finished job (done or failed), appended as results arrive.

A job is skipped when its latest record says done, with the same input digest, and its files exist; a
changed input, job or missing file runs it again, and a failed job is tried again. The file is only ever
appended to and flushed per line, so a killed client loses at most the line it was writing (a torn last
line is ignored on reading). A lock stops two batches from writing one manifest at once.
"""

import fcntl
import json
import os
import time
from pathlib import Path

from renderer.errors import ShadeError

NAME = "shade-batch.jsonl"


class Manifest:
    def __init__(self, path: Path):
        self.path = Path(path)
        self.records: dict[str, dict] = {}
        self._file = None

    def __enter__(self) -> "Manifest":
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._file = open(self.path, "a+", encoding="utf-8")
        try:
            fcntl.flock(self._file.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            self._file.close()
            raise ShadeError(f"{self.path}: another shade batch is using this manifest") from None
        self._file.seek(0)
        for line in self._file:
            try:
                record = json.loads(line)
                self.records[record["job"]] = record
            except (ValueError, KeyError, TypeError):
                continue  # a torn line from a killed run: that job simply runs again
        self._file.seek(0, os.SEEK_END)
        return self

    def __exit__(self, *exc) -> None:
        if self._file is not None:
            self._file.close()  # releases the lock
            self._file = None

    def is_done(self, key: str, digest: str, outputs: list[str]) -> bool:
        r = self.records.get(key)
        return (
            r is not None
            and r.get("status") == "done"
            and r.get("digest") == digest
            and all(os.path.isfile(p) for p in outputs)
        )

    def record(self, key: str, digest: str, status: str, **fields) -> None:
        record = {"job": key, "digest": digest, "status": status, "time": time.time(), **fields}
        self.records[key] = record
        self._file.write(json.dumps(record) + "\n")
        self._file.flush()
