"""``python -m renderer`` is the same as the ``shade`` command."""

from renderer.app.cli import entry

entry()
