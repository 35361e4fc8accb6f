"""The documentation site builds strictly, and served on loopback every page, internal link and anchor
resolves; the generated reference covers every command, config field and preset."""

from __future__ import annotations

import dataclasses
import functools
import http.server
import os
import subprocess
import sys
import threading
import urllib.request
from html.parser import HTMLParser
from pathlib import Path
from urllib.parse import urldefrag, urljoin, urlparse

import doc_examples
import pytest

ROOT = doc_examples.ROOT


@pytest.fixture(scope="module")
def site(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("site")
    env = dict(os.environ, **doc_examples.MKDOCS_ENV)
    done = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(out)], cwd=ROOT,
                          env=env, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-4000:]
    return out


class _Page(HTMLParser):
    def __init__(self):
        super().__init__()
        self.ids: set[str] = set()
        self.links: list[str] = []

    def handle_starttag(self, tag, attrs):
        attrs = dict(attrs)
        if attrs.get("id"):
            self.ids.add(attrs["id"])
        if tag == "a" and attrs.get("name"):
            self.ids.add(attrs["name"])
        for key in ("href", "src"):
            if attrs.get(key) and not (tag == "link" and attrs.get("rel") in ("canonical",)):
                self.links.append(attrs[key])


@pytest.fixture(scope="module")
def served(site):
    handler = functools.partial(_QuietHandler, directory=str(site))
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)  # loopback only
    threading.Thread(target=server.serve_forever, daemon=True).start()
    yield f"http://127.0.0.1:{server.server_address[1]}/"
    server.shutdown()


class _QuietHandler(http.server.SimpleHTTPRequestHandler):
    def log_message(self, *args):
        pass


def crawl(base: str) -> tuple[dict[str, _Page], list[str]]:
    """Every page reachable from `base` by internal links, parsed, and the problems found."""
    pages: dict[str, _Page] = {}
    fetched: dict[str, int] = {}
    anchors: list[tuple[str, str, str]] = []
    todo = [base]
    while todo:
        url = todo.pop()
        if url in fetched:
            continue
        try:
            with urllib.request.urlopen(url, timeout=10) as response:
                fetched[url] = response.status
                body = response.read()
                is_html = response.headers.get_content_type() == "text/html"
        except OSError as e:
            fetched[url] = getattr(e, "code", 0)
            continue
        if not is_html:
            continue
        page = _Page()
        page.feed(body.decode())
        pages[url] = page
        for link in page.links:
            target, fragment = urldefrag(urljoin(url, link))
            if urlparse(target).netloc != urlparse(base).netloc:
                continue  # outside the site (none is fetched)
            if fragment:
                anchors.append((url, target, fragment))
            todo.append(target)
    problems = [f"{url}: HTTP {status}" for url, status in fetched.items() if status != 200]
    problems += [f"{src} links to {target}#{frag}, which has no such anchor" for src, target, frag in anchors
                 if target in pages and frag not in pages[target].ids]
    return pages, problems


def test_every_page_link_and_anchor_resolves_on_the_served_site(site, served):
    pages, problems = crawl(served)
    assert not problems, "\n".join(problems[:20])
    built = {p.parent.relative_to(site).as_posix() for p in site.rglob("index.html")}
    reached = {urlparse(u).path.strip("/") or "." for u in pages}
    assert built - {"search"} <= reached | {"."}, f"pages no link reaches: {sorted(built - reached)}"
    assert len(built) >= 28  # the nav of mkdocs.yml, the home page and 404 aside


def test_the_crawler_reports_a_broken_link_and_a_missing_anchor(tmp_path):
    (tmp_path / "index.html").write_text('<a href="a.html#nope">a</a> <a href="gone.html">b</a>')
    (tmp_path / "a.html").write_text('<h1 id="yes">A</h1>')
    handler = functools.partial(_QuietHandler, directory=str(tmp_path))
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    try:
        _, problems = crawl(f"http://127.0.0.1:{server.server_address[1]}/")
    finally:
        server.shutdown()
    assert any("gone.html: HTTP 404" in p for p in problems) and any("#nope" in p for p in problems)


def test_the_generated_reference_covers_every_command_field_and_preset(site):
    from gymlab import agents
    from gymlab.configs import presets

    cli = (site / "reference" / "cli" / "index.html").read_text()
    for command in ("train", "sweep", "evaluate", "render", "presets", "reproduce", "plot", "report", "validate",
                    "faithfulness", "export", "fingerprint"):
        assert f"gymlab {command}" in cli and f"Usage: gymlab {command}" in cli
    assert "--halving ETA" in cli and "--rank-by" in cli
    config = (site / "reference" / "config" / "index.html").read_text()
    for algo in agents.ALGORITHMS:
        for f in dataclasses.fields(agents.get(algo).Config):
            assert f"<code>{f.name}</code>" in config, f.name
    assert config.count("<td>traced</td>") == sum(
        len(agents.core.fields.traced_fields(agents.get(a).Config)) for a in agents.ALGORITHMS)
    listed = (site / "reference" / "presets" / "index.html").read_text()
    for row in presets.list_presets():
        assert f"{row['algo']} {row['env']} <code>{row['preset']}</code>" in listed
    api = (site / "reference" / "python-api" / "index.html").read_text()
    for name in ("gymlab.workflows.api.train", "gymlab.workflows.api.sweep", "gymlab.workflows.api.Results.curves",
                 "gymlab.workflows.api.Results.plot", "gymlab.store.results.load_params", "gymlab.envs.registry.make"):
        assert f'id="{name}"' in api
    for internal in ("gymlab.store.results.load_all", "gymlab.errors.first_line",
                     "gymlab.envs.registry.register_on_import"):
        assert f'id="{internal}"' not in api  # the reference shows the public API only


def test_the_api_check_finds_a_public_name_without_docstring(tmp_path, monkeypatch):
    gen = doc_examples.reference_script()
    assert gen["undocumented"]() == []
    (tmp_path / "half_documented.py").write_text('def good():\n    """Yes."""\n\n\ndef bad():\n    pass\n')
    monkeypatch.syspath_prepend(str(tmp_path))
    assert gen["undocumented"](("half_documented",)) == ["half_documented.bad"]


@pytest.mark.slow
def test_mkdocs_serve_previews_the_site_on_loopback():
    import socket
    import time

    with socket.socket() as probe:  # a free loopback port
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    env = dict(os.environ, **doc_examples.MKDOCS_ENV)
    server = subprocess.Popen([sys.executable, "-m", "mkdocs", "serve", "--dev-addr", f"127.0.0.1:{port}",
                               "--no-livereload"], cwd=ROOT, env=env, stdout=subprocess.DEVNULL,
                              stderr=subprocess.PIPE, text=True)
    try:
        deadline, page = time.monotonic() + 180, None
        while page is None and time.monotonic() < deadline and server.poll() is None:
            try:
                with urllib.request.urlopen(f"http://127.0.0.1:{port}/reference/config/", timeout=5) as response:
                    page = response.read().decode()
            except OSError:
                time.sleep(1)
        assert page is not None, f"mkdocs serve did not serve: {server.poll()}"
        assert "Config fields" in page and "<code>lr_policy</code>" in page
    finally:
        server.terminate()
        server.wait(timeout=30)
