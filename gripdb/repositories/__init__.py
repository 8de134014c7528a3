"""Queries used by the engineering services (the CRUD path lives in ``gripdb.catalog``)."""
