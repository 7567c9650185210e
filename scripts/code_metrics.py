"""Code-size metrics for issue 28 ("module sizes before and after; the largest function; the parameter count of
the render entry point; `duplicates` before and after").

Usage (standard library only; reads files as text, runs none of them):

    python scripts/code_metrics.py --root /tmp/base --out results/code-metrics/before.json
    python scripts/code_metrics.py --root . --out results/code-metrics/after.json \
        --entry fastpath.renderer:FastRenderer.render --entry fastpath:render

It writes OUT (JSON), OUT with ``.md`` (a table for humans) and ``<name>-duplicates.txt`` (the raw output of the
``duplicates`` command) beside it.

Definitions
-----------
* files: the ``.py`` files below each package that git tracks or that are untracked and not ignored (what the
  ``duplicates`` command reads too); outside a git checkout, every ``.py`` file below the package.
* lines: physical lines. code lines: lines holding a token that is not a comment and not part of a docstring.
  docstring lines: lines of a module/class/function docstring (its first statement, a string) that hold no code.
  comment lines: lines holding only a comment. blank lines: the rest (white space only).
* function size: ``end_lineno - lineno + 1`` of the ``def`` (decorators not counted), nested defs included in
  their parent's size and also listed themselves (qualified name as Python's ``__qualname__``).
* parameters: positional-only + positional + keyword-only + ``*args`` + ``**kwargs``, less a method's first
  ``self``/``cls``.
* ad-hoc caches: distinct ``self._name`` attributes assigned in ``__init__``.
* duplicates: ``shared_lines`` of a pair is the shorter of its two reported line ranges (the longest run only:
  ``(+N more runs)`` are counted in ``more_runs`` but not in lines).
"""
from __future__ import annotations

import argparse
import ast
import io
import json
import re
import shlex
import subprocess
import sys
import tokenize
from pathlib import Path

LIBRARY = ("scene", "fastpath", "groundtruth", "experiments")
PACKAGES = LIBRARY + ("tests",)
DEFAULT_ENTRIES = ("fastpath.renderer:FastRenderer.render", "fastpath.renderer:FastRenderer._render")
TOP = 10
SKIP_TOKENS = {tokenize.COMMENT, tokenize.NL, tokenize.NEWLINE, tokenize.INDENT, tokenize.DEDENT,
               tokenize.ENCODING, tokenize.ENDMARKER}


# ---------------------------------------------------------------------------------------------------- git
def git(root: Path, *args: str) -> str | None:
    try:
        r = subprocess.run(["git", "-C", str(root), *args], capture_output=True, text=True, timeout=60)
    except (OSError, subprocess.TimeoutExpired):
        return None
    return r.stdout if r.returncode == 0 else None


def package_files(root: Path, pkg: str) -> list[Path]:
    out = git(root, "ls-files", "--cached", "--others", "--exclude-standard", "--", pkg)
    if out is not None:
        rels = sorted({line for line in out.splitlines() if line.endswith(".py")})
        return [root / r for r in rels if (root / r).is_file()]
    base = root / pkg
    return sorted(p for p in base.rglob("*.py") if "__pycache__" not in p.parts and ".venv" not in p.parts)


def dotted(rel: str) -> str:
    parts = rel[:-3].split("/")
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


# ---------------------------------------------------------------------------------------------------- lines
def docstring_nodes(tree: ast.AST) -> list[ast.Constant]:
    out = []
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)) and node.body:
            first = node.body[0]
            if (isinstance(first, ast.Expr) and isinstance(first.value, ast.Constant)
                    and isinstance(first.value.value, str)):
                out.append(first.value)
    return out


def line_kinds(text: str, tree: ast.AST | None) -> dict[str, int]:
    lines = text.splitlines()
    n = len(lines)
    doc: set[int] = set()
    if tree is not None:
        for c in docstring_nodes(tree):
            doc.update(range(c.lineno, c.end_lineno + 1))
    code: set[int] = set()
    comment: set[int] = set()
    try:
        for tok in tokenize.generate_tokens(io.StringIO(text).readline):
            if tok.type == tokenize.COMMENT:
                comment.add(tok.start[0])
                continue
            if tok.type in SKIP_TOKENS:
                continue
            span = range(tok.start[0], tok.end[0] + 1)
            if tok.type == tokenize.STRING and all(i in doc for i in span):
                continue
            code.update(span)
    except (tokenize.TokenError, SyntaxError, IndentationError):
        # fall back to a line-based count
        code = {i + 1 for i, s in enumerate(lines) if s.strip() and not s.strip().startswith("#")} - doc
        comment = {i + 1 for i, s in enumerate(lines) if s.strip().startswith("#")}
    doc_only = {i for i in doc if i not in code and 1 <= i <= n}
    comment_only = {i for i in comment if i not in code and i not in doc_only}
    code = {i for i in code if 1 <= i <= n}
    return {"lines": n, "code_lines": len(code), "docstring_lines": len(doc_only),
            "comment_lines": len(comment_only), "blank_lines": n - len(code) - len(doc_only) - len(comment_only)}


