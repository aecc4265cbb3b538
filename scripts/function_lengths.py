#!/usr/bin/env python3
"""Lists the functions longer than N lines in core/, api/, server/ and bench/.

Usage: scripts/function_lengths.py [--max N] [PATH ...]

PATHs are files or folders (default: core api server bench, from the repository
root); every *.cpp and *.h under them is scanned. Prints one line per
function longer than N (default 90) lines,

    path:line name length

longest first (then by path and line), and exits 1 if it printed any, 0 if
none.

Counting rule: a function's length is the number of lines from the line where
its declaration starts (the first token after the previous `;`, `{` or `}` of
the same scope, so a `template <...>` line or a line of attributes counts,
comments and preprocessor lines before it do not) to the line of its closing
brace, both inclusive. A constructor's member-initializer list is part of it.
Lambdas, local classes and anything else inside a function body count toward
the enclosing function. Functions are found in namespaces, `extern "C"`
blocks and class bodies (member functions defined in the class, nested
classes); a lambda initializing a variable outside any function is reported
under the variable's name.

The scanner is a brace matcher, not a parser: it blanks comments, string
literals, character literals (not digit separators such as 1'000) and raw
strings, drops preprocessor lines, and then matches braces. Both branches of
an #if are seen as code, so braces unbalanced across #if/#else would confuse
it (none are today).
"""

import argparse
import os
import re
import sys

DEFAULT_MAX = 90
DEFAULT_ROOTS = ("core", "api", "server", "bench")
EXTENSIONS = (".cpp", ".h")


def literal_end(text, i):
    """The index just past the string or character literal whose opening
    quote is at i (or the end of its line, for an unterminated one)."""
    quote, j, n = text[i], i + 1, len(text)
    while j < n and text[j] != quote and text[j] != "\n":
        j += 2 if text[j] == "\\" else 1
    return j + 1


def blank_literals(text):
    """Returns text with comments, strings, char literals and raw strings
    replaced by spaces (newlines kept, so line numbers stay), and with
    preprocessor lines (and their continuations) blanked too."""
    out = []
    i, n = 0, len(text)
    line_start = True  # only whitespace seen since the last newline

    def blank(segment):
        out.append(re.sub(r"[^\n]", " ", segment))

    while i < n:
        c = text[i]
        if c == "\n":
            out.append(c)
            line_start = True
            i += 1
            continue
        if line_start and c == "#":
            j = i
            while j < n:  # to the end of the line, following backslash continuations
                k = text.find("\n", j)
                if k < 0:
                    k = n
                # a comment opened on a directive line runs on past its end
                if text[j:k].rstrip().endswith("\\"):
                    j = k + 1
                    continue
                j = k
                break
            blank(text[i:j])
            i = j
            continue
        if c in " \t\r\f\v":
            out.append(c)
            i += 1
            continue
        line_start = False
        if text.startswith("//", i):
            j = text.find("\n", i)
            j = n if j < 0 else j
            blank(text[i:j])
            i = j
            continue
        if text.startswith("/*", i):
            j = text.find("*/", i + 2)
            j = n if j < 0 else j + 2
            blank(text[i:j])
            i = j
            continue
        if c == '"':
            prefix = re.search(r"(?:u8|u|U|L)?R$", text[max(0, i - 3):i])
            before = text[i - len(prefix.group(0)) - 1] if prefix and i - len(prefix.group(0)) > 0 else ""
            if prefix and not (before.isalnum() or before == "_"):
                m = re.compile(r'"([^()\\\s]{0,16})\(').match(text, i)
                if m:
                    end = text.find(")" + m.group(1) + '"', m.end())
                    end = n if end < 0 else end + len(m.group(1)) + 2
                    blank(text[i:end])
                    i = end
                    continue
            j = literal_end(text, i)
            blank(text[i:j])
            i = j
            continue
        if c == "'":
            m = re.search(r"[A-Za-z0-9_.]+$", "".join(out[-40:]) if out else "")
            token = m.group(0) if m else ""
            if token and token[0].isdigit():  # digit separator: 1'000'000
                out.append(c)
                i += 1
                continue
            j = literal_end(text, i)
            blank(text[i:j])
            i = j
            continue
        out.append(c)
        i += 1
    return "".join(out)


ACCESS = re.compile(r"^\s*(?:(?:public|private|protected)\s*:(?!:)\s*)+")
OPERATOR = re.compile(r"\boperator\s*(\(\s*\)|\[\s*\]|[^\s(]+)")
ATTRIBUTES = re.compile(r"\[\[.*?\]\]|\balignas\s*\([^()]*\)", re.S)


def normalize(header):
    """The declaration text before a brace, with access labels dropped and
    operator names and `->` made harmless for bracket counting."""
    header = ACCESS.sub("", header)
    header = OPERATOR.sub(lambda m: "operator" + "".join(OPERATOR_CHARS.get(c, c) for c in m.group(1)
                                                        if not c.isspace()), header)
    return header.replace("->", "  ")


# operator symbols spelled as identifier characters, and back for the report
OPERATOR_CHARS = {c: f"_{i}_" for i, c in enumerate("()[]<>=!+-*/%^&|~,")}


def operator_name(name):
    for c, code in OPERATOR_CHARS.items():
        name = name.replace(code, c)
    return name


def top_level(header):
    """Yields (index, char) of the characters of header outside (), <> and []."""
    depth = 0
    for i, c in enumerate(header):
        if c in "(<[":
            depth += 1
        elif c in ")>]":
            depth = max(0, depth - 1)
        elif depth == 0:
            yield i, c
        if c in "(<[" and depth == 1:
            yield i, c


