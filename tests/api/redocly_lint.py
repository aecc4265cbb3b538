#!/usr/bin/env python3
"""Lints the OpenAPI document the server serves with the pinned Redocly CLI.

  redocly_lint.py --tool rt-dump-openapi --work DIR --redocly node_modules/.bin/redocly --config redocly.yaml

Dumps the document (rt-dump-openapi docs DIR: the same JSON GET /v1/openapi.json
answers), runs `redocly lint` with the recommended rules and fails on any error
or warning, listing each with its rule and JSON Pointer. The CLI is the version
pinned in tests/api/package.json, installed by ./test.sh (npm ci).
"""
import argparse
import json
import os
import subprocess
import sys


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--tool", required=True)
    ap.add_argument("--work", required=True)
    ap.add_argument("--redocly", required=True)
    ap.add_argument("--config", required=True)
    a = ap.parse_args()

    if not os.path.exists(a.redocly):
        sys.exit("redocly_lint: %s is missing: run `npm ci` in tests/api (./test.sh does)" % a.redocly)
    os.makedirs(a.work, exist_ok=True)
    subprocess.run([a.tool, "docs", a.work], check=True)
    doc = os.path.join(a.work, "openapi.json")
    # No telemetry or update check: a test does not talk to the network.
    env = dict(os.environ, REDOCLY_TELEMETRY="off", REDOCLY_SUPPRESS_UPDATE_NOTICE="true")
    run = subprocess.run([a.redocly, "lint", doc, "--config", a.config, "--format", "json"],
                         capture_output=True, text=True, env=env, timeout=240)
    try:
        report = json.loads(run.stdout)
        totals = report["totals"]
    except (ValueError, KeyError):
        sys.stderr.write(run.stdout + run.stderr)
        sys.exit("redocly_lint: redocly lint (exit %d) gave no JSON report" % run.returncode)
    for p in report.get("problems", []):
        where = ", ".join(loc.get("pointer", "?") for loc in p.get("location", []))
        print("%s %s: %s (%s)" % (p.get("severity"), p.get("ruleId"), p.get("message"), where))
    print("redocly %s: %d errors, %d warnings" % (report.get("version", "?"), totals["errors"], totals["warnings"]))
    sys.exit(0 if totals["errors"] == 0 and totals["warnings"] == 0 else 1)


if __name__ == "__main__":
    main()
