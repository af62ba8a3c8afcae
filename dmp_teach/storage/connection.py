"""The name of the SQLite connection object before the backend was gathered into
:mod:`dmp_teach.storage.sqlite` (the storage tests inject faults through it)."""

from dmp_teach.storage.sqlite import LibraryConnection, SqliteConnection, shutil

__all__ = ["LibraryConnection", "SqliteConnection", "shutil"]
