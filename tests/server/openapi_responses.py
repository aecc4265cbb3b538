#!/usr/bin/env python3
"""Real responses of the real rt-server against its OpenAPI document.

  openapi_responses.py --server build/bin/rt-server --examples server/examples
                       --web server/web --work DIR [--document FILE]

Starts rt-server on an ephemeral loopback port (with a bearer token and a
render hold, like tests/server/server_process.h and RenderHold), fetches the
document it serves (/v1/openapi.json; --document replaces it, to prove the
check fails on a document that disagrees), then sends requests to EVERY
operation of the document and checks each response:

  - its status code is one the operation lists (or "default");
  - its Content-Type is one of that response's media types;
  - a JSON body (application/json, application/problem+json, */*+json)
    validates against the media type's schema, $refs resolved in the whole
    document (python3-jsonschema, draft 2020-12, formats checked);
  - an event stream's events validate against the schema $defs of their
    event name, when the document names them;
  - a body without a JSON schema: the content type, and the image magic of
    PNG/PPM/PFM bodies;
  - documented headers that are present validate against their schemas
    (integers parsed), and required ones are present.

Fails if any operation of the document was not exercised, and lists the
(operation, status) pairs seen.
"""

import argparse
import base64
import json
import os
import signal
import subprocess
import sys
import time
import urllib.error
import urllib.request

try:
    import jsonschema
    from jsonschema import Draft202012Validator
except ImportError:  # pragma: no cover
    sys.exit("openapi_responses.py needs python3-jsonschema (apt-get install python3-jsonschema)")
try:  # jsonschema >= 4.18
    from referencing import Registry
    from referencing.jsonschema import DRAFT202012
except ImportError:  # Debian's 4.10: RefResolver
    Registry = None
FORMAT_CHECKER = getattr(Draft202012Validator, "FORMAT_CHECKER", None) or jsonschema.draft202012_format_checker

TOKEN = "openapi-responses-token"
DOC_URI = "https://rt.invalid/openapi.json"  # the document's base URI while validating
METHODS = ["get", "put", "post", "delete", "patch", "head", "options", "trace"]
FAILURES = []
SEEN = {}  # (path template, method) -> set of statuses


def fail(what):
    FAILURES.append(what)
    print("FAIL:", what, file=sys.stderr)


def pointer_escape(s):
    return s.replace("~", "~0").replace("/", "~1")


class Response:
    def __init__(self, status, headers, body):
        self.status = status
        self.headers = {k.lower(): v for k, v in headers.items()}
        self.body = body

    def json(self):
        return json.loads(self.body)


