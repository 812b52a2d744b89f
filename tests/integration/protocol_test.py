#!/usr/bin/env python3
"""The client protocol as documented, checked against the real daemon.

proto/schema/ holds one schema per method answer and notification. These cases drive a real
meshtuned (real gmsh workers, a temporary SQLite file) through every method, in the states a
client meets (queued, running, done, failed, cancelled, errors), and validate every answer and
every notification against its schema; a field the daemon sends that no schema lists fails as
much as a documented field it does not send. A last case checks the schemas and
proto/PROTOCOL.md against each other: every method documented has a schema, and every field a
schema names is named in the method's section of PROTOCOL.md.

The validator is a small subset of JSON Schema (type, enum, required, properties,
additionalProperties, items, minimum, minLength, pattern, $ref into common.json), written here
so the test needs nothing beyond Python's standard library.
Usage: protocol_test.py [CASE...]   (BUILD selects the build directory, default "build")
"""
import glob
import json
import os
import re
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from daemon_test import FILLET, ROOT, fillet_spec, run_cases  # noqa: E402

SCHEMA_DIR = os.path.join(ROOT, "proto", "schema")
PROTOCOL_MD = os.path.join(ROOT, "proto", "PROTOCOL.md")


def load_schemas():
    common = json.load(open(os.path.join(SCHEMA_DIR, "common.json")))["definitions"]
    by_method = {}
    for path in sorted(glob.glob(os.path.join(SCHEMA_DIR, "*.json"))):
        if os.path.basename(path) == "common.json":
            continue
        doc = json.load(open(path))
        by_method[doc["method"]] = doc
    return common, by_method


COMMON, SCHEMAS = load_schemas()

TYPES = {
    "object": lambda v: isinstance(v, dict),
    "array": lambda v: isinstance(v, list),
    "string": lambda v: isinstance(v, str),
    "integer": lambda v: isinstance(v, int) and not isinstance(v, bool),
    "number": lambda v: isinstance(v, (int, float)) and not isinstance(v, bool),
    "boolean": lambda v: isinstance(v, bool),
    "null": lambda v: v is None,
}


def resolve(schema):
    while "$ref" in schema:
        name = schema["$ref"].rsplit("/", 1)[-1]
        assert name in COMMON, "unknown $ref %s" % schema["$ref"]
        schema = COMMON[name]
    return schema


def validate(value, schema, where, errors):
    """Appends to `errors` one line per place where `value` breaks `schema`."""
    schema = resolve(schema)
    if "enum" in schema and value not in schema["enum"]:
        errors.append("%s: %r is not one of %r" % (where, value, schema["enum"]))
        return
    types = schema.get("type")
    if types is not None:
        types = [types] if isinstance(types, str) else types
        if not any(TYPES[t](value) for t in types):
            errors.append("%s: %r is not of type %s" % (where, value, "/".join(types)))
            return
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        if "minimum" in schema and value < schema["minimum"]:
            errors.append("%s: %r is below %r" % (where, value, schema["minimum"]))
    if isinstance(value, str):
        if len(value) < schema.get("minLength", 0):
            errors.append("%s: too short" % where)
        if "pattern" in schema and not re.search(schema["pattern"], value):
            errors.append("%s: %r does not match %s" % (where, value, schema["pattern"]))
    if isinstance(value, dict):
        props = schema.get("properties", {})
        for key in schema.get("required", []):
            if key not in value:
                errors.append("%s.%s: documented but not sent" % (where, key))
        extra = schema.get("additionalProperties", True)
        for key, v in value.items():
            if key in props:
                validate(v, props[key], "%s.%s" % (where, key), errors)
            elif extra is False:
                errors.append("%s.%s: sent but not documented" % (where, key))
            elif isinstance(extra, dict):
                validate(v, extra, "%s.%s" % (where, key), errors)
    if isinstance(value, list) and "items" in schema:
        for i, v in enumerate(value):
            validate(v, schema["items"], "%s[%d]" % (where, i), errors)


