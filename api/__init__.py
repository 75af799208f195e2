"""The HTTP API of fixvise (FastAPI): submit parts and kits, trigger planning, read
fixtures, configurations, family plans and pictures, and a web viewer.

``create_app(load_settings())`` builds the application (:mod:`fixvise.settings`: read
once from the environment by the caller, ``fixvise serve``, and passed down).
"""
