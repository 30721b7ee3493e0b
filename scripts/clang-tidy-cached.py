#!/usr/bin/env python3
"""clang-tidy over pmcsim's library and CLI sources, in parallel, with a result cache.

Reads BUILD/compile_commands.json (CMAKE_EXPORT_COMPILE_COMMANDS is on) and, for each translation
unit under the library and CLI folders, runs clang's preprocessor (-E -C: comments are kept because
NOLINT lives in them) with the TU's flags. The key of a TU is the SHA-256 of its preprocessed text,
its flags, every .clang-tidy in the tree and clang-tidy's version, with the checkout's path
replaced by a placeholder so that a clone in another folder shares the cache. A TU whose key has a
clean result stored under the cache folder is not checked again, so a run after a change pays
for the changed TUs only (a changed header changes the key of every TU that includes it).
As in ccache's direct mode, a manifest keyed by the TU's source and flags lists every file its last
preprocessing read, by content; while none of them changed, the key is taken from the manifest and
the preprocessor is not run. (Also as in ccache: a new header that would shadow a listed one
earlier in the include path is not noticed; remove the cache folder after such a change.)

The compile commands are g++'s: warning flags (-W*, -Werror) and sanitizer flags are dropped, so
that clang-tidy reports its checks and nothing of clang's own warning set.

Usage: clang-tidy-cached.py [-p BUILD] [-j N] [--cache-dir DIR] [--no-cache] [--checks GLOB]
                            [FILE ...]
FILE limits the run to those sources. Exit 0 when every TU is clean, 1 when one has a finding,
2 on bad usage. Standard library only.
"""
import argparse
import concurrent.futures
import hashlib
import json
import os
import re
import shlex
import shutil
import subprocess
import sys
import threading
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
# The library and CLI folders; tests, bench and fuzz are not checked.
FOLDERS = ("core", "firmware", "phantoms", "tracker", "seqsim", "loop", "recon", "cli")
# TUs clang cannot parse, each with its reason. They are listed in every run's summary.
EXCLUDED = {
    # Debian 12's ITK 5.2 was configured with GCC only: itk_compiler_detection.h ends in
    # "#error Unsupported compiler" under clang (the same reason fuzz/reliability.cmake compiles
    # the readers without pmc_recon). register_itk_parts.hpp, included only here, goes unchecked.
    "recon/src/register_itk.cpp": "ITK 5.2's headers reject clang 14 (#error Unsupported compiler)",
}
# Bumped when the way a key is computed or a result is judged changes.
KEY_VERSION = "1"
DROP_PREFIXES = ("-W", "-fsanitize", "-fno-sanitize", "-fdiagnostics-color")


def fail_usage(msg):
    print(f"clang-tidy-cached: {msg}", file=sys.stderr)
    sys.exit(2)


def tool_path(name, override):
    path = override or shutil.which(name)
    if not path:
        fail_usage(f"{name} not found (install it: bash scripts/install-deps.sh)")
    return path


def clang_for(tidy):
    """The clang++ of clang-tidy's own LLVM (same front end and resource dir)."""
    sibling = os.path.join(os.path.dirname(os.path.realpath(tidy)), "clang++")
    if os.access(sibling, os.X_OK):
        return sibling
    return tool_path("clang++", None)


def flags_of(entry):
    """The TU's flags for clang: no compiler, output, -c, source, warnings or sanitizers."""
    args = entry["arguments"] if "arguments" in entry else shlex.split(entry["command"])
    out, skip = [], False
    for a in args[1:]:
        if skip:
            skip = False
            continue
        if a == "-o":
            skip = True
            continue
        if a == "-c" or a.startswith(DROP_PREFIXES):
            continue
        if os.path.abspath(os.path.join(entry["directory"], a)) == os.path.abspath(entry["file"]):
            continue
        out.append(a)
    return out


