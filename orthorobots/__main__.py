"""``python -m orthorobots``: the command line (:mod:`orthorobots.cli`)."""

from orthorobots.cli import main

if __name__ == "__main__":
    raise SystemExit(main())
