"""The configurator's routes (service/routers/page.py): ``/`` and ``/static/{path}`` serve the
package's page files with the right media types, gzip-encoded (no ETag: an answer with one is never
compressed, service/compression.py), revalidated by Last-Modified, and nothing outside
service/static."""

from __future__ import annotations

import pytest

from service.routers.page import STATIC_DIR

pytestmark = pytest.mark.one_backend


def test_the_page_and_its_modules(client):
    page = client.get("/")
    assert page.status_code == 200 and page.headers["content-type"] == "text/html; charset=utf-8"
    assert '<script type="importmap">' in page.text and "/static/js/app.js" in page.text
    assert "etag" not in page.headers and page.headers["cache-control"] == "no-cache"
    module = client.get("/static/js/app.js")
    assert module.headers["content-type"] == "text/javascript; charset=utf-8"
    assert module.text == (STATIC_DIR / "js" / "app.js").read_text()
    assert client.get("/static/style.css").headers["content-type"] == "text/css; charset=utf-8"


def test_three_js_goes_out_gzipped_and_is_revalidated(client):
    path = "/static/vendor/three/build/three.core.js"
    response = client.get(path, headers={"Accept-Encoding": "gzip"})
    assert response.status_code == 200 and response.headers["content-encoding"] == "gzip"
    assert response.content == (STATIC_DIR / "vendor/three/build/three.core.js").read_bytes()   # httpx decodes
    again = client.get(path, headers={"If-Modified-Since": response.headers["last-modified"]})
    assert again.status_code == 304 and again.content == b""
    older = client.get(path, headers={"If-Modified-Since": "Mon, 01 Jan 1990 00:00:00 GMT"})
    assert older.status_code == 200
    assert client.get(path, headers={"If-Modified-Since": "not a date"}).status_code == 200


@pytest.mark.parametrize("path", ["/static/../pyproject.toml", "/static/%2e%2e/policy.py", "/static/js",
                                  "/static/nothing.js", "/static/..%2fapp.py"])
def test_nothing_outside_the_static_files(client, path):
    response = client.get(path)
    assert response.status_code == 404
    assert response.headers["content-type"] == "application/problem+json"
