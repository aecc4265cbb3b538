#!/usr/bin/env python3
"""JSON Schema checks of the OpenAPI document and the scene schema.

  validate_openapi.py --tool rt-dump-openapi --work DIR --data tests/api/data
                      [--scenes tests/data/scenes] [--course tests/data/course]

1. The OpenAPI document against a hand-written schema of OpenAPI 3.1's
   required structure.
2. Every schema inside it (components, parameters, headers, media types) and
   the scene schema are valid draft 2020-12 schemas.
3. Scene files: tests/api/data/valid/*.json, tests/data/scenes/*.json and the
   course text scenes converted to JSON must pass the scene schema (both the
   standalone one and components/schemas/Scene), invalid/*.json must fail,
   over-limit/*.json must pass (limits are configurable: the decoder answers
   413 for them, the schema describes them).
4. The schema and decode_json_scene agree: on every file of (3) and on
   hundreds of mutations of a full scene (wrong types, missing keys, unknown
   keys, zero and boundary values), the schema accepts exactly what the
   decoder accepts (a scene over only a size limit counts as accepted).
5. Bodies the server writes (job_to_json, problems), when the tool was built
   with rt_api, validate against their component schemas.

Needs python3-jsonschema (Debian; scripts/packages.txt).
"""

import argparse
import copy
import glob
import importlib.metadata
import json
import os
import subprocess
import sys

try:
    import jsonschema
    from jsonschema import Draft202012Validator
except ImportError:  # pragma: no cover
    sys.exit("validate_openapi.py needs python3-jsonschema (apt-get install python3-jsonschema)")

FAILURES = []
CHECKS = 0


def check(ok, what):
    global CHECKS
    CHECKS += 1
    if not ok:
        FAILURES.append(what)
        print("FAIL:", what, file=sys.stderr)
    return ok


# ---- 1. OpenAPI 3.1 structure -------------------------------------------

X = {"^x-": {}}
METHODS = ["get", "put", "post", "delete", "options", "head", "patch", "trace"]


def or_ref(name):
    return {"if": {"type": "object", "required": ["$ref"]},
            "then": {"$ref": "#/$defs/reference"},
            "else": {"$ref": "#/$defs/" + name}}


