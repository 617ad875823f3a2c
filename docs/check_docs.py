#!/usr/bin/env python3
"""Check that the user guide stays true (stdlib only).

Run from anywhere: ``python3 docs/check_docs.py``. It exits 0 when every check
passes, else 1 with one line per failure (file:line: what). It checks:

1. Links. Every relative link and image path in README.md, CHANGELOG.md,
   ARCHITECTURE.md, ros/README.md and docs/*.md resolves to a file or directory
   of the repository; a ``#anchor`` (into a Markdown file, or the page itself)
   names a heading that exists, by GitHub's slug rules.
2. Commands. In those pages except CHANGELOG.md (history may name flags that are
   gone), every command line of a shell code block (info string ``sh``, ``bash``,
   ``shell`` or ``console``; in ``console`` blocks only lines starting with ``$ ``)
   and every inline code span that starts with ``repose `` or ``repose-server ``
   is checked against the binaries' own ``--help``: the subcommand path exists and
   every ``--flag`` is one that subcommand lists. Recognised forms:
   ``repose …``, ``repose-server …``, a path ending in either (``target/release/
   repose-server …``), ``cargo run [--release] -p repose-server -- …``,
   ``cargo run -p repose-cli -- …`` and ``python -m repose_client …``; leading
   ``NAME=value`` environment assignments are skipped. For other ``cargo``
   commands, ``-p PACKAGE`` must be a workspace package and ``--bench``,
   ``--example`` and ``--test`` must name a target of it.

Binaries: ``REPOSE_BIN`` (default target/debug/repose) and ``REPOSE_SERVER_BIN``
(default target/debug/repose-server); ``REPOSE_PYTHON`` (default
target/venv/bin/python) for ``python -m repose_client`` lines, which are skipped
with a note when that interpreter or its ``repose_client`` is missing.
Output, listings and anything not meant to be checked go in ```text blocks.
"""

from __future__ import annotations

import os
import re
import shlex
import subprocess
import sys
import unicodedata
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

LINK_PAGES = ["README.md", "CHANGELOG.md", "ARCHITECTURE.md", "ros/README.md"]
NO_COMMAND_PAGES = {"CHANGELOG.md"}
SHELL_INFO = {"sh", "bash", "shell", "console"}


def pages() -> list[Path]:
    found = [ROOT / p for p in LINK_PAGES if (ROOT / p).exists()]
    found += sorted((ROOT / "docs").glob("*.md"))
    return found


def rel(path: Path) -> str:
    try:
        return str(path.relative_to(ROOT))
    except ValueError:
        return str(path)


# --------------------------------------------------------------------------
# Markdown structure: fenced blocks, inline code, headings.

FENCE = re.compile(r"^(\s*)(`{3,}|~{3,})(.*)$")


def split_blocks(text: str):
    """Yield ("text", line_no, line) for prose lines and
    ("code", start_line_no, info, [lines]) for fenced code blocks."""
    lines = text.split("\n")
    i = 0
    while i < len(lines):
        m = FENCE.match(lines[i])
        if m:
            fence, info = m.group(2), m.group(3).strip()
            start = i + 1
            body = []
            i += 1
            while i < len(lines):
                close = FENCE.match(lines[i])
                if close and close.group(2)[0] == fence[0] and len(close.group(2)) >= len(fence) \
                        and not close.group(3).strip():
                    break
                body.append(lines[i])
                i += 1
            yield ("code", start, info.split()[0].lower() if info else "", body)
            i += 1
            continue
        yield ("text", i + 1, lines[i])
        i += 1


INLINE_CODE = re.compile(r"(`+)(.+?)(?<!`)\1(?!`)")


def strip_inline_code(line: str) -> str:
    return INLINE_CODE.sub(lambda m: " " * len(m.group(0)), line)


