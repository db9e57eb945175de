"""
Rewrite multi-line docstrings so the summary starts on the second line (pep257 D213).

ament_pep257 ignores D212 and so enforces D213. Usage: ``python tools/fix_d213.py FILE...``.
"""

import argparse
import ast
import os
import sys


def fix(path):
    """Rewrite the docstrings of one file in place; return how many changed."""
    src = open(path).read()
    lines = src.splitlines(keepends=True)
    tree = ast.parse(src)
    edits = []
    for node in ast.walk(tree):
        if not isinstance(node, (ast.Module, ast.FunctionDef, ast.AsyncFunctionDef,
                                 ast.ClassDef)):
            continue
        if not node.body or not isinstance(node.body[0], ast.Expr):
            continue
        c = node.body[0].value
        if not (isinstance(c, ast.Constant) and isinstance(c.value, str)):
            continue
        if c.lineno == c.end_lineno:
            continue
        line = lines[c.lineno - 1]
        col = c.col_offset
        head = line[col:]
        for q in ('"""', "'''"):
            if head.startswith(q) and len(head.rstrip('\n')) > 3:
                indent = ' ' * col
                edits.append((c.lineno - 1, line[:col] + q + '\n' + indent + head[3:]))
                break
    for i, new in edits:
        lines[i] = new
    if edits:
        open(path, 'w').write(''.join(lines))
    return len(edits)


def main(argv=None) -> int:
    """Fix the files named on the command line; print each with its count of changes."""
    ap = argparse.ArgumentParser(prog='fix_d213.py', description=__doc__.strip().splitlines()[0])
    ap.add_argument('files', nargs='+', metavar='FILE', help='Python files to rewrite in place')
    args = ap.parse_args(argv)
    try:
        for p in args.files:
            print(p, fix(p))
        sys.stdout.flush()
    except BrokenPipeError:     # `| head`: the reader has what it wanted
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141
    return 0


if __name__ == '__main__':
    sys.exit(main())
