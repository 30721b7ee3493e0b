#!/usr/bin/env python3
"""Checks each library's real link closure against docs/ARCHITECTURE.md's dependency table.

The table sits between <!-- dependency-table:begin --> and <!-- dependency-table:end -->, one row
per CMake target: library | target | may link (pmcsim) | must not link (third-party). The link
graph comes from the configured build (`cmake --graphviz`, which follows every link edge: PUBLIC,
PRIVATE, INTERFACE, and those of imported targets). For each row, the closure of its target must
hold no pmcsim target outside "may link" and nothing of a third-party package under "must not
link". Each violation is one line, e.g.
  pmc_seqsim links pmc_tracker (docs/ARCHITECTURE.md allows: phantoms, core)

Usage: check-deps.py [-p BUILD] [--dot FILE] [--table FILE]
BUILD defaults to build/ci (configured: cmake --preset ci); --dot reads a graph already written
by `cmake --graphviz=FILE` instead of writing one. Exit 0 when clean, 1 on a violation, 2 on bad
input (a malformed table, a target missing from the build, an unknown third-party name).
Standard library only.
"""
import argparse
import collections
import os
import re
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BEGIN, END = "<!-- dependency-table:begin -->", "<!-- dependency-table:end -->"
NONE = ("—", "-", "")

# Third-party package -> patterns matched against graph nodes: imported target names
# (cmake/PmcDependencies.cmake) and the library files that imported targets link by path.
PACKAGES = {
    "Boost": [r"^Boost::", r"/libboost_[^/]*$"],
    "ITK": [r"^ITK", r"^itk", r"/lib(ITK|itk)[^/]*$"],
    "ISMRMRD": [r"^ISMRMRD::", r"/libismrmrd[^/]*$"],
    "HDF5": [r"^HDF5::", r"^hdf5", r"/libhdf5[^/]*$"],
    "Eigen3": [r"^Eigen3::"],
    "FFTW": [r"^PkgConfig::FFTW3F$", r"/libfftw3f[^/]*$"],
    "Threads": [r"^Threads::", r"/libpthread[^/]*$", r"^-pthread$"],
    "PNG": [r"^PNG::", r"/libpng[^/]*$"],
    "ZLIB": [r"^ZLIB::", r"/libz\.[^/]*$"],
    "nlohmann_json": [r"^nlohmann_json::"],
    "tomlplusplus": [r"^tomlplusplus::"],
}


def die(msg):
    print(f"check-deps: {msg}", file=sys.stderr)
    sys.exit(2)


def split_names(cell):
    cell = cell.strip()
    if cell in NONE:
        return []
    return [n.strip() for n in cell.split(",") if n.strip()]


def read_table(path):
    with open(path, encoding="utf-8") as f:
        text = f.read()
    if BEGIN not in text or END not in text:
        die(f"{path}: markers {BEGIN} and {END} not found")
    body = text.split(BEGIN, 1)[1].split(END, 1)[0]
    rows = [line for line in body.splitlines() if line.strip().startswith("|")]
    if len(rows) < 3:
        die(f"{path}: dependency table has no rows")
    header = [c.strip().lower() for c in rows[0].strip().strip("|").split("|")]
    if len(header) != 4 or not header[0].startswith("library") or not header[1].startswith(
            "target"):
        die(f"{path}: table header {rows[0].strip()!r}: expected "
            "library | target | may link (pmcsim) | must not link (third-party)")
    table = collections.OrderedDict()
    for line in rows[2:]:
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) != 4:
            die(f"{path}: row {line.strip()!r}: expected 4 cells, got {len(cells)}")
        lib, target, may, must_not = cells
        for name in split_names(must_not):
            if name not in PACKAGES:
                die(f"{path}: row {lib}: third-party name {name!r}: expected one of "
                    f"{', '.join(PACKAGES)}")
        table[lib] = {"target": target, "may": split_names(may), "must_not": split_names(must_not)}
    for lib, row in table.items():
        for name in row["may"]:
            if name != "*" and name not in table:
                die(f"{path}: row {lib}: may-link name {name!r} is not a library of the table")
    return table