OPENAPI_31_STRUCTURE = {
    "$schema": "https://json-schema.org/draft/2020-12/schema",
    "type": "object",
    "required": ["openapi", "info", "paths"],
    "properties": {
        "openapi": {"type": "string", "pattern": r"^3\.1\.\d+$"},
        "info": {
            "type": "object",
            "required": ["title", "version"],
            "properties": {
                "title": {"type": "string", "minLength": 1},
                "version": {"type": "string", "minLength": 1},
                "summary": {"type": "string"},
                "description": {"type": "string"},
            },
        },
        "jsonSchemaDialect": {"type": "string"},
        "servers": {"type": "array"},
        "paths": {
            "type": "object",
            "propertyNames": {"pattern": "^(/|x-)"},
            "patternProperties": {"^/": {"$ref": "#/$defs/pathItem"}},
        },
        "webhooks": {"type": "object"},
        "components": {"$ref": "#/$defs/components"},
        "security": {"$ref": "#/$defs/security"},
        "tags": {"type": "array", "items": {"type": "object", "required": ["name"],
                                           "properties": {"name": {"type": "string"}}}},
        "externalDocs": {"type": "object"},
    },
    "patternProperties": X,
    "additionalProperties": False,
    "$defs": {
        "reference": {
            "type": "object",
            "required": ["$ref"],
            "properties": {"$ref": {"type": "string", "format": "uri-reference"},
                           "summary": {"type": "string"}, "description": {"type": "string"}},
            "additionalProperties": False,
        },
        "schema": {"type": ["object", "boolean"]},
        "security": {"type": "array",
                     "items": {"type": "object", "additionalProperties": {"type": "array",
                                                                         "items": {"type": "string"}}}},
        "pathItem": {
            "type": "object",
            "properties": dict({m: {"$ref": "#/$defs/operation"} for m in METHODS},
                               summary={"type": "string"}, description={"type": "string"},
                               servers={"type": "array"},
                               parameters={"type": "array", "items": or_ref("parameter")}),
            "patternProperties": X,
            "additionalProperties": False,
        },
        "operation": {
            "type": "object",
            "required": ["responses"],
            "properties": {
                "tags": {"type": "array", "items": {"type": "string"}},
                "summary": {"type": "string"},
                "description": {"type": "string"},
                "externalDocs": {"type": "object"},
                "operationId": {"type": "string"},
                "parameters": {"type": "array", "items": or_ref("parameter")},
                "requestBody": or_ref("requestBody"),
                "responses": {"$ref": "#/$defs/responses"},
                "callbacks": {"type": "object"},
                "deprecated": {"type": "boolean"},
                "security": {"$ref": "#/$defs/security"},
                "servers": {"type": "array"},
            },
            "patternProperties": X,
            "additionalProperties": False,
        },
        "responses": {
            "type": "object",
            "minProperties": 1,
            "propertyNames": {"pattern": "^([1-5](?:[0-9]{2}|XX)|default|x-.*)$"},
            "patternProperties": {"^([1-5](?:[0-9]{2}|XX)|default)$": or_ref("response")},
        },
        "response": {
            "type": "object",
            "required": ["description"],
            "properties": {
                "description": {"type": "string"},
                "headers": {"type": "object", "additionalProperties": or_ref("header")},
                "content": {"$ref": "#/$defs/content"},
                "links": {"type": "object"},
            },
            "patternProperties": X,
            "additionalProperties": False,
        },
        "content": {
            "type": "object",
            "propertyNames": {"pattern": r"^[\w.+*-]+/[\w.+*-]+(\s*;.*)?$"},
            "additionalProperties": {"$ref": "#/$defs/mediaType"},
        },
        "mediaType": {
            "type": "object",
            "properties": {"schema": {"$ref": "#/$defs/schema"}, "example": True,
                           "examples": {"type": "object"}, "encoding": {"type": "object"}},
            "patternProperties": X,
            "additionalProperties": False,
        },
        "parameter": {
            "type": "object",
            "required": ["name", "in", "schema"],
            "properties": {
                "name": {"type": "string", "minLength": 1},
                "in": {"enum": ["query", "header", "path", "cookie"]},
                "description": {"type": "string"},
                "required": {"type": "boolean"},
                "deprecated": {"type": "boolean"},
                "allowEmptyValue": {"type": "boolean"},
                "style": {"type": "string"},
                "explode": {"type": "boolean"},
                "allowReserved": {"type": "boolean"},
                "schema": {"$ref": "#/$defs/schema"},
                "example": True,
                "examples": {"type": "object"},
            },
            "if": {"properties": {"in": {"const": "path"}}},
            "then": {"required": ["required"], "properties": {"required": {"const": True}}},
            "patternProperties": X,
            "additionalProperties": False,
        },
        "header": {
            "type": "object",
            "required": ["schema"],
            "properties": {
                "description": {"type": "string"},
                "required": {"type": "boolean"},
                "deprecated": {"type": "boolean"},
                "style": {"const": "simple"},
                "explode": {"type": "boolean"},
                "schema": {"$ref": "#/$defs/schema"},
                "example": True,
                "examples": {"type": "object"},
            },
            "patternProperties": X,
            "additionalProperties": False,
        },
        "requestBody": {
            "type": "object",
            "required": ["content"],
            "properties": {"description": {"type": "string"},
                           "content": {"allOf": [{"$ref": "#/$defs/content"}, {"minProperties": 1}]},
                           "required": {"type": "boolean"}},
            "patternProperties": X,
            "additionalProperties": False,
        },
        "securityScheme": {
            "type": "object",
            "required": ["type"],
            "properties": {"type": {"enum": ["apiKey", "http", "mutualTLS", "oauth2", "openIdConnect"]},
                           "description": {"type": "string"}, "scheme": {"type": "string"},
                           "bearerFormat": {"type": "string"}},
            "if": {"properties": {"type": {"const": "http"}}},
            "then": {"required": ["scheme"]},
        },
        "components": {
            "type": "object",
            "properties": {
                "schemas": {"type": "object", "additionalProperties": {"$ref": "#/$defs/schema"}},
                "responses": {"type": "object", "additionalProperties": or_ref("response")},
                "parameters": {"type": "object", "additionalProperties": or_ref("parameter")},
                "headers": {"type": "object", "additionalProperties": or_ref("header")},
                "requestBodies": {"type": "object", "additionalProperties": or_ref("requestBody")},
                "securitySchemes": {"type": "object", "additionalProperties": or_ref("securityScheme")},
            },
            "patternProperties": X,
            "additionalProperties": False,
        },
    },
}


