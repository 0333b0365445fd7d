#!/usr/bin/env python3
"""Lists functions longer than a limit (default 60 lines, body braces included).

A brace scanner, not a parser: a '{' opens a function body when the code before
it, back to the previous ';', '{' or '}', ends in a parameter list ')' with
optional qualifiers, and does not start with a control keyword. Comments and
string literals are blanked first. Good enough for this tree's style; the check
in .ci/test holds fsw/ to the limit.

  tools/function_lengths.py [--limit N] [--fail] PATH...
"""
import argparse
import pathlib
import re
import sys

CONTROL = re.compile(r"^\s*(if|for|while|switch|catch|else|do)\b")
SIGNATURE_END = re.compile(r"\)\s*(const|noexcept|override|final|mutable|&|&&|\s|->\s*[\w:<>,\s*&]+)*$")
NAME = re.compile(r"([~\w:]+(?:<[^()]*>)?)\s*\([^()]*(?:\([^()]*\)[^()]*)*\)[^()]*$", re.S)


def blank(text: str) -> str:
    out = []
    i, n = 0, len(text)
    while i < n:
        c = text[i]
        if text.startswith("//", i):
            j = text.find("\n", i)
            j = n if j < 0 else j
            out.append(" " * (j - i))
            i = j
        elif text.startswith("/*", i):
            j = text.find("*/", i + 2)
            j = n if j < 0 else j + 2
            out.append("".join(ch if ch == "\n" else " " for ch in text[i:j]))
            i = j
        elif c in "\"'":
            j = i + 1
            while j < n and text[j] != c:
                j += 2 if text[j] == "\\" else 1
            out.append(c + " " * (j - i - 1) + c)
            i = j + 1
        else:
            out.append(c)
            i += 1
    return "".join(out)


def functions(path: pathlib.Path):
    text = blank(path.read_text(errors="replace"))
    if text.lstrip().startswith("#"):
        text = re.sub(r"^\s*#.*$", lambda m: " " * len(m.group(0)), text, flags=re.M)
    stack = []  # (is_function, start_line, name)
    last_stop = 0
    line = 1
    for i, c in enumerate(text):
        if c == "\n":
            line += 1
        elif c in ";":
            last_stop = i + 1
        elif c == "{":
            head = text[last_stop:i]
            is_fn = (not any(f for f, _, _ in stack)) and bool(SIGNATURE_END.search(head.rstrip())) \
                and not CONTROL.match(head) and "=" not in head.split("(")[0]
            name = ""
            if is_fn:
                m = NAME.search(head.strip())
                name = m.group(1) if m else head.strip().split("(")[0].split()[-1:]
            stack.append((is_fn, line, name))
            last_stop = i + 1
        elif c == "}":
            if stack:
                is_fn, start, name = stack.pop()
                if is_fn:
                    yield name, start, line - start + 1
            last_stop = i + 1


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--limit", type=int, default=60)
    ap.add_argument("--fail", action="store_true", help="exit 1 if any function is over the limit")
    ap.add_argument("paths", nargs="+")
    a = ap.parse_args()
    over = []
    for p in a.paths:
        root = pathlib.Path(p)
        files = [root] if root.is_file() else sorted(x for x in root.rglob("*") if x.suffix in (".cpp", ".hpp"))
        for f in files:
            for name, start, n in functions(f):
                if n > a.limit:
                    over.append((n, f"{f}:{start}", name))
    for n, where, name in sorted(over, reverse=True):
        print(f"{n:5d}  {where}  {name}")
    print(f"function_lengths: {len(over)} function(s) over {a.limit} lines")
    return 1 if (a.fail and over) else 0


if __name__ == "__main__":
    sys.exit(main())
