"""Persisted records (pydantic) and the DMP library (SQLite)."""
