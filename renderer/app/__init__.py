"""The applications: the ``shade`` command line (one module per command), the demo window and the
turntable. Nothing outside app imports from here."""
