#!/usr/bin/env python3
"""Issue 14's HTTP conventions: `where` in every error body, 405 with Allow, ETag and
If-None-Match, Range on outputs, integer counts and typed settings in job views, and the spec
served by the daemon. Each test starts the real daemon on 127.0.0.1 (a free port, a temporary
data folder); each is one CTest test (`server.http_NAME`); run one by hand with
  python3 tests/server/test_http.py --pbgid build/server/pbgid --source . NAME"""
import hashlib
import json
import os
import re
import subprocess
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import scenes  # noqa: E402
from harness import check, log, main, scaled  # noqa: E402

TINY = {"surfel_count": 500, "bounces": 1, "direct_samples": 1}
TESTS = {}


def test(fn):
    TESTS[fn.__name__[5:]] = fn
    return fn


def upload_box(d):
    r = d.upload(scenes.box_glb())
    check(r.status in (200, 201), "upload: %r" % r)
    return r.json()["id"]


def error_of(r, status, code):
    check(r.status == status, "expected %d, got %r" % (status, r))
    e = r.json()["error"]
    check(e["code"] == code, "expected code %s, got %s" % (code, e))
    check(isinstance(e.get("where"), str) and e["where"], "no where: %s" % e)
    return e


@test
def test_errors(make, source):
    """Unknown routes and invalid JSON name a `where`; a known path with the wrong method is
    405 with the methods it has in Allow; a bodyless error has a where too."""
    d = make().start()
    check(error_of(d.get("/v1/nope"), 404, "not_found")["where"] == "path", "404 where")
    r = d.curl("/v1/jobs", method="POST", data="{bad", content_type="application/json")
    check(error_of(r, 400, "invalid_json")["where"] == "body", "invalid JSON where")
    r = d.curl("/v1/jobs", method="POST", data="[1, 2", content_type="application/json")
    check(error_of(r, 400, "invalid_json")["where"] == "body", "truncated JSON where")
    cases = [("DELETE", "/livez", "GET, HEAD"), ("DELETE", "/v1/jobs", "GET, HEAD, POST"),
             ("PUT", "/v1/scenes/" + "0" * 64, "GET, HEAD, DELETE"),
             ("GET", "/v1/jobs/" + "0" * 32 + "/cancel", "POST"),
             ("GET", "/v1/render", "POST"), ("POST", "/v1/cache", "GET, HEAD, DELETE")]
    for method, path, allow in cases:
        r = d.curl(path, method=method)
        e = error_of(r, 405, "method_not_allowed")
        check(e["where"] == "method", "405 where: %s" % e)
        check(r.header("allow") == allow, "%s %s: Allow %r, not %r" %
              (method, path, r.header("allow"), allow))
    # A served route is unchanged, and a path no route has stays 404.
    check(d.get("/livez").status == 200, "livez")
    check(d.curl("/v1/jobs/x/y/z", method="DELETE").status == 404, "routeless DELETE")
    r = d.get("/readyz")
    if r.status != 200:
        check(r.json()["error"].get("where"), "readyz error lacks where: %r" % r)


