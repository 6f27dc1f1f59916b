"""``python -m renderer`` is the same as the ``shade`` command."""

from renderer.cli import main

raise SystemExit(main())
