# gripdb service image (API, migration step and Dask workers share it)
FROM python:3.11-slim
WORKDIR /app
COPY pyproject.toml README.md alembic.ini ./
COPY gripdb ./gripdb
COPY service ./service
COPY migrations ./migrations
RUN pip install --no-cache-dir -e .
ENV GRIPDB_DATA_DIR=/data
EXPOSE 8000
CMD ["gripdb", "serve", "--host", "0.0.0.0", "--port", "8000"]
