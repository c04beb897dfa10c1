"""``python -m labkit``: the ``labkit`` command line (:func:`labkit.cli.main`)."""

import sys

try:
    from labkit.cli import main
except KeyboardInterrupt:  # Ctrl-C while Python is still starting up
    sys.stderr.write("labkit: interrupted\n")
    sys.exit(130)

if __name__ == "__main__":
    sys.exit(main())
