"""The icarus command, run from a checkout (``python cli.py``, ``import cli``): it lives in ``icarus_lang.cli``."""

from icarus_lang.cli import main

if __name__ == "__main__":
    main()
