"""Errors that the ``ljbreak`` command reports as a message, not a traceback."""


class LJBreakInputError(Exception):
    """Bad input from the user: a sweep file, a dump, a log, an output folder.

    The command-line interface prints the message and exits with status 2;
    library callers can catch it like any other exception.
    """
