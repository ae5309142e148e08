"""``python -m dance_keypose``: the command line (:mod:`dance_keypose.cli`)."""

import os
import signal
import sys

from .cli import main

code = main()
for _signum in (signal.SIGINT, signal.SIGTERM):  # the work is done and reported: a late signal changes nothing
    signal.signal(_signum, signal.SIG_IGN)
bpy = sys.modules.get("bpy")
if bpy is not None and bpy.app.version < (5, 0, 0):
    # bpy 4.5 can hang for ever in its exit teardown after opening a file with a Python-expression
    # driver; the results and messages are written: leave as the batch workers do.
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)
sys.exit(code)