def github_slug(heading: str) -> str:
    """GitHub's anchor for a heading: markup and punctuation dropped (hyphens and
    underscores kept), lower case, spaces to hyphens."""
    text = re.sub(r"!\[([^\]]*)\]\([^)]*\)", r"\1", heading)
    text = re.sub(r"\[([^\]]*)\]\([^)]*\)", r"\1", text)
    text = re.sub(r"<[^>]+>", "", text)
    text = text.replace("`", "").replace("*", "")
    text = text.strip().lower()
    out = []
    for ch in text:
        cat = unicodedata.category(ch)
        if ch in "-_" or ch == " " or cat[0] in "LN" or cat == "Mn":
            out.append("-" if ch == " " else ch)
    return "".join(out)


def anchors_of(path: Path, cache: dict) -> set:
    if path in cache:
        return cache[path]
    slugs: set = set()
    counts: dict = {}
    text = path.read_text(encoding="utf-8")
    for item in split_blocks(text):
        if item[0] != "text":
            continue
        m = re.match(r"^ {0,3}(#{1,6})\s+(.*?)\s*#*\s*$", item[2])
        if not m:
            continue
        slug = github_slug(m.group(2))
        n = counts.get(slug, 0)
        counts[slug] = n + 1
        slugs.add(slug if n == 0 else f"{slug}-{n}")
    # Explicit HTML anchors.
    for m in re.finditer(r'<a\s+(?:name|id)="([^"]+)"', text):
        slugs.add(m.group(1))
    cache[path] = slugs
    return slugs


# --------------------------------------------------------------------------
# 1. Links.

LINK = re.compile(r"!?\[(?:[^\[\]]|\[[^\]]*\])*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")
REF_DEF = re.compile(r"^\s{0,3}\[[^\]]+\]:\s*<?(\S+?)>?(?:\s+.*)?$")
HTML_SRC = re.compile(r"<(?:img|a)\b[^>]*?\b(?:src|href)=\"([^\"]+)\"", re.I)


def check_links(page: Path, failures: list, anchor_cache: dict) -> None:
    text = page.read_text(encoding="utf-8")
    for item in split_blocks(text):
        if item[0] != "text":
            continue
        _, line_no, line = item
        prose = strip_inline_code(line)
        targets = [m.group(1) for m in LINK.finditer(prose)]
        m = REF_DEF.match(prose)
        if m:
            targets.append(m.group(1))
        targets += [m.group(1) for m in HTML_SRC.finditer(prose)]
        for target in targets:
            problem = link_problem(page, target, anchor_cache)
            if problem:
                failures.append(f"{rel(page)}:{line_no}: link `{target}`: {problem}")


def link_problem(page: Path, target: str, anchor_cache: dict):
    if re.match(r"^[a-z][a-z0-9+.-]*:", target, re.I):  # http:, https:, mailto:, …
        return None
    path_part, _, anchor = target.partition("#")
    path_part = path_part.split("?")[0]
    if path_part.startswith("/"):
        return "absolute paths do not resolve on GitHub; use a relative one"
    dest = (page.parent / path_part).resolve() if path_part else page
    if not dest.exists():
        return f"no such file ({rel(dest)})"
    try:
        dest.relative_to(ROOT)
    except ValueError:
        return "points outside the repository"
    if anchor:
        if dest.is_dir() or dest.suffix.lower() != ".md":
            return None  # line anchors into source files etc. are GitHub's business
        if anchor not in anchors_of(dest, anchor_cache):
            return f"no heading with the anchor #{anchor} in {rel(dest)}"
    return None


# --------------------------------------------------------------------------
# 2. Commands against --help.

class Help:
    """The parsed --help of one (sub)command."""

    def __init__(self, subcommands: set, flags: dict, positionals: bool):
        self.subcommands = subcommands  # names
        self.flags = flags  # "--name" or "-x" -> takes a value
        self.positionals = positionals


class Tool:
    def __init__(self, name: str, argv0: list, kind: str):
        self.name, self.argv0, self.kind = name, argv0, kind
        self.cache: dict = {}
        self.missing = None

    def help(self, path: tuple):
        if path in self.cache:
            return self.cache[path]
        try:
            out = subprocess.run(self.argv0 + list(path) + ["--help"], capture_output=True,
                                 text=True, timeout=60, cwd=ROOT)
        except (OSError, subprocess.TimeoutExpired) as e:
            self.missing = f"cannot run {' '.join(self.argv0)}: {e}"
            self.cache[path] = None
            return None
        if out.returncode != 0:
            self.cache[path] = None
            if not path:
                self.missing = f"{' '.join(self.argv0)} --help failed: {out.stderr.strip()[:300]}"
            return None
        parsed = parse_clap(out.stdout) if self.kind == "clap" else parse_argparse(out.stdout)
        self.cache[path] = parsed
        return parsed