def classify(header):
    """What a `{` after `header` opens: ("scope", None) for a namespace,
    class or extern block to look inside; ("function", name) for a function
    body; ("lambda", variable) for a lambda initializing a variable;
    ("skip", None) for anything else (enums, initializers)."""
    h = normalize(ATTRIBUTES.sub(" ", header)).strip()
    h = re.sub(r"^template\s*<", "<", h)
    if h.startswith("<"):  # drop the template parameter list
        depth = 0
        for i, c in enumerate(h):
            depth += c == "<"
            depth -= c == ">"
            if depth == 0:
                h = h[i + 1:].strip()
                break
    if re.match(r"^(?:inline\s+)?namespace\b", h) or re.match(r"^extern\s*$", h) or h == "":
        return ("scope", None) if h != "" else ("skip", None)
    if re.match(r"^(?:typedef\s+)?enum\b", h):
        return ("skip", None)
    if re.match(r"^(?:typedef\s+)?(?:class|struct|union)\b", h) and "(" not in h:
        return ("scope", None)
    equals = [i for i, c in top_level(h) if c == "=" and h[i - 1:i] not in ("=", "!", "<", ">")
              and h[i + 1:i + 2] != "="]
    if equals:
        before = h[:equals[0]]
        if re.search(r"\[[^\]]*\]\s*(?:\([^)]*\))?\s*(?:mutable\s*)?(?:noexcept\s*)?$", h[equals[0] + 1:].split("{")[0]) \
                or re.search(r"\]\s*\(", h[equals[0]:]):
            m = re.search(r"([A-Za-z_]\w*)\s*$", before)
            return ("lambda", m.group(1) if m else "?")
        return ("skip", None)
    for i, c in top_level(h):
        if c == "(":
            m = re.search(r"((?:[A-Za-z_~][\w~]*\s*::\s*)*~?[A-Za-z_]\w*)\s*(?:<[^()]*>)?\s*$", h[:i])
            if not m:
                return ("skip", None)
            name = re.sub(r"\s+", "", m.group(1))
            if name in ("if", "for", "while", "switch", "catch", "return", "sizeof", "decltype"):
                return ("skip", None)
            return ("function", operator_name(name))
    return ("skip", None)


def has_init_list(header):
    """True if header is a constructor signature followed by `:`, that is,
    a member-initializer list is being read."""
    h = normalize(header)
    depth = 0
    closed = False
    for i, c in enumerate(h):
        if c == "(":
            depth += 1
        elif c == ")":
            depth -= 1
            closed = depth == 0 or closed
        elif depth == 0 and closed and c == ":" and h[i - 1:i] != ":" and h[i + 1:i + 2] != ":":
            return True
    return False


def match_brace(text, i):
    """Index of the `}` closing the `{` at i."""
    depth = 0
    for j in range(i, len(text)):
        if text[j] == "{":
            depth += 1
        elif text[j] == "}":
            depth -= 1
            if depth == 0:
                return j
    return len(text) - 1


def functions(text):
    """Yields (start offset, end offset, name) of each function of blanked text."""
    i, n = 0, len(text)
    header_start = 0
    while i < n:
        c = text[i]
        if c in ";}":
            header_start = i + 1
            i += 1
            continue
        if c != "{":
            i += 1
            continue
        header = text[header_start:i]
        kind, name = classify(header)
        if kind == "function" and has_init_list(header):
            before = header.rstrip()
            if before and (before[-1].isalnum() or before[-1] in "_>"):
                # a member initialized with braces, x_{...}: still in the list
                i = match_brace(text, i) + 1
                continue
        if kind == "scope":
            header_start = i + 1
            i += 1
            continue
        end = match_brace(text, i)
        if kind in ("function", "lambda"):
            access = ACCESS.match(header)
            start = header_start + (access.end() if access else len(header) - len(header.lstrip()))
            label = name if kind == "function" else name + " (lambda)"
            yield start, end, label
        if kind == "lambda" or kind == "skip":
            # the rest of the statement (`};`, `}, {...};`) is not a header
            i = end + 1
            continue
        header_start = end + 1
        i = end + 1


def scan_file(path):
    with open(path, encoding="utf-8", errors="replace") as f:
        text = blank_literals(f.read())
    line_of = []
    line = 1
    for c in text:
        line_of.append(line)
        line += c == "\n"
    for start, end, name in functions(text):
        first, last = line_of[start], line_of[end]
        yield first, name, last - first + 1


def source_files(roots):
    for root in roots:
        if os.path.isfile(root):
            yield root
            continue
        for folder, dirs, files in os.walk(root):
            dirs[:] = sorted(d for d in dirs if d not in ("build", "node_modules") and not d.startswith("."))
            for name in sorted(files):
                if name.endswith(EXTENSIONS):
                    yield os.path.join(folder, name)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--max", "-n", type=int, default=DEFAULT_MAX,
                        help="longest allowed function, in lines (default %(default)s)")
    parser.add_argument("paths", nargs="*", help="files or folders (default: core api server)")
    args = parser.parse_args()
    if args.paths:
        roots = args.paths
    else:
        repo = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
        os.chdir(repo)
        roots = list(DEFAULT_ROOTS)
    long_ones = []
    for path in source_files(roots):
        for line, name, length in scan_file(path):
            if length > args.max:
                long_ones.append((-length, path, line, name))
    long_ones.sort()
    for negative_length, path, line, name in long_ones:
        print(f"{path}:{line} {name} {-negative_length}")
    return 1 if long_ones else 0


if __name__ == "__main__":
    sys.exit(main())
