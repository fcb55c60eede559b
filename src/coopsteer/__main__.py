"""``python -m coopsteer``: the command line, as the ``coopsteer`` script runs it."""

from coopsteer.cli import app

app(prog_name="coopsteer")
