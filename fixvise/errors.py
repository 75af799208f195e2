"""The errors a user sees, for every layer: one module, importing nothing of the project.

Each is raised where the fault is found and caught only at the edges: the command line
turns them into one line on stderr and its exit status (``fixvise --help`` lists them:
2 for :class:`InputError` and :class:`BrokerUnreachable`, 3 for
:class:`DatabaseUnreachable`), the API into an HTTP status. :class:`StoreError` is the
base of everything the store refuses; commands report it as bad input.
"""

from __future__ import annotations


class InputError(ValueError):
    """Bad input; the message says what is wrong and where."""


class WorkLimitError(InputError):
    """The estimated enumeration work is above the limit (the message says why)."""


class SettingsError(InputError):
    """A setting (environment variable) has a value that cannot be used; the message
    names it."""


class StoreError(RuntimeError):
    """The store cannot do what was asked (the message says why)."""


class IngestError(StoreError, ValueError):
    """A configuration that cannot be stored; nothing of its chunk was stored."""


class StoreURLError(StoreError, ValueError):
    """A database URL the store cannot use."""


class NotMigratedError(StoreError):
    """The database is not at the migrations' head revision."""


class DatabaseUnreachable(ConnectionError):
    """The database cannot be reached; the message names it and the reason.

    A :class:`ConnectionError`, so retrying runners (Celery) treat it as transient.
    """


class BrokerUnreachable(ConnectionError):
    """The broker cannot be reached; the message names it, the reason and the job."""