def check_structure(doc):
    Draft202012Validator.check_schema(OPENAPI_31_STRUCTURE)
    v = Draft202012Validator(OPENAPI_31_STRUCTURE)
    errors = sorted(v.iter_errors(doc), key=lambda e: list(e.absolute_path))
    for e in errors[:20]:
        check(False, "OpenAPI structure at /%s: %s" % ("/".join(map(str, e.absolute_path)), e.message[:300]))
    check(not errors, "the OpenAPI document has OpenAPI 3.1's structure")
    # Security schemes named in requirements exist.
    schemes = doc.get("components", {}).get("securitySchemes", {})
    reqs = list(doc.get("security", []))
    for item in doc["paths"].values():
        for m in METHODS:
            reqs += item.get(m, {}).get("security", [])
    for r in reqs:
        for name in r:
            check(name in schemes, "security scheme %r is defined" % name)


# ---- 2. every schema is a draft 2020-12 schema --------------------------

def deref(doc, node):
    while isinstance(node, dict) and "$ref" in node and node["$ref"].startswith("#/"):
        target = doc
        for part in node["$ref"][2:].split("/"):
            part = part.replace("~1", "/").replace("~0", "~")
            target = target[int(part)] if isinstance(target, list) else target[part]
        node = target
    return node


def schemas_in(doc):
    """(where, schema) of every schema object the OpenAPI document holds."""
    out = []
    comps = doc.get("components", {})
    for name, s in comps.get("schemas", {}).items():
        out.append(("components/schemas/" + name, s))

    def media(where, content):
        for ct, mt in (content or {}).items():
            if "schema" in mt:
                out.append((where + " " + ct, mt["schema"]))
            for ev, s in mt.get("x-events", {}).items():
                out.append((where + " " + ct + " event " + ev, s))

    def param(where, p):
        if "schema" in p:
            out.append((where + " parameter " + p.get("name", "?"), p["schema"]))

    def header(where, h):
        if "schema" in h:
            out.append((where + " header", h["schema"]))

    def response(where, r):
        for hn, h in r.get("headers", {}).items():
            if "$ref" not in h:
                header(where + " " + hn, h)
        media(where, r.get("content"))

    for name, p in comps.get("parameters", {}).items():
        param("components/parameters/" + name, p)
    for name, h in comps.get("headers", {}).items():
        header("components/headers/" + name, h)
    for name, r in comps.get("responses", {}).items():
        response("components/responses/" + name, r)
    for name, b in comps.get("requestBodies", {}).items():
        media("components/requestBodies/" + name, b.get("content"))
    for path, item in doc["paths"].items():
        for p in item.get("parameters", []):
            if "$ref" not in p:
                param(path, p)
        for m in METHODS:
            op = item.get(m)
            if op is None:
                continue
            where = m.upper() + " " + path
            for p in op.get("parameters", []):
                if "$ref" not in p:
                    param(where, p)
            rb = op.get("requestBody")
            if rb and "$ref" not in rb:
                media(where + " requestBody", rb.get("content"))
            for code, r in op["responses"].items():
                if "$ref" not in r:
                    response(where + " " + code, r)
    return out