def parse_clap(text: str) -> Help:
    subcommands, flags, section = set(), {"-h": False, "--help": False}, None
    positionals = False
    for line in text.splitlines():
        if re.match(r"^[A-Z][A-Za-z ]*:$", line.strip()) and not line.startswith(" "):
            section = line.strip()[:-1]
            continue
        if section == "Commands":
            m = re.match(r"^  (\S+)", line)
            if m:
                subcommands.add(m.group(1))
        elif section == "Arguments":
            if re.match(r"^  <", line) or re.match(r"^  \[", line):
                positionals = True
        elif section == "Options":
            m = re.match(r"^\s+((?:-\w, )?--?[\w-]+(?: <[^>]+>(?:\.\.\.)?)?)", line)
            if m:
                spec = m.group(1)
                takes = "<" in spec
                for name in re.findall(r"(?<![\w-])(--?[\w-]+)", spec.split("<")[0]):
                    flags[name] = takes
    return Help(subcommands, flags, positionals)


def parse_argparse(text: str) -> Help:
    subcommands, flags, section = set(), {}, None
    positionals = False
    for line in text.splitlines():
        m = re.match(r"^  \{([\w,-]+)\}", line)
        if m and section == "positional arguments":
            subcommands = set(m.group(1).split(","))
        if re.match(r"^[a-z][a-z ]*:$", line):
            section = line[:-1]
            continue
        if section in ("options", "optional arguments"):
            m = re.match(r"^  (-.*?)(?:\s{2,}|$)", line)
            if m:
                for part in m.group(1).split(", "):
                    bits = part.split(" ", 1)
                    flags[bits[0]] = len(bits) > 1
        elif section == "positional arguments":
            if re.match(r"^  [a-z]", line) and not subcommands:
                positionals = True
    return Help(subcommands, flags, positionals)


def tools():
    bin_dir = ROOT / "target" / "debug"
    repose = os.environ.get("REPOSE_BIN", str(bin_dir / "repose"))
    server = os.environ.get("REPOSE_SERVER_BIN", str(bin_dir / "repose-server"))
    python = os.environ.get("REPOSE_PYTHON", str(ROOT / "target" / "venv" / "bin" / "python"))
    return {
        "repose": Tool("repose", [repose], "clap"),
        "repose-server": Tool("repose-server", [server], "clap"),
        "python": Tool("python -m repose_client", [python, "-m", "repose_client"], "argparse"),
    }


def workspace_packages() -> dict:
    """Package name -> its directory, from the workspace's Cargo.toml files."""
    packages = {}
    members = re.search(r"members\s*=\s*\[([^\]]*)\]", (ROOT / "Cargo.toml").read_text())
    for member in re.findall(r'"([^"]+)"', members.group(1) if members else ""):
        manifest = ROOT / member / "Cargo.toml"
        if manifest.exists():
            m = re.search(r'^name\s*=\s*"([^"]+)"', manifest.read_text(), re.M)
            if m:
                packages[m.group(1)] = ROOT / member
    return packages


OPERATORS = {"|", "||", "&", "&&", ";", ";;", "(", ")"}
REDIRECTS = {">", ">>", "<", "<<", ">&", "&>", "2>", "2>>", "<<<"}


def shell_commands(lines: list, console: bool):
    """Logical command lines of a shell block: (line offset, tokens)."""
    pending, start = "", None
    for i, raw in enumerate(lines):
        line = raw
        if not pending:
            if console:
                if not line.lstrip().startswith("$ "):
                    continue
                line = line.lstrip()[2:]
            start = i
        text = (pending + "\n" + line) if pending else line
        if text.rstrip().endswith("\\"):
            pending = text.rstrip()[:-1]
            continue
        try:
            lexer = shlex.shlex(text, posix=True, punctuation_chars=True)
            lexer.whitespace_split = True
            lexer.commenters = "#"
            tokens = list(lexer)
        except ValueError:  # an open quote: the command goes on on the next line
            pending = text
            continue
        pending = ""
        yield start, tokens
    if pending:
        yield start, None


