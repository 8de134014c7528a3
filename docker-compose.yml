# Production-shaped deployment: PostgreSQL, a one-shot migration step, the API, a Dask scheduler
# and two workers (topology: README.md, section Production). Secrets come from the environment
# (or an .env file beside this one), never from this file; `docker compose up` refuses to start
# without them:
#   GRIPDB_DB_PASSWORD  the PostgreSQL password of user gripdb (URL-safe characters: it is part
#                       of the database URL)
#   GRIPDB_API_KEYS     comma-separated write keys, >= 16 characters each
name: gripdb

x-database-url: &database-url
  GRIPDB_DATABASE_URL: postgresql+psycopg://gripdb:${GRIPDB_DB_PASSWORD:?set GRIPDB_DB_PASSWORD (the database password)}@postgres:5432/gripdb

services:
  postgres:
    image: postgres:16.6-bookworm
    environment:
      POSTGRES_USER: gripdb
      POSTGRES_PASSWORD: ${GRIPDB_DB_PASSWORD:?set GRIPDB_DB_PASSWORD (the database password)}
      POSTGRES_DB: gripdb
    volumes:
      - pgdata:/var/lib/postgresql/data
    healthcheck:
      test: ["CMD-SHELL", "pg_isready -U gripdb -d gripdb"]
      interval: 5s
      timeout: 3s
      retries: 20

  migrate:
    build: .
    command: ["gripdb", "db", "upgrade"]
    environment:
      <<: *database-url
    depends_on:
      postgres:
        condition: service_healthy
    restart: "no"

  # Dask's own protocol has no authentication: whoever reaches 8786 can run code on the workers,
  # so the scheduler port stays inside the compose network (never published) and the dashboard
  # is published on the host's loopback only
  dask-scheduler:
    build: .
    command: ["dask", "scheduler", "--host", "0.0.0.0", "--port", "8786", "--dashboard-address", ":8787"]
    ports:
      - "127.0.0.1:8787:8787"
    healthcheck:
      test: ["CMD-SHELL", "python -c \"import socket; socket.create_connection(('localhost', 8786), 2)\""]
      interval: 5s
      timeout: 3s
      retries: 20

  # the workers get their inputs from the API through the scheduler: no database, no keys
  dask-worker-1: &worker
    build: .
    command: ["dask", "worker", "tcp://dask-scheduler:8786", "--nworkers", "1", "--nthreads", "1",
              "--memory-limit", "4GiB"]
    depends_on:
      dask-scheduler:
        condition: service_healthy
    healthcheck:
      test: ["CMD-SHELL", "python -c \"import socket; socket.create_connection(('dask-scheduler', 8786), 2)\""]
      interval: 10s
      timeout: 3s
      retries: 10

  dask-worker-2: *worker

  api:
    build: .
    command: ["gripdb", "serve", "--host", "0.0.0.0", "--port", "8000"]
    environment:
      <<: *database-url
      GRIPDB_DASK_ADDRESS: tcp://dask-scheduler:8786
      GRIPDB_API_KEYS: ${GRIPDB_API_KEYS:?set GRIPDB_API_KEYS (comma-separated write keys, 16 characters or more)}
    ports:
      - "8000:8000"
    volumes:
      - gripdb-data:/data
    depends_on:
      migrate:
        condition: service_completed_successfully
      dask-scheduler:
        condition: service_healthy
    healthcheck:
      test: ["CMD-SHELL", "python -c \"import urllib.request; urllib.request.urlopen('http://localhost:8000/readyz', timeout=2)\""]
      interval: 10s
      timeout: 3s
      retries: 10

volumes:
  pgdata:
  gripdb-data:
