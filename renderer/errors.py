"""The project's one error type: a message a user can act on, printed as one line by the CLI."""


class ShadeError(Exception):
    """Bad input or an unusable environment. The message names the problem; no traceback is shown."""
