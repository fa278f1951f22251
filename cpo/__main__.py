import sys

from cpo.cli import program

sys.exit(program())
