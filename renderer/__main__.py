"""``python -m renderer`` is the same as the ``shade`` command."""

from renderer.app.start import main

main()
