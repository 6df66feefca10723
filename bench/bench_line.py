#!/usr/bin/env python3
"""`particle_sim bench --json` output on stdin (this version's JSON Lines or an older version's one
document with "results") as one compact JSON line per result, each labelled `binary`=argv[1]."""
import json
import sys

text = sys.stdin.read()
try:
    docs = [json.loads(text)]
except json.JSONDecodeError:
    docs = [json.loads(line) for line in text.splitlines() if line.strip()]
for d in docs:
    for r in d.get("results", [d]):
        if "error" in r:
            print(json.dumps({"binary": sys.argv[1], "error": r["error"]}))
        else:
            print(json.dumps(dict(r, binary=sys.argv[1])))
