"""The store's identity (:class:`~db.models.StoreIdentityRow`), read from the database."""

from __future__ import annotations

from sqlalchemy import select

from db.errors import where
from db.models import StoreIdentityRow
from db.store import Store


def store_id(store: Store) -> str:
    """The store's random id (a UUID string), written once by migration 0004."""
    with store.session() as s:
        sid = s.scalar(select(StoreIdentityRow.store_id))
    if sid is None:  # the row is the migration's: a store without it was tampered with
        raise LookupError(f"the store at {where(store.url)} has no identity row (store_identity)")
    return sid
