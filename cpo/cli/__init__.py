"""The ``cpo`` command line, a thin layer over the Python API (:mod:`cpo.api`): the parser
(:mod:`.parser`), the flags of 0.2 (:mod:`.legacy`), the entry point and Ctrl-C
(:mod:`.main`, :mod:`.interrupt`), one module per command group (:mod:`.source`,
:mod:`.solve`, :mod:`.results`, :mod:`.bench`, :mod:`.listings`, :mod:`.clouds`), what they
write (:mod:`.outputs`) and print (:mod:`.report`). Makefile targets are thin wrappers
around it. Importing this package loads only the parser: a command's module (and with it
numpy, the solvers and every layer) loads when the command runs."""

from __future__ import annotations

from .main import main, program
from .parser import build_parser

__all__ = ["build_parser", "main", "program"]