def write_graph(build, out_dir):
    if not os.path.isfile(os.path.join(build, "CMakeCache.txt")):
        die(f"{build}: not a configured build folder (cmake --preset ci)")
    dot = os.path.join(out_dir, "deps.dot")
    run = subprocess.run(["cmake", f"--graphviz={dot}", "."], cwd=build, capture_output=True,
                         text=True)
    if run.returncode != 0 or not os.path.isfile(dot):
        die(f"cmake --graphviz failed in {build}:\n{run.stdout}{run.stderr}")
    return dot


def read_graph(dot):
    """node label -> set of labels it links (direct edges of every style)."""
    labels, edges = {}, collections.defaultdict(set)
    node = re.compile(r'^\s*"(node\d+)" \[ label = "([^"]*)"')
    edge = re.compile(r'^\s*"(node\d+)" -> "(node\d+)"')
    with open(dot, encoding="utf-8") as f:
        for line in f:
            if m := node.match(line):
                labels[m.group(1)] = m.group(2).split("\\n")[0]
            elif m := edge.match(line):
                edges[m.group(1)].add(m.group(2))
    graph = collections.defaultdict(set)
    for src, dsts in edges.items():
        graph[labels[src]].update(labels[d] for d in dsts)
    return set(labels.values()), graph


def closure(graph, start):
    """Every node reachable from start, each with the node it was reached from."""
    parent, queue = {start: None}, collections.deque([start])
    while queue:
        n = queue.popleft()
        for m in sorted(graph.get(n, ())):
            if m not in parent:
                parent[m] = n
                queue.append(m)
    del parent[start]
    return parent


def via(parent, start, node):
    chain = [node]
    while parent.get(chain[-1]) not in (None, start):
        chain.append(parent[chain[-1]])
    return "" if len(chain) == 1 else f" via {' -> '.join(reversed(chain[1:]))}"


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("-p", dest="build", default=os.path.join(ROOT, "build", "ci"))
    ap.add_argument("--dot", help="graph written by cmake --graphviz (default: write one)")
    ap.add_argument("--table", default=os.path.join(ROOT, "docs", "ARCHITECTURE.md"))
    opts = ap.parse_args()
    table = read_table(opts.table)
    doc = os.path.relpath(opts.table, ROOT)
    with tempfile.TemporaryDirectory() as tmp:
        nodes, graph = read_graph(opts.dot or write_graph(opts.build, tmp))
    ours = {row["target"]: lib for lib, row in table.items()}
    problems = []
    for lib, row in table.items():
        target = row["target"]
        if target not in nodes:
            die(f"{doc}: row {lib}: target {target} is not in the build's link graph")
        reach = closure(graph, target)
        allowed = set(table) if "*" in row["may"] else set(row["may"])
        for node in sorted(reach):
            if node in ours:
                if ours[node] not in allowed:
                    allows = ", ".join(row["may"]) or "none"
                    problems.append(f"{target} links {node}{via(reach, target, node)} "
                                    f"({doc} allows: {allows})")
            elif node.startswith("pmc_"):
                problems.append(f"{target} links {node}{via(reach, target, node)}, a pmcsim "
                                f"target that {doc}'s table does not list")
        for pkg in row["must_not"]:
            hits = sorted(n for n in reach if any(re.search(p, n) for p in PACKAGES[pkg]))
            if hits:
                problems.append(f"{target} links {pkg} ({hits[0]}{via(reach, target, hits[0])}; "
                                f"{doc} forbids: {', '.join(row['must_not'])})")
    for p in problems:
        print(f"check-deps: {p}")
    if problems:
        print(f"check-deps: {len(problems)} forbidden links")
        return 1
    print(f"check-deps: {len(table)} targets link only what {doc} allows")
    return 0


if __name__ == "__main__":
    sys.exit(main())
