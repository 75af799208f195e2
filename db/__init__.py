"""The SQL store: every configuration of every part, keyed by lattice-invariant layouts.

One code path for SQLite (the embedded default) and PostgreSQL, chosen by a URL
(:mod:`fixvise.settings`). The public entry points are in :mod:`db.store` (open a store,
register parts and kits, runs, :func:`db.store.store_result`), :mod:`db.ingest`
(bulk, idempotent, per-chunk transactional ingest) and :mod:`db.queries` (typed
read queries). ``db`` imports ``enumerator`` for :class:`~enumerator.model.Part` and
:class:`~enumerator.model.Kit`; ``enumerator`` never imports ``db``.
"""
