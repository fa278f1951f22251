"""The exceptions cpo raises on purpose: one family, rooted at :class:`Error`.

Every message is meant for a person: it names the file, parameter or resource, what was
expected and what arrived.
"""

from __future__ import annotations


class Error(Exception):
    """Base class of every error cpo raises on purpose (``cpo.Error``)."""


class InputError(Error, ValueError):
    """A file or a parameter is not what was expected."""


class DataUnavailableError(Error):
    """A data file is neither on disk nor downloadable (offline, or checksum mismatch)."""


class ResourceError(Error):
    """An estimate says the work would need more memory or time than allowed; nothing was
    allocated. The message gives the estimate and what to change."""


class SolverError(Error):
    """A solver package is missing or failed in a way that yields no result."""


class OutputError(Error):
    """A result could not be written where it was asked to go (the folder filled up or went
    away during the work); the message says where it was kept instead."""
