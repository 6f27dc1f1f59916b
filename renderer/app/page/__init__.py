"""The web page of ``shade web``: its HTML, style and script, read as package data."""