@test
def test_etag_range(make, source):
    """Scenes and outputs carry their content hash as ETag; If-None-Match with it answers 304
    with no body; Range on an output answers 206 with Content-Range and exactly those bytes,
    416 with `bytes */size` past the end; JSON routes ignore Range."""
    d = make().start()
    sid = upload_box(d)
    r = d.get("/v1/scenes/" + sid)
    check(r.status == 200 and r.header("etag") == '"%s"' % sid, "scene ETag: %r" % r)
    r = d.get("/v1/scenes/" + sid, headers=['If-None-Match: "x", "%s"' % sid])
    check(r.status == 304 and r.body == b"", "scene If-None-Match: %r" % r)
    r = d.get("/v1/scenes/" + sid, headers=['If-None-Match: "%s"' % ("0" * 64)])
    check(r.status == 200 and r.json()["id"] == sid, "other tag: %r" % r)
    r = d.curl("/v1/scenes/" + sid, method="HEAD")
    check(r.status == 200 and r.header("etag") == '"%s"' % sid, "HEAD ETag: %r" % r)

    j = d.submit(sid, width=16, height=16, settings=TINY, outputs=["png", "exr"])
    j = d.wait_job(j["id"])
    check(j["state"] == "completed", "job: %s" % j)
    url = "/v1/jobs/%s/output.exr" % j["id"]
    full = d.get(url)
    check(full.status == 200 and len(full.body) > 100, "output: %r" % full)
    etag = '"%s"' % hashlib.sha256(full.body).hexdigest()
    check(full.header("etag") == etag, "output ETag %r, body hash %s" % (full.header("etag"), etag))
    check(full.header("accept-ranges") == "bytes", "Accept-Ranges: %r" % full)
    r = d.get(url, headers=["If-None-Match: W/" + etag])
    check(r.status == 304 and r.body == b"", "output If-None-Match: %r" % r)
    check(d.get(url, headers=["If-None-Match: *"]).status == 304, "If-None-Match: *")
    n = len(full.body)
    for spec, first, last in (("10-19", 10, 19), ("0-0", 0, 0), ("%d-" % (n - 5), n - 5, n - 1),
                              ("-7", n - 7, n - 1), ("50-%d" % (n + 100), 50, n - 1)):
        r = d.get(url, headers=["Range: bytes=" + spec])
        check(r.status == 206, "Range %s: %r" % (spec, r))
        check(r.body == full.body[first:last + 1], "Range %s: wrong bytes" % spec)
        check(r.header("content-range") == "bytes %d-%d/%d" % (first, last, n),
              "Range %s: Content-Range %r" % (spec, r.header("content-range")))
    for spec in ("%d-" % n, "%d-%d" % (n + 10, n + 20)):
        r = d.get(url, headers=["Range: bytes=" + spec])
        check(r.status == 416, "Range %s: %r" % (spec, r))
        check(r.header("content-range") == "bytes */%d" % n, "416 Content-Range: %r" % r)
        check(b"\"where\":\"Range\"" in r.body, "416 where: %r" % r)
    r = d.get("/v1/jobs/" + j["id"], headers=["Range: bytes=0-9"])
    check(r.status == 200 and r.json()["id"] == j["id"], "JSON with Range: %r" % r)
    r = d.get("/v1/jobs/" + "0" * 32 + "/output.png", headers=["Range: bytes=0-3"])
    check(r.status == 404 and r.json()["error"]["code"] == "not_found", "404 with Range: %r" % r)


@test
def test_job_json(make, source):
    """Counts in a job's stats are JSON integers; the job's settings are a typed JSON object
    in the view of every route (POST /v1/jobs, GET /v1/jobs/ID, the list, /v1/render's job)."""
    d = make().start()
    sid = upload_box(d)
    posted = d.submit(sid, width=16, height=16, settings=TINY, outputs=["png"])
    j = d.wait_job(posted["id"])
    check(j["state"] == "completed", "job: %s" % j)
    raw = d.get("/v1/jobs/" + j["id"]).body.decode()
    counts = j["stats"]["counts"]
    check(counts, "no counts: %s" % j["stats"])
    # Whole counts are integers; only means (mean_clusters_splatted ...) stay fractional.
    for k, v in counts.items():
        check(isinstance(v, int) or v != int(v), "count %s is %r" % (k, v))
        if isinstance(v, int):
            check(re.search(r'"%s":%d[,}]' % (k, v), raw), "%s not an integer in the text" % k)
    check(isinstance(counts.get("surfels"), int) and counts["surfels"] > 0,
          "surfels count: %s" % counts)
    r = d.curl("/v1/render?width=8&height=8&bounces=0&direct_samples=1&surfel_count=500",
               method="POST", data=scenes.box_glb(), content_type="model/gltf-binary")
    check(r.status == 200, "render: %r" % r)
    rendered = d.job(r.header("x-pbgi-job"))
    listed = d.get("/v1/jobs").json()["jobs"]
    views = [posted, j, rendered] + listed
    for v in views:
        s = v["settings"]
        check(isinstance(s, dict), "settings not an object: %r" % s)
        check(isinstance(s["bounces"], int) and isinstance(s["direct_samples"], int),
              "settings not typed: %s" % s)
        check(isinstance(s["max_solid_angle"], float), "max_solid_angle: %s" % s)
    check(rendered["settings"]["bounces"] == 0 and j["settings"]["bounces"] == 1, "values")
    log("%d views, %d counts checked" % (len(views), len(counts)))


