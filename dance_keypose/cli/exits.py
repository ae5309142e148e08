"""The command line's exit codes (one home: the sub-commands and ``cli.main`` read them here)."""

EXIT_OK, EXIT_FAILED, EXIT_USAGE = 0, 1, 2
#: Ctrl-C (SIGINT) outside a take: 128 + SIGINT, as shells report it.
EXIT_INTERRUPTED = 130
#: stdout closed by its reader (``| head``): 128 + SIGPIPE, as a shell reports a command killed by it.
EXIT_OUTPUT_CLOSED = 141
