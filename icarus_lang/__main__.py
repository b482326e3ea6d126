"""``python -m icarus_lang``: the icarus command."""

from .cli import main

main(prog_name="icarus")
