"""No product file over 500 lines and no Rust function over 80: the code's habits, checked.
Vendored crates and recorded results are not the product. Prints each offender; exits 1 if any."""

import pathlib
import re
import sys

ROOT = pathlib.Path(__file__).resolve().parents[1]
KINDS = {".rs", ".py", ".sh", ".wgsl"}
SKIP = ("vendor/", "target/", ".venv/", "bench/results/", ".git/")
FN = re.compile(r"^(\s*)(pub(\([^)]*\))?\s+)?(const\s+)?(async\s+)?(unsafe\s+)?fn\s+(\w+)")


def functions(lines):
    """(name, first line, length) of each Rust function whose body ends at its own indentation."""
    for i, line in enumerate(lines):
        m = FN.match(line)
        if not m:
            continue
        j = i
        while j < len(lines) and "{" not in lines[j] and not lines[j].rstrip().endswith(";"):
            j += 1
        if j >= len(lines) or "{" not in lines[j] or lines[j].count("{") == lines[j].count("}"):
            continue
        close = " " * len(m.group(1)) + "}"
        k = next((k for k in range(j + 1, len(lines)) if lines[k].rstrip() == close), j)
        yield m.group(7), i + 1, k - i + 1


def main():
    bad = []
    for p in sorted(ROOT.rglob("*")):
        rel = p.relative_to(ROOT).as_posix()
        if p.suffix not in KINDS or not p.is_file() or rel.startswith(SKIP):
            continue
        lines = p.read_text(errors="replace").split("\n")
        if len(lines) > 501:
            bad.append(f"{rel}: {len(lines) - 1} lines (at most 500)")
        if p.suffix == ".rs":
            bad += [f"{rel}:{at}: fn {name} is {n} lines (at most 80)" for name, at, n in functions(lines) if n > 80]
    print("\n".join(bad) if bad else "size check: no file over 500 lines, no function over 80")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
