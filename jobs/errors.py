"""Faults of the job machinery as clean errors (light: the CLI imports this at start)."""

from __future__ import annotations


class BrokerUnreachable(ConnectionError):
    """The broker cannot be reached; the message names it, the reason and the job."""


def broker_reason(exc: BaseException) -> str:
    """``connection refused`` from kombu's ``Error 111 connecting to H:P. Connection refused.``"""
    text = str(exc).strip().rstrip(".")
    last = text.rsplit(". ", 1)[-1].strip() or type(exc).__name__
    return last[:1].lower() + last[1:]