class Checker:
    def __init__(self, doc):
        self.doc = doc
        if Registry is not None:
            self.registry = Registry().with_resource(DOC_URI, DRAFT202012.create_resource(doc))
        else:
            # RefResolver takes every object with an "$id" member for a schema
            # with an id, and the paths hold a schema whose properties name
            # "$id" (GET /v1/scene.schema.json): it gets the components only
            # (as tests/api/validate_openapi.py), and the schema itself.
            self.registry = None
            self.resolver = jsonschema.RefResolver("", {"components": doc["components"]})

    def node(self, pointer):
        n = self.doc
        for part in pointer.split("/")[1:]:
            part = part.replace("~1", "/").replace("~0", "~")
            n = n[int(part)] if isinstance(n, list) else n[part]
        return n

    def deref(self, pointer):
        """(pointer, node) after following $refs."""
        n = self.node(pointer)
        for _ in range(16):
            if not (isinstance(n, dict) and "$ref" in n):
                break
            pointer = n["$ref"][1:]
            n = self.node(pointer)
        return pointer, n

    def validate(self, schema_pointer, instance, what):
        if self.registry is not None:
            v = Draft202012Validator({"$ref": DOC_URI + "#" + schema_pointer}, registry=self.registry,
                                     format_checker=FORMAT_CHECKER)
        else:
            v = Draft202012Validator(self.node(schema_pointer), resolver=self.resolver, format_checker=FORMAT_CHECKER)
        errors = sorted(v.iter_errors(instance), key=lambda e: list(e.absolute_path))
        for e in errors[:5]:
            fail("%s: body%s: %s" % (what, "".join("[%r]" % p for p in e.absolute_path), e.message[:300]))
        return not errors

    def check(self, template, method, r):
        what = "%s %s -> %d" % (method.upper(), template, r.status)
        op_ptr = "/paths/" + pointer_escape(template) + "/" + method
        try:
            op = self.node(op_ptr)
        except KeyError:
            fail("%s: the document has no such operation" % what)
            return
        SEEN.setdefault((template, method), set()).add(r.status)
        responses = op.get("responses", {})
        code = str(r.status)
        key = code if code in responses else (code[0] + "XX" if code[0] + "XX" in responses else "default")
        if key not in responses:
            fail("%s: status not in the document (%s)" % (what, ", ".join(sorted(responses))))
            return
        resp_ptr, resp = self.deref(op_ptr + "/responses/" + pointer_escape(key))
        self.check_headers(resp_ptr, resp, r, what)
        content = resp.get("content")
        if not content:
            if r.body:
                fail("%s: a body (%d bytes) where the document has none" % (what, len(r.body)))
            return
        ctype = r.headers.get("content-type", "")
        media = match_media(ctype, content.keys())
        if media is None:
            fail("%s: Content-Type %r is not one of %s" % (what, ctype, sorted(content)))
            return
        media_ptr = resp_ptr + "/content/" + pointer_escape(media)
        mt = content[media]
        base = media.split(";")[0].strip()
        if "schema" in mt and (base.endswith("/json") or base.endswith("+json")):
            try:
                body = json.loads(r.body)
            except ValueError as e:
                fail("%s: not JSON: %s" % (what, e))
                return
            self.validate(media_ptr + "/schema", body, what)
        elif base == "text/event-stream":
            defs = mt.get("schema", {}).get("$defs", {})
            for event, data in parse_sse(r.body.decode("utf-8", "replace")):
                if event in defs:
                    try:
                        body = json.loads(data)
                    except ValueError as e:
                        fail("%s: event %s: not JSON: %s" % (what, event, e))
                        continue
                    self.validate(media_ptr + "/schema/$defs/" + pointer_escape(event), body,
                                  what + " event " + event)
        else:
            magic = {"image/png": b"\x89PNG\r\n\x1a\n", "image/x-portable-pixmap": b"P6",
                     "image/x-portable-floatmap": b"PF"}.get(base)
            if magic and r.status == 200 and not r.body.startswith(magic):
                fail("%s: a %s body that does not start with %r" % (what, base, magic))

    def check_headers(self, resp_ptr, resp, r, what):
        for name in resp.get("headers", {}):
            h_ptr, h = self.deref(resp_ptr + "/headers/" + pointer_escape(name))
            value = r.headers.get(name.lower())
            if value is None:
                if h.get("required"):
                    fail("%s: required header %s missing" % (what, name))
                continue
            if "schema" not in h:
                continue
            s_ptr, s = self.deref(h_ptr + "/schema")
            instance = value
            if s.get("type") == "integer" or s.get("type") == ["integer"]:
                try:
                    instance = int(value)
                except ValueError:
                    fail("%s: header %s = %r is not an integer" % (what, name, value))
                    continue
            self.validate(s_ptr, instance, what + " header " + name)


def match_media(ctype, keys):
    """The document's media type the Content-Type is (parameters the key names must match)."""
    got = [p.strip().lower() for p in ctype.split(";")]
    for k in keys:
        want = [p.strip().lower() for p in k.split(";")]
        if want[0] == got[0] and all(p in got[1:] for p in want[1:]):
            return k
    for k in keys:  # a range: image/*, */*
        want = k.split(";")[0].strip().lower()
        if want == "*/*" or (want.endswith("/*") and got[0].startswith(want[:-1])):
            return k
    return None


def parse_sse(text):
    events, event, data = [], "message", []
    for line in text.split("\n"):
        line = line.rstrip("\r")
        if not line:
            if data:
                events.append((event, "\n".join(data)))
            event, data = "message", []
        elif line.startswith(":"):
            continue
        elif line.startswith("event:"):
            event = line[6:].strip()
        elif line.startswith("data:"):
            data.append(line[5:].lstrip())
    if data:
        events.append((event, "\n".join(data)))
    return events


class Client:
    def __init__(self, port):
        self.base = "http://127.0.0.1:%d" % port

    def request(self, method, path, body=None, ctype=None, headers=None, auth=True, timeout=60):
        h = dict(headers or {})
        if auth:
            h["Authorization"] = "Bearer " + TOKEN
        if ctype:
            h["Content-Type"] = ctype
        if isinstance(body, str):
            body = body.encode()
        req = urllib.request.Request(self.base + path, data=body, method=method, headers=h)
        try:
            with urllib.request.urlopen(req, timeout=timeout) as resp:
                return Response(resp.status, dict(resp.headers), resp.read())
        except urllib.error.HTTPError as e:
            return Response(e.code, dict(e.headers), e.read())