def check_schemas(doc, scene_schema):
    found = schemas_in(doc)
    check(len(found) > 40, "found the document's schemas (%d)" % len(found))
    for where, s in found + [("scene.schema.json", scene_schema)]:
        try:
            Draft202012Validator.check_schema(s)
            check(True, where)
        except jsonschema.exceptions.SchemaError as e:
            check(False, "%s is not a valid draft 2020-12 schema: %s" % (where, e.message[:300]))


def check_defaults_and_examples(scene_schema):
    """Every default and example in the scene schema is valid where it stands."""
    resolver = jsonschema.RefResolver.from_schema(scene_schema)
    n = 0

    def walk(node, where):
        nonlocal n
        if isinstance(node, dict):
            values = ([node["default"]] if "default" in node else []) + list(node.get("examples", []))
            if values and node is not scene_schema.get("properties", {}).get("$schema"):
                v = Draft202012Validator(node, resolver=resolver)
                for value in values:
                    n += 1
                    check(v.is_valid(value), "scene schema %s: default/example %s is valid there"
                          % (where or "/", json.dumps(value)[:100]))
            for k, sub in node.items():
                if k not in ("default", "examples", "const", "enum"):
                    walk(sub, where + "/" + k)
        elif isinstance(node, list):
            for i, sub in enumerate(node):
                walk(sub, "%s/%d" % (where, i))

    walk(scene_schema, "")
    check(n >= 15, "scene schema defaults and examples checked (%d)" % n)


# ---- 3 and 4. scenes against the schema and the decoder -----------------

def components_resolver(doc):
    """A resolver for the document's "#/components/..." refs. Only the
    components are handed over: python3-jsonschema's RefResolver takes every
    object with an "$id" member for a schema with an id, and the paths hold a
    schema whose properties name "$id" (GET /v1/scene.schema.json)."""
    return jsonschema.RefResolver("", {"components": doc["components"]})


class SceneValidators:
    def __init__(self, doc, scene_schema):
        self.standalone = Draft202012Validator(scene_schema)
        # components/schemas/Scene, resolved inside the OpenAPI document.
        resolver = components_resolver(doc)
        self.component = Draft202012Validator(doc["components"]["schemas"]["Scene"], resolver=resolver)

    def valid(self, scene, name, both=True):
        a = self.standalone.is_valid(scene)
        if not both:  # the two are the same schema (rt_openapi_tests checks): once is enough for mutations
            return a
        b = self.component.is_valid(scene)
        check(a == b, "%s: standalone schema and components/schemas/Scene agree" % name)
        return a

    def why(self, scene):
        e = jsonschema.exceptions.best_match(self.standalone.iter_errors(scene))
        return "" if e is None else "/%s: %s" % ("/".join(map(str, e.absolute_path)), e.message[:200])


def decode(tool, files):
    verdicts = {}
    for i in range(0, len(files), 200):
        out = subprocess.run([tool, "decode"] + files[i:i + 200], check=True, capture_output=True, text=True).stdout
        verdicts.update(json.loads(out))
    return verdicts


def schema_should_accept(verdict):
    """The schema describes the configurable limits without enforcing them."""
    if verdict["ok"]:
        return True
    if verdict["over_limit"] and len(verdict["errors"]) == 1:
        return True
    return False


def load(path):
    with open(path, encoding="utf-8") as f:
        return json.load(f)


