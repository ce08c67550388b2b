#!/usr/bin/env python3
"""Checks grafana/pmon.json against the servers' sources: every pmon_* metric a panel queries is
a family some server exports (its name a string literal under services/), so the dashboard cannot
drift from the metric names. Usage: check_dashboard.py SOURCE_DIR"""
import json
import pathlib
import re
import sys

root = pathlib.Path(sys.argv[1])
dash = json.loads((root / "grafana" / "pmon.json").read_text(encoding="utf-8"))
exprs = []


def walk(panels):
    for p in panels:
        exprs.extend(t["expr"] for t in p.get("targets", []))
        walk(p.get("panels", []))


walk(dash["panels"])
used = set()
for e in exprs:
    for name in re.findall(r"\bpmon_[a-z0-9_]+", e):
        used.add(re.sub(r"_(bucket|count|sum)$", "", name))
exported = set()
for src in (root / "services").rglob("*.cc"):
    exported.update(re.findall(r'"(pmon_[a-z0-9_]+)"', src.read_text(encoding="utf-8")))
missing = sorted(used - exported)
if not exprs or missing:
    print("grafana/pmon.json queries metrics no server exports: " + ", ".join(missing))
    sys.exit(1)
print(f"{len(exprs)} queries, {len(used)} metric families, all exported")
