"""The HTTP API of fixvise (FastAPI): submit parts and kits, trigger planning, read
fixtures, configurations, family plans and pictures, and a web viewer.

``create_app(ApiSettings.from_env())`` builds the application; settings are read once
from the environment by the caller (``fixvise serve``) and passed down.
"""