class Checked:
    """Every message seen, validated as it arrives; `problems` collects what broke."""

    def __init__(self):
        self.problems = []
        self.seen = set()

    def check(self, name, value, kind="result"):
        doc = SCHEMAS.get(name)
        assert doc is not None, "no schema for %s" % name
        assert doc["kind"] == kind, "%s is a %s, not a %s" % (name, doc["kind"], kind)
        errors = []
        validate(value, doc["schema"], name, errors)
        for key in doc.get("required_too", []):
            if key not in value:
                errors.append("%s.%s: documented but not sent" % (name, key))
        self.seen.add(name)
        self.problems.extend(errors)
        return value

    def result(self, client, method, params=None):
        r = client.call(method, params)
        assert "result" in r, "%s: %s" % (method, r)
        for note in client.notes:
            self.note(note)
        client.notes = []
        return self.check(method, r["result"])

    def error(self, client, method, params=None):
        r = client.call(method, params)
        assert "error" in r, "%s should fail: %s" % (method, r)
        self.check("error", r["error"], "error")
        return r["error"]

    def note(self, msg):
        if "method" in msg and "id" not in msg:
            self.check(msg["method"], msg["params"], "notification")

    def watch_to_end(self, client, job, timeout=300):
        self.result(client, "job.watch", {"job": job})
        deadline = time.time() + timeout
        while time.time() < deadline:
            m = client.read()
            self.note(m)
            if m.get("method") == "job.done" and m["params"]["job"] == job:
                return m["params"]
        raise AssertionError("job %d did not finish" % job)

    def verdict(self):
        assert not self.problems, "%d mismatches with proto/schema:\n  %s" % (
            len(self.problems), "\n  ".join(sorted(set(self.problems))))


SMALL_JOB = {"initial_population": 8, "population": 4, "max_iterations": 12}
NO_SURFACE = "Point(1) = {0, 0, 0};\nPoint(2) = {1, 0, 0};\nLine(1) = {1, 2};\n"


def case_every_answer_and_notification_matches_its_schema(d):
    c, v = d.client(), Checked()
    v.result(c, "auth", {"token": "anything"})
    v.result(c, "server.info")
    v.result(c, "adapters.list")

    # A job that runs to its end, watched all the way, then read every way there is.
    sub = v.result(c, "job.submit", fillet_spec(ga={"preset": "fast", "overrides": SMALL_JOB}))
    job = sub["job"]
    v.result(c, "job.get", {"job": job})   # queued or running
    v.result(c, "job.list", {})
    done = v.watch_to_end(c, job)
    assert done["state"] == "done", done
    v.result(c, "job.get", {"job": job})   # done, from the store
    v.result(c, "job.list", {"state": "done"})
    v.result(c, "job.result", {"job": job})
    v.result(c, "job.result", {"job": job, "mesh": "msh", "default_mesh": "vtu"})
    traj = v.result(c, "job.trajectory", {"job": job})
    # job.mesh from the store (the default) and meshed again (a successful row but the best).
    v.result(c, "job.mesh", {"job": job, "seq": 0})
    ok = [e["seq"] for e in traj["evaluations"] if e["status"] == "ok" and e["seq"] and
          e["score"] != traj["best_score"]]
    v.result(c, "job.mesh", {"job": job, "seq": ok[-1], "format": "vtu"})
    v.error(c, "job.mesh", {"job": job, "seq": len(traj["evaluations"])})
    v.result(c, "history.query", {"geometry": sub["geometry"], "limit": 5})
    v.result(c, "history.query", {"geometry": sub["geometry"], "order": "time", "limit": 5})
    # an ordinary job's evaluations name no area; a filter on an area keeps none of them
    none = v.result(c, "history.query", {"geometry": sub["geometry"], "area": 1})
    assert none["count"] == 0, none
    for bad in (0, -3, "", 1.5, [1], True):
        e = v.error(c, "history.query", {"geometry": sub["geometry"], "area": bad})
        assert e["code"] == -32602 and "params.area" in e["message"], (bad, e)
    v.result(c, "job.watch", {"job": job})   # an ended job: the answer, then job.done at once
    v.note(c.read())

    # What the mesher sees in a geometry; one it cannot load is refused at submission.
    v.result(c, "geometry.check", {"geometry": {"format": "geo",
                                                "content": open(FILLET).read()}})
    v.error(c, "job.submit", {"geometry": {"format": "geo", "content": NO_SURFACE}})
    # A job whose every mesh fails (Gmsh 4.8.4's algorithm 8 crashes) fails; its job.done
    # carries the error.
    bad = v.result(c, "job.submit", fillet_spec(
        fixed={"Mesh.Algorithm": 8, "Mesh.RecombineAll": True},
        variables=[{"name": "Mesh.Smoothing", "min": 0, "max": 10}],
        ga={"preset": "fast", "overrides": SMALL_JOB}))
    done = v.watch_to_end(c, bad["job"])
    assert done["state"] == "failed" and done.get("error"), done
    v.result(c, "job.get", {"job": bad["job"]})

    # A cancelled job, and an unwatch.
    long = v.result(c, "job.submit", fillet_spec(seed=11, ga={"preset": "guided"}))
    v.result(c, "job.watch", {"job": long["job"]})
    v.result(c, "job.unwatch", {"job": long["job"]})
    v.result(c, "job.cancel", {"job": long["job"]})
    v.result(c, "job.get", {"job": long["job"]})

    # Errors keep their documented shape, limit errors name the limit.
    v.error(c, "job.get", {"job": 999})
    v.error(c, "job.start")
    v.error(c, "job.submit", {"geometry": {"format": "geo", "content": "SystemCall \"ls\";\n"}})
    big = v.error(c, "job.submit", {"geometry": {"format": "geo",
                                                 "content": "//" + "x" * (9 << 20)}})
    if big["code"] != -32002 or not big.get("data", {}).get("limit"):
        v.problems.append("a limit error must be -32002 with data.limit: %r" % big)
    c.close()
    v.verdict()
    # job.state needs a write that fails: robust_test checks it against its schema on a
    # filled disk (failed_store_write_pauses_the_job_until_there_is_room).
    missing = set(SCHEMAS) - v.seen - {"job.state"}
    assert not missing, "methods never exercised: %s" % sorted(missing)


