"""HTTP layer only: routers, request/response schemas, dependencies, error handlers."""
