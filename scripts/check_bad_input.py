#!/usr/bin/env python3
"""Checks docs/bad-input.md against the tests it names (the ctest `bad_input_table`).

Each table row names a test (file and test name). The row passes when that test's body asserts
the row's code (one of the codes in its Code cell: a canonical code such as INVALID_ARGUMENT,
written there or as absl's kInvalidArgument; a stop reason; or `exit N`, a command-line test's
EXIT N) and contains every piece of its message (pieces are separated by `…`; in C++ the test's
string literals are read with adjacent literals joined; in CMake the MATCH regex without its
escapes). Usage: scripts/check_bad_input.py [REPO_ROOT]
"""
import pathlib
import re
import sys

root = pathlib.Path(sys.argv[1] if len(sys.argv) > 1 else pathlib.Path(__file__).parent.parent)
table = (root / "docs" / "bad-input.md").read_text(encoding="utf-8")


def cells(line):
    return [c.strip() for c in line.strip().strip("|").split("|")]


def cc_body(text, name):
    m = re.search(r"^TEST(?:_P|_F)?\(\s*\w+\s*,\s*" + re.escape(name) + r"\s*\)", text, re.M)
    if not m:
        return None
    end = re.search(r"^(?:TEST|INSTANTIATE_TEST)", text[m.end():], re.M)
    return text[m.start(): m.end() + (end.start() if end else len(text))]


def cc_literals(body):
    lits = []
    pos = 0
    token = re.compile(r'R"([^(]*)\((.*?)\)\1"|"((?:[^"\\\n]|\\.)*)"', re.S)
    joined, last_end = None, None
    for m in token.finditer(body):
        s = m.group(2) if m.group(2) is not None else re.sub(
            r"\\(.)", lambda e: {"n": "\n", "t": "\t"}.get(e.group(1), e.group(1)), m.group(3))
        if joined is not None and body[last_end:m.start()].strip() == "":
            joined += s
        else:
            if joined is not None:
                lits.append(joined)
            joined = s
        last_end = m.end()
    if joined is not None:
        lits.append(joined)
    return lits


def absl_name(code):
    return "k" + "".join(p.capitalize() for p in code.lower().split("_"))


failures = []
rows = 0
for line in table.splitlines():
    if not line.startswith("|") or line.startswith("|---") or line.startswith("| Input"):
        continue
    c = cells(line)
    if len(c) != 5:
        failures.append(f"malformed row: {line}")
        continue
    rows += 1
    _input, _where, code, message, test = c
    t = re.findall(r"`([^`]+)`", test)
    if len(t) != 2:
        failures.append(f"{_input}: the Test cell must be `FILE` `TEST`")
        continue
    path, name = root / t[0], t[1]
    if not path.exists():
        failures.append(f"{_input}: {t[0]} does not exist")
        continue
    text = path.read_text(encoding="utf-8")
    if path.suffix == ".cc":
        body = cc_body(text, name)
        if body is None:
            failures.append(f"{_input}: no test {name} in {t[0]}")
            continue
        haystack = cc_literals(body)
    else:
        at = text.find(name)
        if at < 0:
            failures.append(f"{_input}: no test {name} in {t[0]}")
            continue
        nxt = text.find("pmon_cli_test(", at + len(name))
        body = text[at: nxt if nxt > 0 else len(text)]
        haystack = [body.replace("\\", "")]
    codes = re.findall(r"\b[A-Z][A-Z_]{4,}\b", code)
    wanted = [w for k in codes for w in (k, absl_name(k))]
    wanted += [f"EXIT {n}" for n in re.findall(r"exit (\d+)", code)]
    if not any(w in body for w in wanted):
        failures.append(f"{_input}: {name} asserts none of {wanted}")
    if message.startswith("—"):
        continue
    pieces = [p.strip("`") for p in re.split(r"`?…`?", message)]
    for p in pieces:
        if len(p) >= 3 and not any(p in h for h in haystack):
            failures.append(f"{_input}: {name} does not assert '{p}'")

if failures:
    print("\n".join(failures))
    print(f"bad-input table: {len(failures)} problem(s) in {rows} rows")
    sys.exit(1)
print(f"bad-input table: {rows} rows, each asserted by its test")
