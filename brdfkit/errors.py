"""The error a user's mistake raises: the CLI prints its message and exits 2, no traceback."""


class UserError(ValueError):
    """Bad input: the message names the file, the key path, the value and what is allowed."""
