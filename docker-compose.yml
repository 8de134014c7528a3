# Production-shaped deployment: PostgreSQL, a one-shot migration step, the API, a Dask scheduler
# and two workers. Set GRIPDB_API_KEYS (comma-separated, >= 16 characters each) before `docker compose up`.
name: gripdb

x-gripdb-env: &gripdb-env
  GRIPDB_DATABASE_URL: postgresql+psycopg://gripdb:gripdb@postgres:5432/gripdb
  GRIPDB_DASK_ADDRESS: tcp://dask-scheduler:8786
  GRIPDB_DATA_DIR: /data
  GRIPDB_API_KEYS: ${GRIPDB_API_KEYS:?set GRIPDB_API_KEYS}

services:
  postgres:
    image: postgres:16
    environment:
      POSTGRES_USER: gripdb
      POSTGRES_PASSWORD: gripdb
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
    environment: *gripdb-env
    depends_on:
      postgres:
        condition: service_healthy
    restart: "no"

  dask-scheduler:
    build: .
    command: ["dask", "scheduler", "--host", "0.0.0.0", "--port", "8786", "--dashboard-address", ":8787"]
    ports:
      - "8787:8787"
    healthcheck:
      test: ["CMD-SHELL", "python -c \"import socket; socket.create_connection(('localhost', 8786), 2)\""]
      interval: 5s
      timeout: 3s
      retries: 20

  dask-worker-1: &worker
    build: .
    command: ["dask", "worker", "tcp://dask-scheduler:8786", "--nworkers", "1", "--nthreads", "1",
              "--memory-limit", "4GiB"]
    environment: *gripdb-env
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
    environment: *gripdb-env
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
