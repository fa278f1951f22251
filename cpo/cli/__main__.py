"""``python -m cpo.cli``: the ``cpo`` program."""

import sys

from cpo.cli.main import program

sys.exit(program())