def small_scene(w=16, h=12, samples=None, path=False):
    s = ["DIMENSIONS %d %d" % (w, h), "BG_COLOR 0.1 0.2 0.3"]
    if path:
        s += ["RAY_DEPTH 4", "SAMPLES %d" % (samples or 4)]
    else:
        s += ["RAY_DEPTH 3", "AMBIENT_LIGHT 0.2 0.2 0.2"]
    s += ["CAMERA_POSITION 0 0 -5", "CAMERA_RIGHT 1 0 0", "CAMERA_UP 0 1 0", "CAMERA_FORWARD 0 0 1",
          "CAMERA_FOV_X 0.8", "", "NEW_PRIMITIVE", "ELLIPSOID 1 1 1", "POSITION 0 0 0", "COLOR 0.8 0.5 0.2"]
    if path:
        s += ["EMISSION 1 1 1"]
    else:
        s += ["", "NEW_LIGHT", "LIGHT_INTENSITY 1 1 1", "LIGHT_DIRECTION 0 -1 1"]
    return "\n".join(s) + "\n"


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--server", required=True)
    ap.add_argument("--examples", required=True)
    ap.add_argument("--web", required=True)
    ap.add_argument("--work", required=True)
    ap.add_argument("--document", help="check against this document rather than the served one")
    a = ap.parse_args()
    os.makedirs(a.work, exist_ok=True)
    hold = os.path.join(a.work, "hold")
    if os.path.exists(hold):
        os.remove(hold)
    log = open(os.path.join(a.work, "server.log"), "wb")
    proc = subprocess.Popen([a.server, "--host", "127.0.0.1", "--port", "0", "--examples-dir", a.examples,
                             "--web-dir", a.web, "--token", TOKEN, "--hold-renders-while", hold,
                             "--max-width", "256", "--queue-capacity", "2", "--render-workers", "1",
                             "--max-body-bytes", str(1 << 20)],
                            stdout=subprocess.PIPE, stderr=log)
    try:
        line = proc.stdout.readline().decode()
        if "listening on" not in line:
            sys.exit("rt-server did not start: %r" % line)
        run(Client(int(line.rsplit(":", 1)[1])), a, hold)
    finally:
        if os.path.exists(hold):
            os.remove(hold)
        proc.send_signal(signal.SIGTERM)
        try:
            proc.wait(timeout=20)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def run(c, a, hold):
    served = c.request("GET", "/v1/openapi.json")
    if served.status != 200:
        sys.exit("GET /v1/openapi.json: %d" % served.status)
    doc = json.load(open(a.document)) if a.document else served.json()
    k = Checker(doc)

    def call(template, method, path, expect=None, **kw):
        r = c.request(method.upper(), path, **kw)
        k.check(template, method, r)
        if expect is not None and r.status != expect:
            fail("%s %s: status %d, the test expected %d: %s" % (method.upper(), path, r.status, expect,
                                                                 r.body[:300]))
        return r

    def wait_job(jid, state="succeeded"):
        deadline = time.time() + 120
        while time.time() < deadline:
            r = c.request("GET", "/v1/jobs/" + jid)
            if r.status == 200 and r.json().get("state") in (state, "failed", "cancelled"):
                return r.json()
            time.sleep(0.05)
        fail("job %s did not reach %s" % (jid, state))
        return {}

    k.check("/v1/openapi.json", "get", served)

    # Open routes, the frontend, problems, 401 and 405.
    call("/", "get", "/", 200, auth=False)
    call("/healthz", "get", "/healthz", 200, auth=False)
    call("/readyz", "get", "/readyz", 200, auth=False)
    call("/metrics", "get", "/metrics", 200, auth=False)
    r = c.request("DELETE", "/healthz", auth=False)
    k.check("/healthz", "get", r)  # the path's 405, listed under its one operation
    if r.status != 405:
        fail("DELETE /healthz: %d, expected 405" % r.status)
    call("/v1/openapi.json", "get", "/v1/openapi.json", 401, auth=False)
    call("/v1/scene.schema.json", "get", "/v1/scene.schema.json", 200)
    call("/problems/{type}", "get", "/problems/invalid-scene", 200, auth=False)
    call("/problems/{type}", "get", "/problems/no-such-problem", 404, auth=False)

    # Examples.
    ex = call("/v1/examples", "get", "/v1/examples", 200)
    names = [e.get("name") for e in ex.json().get("examples", ex.json() if isinstance(ex.json(), list) else [])] \
        if ex.status == 200 else []
    for n in names:
        call("/v1/examples/{name}", "get", "/v1/examples/" + n, 200)
    call("/v1/examples/{name}", "get", "/v1/examples/no-such-example", 404)

    # Random scenes.
    call("/v1/scenes/random", "get", "/v1/scenes/random?homework=2&seed=7", 200)
    call("/v1/scenes/random", "get", "/v1/scenes/random?homework=99&seed=7", 400)

    # Jobs: a Whitted job and a path-traced one (its variance image), and a
    # held one for the not-ready answers.
    w = call("/v1/jobs", "post", "/v1/jobs", 202, body=small_scene(), ctype="text/plain")
    p = call("/v1/jobs", "post", "/v1/jobs", 202, body=small_scene(path=True, samples=4), ctype="text/plain")
    wid, pid = w.json()["id"], p.json()["id"]
    wait_job(wid)
    wait_job(pid)
    call("/v1/jobs", "post", "/v1/jobs", 400, body="DIMENSIONS 4\n", ctype="text/plain")
    call("/v1/jobs", "post", "/v1/jobs", 413, body=small_scene(w=1024), ctype="text/plain")
    call("/v1/jobs", "post", "/v1/jobs", 415, body=small_scene(), ctype="image/gif")
    call("/v1/jobs", "post", "/v1/jobs", 401, body=small_scene(), ctype="text/plain", auth=False)
    call("/v1/jobs", "post", "/v1/jobs", 413, body="#" * (2 << 20), ctype="text/plain")

    call("/v1/jobs", "get", "/v1/jobs", 200)
    call("/v1/jobs", "get", "/v1/jobs?limit=2", 200)
    call("/v1/jobs", "get", "/v1/jobs?state=nonsense", 400)
    for jid in (wid, pid):
        call("/v1/jobs/{id}", "get", "/v1/jobs/" + jid, 200)
        call("/v1/jobs/{id}/events", "get", "/v1/jobs/%s/events" % jid, 200)
        for img in ("image.png", "image.ppm", "image.pfm", "image.f32", "thumb.png", "preview.png"):
            r = call("/v1/jobs/{id}/" + img, "get", "/v1/jobs/%s/%s" % (jid, img), 200)
            etag = r.headers.get("etag")
            if etag and img != "preview.png":
                call("/v1/jobs/{id}/" + img, "get", "/v1/jobs/%s/%s" % (jid, img), 304,
                     headers={"If-None-Match": etag})
            elif etag:
                call("/v1/jobs/{id}/" + img, "get", "/v1/jobs/%s/%s" % (jid, img), None,
                     headers={"If-None-Match": etag})
        call("/v1/jobs/{id}/image.png", "get", "/v1/jobs/%s/image.png" % jid, 206, headers={"Range": "bytes=0-9"})
        call("/v1/jobs/{id}/image.pfm", "get", "/v1/jobs/%s/image.pfm" % jid, 416,
             headers={"Range": "bytes=99999999-"})
    call("/v1/jobs/{id}/image.var.pfm", "get", "/v1/jobs/%s/image.var.pfm" % pid, 200)
    call("/v1/jobs/{id}/image.var.pfm", "get", "/v1/jobs/%s/image.var.pfm" % wid, None)
    call("/v1/jobs/{id}", "get", "/v1/jobs/nope", 404)
    call("/v1/jobs/{id}/image.png", "get", "/v1/jobs/nope/image.png", 404)

    # Compare, diff and FLIP images.
    png = c.request("GET", "/v1/jobs/%s/image.png" % wid).body
    call("/v1/jobs/{id}/diff.png", "get", "/v1/jobs/%s/diff.png" % wid, 404)
    call("/v1/jobs/{id}/compare", "post", "/v1/jobs/%s/compare" % wid, 200, body=png, ctype="image/png")
    call("/v1/jobs/{id}/diff.png", "get", "/v1/jobs/%s/diff.png" % wid, 200)
    call("/v1/jobs/{id}/flip.png", "get", "/v1/jobs/%s/flip.png" % wid, 200)
    call("/v1/jobs/{id}/compare", "post", "/v1/jobs/%s/compare" % wid, 400, body=b"not an image", ctype="image/png")
    call("/v1/jobs/{id}/compare", "post", "/v1/jobs/%s/compare" % wid, 415, body=png, ctype="text/plain")
    small = c.request("POST", "/v1/render", body=small_scene(w=8, h=6), ctype="text/plain").body
    call("/v1/jobs/{id}/compare", "post", "/v1/jobs/%s/compare" % wid, 422, body=small, ctype="image/png")
    call("/v1/jobs/{id}/compare", "post", "/v1/jobs/nope/compare", 404, body=png, ctype="image/png")

    # The synchronous render: each format, and its 202 when it outlasts its wait.
    for fmt in ("png", "ppm", "pfm", "f32"):
        call("/v1/render", "post", "/v1/render?format=" + fmt, 200, body=small_scene(), ctype="text/plain")
    call("/v1/render", "post", "/v1/render", 400, body="NOT_A_COMMAND\n", ctype="text/plain")
    call("/v1/render", "post", "/v1/render", 415, body=small_scene(), ctype="image/gif")

    # Held renders: not ready (409), the synchronous render's 202, the queue full (429) and a cancel (DELETE).
    open(hold, "w").write("0\n")
    h = call("/v1/jobs", "post", "/v1/jobs", 202, body=small_scene(w=20), ctype="text/plain")
    hid = h.json()["id"]
    call("/v1/render", "post", "/v1/render?timeout_ms=50", 202, body=small_scene(w=21), ctype="text/plain")
    for img in ("image.png", "preview.png", "thumb.png"):
        call("/v1/jobs/{id}/" + img, "get", "/v1/jobs/%s/%s" % (hid, img), 409)
    call("/v1/jobs/{id}/compare", "post", "/v1/jobs/%s/compare" % hid, 409, body=png, ctype="image/png")
    for i in range(4):
        r = call("/v1/jobs", "post", "/v1/jobs", None, body=small_scene(w=22 + i), ctype="text/plain")
        if r.status == 429:
            break
    else:
        fail("the queue never answered 429")
    call("/v1/jobs/{id}", "delete", "/v1/jobs/" + hid, 200)
    call("/v1/jobs/{id}", "delete", "/v1/jobs/nope", 404)
    os.remove(hold)

    # Gradings: JSON with a random case and a scene case, then its images and events.
    scene = small_scene()
    cand = base64.b64encode(c.request("POST", "/v1/render", body=scene, ctype="text/plain").body).decode()
    g = call("/v1/gradings", "post", "/v1/gradings", 202, ctype="application/json",
             body=json.dumps({"cases": [{"scene": scene, "image": cand}], "policy": {"max_flip": 0.5}}))
    gid = g.json()["id"]
    deadline = time.time() + 120
    while time.time() < deadline:
        gr = call("/v1/gradings/{id}", "get", "/v1/gradings/" + gid, 200)
        if gr.status != 200 or gr.json().get("state") == "succeeded":
            break
        time.sleep(0.05)
    call("/v1/gradings/{id}/events", "get", "/v1/gradings/%s/events" % gid, 200)
    for img in ("diff.png", "flip.png", "candidate.png"):
        call("/v1/gradings/{id}/cases/{index}/" + img, "get", "/v1/gradings/%s/cases/0/%s" % (gid, img), 200)
        call("/v1/gradings/{id}/cases/{index}/" + img, "get", "/v1/gradings/%s/cases/7/%s" % (gid, img), 404)
    call("/v1/gradings/{id}", "get", "/v1/gradings/gnope", 404)
    call("/v1/gradings/{id}/events", "get", "/v1/gradings/gnope/events", 404)
    call("/v1/gradings", "post", "/v1/gradings", 400, body="{", ctype="application/json")
    call("/v1/gradings", "post", "/v1/gradings", 415, body="cases", ctype="text/plain")

    # Every operation of the document was exercised.
    for template, item in doc["paths"].items():
        for method in item:
            if method in METHODS and (template, method) not in SEEN:
                fail("%s %s: not exercised" % (method.upper(), template))
    for (template, method), codes in sorted(SEEN.items()):
        print("%-7s %-45s %s" % (method.upper(), template, " ".join(str(s) for s in sorted(codes))))
    if FAILURES:
        print("%d failures" % len(FAILURES), file=sys.stderr)
        sys.exit(1)
    print("all %d operations answered as the document says" % len(SEEN))


if __name__ == "__main__":
    main()
