"""``python -m dance_keypose``: the command line (:mod:`dance_keypose.cli`), ended as the installed
``dance-keypose`` command ends (:func:`dance_keypose.cli.console`)."""

from .cli import console

console()