@test
def test_openapi_served(make, source):
    """GET /v1/openapi.yaml answers the spec compiled in, byte for byte the repository's."""
    d = make().start()
    r = d.get("/v1/openapi.yaml")
    check(r.status == 200, "openapi: %r" % r)
    with open(os.path.join(source, "api", "openapi.yaml"), "rb") as f:
        check(r.body == f.read(), "the served spec differs from api/openapi.yaml")
    check("yaml" in r.header("content-type", ""), "content type %r" % r.header("content-type"))
    check(r.header("etag", "").startswith('"'), "spec ETag: %r" % r.header("etag"))
    r2 = d.get("/v1/openapi.yaml", headers=["If-None-Match: " + r.header("etag")])
    check(r2.status == 304, "spec If-None-Match: %r" % r2)


@test
def test_jobs_cursor(make, source):
    """GET /v1/jobs pages with a `next` link (a cursor): following it lists every job once,
    newest first, with the state filter kept; the last page's next is null; a bad cursor is
    400 naming it."""
    d = make().start()
    sid = upload_box(d)
    ids = []
    for i in range(7):
        ids.append(d.submit(sid, width=8, height=8, priority=50,
                            settings={"bounces": 0, "direct_samples": 1, "surfel_count": 500},
                            outputs=["png"])["id"])
    for i in ids:
        check(d.wait_job(i)["state"] == "completed", "job %s" % i)
    for query, want in (("/v1/jobs?limit=3", ids), ("/v1/jobs?limit=2&state=completed", ids)):
        seen, pages, url = [], 0, query
        while url:
            r = d.get(url)
            check(r.status == 200, "%s: %r" % (url, r))
            body = r.json()
            seen += [j["id"] for j in body["jobs"]]
            pages += 1
            url = body["next"]
            check(url is None or "cursor=" in url, "next link: %r" % url)
            check(pages < 10, "paging does not end")
        check(seen == list(reversed(want)), "%s: listed %s, want %s" % (query, seen, want))
        log("%s: %d pages" % (query, pages))
    check(d.get("/v1/jobs?limit=7").json()["next"] is None, "a full single page has no next")
    r = d.get("/v1/jobs?cursor=abc")
    check(r.status == 400 and r.json()["error"]["where"] == "cursor", "bad cursor: %r" % r)

    # `pbgi jobs` follows the links too: every job once, newest first, in as many requests as
    # pages; --limit stops early.
    import harness
    check(harness.CLIENT, "no pbgi client given (--client)")
    server = ["--server", "http://127.0.0.1:%d" % d.port]

    def pbgi_jobs(*args):
        before = d.log().count("GET /v1/jobs -> ")
        r = subprocess.run([harness.CLIENT, "jobs"] + list(args) + server, capture_output=True,
                           text=True, timeout=scaled(60))
        check(r.returncode == 0, "pbgi jobs %s: %s" % (args, r.stderr))
        rows = [line.split()[0] for line in r.stdout.splitlines()[1:]]
        return rows, d.log().count("GET /v1/jobs -> ") - before

    for args, want, requests in ((("--page-size", "3"), ids[::-1], 3),
                                 (("--page-size", "2", "--limit", "5"), ids[::-1][:5], 3),
                                 (("--state", "completed", "--page-size", "7"), ids[::-1], 1),
                                 ((), ids[::-1], 1),
                                 (("--state", "queued",), [], 1)):
        rows, n = pbgi_jobs(*args)
        check(rows == want, "pbgi jobs %s listed %s, want %s" % (args, rows, want))
        check(n == requests, "pbgi jobs %s made %d requests, want %d" % (args, n, requests))
    log("pbgi jobs: 7 jobs over 3 pages of 3, 5 of them with --limit 5")


if __name__ == "__main__":
    main(TESTS)
