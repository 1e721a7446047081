#!/usr/bin/env python3
"""Lengths of the C++ functions under native/ (the style guide's "functions
short enough to read at once"): prints the functions longer than --over lines,
longest first, and a count. Test files (native/tests/, native/fuzz/,
native/bench/) are counted separately with --tests.

A function is a brace block that opens after a ")" (optionally followed by
const / noexcept / override / an initialiser list / a trailing return type)
and is not inside another function; lambdas and local blocks count towards
the function around them. Comments, string and character literals are
blanked first, so braces inside them do not count. Length is the number of
lines from the line of the signature's name to the closing brace.

    scripts/function_lengths.py [--over 80] [--tests] [ROOT]
"""
import argparse
import pathlib
import re
import sys

# ") : a_(x), b_" before a "{": a brace initialiser inside an initialiser list.
INIT_BRACE = re.compile(r"\)\s*(const\s*)?(noexcept\s*)?:(?!:)[^;{}]*[\w>]\s*$|\)\s*:(?!:).*\}\s*,[^;{}]*[\w>]\s*$", re.S)

CONTROL = {"if", "for", "while", "switch", "catch", "return", "sizeof", "decltype", "alignof", "static_assert"}


def blank_comments_and_literals(text):
    """The text with comments and literal contents replaced by spaces (newlines kept)."""
    out, i, n = [], 0, len(text)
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
            out.append(re.sub(r"[^\n]", " ", text[i:j]))
            i = j
        elif text.startswith('R"', i) and (i == 0 or not (text[i - 1].isalnum() or text[i - 1] == "_")):
            k = text.find("(", i)
            delim = ")" + text[i + 2:k] + '"'
            j = text.find(delim, k)
            j = n if j < 0 else j + len(delim)
            out.append(re.sub(r"[^\n]", " ", text[i:j]))
            i = j
        elif c in "\"'":
            if c == "'" and i > 0 and text[i - 1].isalnum():  # digit separator 1'000
                out.append(c)
                i += 1
                continue
            j = i + 1
            while j < n and text[j] != c:
                j += 2 if text[j] == "\\" else 1
            out.append(c + " " * (j - i - 1) + c)
            i = j + 1
        else:
            out.append(c)
            i += 1
    return "".join(out)


def function_name(head):
    """Name of the function whose signature ends `head` (text before its "{"), or None."""
    head = head.rstrip()
    # Drop a constructor initialiser list: ") : a_(x), b_(y)" -> ")".
    depth = 0
    for pos in range(len(head) - 1, -1, -1):
        ch = head[pos]
        if ch in ")]}":
            depth += 1
        elif ch in "([{":
            depth -= 1
        elif ch == ":" and depth == 0 and (pos == 0 or head[pos - 1] != ":") and head[pos + 1:pos + 2] != ":":
            if ")" in head[:pos]:
                head = head[:pos].rstrip()
            break
        elif ch == ";" and depth == 0:
            break
    head = re.sub(r"(\s*(const|noexcept|override|final|mutable|&|&&))*$", "", head)
    head = re.sub(r"\s*->\s*[\w:<>,\s*&]+$", "", head)
    if not head.endswith(")"):
        return None
    depth = 0
    for pos in range(len(head) - 1, -1, -1):
        if head[pos] == ")":
            depth += 1
        elif head[pos] == "(":
            depth -= 1
            if depth == 0:
                m = re.search(r"([~\w:]+(?:<[^<>()]*>)?|operator\s*\S+)\s*$", head[:pos])
                if not m:
                    return None
                name = m.group(1)
                if name.split("::")[-1] in CONTROL:
                    return None
                return name
    return None


def functions(path):
    """(name, first line, line count) of every outermost function in the file."""
    text = blank_comments_and_literals(path.read_text(encoding="utf-8", errors="replace"))
    found, stack = [], []  # stack: ("fn", name, line) | ("scope",) | ("block",)
    last_stmt_end = 0
    for pos, ch in enumerate(text):
        if ch in ";}":
            if ch == "}" and stack:
                kind = stack.pop()
                if kind[0] == "fn":
                    end_line = text.count("\n", 0, pos) + 1
                    found.append((kind[1], kind[2], end_line - kind[2] + 1))
                if kind[0] == "init":
                    continue  # still inside the constructor's signature
            last_stmt_end = pos + 1
        elif ch == "{":
            in_fn = any(k[0] == "fn" for k in stack)
            head = text[last_stmt_end:pos]
            if not in_fn and INIT_BRACE.search(head):
                stack.append(("init",))  # a member's brace initialiser in a constructor's initialiser list
                continue
            name = None if in_fn else function_name(head)
            if name:
                name_pos = last_stmt_end + head.rfind(name.split("::")[-1])
                stack.append(("fn", name, text.count("\n", 0, name_pos) + 1))
            elif in_fn:
                stack.append(("block",))
            else:
                stack.append(("scope",))  # namespace, class, struct, enum, initialiser
            last_stmt_end = pos + 1
    return found


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("root", nargs="?", default=str(pathlib.Path(__file__).resolve().parent.parent / "native"))
    ap.add_argument("--over", type=int, default=80, help="list functions longer than this many lines (default 80)")
    ap.add_argument("--tests", action="store_true", help="count test, fuzz and benchmark files instead")
    args = ap.parse_args()
    root = pathlib.Path(args.root)
    test_dirs = {"tests", "fuzz", "bench"}
    rows, total_lines, total_fns = [], 0, 0
    for path in sorted(root.rglob("*")):
        if path.suffix not in {".cpp", ".h", ".hpp", ".cc"}:
            continue
        is_test = bool(test_dirs & set(path.relative_to(root).parts[:-1]))
        if is_test != args.tests:
            continue
        total_lines += path.read_text(encoding="utf-8", errors="replace").count("\n")
        for name, line, length in functions(path):
            total_fns += 1
            if length > args.over:
                rows.append((length, f"{path.relative_to(root)}:{line}", name))
    rows.sort(key=lambda r: (-r[0], r[1]))
    for length, where, name in rows:
        print(f"{length:5d}  {name}  ({where})")
    print(f"{len(rows)} of {total_fns} functions over {args.over} lines in {total_lines} lines")
    return 0


if __name__ == "__main__":
    sys.exit(main())