# ---------------------------------------------------------------------------------------------------- ast
def params_of(fn: ast.FunctionDef | ast.AsyncFunctionDef, in_class: bool) -> dict:
    a = fn.args
    positional = [x.arg for x in a.posonlyargs + a.args]
    decos = {d.id if isinstance(d, ast.Name) else getattr(d, "attr", None) for d in fn.decorator_list}
    dropped = None
    if in_class and positional and positional[0] in ("self", "cls") and "staticmethod" not in decos:
        dropped = positional.pop(0)
    kwonly = [x.arg for x in a.kwonlyargs]
    n_defaults = len(a.defaults) + sum(d is not None for d in a.kw_defaults)
    names = positional + kwonly
    if a.vararg:
        names.append("*" + a.vararg.arg)
    if a.kwarg:
        names.append("**" + a.kwarg.arg)
    return {"count": len(names), "positional": len(positional), "keyword_only": len(kwonly),
            "varargs": a.vararg is not None, "varkw": a.kwarg is not None,
            "required": len(positional) + len(kwonly) - n_defaults, "names": names, "dropped": dropped}


def self_attrs(fn: ast.FunctionDef | ast.AsyncFunctionDef) -> set[str]:
    args = fn.args.posonlyargs + fn.args.args
    if not args:
        return set()
    me = args[0].arg
    out = set()
    for node in ast.walk(fn):
        targets = []
        if isinstance(node, ast.Assign):
            targets = node.targets
        elif isinstance(node, (ast.AnnAssign, ast.AugAssign)):
            targets = [node.target]
        stack = list(targets)
        while stack:
            t = stack.pop()
            if isinstance(t, (ast.Tuple, ast.List)):
                stack.extend(t.elts)
            elif isinstance(t, ast.Starred):
                stack.append(t.value)
            elif isinstance(t, ast.Attribute) and isinstance(t.value, ast.Name) and t.value.id == me:
                out.add(t.attr)
    return out


class Indexer(ast.NodeVisitor):
    """Functions and classes of one module, by qualified name."""

    def __init__(self, module: str, rel: str):
        self.module, self.rel = module, rel
        self.stack: list[tuple[str, str]] = []   # (name, 'class'|'function')
        self.functions: list[dict] = []
        self.classes: list[dict] = []
        self.defs: dict[str, ast.AST] = {}

    def _qual(self, name: str) -> str:
        parts = []
        for n, kind in self.stack:
            parts.append(n)
            if kind == "function":
                parts.append("<locals>")
        return ".".join(parts + [name])

    def _function(self, node):
        qual = self._qual(node.name)
        in_class = bool(self.stack) and self.stack[-1][1] == "class"
        self.defs[qual] = node
        self.functions.append({"qualname": f"{self.module}.{qual}", "file": self.rel, "line": node.lineno,
                               "lines": node.end_lineno - node.lineno + 1, "method": in_class,
                               "params": params_of(node, in_class)})
        self.stack.append((node.name, "function"))
        self.generic_visit(node)
        self.stack.pop()

    visit_FunctionDef = visit_AsyncFunctionDef = _function

    def visit_ClassDef(self, node: ast.ClassDef):
        qual = self._qual(node.name)
        self.defs[qual] = node
        methods = [b for b in node.body if isinstance(b, (ast.FunctionDef, ast.AsyncFunctionDef))]
        init = next((m for m in methods if m.name == "__init__"), None)
        init_attrs = self_attrs(init) if init else set()
        all_attrs = set().union(*(self_attrs(m) for m in methods)) if methods else set()
        fields = [b for b in node.body if isinstance(b, ast.AnnAssign)]
        self.classes.append({"qualname": f"{self.module}.{qual}", "file": self.rel, "line": node.lineno,
                             "lines": node.end_lineno - node.lineno + 1, "methods": len(methods),
                             "annotated_fields": len(fields),
                             "init_attrs": len(init_attrs),
                             "init_private_attrs": len([a for a in init_attrs if a.startswith("_")]),
                             "private_attrs_any_method": len([a for a in all_attrs if a.startswith("_")])})
        self.stack.append((node.name, "class"))
        self.generic_visit(node)
        self.stack.pop()