def simple_commands(tokens: list):
    current = []
    skip = False
    for t in tokens:
        if skip:
            skip = False
            continue
        if t in OPERATORS:
            if current:
                yield current
            current = []
        elif t in REDIRECTS or re.fullmatch(r"\d?[<>]+&?", t):
            skip = True
        else:
            current.append(t)
    if current:
        yield current


def resolve(words: list, packages: dict):
    """(tool key, args) for a command the checker knows, ("cargo", problem) for a
    cargo command with a problem, or None."""
    while words and re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*=\S*", words[0]):
        words = words[1:]
    if not words:
        return None
    prog = words[0]
    base = prog.rsplit("/", 1)[-1]
    if base in ("repose", "repose-server"):
        return base, words[1:]
    if re.fullmatch(r"python3?(\.\d+)?", base) and words[1:3] == ["-m", "repose_client"]:
        return "python", words[3:]
    if base != "cargo" or len(words) < 2:
        return None
    sub = words[1]
    args = words[2:]
    before, after = (args[:args.index("--")], args[args.index("--") + 1:]) if "--" in args else (args, [])
    package, targets, i = None, [], 0
    while i < len(before):
        a = before[i]
        if a in ("-p", "--package") and i + 1 < len(before):
            package = before[i + 1]
            i += 2
            continue
        if a.startswith("--package="):
            package = a.split("=", 1)[1]
        if a in ("--bench", "--example", "--test", "--bin") and i + 1 < len(before):
            targets.append((a[2:], before[i + 1]))
            i += 2
            continue
        i += 1
    if package is not None and package not in packages:
        return "cargo", f"`-p {package}` is not a workspace package ({', '.join(sorted(packages))})"
    for kind, name in targets:
        pkg_dir = packages.get(package) if package else None
        if kind == "bin":
            continue
        folder = {"bench": "benches", "example": "examples", "test": "tests"}[kind]
        dirs = [pkg_dir] if pkg_dir else list(packages.values())
        if not any((d / folder / f"{name}.rs").exists() or (d / folder / name / "main.rs").exists()
                   for d in dirs):
            return "cargo", f"`--{kind} {name}`: no such target{' in ' + package if package else ''}"
    if sub == "run":
        if package == "repose-server" or ("bin", "repose-server") in targets:
            return "repose-server", after
        if package == "repose-cli" or ("bin", "repose") in targets:
            return "repose", after
        if package == "repose-client":
            return "cargo", "`repose-client` is the client library and has no binary; the CLI is `-p repose-cli`"
    return None


def check_args(tool: Tool, args: list, inline: bool):
    """Problems of one command's arguments against the tool's --help."""
    root = tool.help(())
    if root is None:
        return None  # reported once, as the tool's absence
    path: list = []
    current = root
    problems = []
    descended_possible = True
    if inline:
        args = [re.sub(r"^[\[(]+|(?:[\])]|\.\.\.|…|,)+$", "", a) for a in args]
        args = [a for a in args if a]
    i = 0
    while i < len(args):
        t = args[i]
        if t == "--":
            break
        if t.startswith("--") and len(t) > 2:
            name = t.split("=", 1)[0]
            if not re.fullmatch(r"--[A-Za-z0-9][\w-]*", name):
                i += 1
                continue
            if name not in current.flags:
                problems.append(f"`{name}` is not an option of `{' '.join([tool.name] + path)}`")
            elif current.flags[name] and "=" not in t and not (inline and i + 1 < len(args)
                                                                and args[i + 1].startswith("-")):
                i += 1  # its value
            i += 1
            continue
        if re.fullmatch(r"-[A-Za-z]", t):
            if t not in current.flags:
                problems.append(f"`{t}` is not an option of `{' '.join([tool.name] + path)}`")
            elif current.flags[t] and not (inline and i + 1 < len(args) and args[i + 1].startswith("-")):
                i += 1
            i += 1
            continue
        if inline and not re.fullmatch(r"[a-z][a-z0-9-]*", t):
            # A placeholder, `…`, `[`, `|`: no more subcommands; flags still checked.
            descended_possible = False
            i += 1
            continue
        if descended_possible and current.subcommands:
            if t in current.subcommands:
                path.append(t)
                nxt = tool.help(tuple(path))
                if nxt is None:
                    problems.append(f"`{' '.join([tool.name] + path)} --help` failed")
                    return problems
                current = nxt
            else:
                problems.append(f"`{t}` is not a subcommand of `{' '.join([tool.name] + path)}`"
                                f" ({', '.join(sorted(current.subcommands - {'help'}))})")
                return problems
        else:
            descended_possible = False
        i += 1
    if current.subcommands and not (set(args) & {"-h", "--help", "-V", "--version", "help"}) and not inline:
        problems.append(f"`{' '.join([tool.name] + path)}` needs a subcommand"
                        f" ({', '.join(sorted(current.subcommands - {'help'}))})")
    return problems


