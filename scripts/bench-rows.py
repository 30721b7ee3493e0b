#!/usr/bin/env python3
"""Rows for docs/performance.md from a benchmark's output.

Reads Google Benchmark JSON (a binary run with --benchmark_format=json or --benchmark_out=F.json)
or a `/usr/bin/time -v` log (the program's own output may be mixed in), and prints one markdown
row per benchmark (or one for the timed command) in the table's column order:

    | date | commit | area | measurement | command | figure | conditions |

The date is now (or the JSON context's), the commit `git rev-parse --short HEAD` of the
current directory unless --commit is given. Stdlib only.

    python3 scripts/bench-rows.py --command "build/release/bench/bench_seqsim" --area engine out.json
    /usr/bin/time -v pmcsim reproduce all 2> t.log
    python3 scripts/bench-rows.py --command "/usr/bin/time -v pmcsim reproduce all" --area reproduce t.log

Exit 2 with one line on bad usage or an input that is neither format.
"""
import argparse
import datetime
import json
import re
import subprocess
import sys

COLUMNS = ["date", "commit", "area", "measurement", "command", "figure", "conditions"]
# Keys of a Google Benchmark entry that are not user counters.
STANDARD_KEYS = {
    "name", "family_index", "per_family_instance_index", "run_name", "run_type", "repetitions",
    "repetition_index", "threads", "iterations", "real_time", "cpu_time", "time_unit",
    "aggregate_name", "aggregate_unit", "error_occurred", "error_message", "label",
}


def fail(message):
    print(f"bench-rows: {message}", file=sys.stderr)
    sys.exit(2)


def cell(text):
    return str(text).replace("|", "\\|").replace("\n", " ").strip()


def row(values):
    return "| " + " | ".join(cell(values[c]) for c in COLUMNS) + " |"


def git_commit():
    try:
        out = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True,
                             text=True, check=True)
        return out.stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "?"


def number(x):
    """A figure with a few significant digits, without exponent noise for ordinary sizes."""
    if isinstance(x, bool) or not isinstance(x, (int, float)):
        return str(x)
    if x == 0:
        return "0"
    if abs(x) >= 1e6 or abs(x) < 1e-3:
        return f"{x:.3g}"
    return f"{x:.4g}"


UNIT_S = {"ns": 1e-9, "us": 1e-6, "ms": 1e-3, "s": 1.0}


def duration(value, unit):
    """A Google Benchmark time in its unit -> '1.23 ms' in the unit that reads best."""
    if not isinstance(value, (int, float)) or unit not in UNIT_S:
        return f"{value} {unit}"
    s = value * UNIT_S[unit]
    for name, scale in (("s", 1.0), ("ms", 1e-3), ("µs", 1e-6)):
        if abs(s) >= scale:
            return f"{s / scale:.3g} {name}"
    return f"{s / 1e-9:.3g} ns"


def benchmark_rows(doc, base):
    context = doc.get("context", {})
    conditions = []
    if "num_cpus" in context:
        conditions.append(f"{context['num_cpus']} CPUs")
    if context.get("load_avg"):
        conditions.append("load " + "/".join(f"{v:.1f}" for v in context["load_avg"]))
    if context.get("library_build_type"):
        conditions.append(f"benchmark library {context['library_build_type']}")
    date = base["date"]
    if base["date_from_input"] and context.get("date"):
        date = context["date"][:16].replace("T", " ")
    rows = []
    for b in doc.get("benchmarks", []):
        name = b.get("name", "?")
        if b.get("error_occurred"):
            figure = "error: " + b.get("error_message", "")
        else:
            unit = b.get("time_unit", "ns")
            parts = [f"real {duration(b.get('real_time'), unit)}",
                     f"CPU {duration(b.get('cpu_time'), unit)} (main thread)"]
            if "iterations" in b:
                parts.append(f"{b['iterations']} iterations")
            for key, value in b.items():
                if key not in STANDARD_KEYS and isinstance(value, (int, float)):
                    parts.append(f"{key} {number(value)}")
            if b.get("label"):
                parts.append(b["label"])
            figure = ", ".join(parts)
        values = dict(base)
        values.update(date=date, figure=figure,
                      measurement=f"{base['measurement']}: {name}" if base["measurement"] else name,
                      conditions=base["conditions"] or ", ".join(conditions))
        rows.append(row(values))
    if not rows:
        fail("the JSON holds no benchmarks")
    return rows


