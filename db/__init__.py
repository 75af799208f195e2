"""The SQL store: every configuration of every part, keyed by lattice-invariant layouts.

One code path for SQLite (the embedded default) and PostgreSQL, chosen by a URL
(:mod:`fixvise.settings`). The public entry points are in :mod:`db.store` (open a store,
register parts and kits, runs, :func:`db.store.store_result`), :mod:`db.ingest`
(bulk, idempotent, per-chunk transactional ingest of configuration arrays),
:mod:`db.reads` (the read model: stored configurations as arrays with their row ids,
metrics, members, plans) and :mod:`db.queries` (typed read queries). ``db`` imports
``enumerator`` for :class:`~enumerator.model.Part`, :class:`~enumerator.model.Kit` and
:class:`~enumerator.keys.Canonical`, and :mod:`formats` for SPEC 8 dicts; neither
imports ``db``.
"""