def case_sweep_job_answers_match_their_schemas(d):
    """A sweep job's extra fields: job.result's volume, the swept mesh, job.mesh's volume."""
    c, v = d.client(), Checked()
    job = v.result(c, "job.submit", fillet_spec(
        sweep={"extrude": [0, 0, 0.3], "layers": 3},
        ga={"preset": "fast", "overrides": SMALL_JOB}))["job"]
    done = v.watch_to_end(c, job)
    assert done["state"] == "done", done
    res = v.result(c, "job.result", {"job": job, "mesh": "vtu"})
    assert res["volume"]["elements"] > 0 and res["mesh"]["swept"], res.get("volume_note")
    v.result(c, "job.mesh", {"job": job, "seq": 0, "format": "msh"})
    c.close()
    v.verdict()


def documented_sections():
    """Method name -> the text of its section in PROTOCOL.md (### `name` ... next ###)."""
    text = open(PROTOCOL_MD).read()
    sections = {}
    parts = re.split(r"^### ", text, flags=re.M)
    for part in parts[1:]:
        m = re.match(r"`([a-z.]+)`", part)
        if m:
            sections[m.group(1)] = part
    return text, sections


def schema_fields(schema, out):
    schema = resolve(schema)
    for key, sub in schema.get("properties", {}).items():
        out.add(key)
        schema_fields(sub, out)
    if isinstance(schema.get("items"), dict):
        schema_fields(schema["items"], out)
    return out


def case_schemas_and_protocol_md_agree(_):
    text, sections = documented_sections()
    problems = []
    for method in sections:
        if method not in SCHEMAS:
            problems.append("PROTOCOL.md documents %s but proto/schema has no schema" % method)
    notifications = ["job.progress", "job.done"]
    for method, doc in SCHEMAS.items():
        if doc["kind"] == "error":
            where = text[text.index("## Errors"):text.index("## Limits")]
        elif doc["kind"] == "notification":
            where = sections.get("job.watch", "")
        else:
            where = sections.get(method)
            if where is None:
                problems.append("proto/schema has %s but PROTOCOL.md has no section" % method)
                continue
        # Shared shapes (progress, the job summary, breakdowns) are documented once, under
        # job.get or the data types; their fields may be named anywhere in the document.
        for field in sorted(schema_fields(doc["schema"], set())):
            quoted = re.compile(r'[`"]%s[`"]' % re.escape(field))
            if not quoted.search(where) and not quoted.search(text):
                problems.append("%s: field %s is in its schema but nowhere in PROTOCOL.md"
                                % (method, field))
    for n in notifications:
        if n not in SCHEMAS:
            problems.append("no schema for the %s notification" % n)
    assert not problems, "\n  ".join([""] + problems)


CASES = [case_schemas_and_protocol_md_agree,
         case_every_answer_and_notification_matches_its_schema,
         case_sweep_job_answers_match_their_schemas]


def main():
    return run_cases("protocol", CASES, sys.argv[1:])


if __name__ == "__main__":
    assert os.path.exists(FILLET)
    sys.exit(main())