def config_text():
    """Every .clang-tidy in the checkout, with its path (clang-tidy reads the nearest one)."""
    parts = []
    for dirpath, dirnames, filenames in os.walk(ROOT):
        dirnames[:] = sorted(d for d in dirnames if d not in (".git", "build"))
        if ".clang-tidy" in filenames:
            path = os.path.join(dirpath, ".clang-tidy")
            with open(path, encoding="utf-8") as f:
                parts.append(os.path.relpath(path, ROOT) + "\n" + f.read())
    return "\n".join(parts)


def select(entries, only):
    chosen, excluded = [], []
    wanted = {os.path.abspath(p) for p in only}
    for e in entries:
        path = os.path.abspath(os.path.join(e["directory"], e["file"]))
        rel = os.path.relpath(path, ROOT)
        if rel.split(os.sep)[0] not in FOLDERS:
            continue
        if wanted and path not in wanted:
            continue
        if rel in EXCLUDED:
            excluded.append(rel)
            continue
        chosen.append((rel, path, e))
    return sorted(chosen), sorted(set(excluded))


_file_hashes = {}  # path -> SHA-256 of its content, or None when unreadable; one run's memo


def file_hash(path):
    if path not in _file_hashes:
        try:
            with open(path, "rb") as f:
                _file_hashes[path] = hashlib.sha256(f.read()).hexdigest()
        except OSError:
            _file_hashes[path] = None
    return _file_hashes[path]


def portable(path):
    return "@ROOT@" + path[len(ROOT):] if path.startswith(ROOT + os.sep) else path


def direct_key(opts, salt, rel, path, flags):
    """ccache's direct mode: the TU's key from a manifest of the files its last preprocessing
    read (source and every header, by content), without running the preprocessor."""
    h = hashlib.sha256()
    for part in (salt, rel, "\0".join(flags).replace(ROOT, "@ROOT@"), file_hash(path) or ""):
        h.update(part.encode())
        h.update(b"\0")
    mkey = h.hexdigest()
    manifest = os.path.join(opts.cache_dir, "manifests", mkey[:2], mkey + ".json")
    try:
        with open(manifest, encoding="utf-8") as f:
            m = json.load(f)
    except (OSError, ValueError):
        return None, manifest
    for name, digest in m["files"]:
        if file_hash(name.replace("@ROOT@", ROOT, 1)) != digest:
            return None, manifest
    os.utime(manifest)
    return m["key"], manifest


def write_manifest(manifest, key, directory, pre):
    names = set()
    for m in re.finditer(rb'^# \d+ "([^"<>]+)"', pre, re.MULTILINE):
        names.add(os.path.normpath(os.path.join(directory, m.group(1).decode(errors="replace"))))
    files = [[portable(n), file_hash(n)] for n in sorted(names)]
    if any(d is None for _, d in files):
        return
    os.makedirs(os.path.dirname(manifest), exist_ok=True)
    tmp = f"{manifest}.{os.getpid()}.{threading.get_ident()}"
    with open(tmp, "w", encoding="utf-8") as f:
        json.dump({"key": key, "files": files}, f)
    os.replace(tmp, manifest)


def key_of(opts, clang, salt, rel, path, entry):
    flags = flags_of(entry)
    key, manifest = direct_key(opts, salt, rel, path, flags)
    if key:
        return key, flags, ""
    pre = subprocess.run([clang, *flags, "-E", "-C", path], cwd=entry["directory"],
                         capture_output=True)
    if pre.returncode != 0:
        return None, flags, pre.stderr.decode(errors="replace")
    h = hashlib.sha256()
    for part in (salt, rel, "\0".join(flags).replace(ROOT, "@ROOT@")):
        h.update(part.encode())
        h.update(b"\0")
    h.update(pre.stdout.replace(ROOT.encode(), b"@ROOT@"))
    key = h.hexdigest()
    if not opts.no_cache:
        write_manifest(manifest, key, entry["directory"], pre.stdout)
    return key, flags, ""


