"""The one exception the library raises for bad input."""


class InputError(ValueError):
    """Bad input: a file, an option value or a capture that cannot be used.

    The message names the problem and the fix in one line; the command line prints it as
    ``error: <message>`` on stderr and exits with status 2.
    """
