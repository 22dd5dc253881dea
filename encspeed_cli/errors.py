"""The exception the library raises for bad input, and the one it raises when stopped."""


class InputError(ValueError):
    """Bad input: a file, an option value or a capture that cannot be used.

    The message names the problem and the fix in one line; the command line prints it as
    ``error: <message>`` on stderr and exits with status 2.
    """


class Interrupted(KeyboardInterrupt):
    """The work was stopped (Ctrl-C, SIGINT) part way; the message says what was kept and
    how to go on. The command line prints it as ``interrupted: <message>`` on stderr and
    exits with status 130, as a shell does for a process its interrupt ended."""