# ---------------------------------------------------------------------------------------------------- modules
def analyse(root: Path) -> tuple[dict, dict]:
    packages: dict[str, dict] = {}
    index: dict[str, dict] = {}   # dotted module -> {tree, defs, rel}
    for pkg in PACKAGES:
        mods = []
        for path in package_files(root, pkg):
            rel = path.relative_to(root).as_posix()
            text = path.read_text(encoding="utf-8", errors="replace")
            module = dotted(rel)
            try:
                tree = ast.parse(text, filename=rel)
                error = None
            except SyntaxError as e:
                tree, error = None, f"{type(e).__name__}: {e}"
            m = {"module": module, "file": rel, **line_kinds(text, tree)}
            ix = Indexer(module, rel)
            if tree is not None:
                ix.visit(tree)
            m.update(classes=len(ix.classes), functions=len(ix.functions),
                     largest_function=max((f["lines"] for f in ix.functions), default=0))
            if error:
                m["parse_error"] = error
            mods.append({"summary": m, "functions": ix.functions, "classes": ix.classes})
            index[module] = {"tree": tree, "defs": ix.defs, "rel": rel, "is_package": rel.endswith("__init__.py")}
        summaries = [x["summary"] for x in mods]
        totals = {k: sum(s[k] for s in summaries)
                  for k in ("lines", "code_lines", "docstring_lines", "comment_lines", "blank_lines",
                            "classes", "functions")}
        packages[pkg] = {"modules": len(mods), **totals, "module_list": mods}
    return packages, index


# ---------------------------------------------------------------------------------------------------- entries
def resolve_from(module: str, is_package: bool, node: ast.ImportFrom) -> str:
    if node.level == 0:
        return node.module or ""
    base = module.split(".")
    if not is_package:
        base = base[:-1]
    base = base[:len(base) - (node.level - 1)] if node.level > 1 else base
    return ".".join(base + ([node.module] if node.module else []))


def find_entry(index: dict, module: str, qual: str, hops: int = 0) -> dict:
    info = index.get(module)
    if info is None:
        return {"found": False, "why": f"no module {module} in the packages"}
    node = info["defs"].get(qual)
    if node is not None:
        via = {}
    else:
        # a re-export: `from .x import name [as alias]` in this module
        head, _, rest = qual.partition(".")
        tree = info["tree"]
        if tree is None or hops > 5:
            return {"found": False, "why": f"{qual} not defined in {module}"}
        for st in tree.body:
            if isinstance(st, ast.ImportFrom):
                for al in st.names:
                    if (al.asname or al.name) == head:
                        target = resolve_from(module, info["is_package"], st)
                        sub = f"{target}.{al.name}"
                        if sub in index and rest:   # `from pkg import submodule`
                            r = find_entry(index, sub, rest, hops + 1)
                        elif sub in index:
                            return {"found": False, "why": f"{module}.{head} is the module {sub}"}
                        else:
                            r = find_entry(index, target, al.name + ("." + rest if rest else ""), hops + 1)
                        r.setdefault("reexported_by", []).insert(0, module)
                        return r
            elif isinstance(st, ast.Assign) and any(isinstance(t, ast.Name) and t.id == head for t in st.targets):
                if isinstance(st.value, (ast.Name, ast.Attribute)) and hops <= 5:   # `render = other`
                    r = find_entry(index, module, ast.unparse(st.value) + ("." + rest if rest else ""), hops + 1)
                    if r["found"]:
                        r.setdefault("reexported_by", []).insert(0, f"{module} ({head} = {ast.unparse(st.value)})")
                        return r
                return {"found": False, "why": f"{module}.{head} is assigned ({ast.unparse(st.value)[:80]}), "
                                               f"not defined by def/class"}
        return {"found": False, "why": f"{qual} not defined in {module}"}
    out = {"found": True, "qualname": f"{module}.{qual}", "file": info["rel"], "line": node.lineno,
           "lines": node.end_lineno - node.lineno + 1, **via}
    if isinstance(node, ast.ClassDef):
        init = next((b for b in node.body if isinstance(b, (ast.FunctionDef, ast.AsyncFunctionDef))
                     and b.name == "__init__"), None)
        out["kind"] = "class"
        if init is not None:
            out["params"] = params_of(init, True)
            out["params_of"] = "__init__"
        else:
            fields = [b.target.id for b in node.body if isinstance(b, ast.AnnAssign)
                      and isinstance(b.target, ast.Name)]
            out["params"] = {"count": len(fields), "names": fields}
            out["params_of"] = "annotated fields (no __init__)"
    else:
        parent = qual.rsplit(".", 1)[0] if "." in qual else None
        in_class = parent is not None and isinstance(info["defs"].get(parent), ast.ClassDef)
        out["kind"] = "method" if in_class else "function"
        out["params"] = params_of(node, in_class)
    return out


