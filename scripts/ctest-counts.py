#!/usr/bin/env python3
"""Counts of one ctest run from its JUnit file (`ctest --output-junit FILE`).

Prints "PASSED FAILED SKIPPED" on stdout, and on stderr one line per skipped test with the reason
its output gives (googletest's GTEST_SKIP message, or ctest's own "not run" cause). A test counts as
skipped when ctest reports it skipped or not run (gtest_discover_tests marks "[  SKIPPED ]" output as
skipped); failed when it failed or timed out; passed otherwise.

Usage: ctest-counts.py JUNIT.xml [--stage NAME]
"""
import argparse
import sys
import xml.etree.ElementTree as ET


def skip_reason(out: str) -> str:
    """googletest prints "FILE:LINE: Skipped", then the message, then "[  SKIPPED ] NAME"."""
    lines = out.splitlines()
    for i, line in enumerate(lines):
        if line.rstrip().endswith(": Skipped"):
            msg = []
            for nxt in lines[i + 1:]:
                if nxt.startswith("[  SKIPPED ]"):
                    break
                msg.append(nxt.strip())
            text = " ".join(m for m in msg if m)
            return text or "skipped without a message"
    if "[  SKIPPED ]" in out:
        return "skipped without a message"
    return "not run (ctest: a required file, fixture or resource is missing)"


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("junit")
    ap.add_argument("--stage", default="")
    opts = ap.parse_args()
    try:
        root = ET.parse(opts.junit).getroot()
    except (OSError, ET.ParseError) as e:
        print(f"ctest-counts: {opts.junit}: cannot read the JUnit file: {e}", file=sys.stderr)
        print("0 0 0")
        return 0
    passed = failed = skipped = 0
    prefix = f"{opts.stage}: " if opts.stage else ""
    for case in root.iter("testcase"):
        status = case.get("status", "run")
        out = "".join(t.text or "" for t in case.iter("system-out"))
        if case.find("failure") is not None or case.find("error") is not None or status == "fail":
            failed += 1
        elif case.find("skipped") is not None or status in ("notrun", "disabled"):
            skipped += 1
            print(f"{prefix}skipped {case.get('name')}: {skip_reason(out)}", file=sys.stderr)
        else:
            passed += 1
    print(passed, failed, skipped)
    return 0


if __name__ == "__main__":
    sys.exit(main())
