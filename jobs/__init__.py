"""Jobs (issue 7): PLM drops, DXF import, the planning pipeline, the local runner and Celery.

Nothing in :mod:`enumerator` or :mod:`ranking` imports from here.
"""