TIME_FIELDS = {
    "command": re.compile(r'^\s*Command being timed: "(.*)"\s*$'),
    "user": re.compile(r"^\s*User time \(seconds\): ([0-9.]+)\s*$"),
    "sys": re.compile(r"^\s*System time \(seconds\): ([0-9.]+)\s*$"),
    "wall": re.compile(r"^\s*Elapsed \(wall clock\) time \(h:mm:ss or m:ss\): ([0-9:.]+)\s*$"),
    "rss_kb": re.compile(r"^\s*Maximum resident set size \(kbytes\): ([0-9]+)\s*$"),
    "vcs": re.compile(r"^\s*Voluntary context switches: ([0-9]+)\s*$"),
    "exit": re.compile(r"^\s*Exit status: ([0-9]+)\s*$"),
}


def wall_text(text):
    """'1:02:03.4' or '7:27.80' -> '1:02:03.4' / '7:27.8' (as time prints it, trailing zero cut)."""
    parts = text.split(":")
    seconds = float(parts[-1])
    head = ":".join(parts[:-1])
    return f"{head}:{seconds:04.1f}" if head else f"{seconds:.1f} s"


def time_rows(lines, base):
    found = {}
    for line in lines:
        for key, pattern in TIME_FIELDS.items():
            m = pattern.match(line)
            if m:
                found[key] = m.group(1)
    if not {"user", "sys", "wall"} <= found.keys():
        return None
    user, system = float(found["user"]), float(found["sys"])
    parts = [f"{wall_text(found['wall'])} wall",
             f"{user:.1f} + {system:.1f} = {user + system:.1f} CPU-s"]
    if "rss_kb" in found:
        kb = int(found["rss_kb"])
        if kb >= 2**20:
            parts.append(f"{kb * 1024 / 1e9:.2f} GB peak RSS ({kb / 2**20:.2f} GiB)")
        else:
            parts.append(f"{kb / 1024:.0f} MiB peak RSS")
    if "vcs" in found:
        parts.append(f"{int(found['vcs']):,} voluntary context switches")
    if found.get("exit", "0") != "0":
        parts.append(f"exit status {found['exit']}")
    values = dict(base)
    values.update(measurement=base["measurement"] or found.get("command", "timed command"),
                  figure=", ".join(parts))
    return [row(values)]


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("input", help="Google Benchmark JSON or a /usr/bin/time -v log; - for stdin")
    p.add_argument("--command", required=True, help="the command that produced the input")
    p.add_argument("--area", default="", help="engine, recon, reproduce, ... (the table's area)")
    p.add_argument("--measurement", default="", help="what was measured (default: from the input)")
    p.add_argument("--conditions", default="", help="machine and load (default: from the input)")
    p.add_argument("--date", help="YYYY-MM-DD (default: the input's, else today)")
    p.add_argument("--commit", help="default: git rev-parse --short HEAD")
    p.add_argument("--header", action="store_true", help="print the table's header first")
    a = p.parse_args()
    if a.date and not re.fullmatch(r"\d{4}-\d{2}-\d{2}( \d{2}:\d{2})?", a.date):
        fail(f"--date={a.date} must be YYYY-MM-DD or 'YYYY-MM-DD HH:MM'")
    try:
        text = sys.stdin.read() if a.input == "-" else open(a.input, encoding="utf-8").read()
    except OSError as e:
        fail(f"cannot read {a.input}: {e.strerror}")
    base = {
        "date": a.date or datetime.datetime.now().strftime("%Y-%m-%d %H:%M"),
        "date_from_input": not a.date,
        "commit": a.commit or git_commit(), "area": a.area, "measurement": a.measurement,
        "command": f"`{a.command}`", "figure": "", "conditions": a.conditions,
    }
    rows = None
    stripped = text.lstrip()
    if stripped.startswith("{"):
        try:
            doc = json.loads(stripped)
        except json.JSONDecodeError as e:
            fail(f"{a.input}: not valid JSON (line {e.lineno}: {e.msg})")
        if not isinstance(doc, dict) or "benchmarks" not in doc:
            fail(f"{a.input}: JSON without a 'benchmarks' array (not Google Benchmark output)")
        rows = benchmark_rows(doc, base)
    else:
        rows = time_rows(text.splitlines(), base)
    if rows is None:
        fail(f"{a.input}: neither Google Benchmark JSON nor a /usr/bin/time -v log "
             "(no 'User time', 'System time' and 'Elapsed (wall clock)' lines)")
    if a.header:
        print("| " + " | ".join(COLUMNS) + " |")
        print("|" + "---|" * len(COLUMNS))
    print("\n".join(rows))


if __name__ == "__main__":
    main()