def exported_renders(index: dict, package: str = "fastpath") -> list[str]:
    """Top-level names in ``package/__init__.py`` (defined, imported or in __all__) called render / render_*."""
    info = index.get(package)
    if info is None or info["tree"] is None:
        return []
    names = set()
    for st in info["tree"].body:
        if isinstance(st, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            names.add(st.name)
        elif isinstance(st, (ast.ImportFrom, ast.Import)):
            names.update((al.asname or al.name).split(".")[0] for al in st.names)
        elif isinstance(st, ast.Assign):
            for t in st.targets:
                if isinstance(t, ast.Name):
                    names.add(t.id)
                    if t.id == "__all__" and isinstance(st.value, (ast.List, ast.Tuple)):
                        names.update(e.value for e in st.value.elts
                                     if isinstance(e, ast.Constant) and isinstance(e.value, str))
    return sorted(n for n in names if n == "render" or n.startswith("render_"))


def entries(index: dict, extra: list[str]) -> list[dict]:
    wanted = list(DEFAULT_ENTRIES) + [f"fastpath:{n}" for n in exported_renders(index)]
    for e in extra:
        if e not in wanted:
            wanted.append(e)
    out = []
    for spec in wanted:
        if ":" not in spec:
            out.append({"entry": spec, "found": False, "why": "give MODULE:QUALNAME"})
            continue
        module, qual = spec.split(":", 1)
        out.append({"entry": spec, **find_entry(index, module, qual)})
    return out


# ---------------------------------------------------------------------------------------------------- duplicates
ROW = re.compile(r"^D\d+\s+(\S+):(\d+)-(\d+)\s+~\s+(\S+):(\d+)-(\d+)(.*)$")


def run_duplicates(root: Path, repo: Path, seconds: int) -> tuple[list[str], str]:
    cmd = ["duplicates", "--repo", str(repo), "--most", "200", "--seconds", str(seconds)]
    try:
        r = subprocess.run(cmd, capture_output=True, text=True, timeout=seconds + 60, cwd=root)
        text = r.stdout + (("\n" + r.stderr) if r.stderr.strip() else "")
    except (OSError, subprocess.TimeoutExpired) as e:
        text = f"incomplete: could not run duplicates: {e}"
    return cmd, text


def parse_duplicates(text: str, prefix: str = "") -> dict:
    lines = text.splitlines()
    head = lines[0] if lines else ""
    m = re.match(r"^(\d+) pairs? of places \((\d+) files? read\)", head)
    m0 = re.match(r"^no duplicates \((\d+) files? read\)", head)
    rows = []
    for line in lines[1:]:
        r = ROW.match(line)
        if not r:
            continue
        a, a0, a1, b, b0, b1, tail = r.groups()
        a, b = prefix + a, prefix + b
        more = re.search(r"\(\+(\d+) more runs?\)", tail)
        rows.append({"a": f"{a}:{a0}-{a1}", "b": f"{b}:{b0}-{b1}", "a_file": a, "b_file": b,
                     "shared_lines": min(int(a1) - int(a0) + 1, int(b1) - int(b0) + 1),
                     "shape": " shape" in tail, "boilerplate": "boilerplate" in tail,
                     "more_runs": int(more.group(1)) if more else 0})
    more_pairs = re.search(r"\(\+(\d+) more pairs?\)", text)
    return {"header": head,
            "pairs": int(m.group(1)) if m else (0 if m0 else None),
            "files_read": int(m.group(2)) if m else (int(m0.group(1)) if m0 else None),
            "rows_listed": len(rows), "more_pairs_not_listed": int(more_pairs.group(1)) if more_pairs else 0,
            "incomplete": [l for l in lines if l.startswith("incomplete:")],
            "left_out": [l for l in lines if l.startswith("left out:")],
            "rows": rows}


def summarise_rows(rows: list[dict]) -> dict:
    return {"pairs": len(rows), "shared_lines": sum(r["shared_lines"] for r in rows),
            "non_boilerplate_pairs": sum(not r["boilerplate"] for r in rows),
            "non_boilerplate_shared_lines": sum(r["shared_lines"] for r in rows if not r["boilerplate"]),
            "identical_pairs": sum(not r["shape"] for r in rows),
            "more_runs_not_counted": sum(r["more_runs"] for r in rows)}


def duplicates(root: Path, raw_path: Path, seconds: int) -> dict:
    raw = []
    cmd, text = run_duplicates(root, root, seconds)
    raw.append(f"$ (cd {root} && {shlex.join(cmd)})\n{text.rstrip()}\n")
    whole = parse_duplicates(text)

    def pkg(f):
        return f.split("/", 1)[0]

    lib_rows = [r for r in whole["rows"] if pkg(r["a_file"]) in LIBRARY and pkg(r["b_file"]) in LIBRARY]
    test_rows = [r for r in whole["rows"] if "tests" in (pkg(r["a_file"]), pkg(r["b_file"]))]
    other_rows = [r for r in whole["rows"] if r not in lib_rows and r not in test_rows]
    out = {"command": shlex.join(cmd), "tree": {**summarise_rows(whole["rows"]),
                                                **{k: v for k, v in whole.items() if k != "rows"}},
           "library_from_tree": summarise_rows(lib_rows), "involving_tests_from_tree": summarise_rows(test_rows),
           "other_from_tree": summarise_rows(other_rows), "per_package": {}, "rows": whole["rows"]}
    for p in PACKAGES:
        if not (root / p).is_dir():
            continue
        cmd, text = run_duplicates(root, root / p, seconds)
        raw.append(f"$ (cd {root} && {shlex.join(cmd)})\n{text.rstrip()}\n")
        d = parse_duplicates(text, prefix=p + "/")
        out["per_package"][p] = {**summarise_rows(d["rows"]), **{k: v for k, v in d.items() if k != "rows"},
                                 "rows": d["rows"]}
    per_lib = [out["per_package"][p] for p in LIBRARY if p in out["per_package"]]
    out["library_within_packages"] = {"pairs": sum(d["pairs"] or 0 for d in per_lib),
                                      "shared_lines": sum(d["shared_lines"] for d in per_lib)}
    raw_path.write_text("\n".join(raw))
    return out


# ---------------------------------------------------------------------------------------------------- report
def build(root: Path, extra_entries: list[str], seconds: int, raw_path: Path, argv: list[str]) -> dict:
    commit = (git(root, "rev-parse", "HEAD") or "").strip() or None
    status = git(root, "status", "--porcelain")
    dirty_files = status.splitlines() if status else []
    packages, index = analyse(root)
    lib = [m for p in LIBRARY for m in packages[p]["module_list"]]
    every = lib + packages["tests"]["module_list"]
    lib_lines = sum(packages[p]["lines"] for p in LIBRARY)
    lib_doc = sum(packages[p]["docstring_lines"] for p in LIBRARY)
    lib_code = sum(packages[p]["code_lines"] for p in LIBRARY)

    def fns(mods):
        return [f for m in mods for f in m["functions"]]

    def slim(f):
        return {"qualname": f["qualname"], "file": f["file"], "line": f["line"], "lines": f["lines"]}

    def by_params(f):
        return {**slim(f), "params": f["params"]["count"], "names": f["params"]["names"]}

    def top_functions(mods):
        return [slim(f) for f in sorted(fns(mods), key=lambda f: (-f["lines"], f["qualname"]))[:TOP]]

    def top_params(mods):
        return [by_params(f) for f in sorted(fns(mods), key=lambda f: (-f["params"]["count"], f["qualname"]))[:TOP]]

    def top_modules(mods):
        return [{k: m["summary"][k] for k in ("module", "file", "lines", "code_lines", "docstring_lines", "classes",
                                                "functions", "largest_function")}
                for m in sorted(mods, key=lambda m: (-m["summary"]["lines"], m["summary"]["file"]))[:TOP]]

    classes = [c for m in lib for c in m["classes"]]
    report = {
        "root": str(root.resolve()),
        "commit": commit,
        "dirty": bool(dirty_files),
        "dirty_files": dirty_files[:50],
        "dirty_files_count": len(dirty_files),
        "command": shlex.join(["python", *argv]),
        "definitions": __doc__.split("Definitions\n-----------\n", 1)[1].strip(),
        "packages": {p: {k: v for k, v in packages[p].items() if k != "module_list"} for p in PACKAGES},
        "library": {"packages": list(LIBRARY), "modules": len(lib), "lines": lib_lines, "code_lines": lib_code,
                    "docstring_lines": lib_doc,
                    "comment_lines": sum(packages[p]["comment_lines"] for p in LIBRARY),
                    "docstring_share_of_lines": round(lib_doc / lib_lines, 4) if lib_lines else None,
                    "docstring_per_code_line": round(lib_doc / lib_code, 4) if lib_code else None},
        "largest_modules": top_modules(lib),
        "largest_modules_incl_tests": top_modules(every),
        "largest_functions": top_functions(lib),
        "largest_functions_tests": top_functions(packages["tests"]["module_list"]),
        "most_parameters": top_params(lib),
        "fastpath_exported_renders": exported_renders(index),
        "render_entries": entries(index, extra_entries),
        "largest_classes": [c for c in sorted(classes, key=lambda c: (-c["lines"], c["qualname"]))[:TOP]],
        "most_init_private_attrs": [c for c in sorted(classes, key=lambda c: (-c["init_private_attrs"],
                                                                                c["qualname"]))[:TOP]
                                    if c["init_private_attrs"]],
        "modules": {p: [m["summary"] for m in packages[p]["module_list"]] for p in PACKAGES},
    }
    report["duplicates"] = duplicates(root, raw_path, seconds)
    return report


def markdown(r: dict, raw_name: str) -> str:
    L = []
    add = L.append
    dirty = f" (dirty: {r['dirty_files_count']} entries in `git status --porcelain`)" if r["dirty"] else " (clean)"
    add(f"# Code metrics: `{r['root']}`\n")
    add(f"- commit `{r['commit']}`{dirty}")
    add(f"- made by `{r['command']}`\n")
    add("## Packages\n")
    add("| package | modules | lines | code | docstring | comment | blank | classes | functions |")
    add("| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |")
    for p, d in r["packages"].items():
        add(f"| {p} | {d['modules']} | {d['lines']} | {d['code_lines']} | {d['docstring_lines']} | "
            f"{d['comment_lines']} | {d['blank_lines']} | {d['classes']} | {d['functions']} |")
    lib = r["library"]
    add(f"| **library** | {lib['modules']} | {lib['lines']} | {lib['code_lines']} | {lib['docstring_lines']} | "
        f"{lib['comment_lines']} | | | |\n")
    if lib["lines"] and lib["code_lines"]:
        add(f"Docstrings are **{100 * lib['docstring_share_of_lines']:.1f}%** of the library's lines "
            f"({lib['docstring_lines']} of {lib['lines']}; {lib['docstring_per_code_line']:.2f} per code line).\n")
    add("## Largest modules (library)\n")
    add("| module | lines | code | docstring | classes | functions | largest function |")
    add("| --- | ---: | ---: | ---: | ---: | ---: | ---: |")
    for m in r["largest_modules"]:
        add(f"| `{m['file']}` | {m['lines']} | {m['code_lines']} | {m['docstring_lines']} | {m['classes']} | "
            f"{m['functions']} | {m['largest_function']} |")
    add("\n## Largest functions and methods (library)\n")
    add("| function | file:line | lines |")
    add("| --- | --- | ---: |")
    for f in r["largest_functions"]:
        add(f"| `{f['qualname']}` | `{f['file']}:{f['line']}` | {f['lines']} |")
    add("\n## Most parameters (library; self/cls not counted)\n")
    add("| function | file:line | parameters |")
    add("| --- | --- | ---: |")
    for f in r["most_parameters"]:
        add(f"| `{f['qualname']}` | `{f['file']}:{f['line']}` | {f['params']} |")
    add("\n## Render entry points\n")
    add("| entry | found | parameters | required | keyword-only | lines |")
    add("| --- | --- | ---: | ---: | ---: | ---: |")
    for e in r["render_entries"]:
        if e["found"]:
            p = e["params"]
            via = f" (via {', '.join(e['reexported_by'])})" if e.get("reexported_by") else ""
            add(f"| `{e['entry']}`{via} | {e['kind']} `{e['file']}:{e['line']}` | {p['count']} | "
                f"{p.get('required', '')} | {p.get('keyword_only', '')} | {e['lines']} |")
        else:
            add(f"| `{e['entry']}` | no: {e['why']} | | | | |")
    ex = r["fastpath_exported_renders"]
    add("\n`fastpath/__init__.py` exports " + (", ".join(f"`{n}`" for n in ex) if ex else "no `render`/`render_*`")
        + ".")
    add("\n## Largest classes (library)\n")
    add("| class | file:line | lines | methods | attrs set in `__init__` | of them `_private` (ad-hoc caches) |")
    add("| --- | --- | ---: | ---: | ---: | ---: |")
    for c in r["largest_classes"]:
        add(f"| `{c['qualname']}` | `{c['file']}:{c['line']}` | {c['lines']} | {c['methods']} | "
            f"{c['init_attrs']} | {c['init_private_attrs']} |")
    d = r["duplicates"]
    t = d["tree"]
    add("\n## `duplicates`\n")
    add(f"Raw output: `{raw_name}`. Shared lines: per pair, the shorter side of its longest run.\n")
    add("| scope | pairs | shared lines | not boilerplate: pairs | lines |")
    add("| --- | ---: | ---: | ---: | ---: |")
    add(f"| whole tree (tool default; {t['files_read']} files) | {t['pairs']} | {t['shared_lines']} | "
        f"{t['non_boilerplate_pairs']} | {t['non_boilerplate_shared_lines']} |")
    for key, label in (("library_from_tree", "library (both sides in scene/fastpath/groundtruth/experiments)"),
                       ("involving_tests_from_tree", "involving tests"), ("other_from_tree", "other (scripts, ...)")):
        s = d[key]
        add(f"| {label} | {s['pairs']} | {s['shared_lines']} | {s['non_boilerplate_pairs']} | "
            f"{s['non_boilerplate_shared_lines']} |")
    for p, s in d["per_package"].items():
        add(f"| `--repo {p}` alone ({s['files_read']} files) | {s['pairs']} | {s['shared_lines']} | "
            f"{s['non_boilerplate_pairs']} | {s['non_boilerplate_shared_lines']} |")
    notes = t["incomplete"] + t["left_out"]
    if t["more_pairs_not_listed"]:
        notes.append(f"{t['more_pairs_not_listed']} more pairs not listed: shared lines are a lower bound")
    if notes:
        add("\n" + "\n".join(f"- {n}" for n in notes))
    return "\n".join(L) + "\n"


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--root", default=".", help="the checkout to measure (default: .)")
    ap.add_argument("--out", required=True, help="the JSON to write; .md and -duplicates.txt go beside it")
    ap.add_argument("--entry", action="append", default=[], metavar="MODULE:QUALNAME",
                    help="a render entry point whose parameters to count (repeatable), e.g. "
                         "fastpath.renderer:FastRenderer.render; added to the defaults")
    ap.add_argument("--seconds", type=int, default=120, help="time limit passed to duplicates (default 120)")
    a = ap.parse_args(argv[1:])
    root = Path(a.root)
    out = Path(a.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    raw = out.with_name(out.stem + "-duplicates.txt")
    r = build(root, a.entry, a.seconds, raw, argv)
    out.write_text(json.dumps(r, indent=1) + "\n")
    out.with_suffix(".md").write_text(markdown(r, raw.name))
    lib = r["library"]
    f = r["largest_functions"][0] if r["largest_functions"] else None
    m = r["largest_modules"][0] if r["largest_modules"] else {"file": None, "lines": None}
    print(f"{out}: library {lib['modules']} modules, {lib['lines']} lines, docstring share "
          f"{lib['docstring_share_of_lines']}; largest module {m['file']} ({m['lines']}); "
          f"largest function {f and f['qualname']} ({f and f['lines']}); "
          f"duplicates {r['duplicates']['tree']['pairs']} pairs in the tree, "
          f"{r['duplicates']['library_from_tree']['pairs']} in the library")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
