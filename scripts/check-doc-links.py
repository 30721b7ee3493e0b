#!/usr/bin/env python3
"""Checks that the documentation's links and file references point into the repository.

In every tracked markdown file:
  - each relative markdown link [text](target) resolves (relative to the file; #anchors ignored);
  - each path-like mention `dir/.../name.ext` whose first component is a tracked top-level entry
    (seqsim/, docs/, tests/, scripts/, ...) names a tracked file (globs like tests/x/*_test.cpp must
    match one); `pmc/LIB/name.hpp` is read as LIB's public header;
  - each bare source file name in backticks (`name.cpp`, `.hpp`, `.py`, `.sh`, `.cmake`) is the
    name of some tracked file.
In every tracked file (code comments, help text, scripts, CMake):
  - each docs/NAME.md exists, and a section quoted after it (docs/NAME.md, "Section") is a heading
    of that file;
  - no capitalised markdown name (README.md, CHANGELOG.md, ...) that is not in the repository.
HTML comments in markdown (placeholders for what is not built yet) are not checked.
Prints one line per problem (file:line: message) and exits 1 if there is any, else 0. Stdlib only;
run from anywhere inside the repository:  python3 scripts/check-doc-links.py
"""
import fnmatch
import os
import re
import subprocess
import sys

SOURCE_EXT = (".cpp", ".hpp", ".py", ".sh", ".cmake")
TEXT_EXT = (".cpp", ".hpp", ".h", ".py", ".sh", ".cmake", ".txt", ".md", ".toml", ".json", ".env",
            ".supp", ".yml", ".yaml")
LINK = re.compile(r"\[[^\]]*\]\(([^)\s]+)(?:\s+\"[^\"]*\")?\)")
BACKTICK = re.compile(r"`([^`\n]+)`")
PATH = re.compile(r"(?<![\w./~$-])((?:\.?[\w-]+/)+[\w.*<>{}-]*\.[A-Za-z0-9*]+)")
DOC_REF = re.compile(r"(?<![\w./-])(docs/[\w.-]+\.md)(?:,?\s*\"([^\"]+)\")?")
# A document named in capitals (MEASURED.md, ARCHITECTURE.md): project documents, never outputs.
MD_NAME = re.compile(r"(?<![\w./-])([A-Z][A-Z_-]*\.md)\b")
COMMENT = re.compile(r"<!--.*?-->", re.S)


def git(*args):
    return subprocess.run(["git", *args], capture_output=True, text=True, check=True).stdout


def headings(path):
    out = []
    in_code = False
    with open(path, encoding="utf-8") as f:
        for line in f:
            if line.startswith("```"):
                in_code = not in_code
            elif not in_code and line.startswith("#"):
                out.append(line.lstrip("#").strip().lower())
    return out


def main():
    root = git("rev-parse", "--show-toplevel").strip()
    os.chdir(root)
    files = [f for f in git("ls-files").splitlines() if os.path.isfile(f)]
    tracked = set(files)
    tops = {f.split("/", 1)[0] for f in files}
    basenames = {os.path.basename(f) for f in files}
    dirs = {os.path.dirname(f) for f in files}
    dirs |= {d.rsplit("/", i)[0] for d in list(dirs) for i in range(1, d.count("/") + 1)}
    problems = []

    def exists(path):
        path = os.path.normpath(path)
        if any(c in path for c in "*?<>{}"):
            if any(c in path for c in "<>{}"):
                return True  # a pattern with placeholders (tests/<folder>/...): not checkable
            return any(fnmatch.fnmatch(f, path) for f in files)
        return path in tracked or path in dirs

    def check_path(md, n, mention):
        mention = mention.rstrip(".,;:)")
        first = mention.split("/", 1)[0]
        if mention.startswith("pmc/"):
            parts = mention.split("/")
            if len(parts) >= 3:
                lib = parts[1]
                candidates = [f"{lib}/include/{mention}", f"firmware/{lib}/include/{mention}"]
                if not any(exists(c) for c in candidates):
                    problems.append(f"{md}:{n}: `{mention}`: no such public header")
            return
        if first not in tops:
            return  # an output path, a build path or an example (results/, build/, DIR/...)
        if not exists(mention):
            problems.append(f"{md}:{n}: {mention}: not a file in the repository")

    for md in (f for f in files if f.endswith(".md")):
        base = os.path.dirname(md)
        with open(md, encoding="utf-8") as f:
            content = f.read()
        # Blank out comments but keep their newlines, so line numbers stay right.
        content = COMMENT.sub(lambda m: "\n" * m.group(0).count("\n"), content)
        for n, line in enumerate(content.splitlines(), 1):
            for target in LINK.findall(line):
                if re.match(r"[a-z]+:", target) or target.startswith("#"):
                    continue
                path = target.split("#", 1)[0]
                if path and not exists(os.path.join(base, path)):
                    problems.append(f"{md}:{n}: link {target}: no such file")
            text = LINK.sub(" ", line)
            for mention in PATH.findall(text):
                check_path(md, n, mention)
            for code in BACKTICK.findall(text):
                tok = code.strip()
                if re.fullmatch(r"[\w.-]+", tok) and tok.endswith(SOURCE_EXT) \
                        and tok not in basenames:
                    problems.append(f"{md}:{n}: `{tok}`: no tracked file of that name")

    heads = {}
    for path in files:
        if path == "scripts/check-doc-links.py":
            continue  # its own docstring names examples
        if not path.endswith(TEXT_EXT) and "." in os.path.basename(path):
            continue
        try:
            with open(path, encoding="utf-8") as f:
                lines = f.readlines()
        except (UnicodeDecodeError, OSError):
            continue
        for n, line in enumerate(lines, 1):
            for doc, section in DOC_REF.findall(line):
                if doc not in tracked:
                    problems.append(f"{path}:{n}: {doc}: no such file")
                elif section:
                    if doc not in heads:
                        heads[doc] = headings(doc)
                    want = section.strip().lower()
                    if not any(want in h for h in heads[doc]):
                        problems.append(f"{path}:{n}: {doc} has no section \"{section}\"")
            for name in MD_NAME.findall(line):
                if name not in basenames:
                    problems.append(f"{path}:{n}: {name}: not a file in the repository")

    for p in problems:
        print(p)
    if problems:
        print(f"check-doc-links: {len(problems)} problem(s)", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