def check_scene_files(args, v, work):
    files = {}  # path -> expected: "valid" | "invalid" | "over-limit" | None (only agree with the decoder)
    for kind in ("valid", "invalid", "over-limit"):
        for p in sorted(glob.glob(os.path.join(args.data, kind, "*.json"))):
            files[p] = kind
    check(sum(1 for k in files.values() if k == "invalid") >= 20, "enough invalid scene files")
    if args.scenes:
        for p in sorted(glob.glob(os.path.join(args.scenes, "*.json"))):
            files[p] = "valid"
    if args.course:
        conv = os.path.join(work, "course-json")
        os.makedirs(conv, exist_ok=True)
        for p in sorted(glob.glob(os.path.join(args.course, "*.txt"))):
            if os.path.basename(p).startswith("SOURCES"):
                continue
            out = os.path.join(conv, os.path.basename(p)[:-4] + ".json")
            r = subprocess.run([args.tool, "text-to-json", p, out], capture_output=True, text=True)
            if r.returncode == 0:
                files[out] = "valid"
            else:
                print("note: %s does not decode (%s): not a JSON scene to check" % (p, r.stderr.strip()))
        check(any(k.startswith(conv) for k in files), "course scenes converted to JSON")
    verdicts = decode(args.tool, list(files))
    for p, kind in files.items():
        name = os.path.relpath(p)
        scene = load(p)
        ok = v.valid(scene, name)
        if kind == "valid":
            check(ok, "%s passes the schema %s" % (name, "" if ok else v.why(scene)))
            check(verdicts[p]["ok"], "%s decodes" % name)
        elif kind == "invalid":
            check(not ok, "%s fails the schema" % name)
            check(not verdicts[p]["ok"], "%s does not decode" % name)
        else:
            check(ok, "%s (over a configurable limit only) passes the schema %s" % (name, "" if ok else v.why(scene)))
            check(verdicts[p]["over_limit"], "%s is over a decoder limit" % name)
        check(ok == schema_should_accept(verdicts[p]),
              "%s: schema says %s, decoder %s" % (name, ok, verdicts[p]))
    return len(files)


def mutations(base):
    """(label, scene) variations of a full scene, each a small change."""
    values = [None, True, False, "x", "", {}, [], 0, -1, 1, 1.5, 0.0, -0.0, 640.0, [0, 0, 0], [1, 1, 1],
              [-1, 1, 1], [1, 2], [1, 2, 3, 4], [0, 0, 0, 0], [1, "2", 3], [1, None, 3], [[1], [2], [3]],
              1e39, -1e39, 3.5e38, 3.4028234663852886e38, -3.4028234663852886e38, 3.141592653589793,
              3.14159265358979, 1e-300, 16384, 16385, 64, 65, 1000000, "whitted", "flat", "diffuse", "metallic",
              "dielectric", "glass", "plane", "ellipsoid", "box", "directional", "point", [0, 0, 1],
              [1, 0, 0, 0], {"type": "point"}]
    keys = set()

    def walk(node, path):
        if isinstance(node, dict):
            keys.update(node)
            for k, val in node.items():
                yield path + [k], val
                yield from walk(val, path + [k])
        elif isinstance(node, list):
            for i, val in enumerate(node):
                yield path + [i], val
                yield from walk(val, path + [i])

    def at(scene, path):
        for p in path:
            scene = scene[p]
        return scene

    places = list(walk(base, []))
    out = []
    for path, old in places:
        label = "/" + "/".join(map(str, path))
        for val in values:
            if val == old and type(val) is type(old):
                continue
            s = copy.deepcopy(base)
            at(s, path[:-1])[path[-1]] = copy.deepcopy(val)
            out.append(("%s = %s" % (label, json.dumps(val)), s))
        parent = at(base, path[:-1])
        s = copy.deepcopy(base)
        del at(s, path[:-1])[path[-1]]
        out.append(("delete " + label, s))
        if isinstance(parent, dict) and path[-1] == sorted(parent)[0]:
            for k in sorted(keys) + ["bogus", "$id"]:
                if k in parent:
                    continue
                s = copy.deepcopy(base)
                at(s, path[:-1])[k] = [1, 1, 1]
                out.append(("add %s/%s" % ("/" + "/".join(map(str, path[:-1])), k), s))
    # Boundaries the decoder checks.
    for fov in (0, 1e-300, 3.141592653589793, 3.1415926535897927, 4, -1):
        s = copy.deepcopy(base)
        s["camera"]["fov_x"] = fov
        out.append(("fov_x = %r" % fov, s))
    for att in ([0, 0, 0], [0, 0, 1], [-0.0, 0, 1], [-1e-300, 1, 0], [1e-300, 0, 0]):
        s = copy.deepcopy(base)
        s["lights"][1]["attenuation"] = att
        out.append(("attenuation = %r" % att, s))
    for top in ([], None, "scene", 1):
        out.append(("document = %r" % top, top))
    return out


