# gripdb service image (API, migration step and Dask workers share it)
FROM python:3.11.7-slim-bookworm

# an unprivileged user: the processes write only the data directory
RUN useradd --system --uid 10001 --user-group --home-dir /app --shell /usr/sbin/nologin gripdb \
    && mkdir -p /data && chown gripdb:gripdb /data

WORKDIR /app
# every dependency at the version the tests passed with (constraints.txt, pip freeze without gripdb)
COPY constraints.txt pyproject.toml README.md alembic.ini ./
COPY gripdb ./gripdb
COPY service ./service
COPY migrations ./migrations
# a regular (not editable) install into site-packages; the build's leftovers go
RUN pip install --no-cache-dir --constraint constraints.txt . \
    && rm -rf build gripdb.egg-info

# the installed package finds its migrations here (gripdb/migrate.py); matplotlib (reports) may
# not write the home directory
ENV GRIPDB_DATA_DIR=/data \
    GRIPDB_MIGRATIONS_DIR=/app/migrations \
    PYTHONDONTWRITEBYTECODE=1 \
    MPLCONFIGDIR=/tmp/matplotlib
USER gripdb
EXPOSE 8000
CMD ["gripdb", "serve", "--host", "0.0.0.0", "--port", "8000"]
