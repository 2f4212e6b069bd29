"""The one exception type for user mistakes (bad input, impossible requests).

The CLI prints these as a one-line ``error: ...`` with exit status 2; anything else is a bug
and keeps its traceback.
"""


class MeshlightError(ValueError):
    """A user-facing error: the message names the input and says what to do."""