def check(job):
    rel, path, entry, opts, clang, tidy, salt = job
    t0 = time.monotonic()
    key, flags, err = key_of(opts, clang, salt, rel, path, entry)
    if key is None:
        return rel, "failed", f"preprocessing failed:\n{err}", time.monotonic() - t0
    stamp = os.path.join(opts.cache_dir, key[:2], key)
    if not opts.no_cache and os.path.exists(stamp):
        os.utime(stamp)  # a stamp in use is never pruned
        return rel, "cached", "", time.monotonic() - t0
    cmd = [tidy, "--quiet", *([f"--checks={opts.checks}"] if opts.checks else []), path, "--",
           *flags]
    run = subprocess.run(cmd, cwd=entry["directory"], capture_output=True, text=True,
                         errors="replace")
    text = run.stdout + "".join(
        line + "\n" for line in run.stderr.splitlines()
        if not re.match(r"^\d+ (warning|error)s? generated\.$", line))
    clean = run.returncode == 0 and not re.search(r": (warning|error):", text)
    if clean and not opts.checks:
        os.makedirs(os.path.dirname(stamp), exist_ok=True)
        tmp = f"{stamp}.{os.getpid()}"
        with open(tmp, "w", encoding="utf-8") as f:
            f.write(rel + "\n")
        os.replace(tmp, stamp)
    return rel, "clean" if clean else "failed", text, time.monotonic() - t0


def prune(cache_dir, max_age_days=30):
    """Removes stamps unused for max_age_days (each is a few bytes; this bounds their number)."""
    limit = time.time() - max_age_days * 86400
    for dirpath, _, filenames in os.walk(cache_dir):
        for name in filenames:
            path = os.path.join(dirpath, name)
            try:
                if os.stat(path).st_mtime < limit:
                    os.remove(path)
            except OSError:
                pass


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("-p", dest="build", default=os.path.join(ROOT, "build", "ci"),
                    help="build folder with compile_commands.json (default build/ci)")
    ap.add_argument("-j", dest="jobs", type=int, default=int(os.environ.get("PMC_JOBS", "2")))
    ap.add_argument("--cache-dir", default=os.environ.get(
        "PMC_TIDY_CACHE", os.path.join(os.path.expanduser("~"), ".cache", "pmcsim", "clang-tidy")))
    ap.add_argument("--no-cache", action="store_true", help="check every TU, store nothing")
    ap.add_argument("--checks", help="override the check set (exploration; stores nothing)")
    ap.add_argument("--clang-tidy", help="clang-tidy binary (default: clang-tidy on PATH)")
    ap.add_argument("files", nargs="*")
    opts = ap.parse_args()
    if opts.jobs < 1:
        fail_usage(f"-j {opts.jobs}: must be >= 1")
    db = os.path.join(opts.build, "compile_commands.json")
    if not os.path.isfile(db):
        fail_usage(f"{db}: not found (configure first: cmake --preset ci)")
    with open(db, encoding="utf-8") as f:
        entries = json.load(f)
    tidy = tool_path("clang-tidy", opts.clang_tidy)
    clang = clang_for(tidy)
    version = subprocess.run([tidy, "--version"], capture_output=True, text=True).stdout
    salt = "\0".join((KEY_VERSION, version, config_text()))
    units, excluded = select(entries, opts.files)
    if not units:
        fail_usage("no translation unit selected")
    t0 = time.monotonic()
    jobs = [(rel, path, e, opts, clang, tidy, salt) for rel, path, e in units]
    counts = {"cached": 0, "clean": 0, "failed": 0}
    failed = []
    with concurrent.futures.ThreadPoolExecutor(max_workers=opts.jobs) as pool:
        for rel, status, text, _ in pool.map(check, jobs):
            counts[status] += 1
            if status == "failed":
                failed.append(rel)
                sys.stdout.write(text if text.endswith("\n") or not text else text + "\n")
    if not opts.no_cache:
        prune(opts.cache_dir)
    for rel in excluded:
        print(f"clang-tidy: not checked: {rel}: {EXCLUDED[rel]}")
    print(f"clang-tidy: {len(units)} TUs ({counts['cached']} cached, {counts['clean']} checked "
          f"clean, {counts['failed']} with findings) in {time.monotonic() - t0:.1f} s")
    for rel in failed:
        print(f"clang-tidy: FAILED {rel}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
