"""The numeric core: arrays in, arrays out.

Nothing below this package may import FastAPI, Starlette or SQLAlchemy (checked by
``tests/test_architecture.py``), so the computation runs unchanged in the API process, a
Dask worker, the CLI or a notebook.
"""