INLINE_CMD = re.compile(r"^(?:[A-Z_][A-Z0-9_]*=\S+\s+)*(?:\S*/)?(repose|repose-server)\s+\S")


def inline_words(span: str) -> list:
    span = span.replace("\\|", "|")
    words = []
    for w in span.split():
        if w in ("|", "&&", ";", ">", "2>"):
            break
        words.append(w)
    return words


def check_commands(page: Path, tool_map: dict, packages: dict, failures: list, notes: set,
                   missing: dict) -> int:
    checked = 0
    text = page.read_text(encoding="utf-8")

    def judge(line_no: int, words: list, inline: bool, shown: str):
        nonlocal checked
        found = resolve(words, packages)
        if found is None:
            return
        key, args = found
        if key == "cargo":
            failures.append(f"{rel(page)}:{line_no}: `{shown}`: {args}")
            return
        tool = tool_map[key]
        problems = check_args(tool, args, inline)
        if problems is None:
            if key == "python":
                notes.add(f"note: `python -m repose_client` commands not checked ({tool.missing})")
            else:
                missing.setdefault(tool.missing, []).append(f"{rel(page)}:{line_no}")
            return
        checked += 1
        for p in problems:
            failures.append(f"{rel(page)}:{line_no}: `{shown}`: {p}")

    for item in split_blocks(text):
        if item[0] == "code":
            _, start, info, body = item
            if info not in SHELL_INFO:
                continue
            for offset, tokens in shell_commands(body, info == "console"):
                line_no = start + 1 + offset
                if tokens is None:
                    failures.append(f"{rel(page)}:{line_no}: unbalanced quote in a shell block")
                    continue
                for words in simple_commands(tokens):
                    judge(line_no, words, False, " ".join(words)[:90])
        else:
            _, line_no, line = item
            for m in INLINE_CODE.finditer(line):
                span = m.group(2).strip()
                if INLINE_CMD.match(span):
                    judge(line_no, inline_words(span), True, span[:90])
    return checked


def main() -> int:
    failures: list = []
    notes: set = set()
    missing: dict = {}
    anchor_cache: dict = {}
    tool_map = tools()
    packages = workspace_packages()
    checked = 0
    all_pages = pages()
    for page in all_pages:
        check_links(page, failures, anchor_cache)
        if rel(page) not in NO_COMMAND_PAGES:
            checked += check_commands(page, tool_map, packages, failures, notes, missing)
    for why, where in missing.items():
        failures.append(f"{why} (build it, or set REPOSE_BIN / REPOSE_SERVER_BIN): "
                        f"{len(where)} commands not checked, first at {where[0]}")
    for n in sorted(notes):
        print(n)
    if failures:
        print(f"check_docs: {len(failures)} problem(s) in {len(all_pages)} pages:", file=sys.stderr)
        for f in failures:
            print(f"  {f}", file=sys.stderr)
        return 1
    print(f"check_docs: {len(all_pages)} pages, every link resolves, {checked} commands match their --help")
    return 0


if __name__ == "__main__":
    sys.exit(main())
