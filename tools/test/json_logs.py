#!/usr/bin/python3
"""ctest: a `pmon` command's log lines (--log-format json) and its --json stdout
(tools/pmon/commands.h, docs/observability.md). Runs the real binary once and checks:
  - the exit code;
  - stdout is exactly one JSON object (when --stdout-json), never a log line;
  - every stderr line that starts with '{' parses and carries ts, level, logger, event; with
    --all-json every stderr line does (no progress lines: --quiet --log-level info);
  - each --expect EVENT:FIELD,FIELD… has a line of that event with those fields, in that order of
    events (command_start before command_done);
  - --forbid TEXT does not occur on stderr (a carriage return of a progress bar).

  json_logs.py --exit 0 --stdout-json --expect command_start:model,data \
      --expect command_done:exit_code,duration_s -- pmon hmm fit … --json --log-format json
"""
import argparse
import json
import subprocess
import sys


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--exit", type=int, required=True)
    ap.add_argument("--stdout-json", action="store_true")
    ap.add_argument("--all-json", action="store_true")
    ap.add_argument("--expect", action="append", default=[])
    ap.add_argument("--forbid", action="append", default=[])
    ap.add_argument("command", nargs="+")
    a = ap.parse_args()
    p = subprocess.run(a.command, capture_output=True, text=True, timeout=120)
    print("exit %d\n--- stdout\n%s--- stderr\n%s---" % (p.returncode, p.stdout, p.stderr))
    errors = []
    if p.returncode != a.exit:
        errors.append("exit code %d, expected %d" % (p.returncode, a.exit))
    if a.stdout_json:
        lines = p.stdout.splitlines()
        if len(lines) != 1:
            errors.append("stdout has %d lines, expected one JSON object" % len(lines))
        else:
            try:
                out = json.loads(lines[0])
                if not isinstance(out, dict) or "event" in out:
                    errors.append("stdout is not the command's JSON object: %s" % lines[0])
            except ValueError as e:
                errors.append("stdout does not parse: %s" % e)
    events = []
    for line in p.stderr.splitlines():
        if not line.startswith("{"):
            if a.all_json:
                errors.append("stderr line is not JSON: %r" % line)
            continue
        try:
            j = json.loads(line)
        except ValueError as e:
            errors.append("stderr line does not parse (%s): %r" % (e, line))
            continue
        missing = [k for k in ("ts", "level", "logger", "event") if k not in j]
        if missing or list(j)[:4] != ["ts", "level", "logger", "event"]:
            errors.append("log line without ts, level, logger, event first: %r" % line)
        events.append(j)
    at = 0
    for spec in a.expect:
        name, _, fields = spec.partition(":")
        want = [f for f in fields.split(",") if f]
        found = None
        for i in range(at, len(events)):
            if events[i].get("event") == name and all(f in events[i] for f in want):
                found = i
                break
        if found is None:
            errors.append("no %s line with %s after the previous expectation" % (name, want))
        else:
            at = found + 1
    for text in a.forbid:
        if text.encode().decode("unicode_escape") in p.stderr:
            errors.append("stderr holds %r" % text)
    for e in errors:
        print("FAIL:", e)
    return 1 if errors else 0


if __name__ == "__main__":
    sys.exit(main())