def check_mutations(args, v, work):
    base = load(os.path.join(args.data, "valid", "every-key.json"))
    muts = mutations(base)
    d = os.path.join(work, "mutations")
    os.makedirs(d, exist_ok=True)
    files = []
    for i, (label, scene) in enumerate(muts):
        p = os.path.join(d, "m%05d.json" % i)
        with open(p, "w", encoding="utf-8") as f:
            json.dump(scene, f)
        files.append(p)
    verdicts = decode(args.tool, files)
    accepted = rejected = 0
    for (label, scene), p in zip(muts, files):
        ok = v.valid(scene, label, both=False)
        want = schema_should_accept(verdicts[p])
        accepted += want
        rejected += not want
        if not check(ok == want, "mutation %s" % label):
            print("  schema %s, decoder %s %s" % (
                "accepts" if ok else "rejects (" + v.why(scene) + ")", "accepts" if want else "rejects",
                [e["path"] + ": " + e["message"] for e in verdicts[p]["errors"]][:3]), file=sys.stderr)
    check(accepted > 50 and rejected > 300, "mutations exercise both sides (%d accepted, %d rejected)"
          % (accepted, rejected))
    return len(muts)


# ---- 5. bodies the server writes ----------------------------------------

def check_samples(args, doc, work):
    out = os.path.join(work, "samples.json")
    r = subprocess.run([args.tool, "samples", out], capture_output=True, text=True)
    if r.returncode == 3:
        print("note: rt-dump-openapi was built without rt_api: no server bodies to check")
        return 0
    check(r.returncode == 0, "rt-dump-openapi samples: %s" % r.stderr)
    samples = load(out)
    resolver = components_resolver(doc)
    schemas = dict(doc["components"]["schemas"])
    schemas["NotReadyProblem"] = deref(doc, doc["components"]["responses"]["NotReady"])[
        "content"]["application/problem+json"]["schema"]
    n = 0
    for name, bodies in samples.items():
        validator = Draft202012Validator(schemas[name], resolver=resolver)
        for body in bodies:
            n += 1
            errs = list(validator.iter_errors(body))
            check(not errs, "%s body %s: %s" % (name, json.dumps(body)[:200],
                                                 [e.message[:200] for e in errs[:3]]))
    # The JobStatus schema's properties are exactly what job_to_json writes.
    props = set(schemas["JobStatus"]["properties"])
    for body in samples["JobStatus"]:
        check(set(body) == props, "JobStatus members %s" % sorted(set(body) ^ props))
    return n


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--tool", required=True)
    ap.add_argument("--work", required=True)
    ap.add_argument("--data", required=True)
    ap.add_argument("--scenes")
    ap.add_argument("--course")
    args = ap.parse_args()
    os.makedirs(args.work, exist_ok=True)
    subprocess.run([args.tool, "docs", args.work], check=True)
    doc = load(os.path.join(args.work, "openapi.json"))
    scene_schema = load(os.path.join(args.work, "scene.schema.json"))

    check_structure(doc)
    check_schemas(doc, scene_schema)
    check_defaults_and_examples(scene_schema)
    v = SceneValidators(doc, scene_schema)
    n_files = check_scene_files(args, v, args.work)
    n_mut = check_mutations(args, v, args.work)
    n_samples = check_samples(args, doc, args.work)

    print("jsonschema %s: %d checks, %d scene files, %d mutations, %d server bodies"
          % (importlib.metadata.version("jsonschema"), CHECKS, n_files, n_mut, n_samples))
    if FAILURES:
        print("%d FAILED" % len(FAILURES), file=sys.stderr)
        return 1
    print("all passed")
    return 0


if __name__ == "__main__":
    sys.exit(main())
