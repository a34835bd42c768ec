#!/usr/bin/env python3
"""Checks the layering of the runtime crates: no import circle among the modules of
estimator_core, ros_bridge and py_ext, no ROS name in estimator_core, no source file over
600 lines of code outside tests, and no function over clippy's 150 lines. Exits 1 naming what
it found.

    python3 scripts/check_layers.py [--max-lines 600] [--sizes]

clippy's `too_many_lines` (Cargo.toml, clippy.toml) holds every function at 150 lines; the few
longer ones carry `#[allow(clippy::too_many_lines)]`, and this script holds each of them, and
each file of LONG_FILES, at the size it has in LONG_FUNCTIONS / LONG_FILES: they may shrink
(then lower the figure, or drop the entry), never grow, and no other function may take the
attribute. `--sizes` prints the sizes as measured here, for updating the tables.

A module is a source file; an edge is a `use crate::…` / `use super::…` / `crate::…::` path
naming another module. A parent's `mod`/`pub use` of its own children is not an edge (that is
how a module shows its parts), so a child may use its parent's items. Circles are looked for
among the files, and among the top-level modules, each with its submodules as one.
"""

import argparse
import pathlib
import re
import sys

ROOT = pathlib.Path(__file__).resolve().parents[1]
CRATES = {"estimator_core": "estimator_core/src", "ros_bridge": "ros_bridge/src", "py_ext": "py_ext/src"}
# names of ROS that belong to its adapter, not to the core
ROS_NAMES = ["16UC1", "32FC1", "mono16", "ROS_PACKAGE_PATH", "sensor_msgs", "rosrust"]
# files over the limit, each held at its lines of code (as counted here)
LONG_FILES = {
    "cli/src/bench.rs": 621,
    "cli/src/eval.rs": 1173,
    "cli/src/eval_detector.rs": 969,
    "cli/src/fuzz.rs": 820,
    "cli/src/train.rs": 930,
    "estimator_core/src/pipeline/mod.rs": 794,
    "synth/src/scene/mod.rs": 701,
}
# functions over clippy's limit, each held at its lines of code (as counted here)
LONG_FUNCTIONS = {
    "cli/src/bench.rs::run": 196,
    "cli/src/eval_detector.rs::run": 199,
    "cli/src/eval_report.rs::markdown": 487,
    "cli/src/replay.rs::run": 271,
    "cli/src/synth_report.rs::run": 218,
    "cli/src/train.rs::run": 264,
    "ros_bridge/src/bin/hand_orientation_node/main.rs::run": 186,
    "synth/src/samples.rs::scene_samples": 180,
    "synth/src/scene/mod.rs::sample": 205,
}
ALLOW = "#[allow(clippy::too_many_lines)]"
PATH = re.compile(r"\b(crate|super|self)((?:::[A-Za-z_][A-Za-z0-9_]*)+)")
GROUP = re.compile(r"\buse\s+(crate|super|self)((?:::[A-Za-z_][A-Za-z0-9_]*)*)::\{([^;]*)\}", re.S)


def code_of(text):
    """`text` less comments, strings and `#[cfg(test)]` modules at the end of files."""
    # one pass, left to right: a `//` inside a string ("http://...") is no comment, and a quote
    # inside a comment starts no string
    text = re.sub(r'"(?:\\.|[^"\\])*"|//[^\n]*', lambda m: '""' if m.group(0)[0] == '"' else "", text)
    cut = re.search(r"#\[cfg\(test\)\]\s*(pub(\([a-z]+\))?\s+)?mod\s+\w+\s*\{", text)
    return text[: cut.start()] if cut else text


def modules(src):
    """{module path tuple: file} of a crate's source tree (`lib.rs`/`main.rs` the root)."""
    out = {}
    for f in src.rglob("*.rs"):
        rel = f.relative_to(src).with_suffix("")
        parts = list(rel.parts)
        if parts[0] == "bin":
            continue
        if parts[-1] == "mod" or (len(parts) == 1 and parts[0] in ("lib", "main")):
            parts = parts[:-1]
        out[tuple(parts)] = f
    return out


def resolve(mods, here, head, tail):
    """The module a path names: the longest module prefix of it."""
    if head == "crate":
        base = ()
    elif head == "super":
        base = here[:-1]
        while tail and tail[0] == "super":
            base, tail = base[:-1], tail[1:]
    else:
        base = here
    full = base + tuple(tail)
    for n in range(len(full), -1, -1):
        if full[:n] in mods:
            return full[:n]
    return None


def edges(mods):
    out = {m: set() for m in mods}
    for m, f in mods.items():
        code = code_of(f.read_text())
        paths = [(h, t.strip(":").split("::")) for h, t in PATH.findall(code)]
        for h, prefix, group in GROUP.findall(code):
            for item in re.split(r",", group):
                item = item.strip().split(" as ")[0].strip("{} ")
                if item and item != "self":
                    paths.append((h, [p for p in prefix.strip(":").split("::") if p] + item.split("::")))
        for h, tail in paths:
            tail = [t for t in tail if t and t != "self" and t != "*"]
            target = resolve(mods, m, h, tail)
            # a module's own children (and itself) are not an edge of it
            if target is None or target[: len(m)] == m:
                continue
            out[m].add(target)
    return out


def cycles(graph):
    """Strongly connected components of more than one module (Tarjan)."""
    index, low, stack, on, found = {}, {}, [], set(), []
    counter = [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                found.append(sorted(comp))

    sys.setrecursionlimit(10000)
    for v in graph:
        if v not in index:
            visit(v)
    return found


def long_functions(f):
    """{function name: lines of code} of the functions of `f` that carry ALLOW."""
    text = f.read_text()
    out = {}
    for m in re.finditer(re.escape(ALLOW), text):
        rest = code_of(text[m.end():])
        fn = re.search(r"\bfn\s+(\w+)", rest)
        if fn is None:
            continue
        depth, body = 0, None
        for i, c in enumerate(rest[fn.end():], fn.end()):
            if c == "{":
                depth += 1
                body = i if body is None else body
            elif c == "}":
                depth -= 1
                if depth == 0:
                    lines = [l for l in rest[fn.start():i].split("\n") if l.strip()]
                    out[fn.group(1)] = len(lines)
                    break
    return out


def name(crate, m):
    return "::".join((crate,) + m)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--max-lines", type=int, default=600)
    ap.add_argument("--sizes", action="store_true", help="print the measured sizes and stop")
    args = ap.parse_args()
    problems = []
    for crate, src in CRATES.items():
        mods = modules(ROOT / src)
        graph = edges(mods)
        # files, then each top-level module with its submodules as one
        top = {}
        for m, targets in graph.items():
            for t in targets:
                if m[:1] != t[:1] and m and t:
                    top.setdefault(m[:1], set()).add(t[:1])
        for t in list(top.values()):
            for x in t:
                top.setdefault(x, set())
        for g in (graph, top):
            for comp in cycles(g):
                inside = {c: sorted(name(crate, t) for t in g[c] if t in comp) for c in comp}
                problems.append("import circle: " + "; ".join(f"{name(crate, c)} -> {', '.join(t)}" for c, t in inside.items()))
    for f in sorted((ROOT / CRATES["estimator_core"]).rglob("*.rs")):
        code = code_of(f.read_text())
        for n in ROS_NAMES:
            if re.search(rf"\b{re.escape(n)}\b", code) or f'"{n}"' in f.read_text():
                problems.append(f"ROS name {n!r} in {f.relative_to(ROOT)}")
    sizes = {}
    for f in sorted(ROOT.glob("*/src/**/*.rs")):
        rel = str(f.relative_to(ROOT))
        for fn, n in long_functions(f).items():
            sizes[f"{rel}::{fn}"] = n
            held = LONG_FUNCTIONS.get(f"{rel}::{fn}")
            if held is None:
                problems.append(f"{rel}: {fn} takes {ALLOW}, which only LONG_FUNCTIONS' functions may")
            elif n > held:
                problems.append(f"{rel}: {fn} grew to {n} lines (held at {held}); split it by idea")
        if f.name == "tests.rs" or "tests" in f.parts[:-1]:
            continue
        lines = code_of(f.read_text()).count("\n")
        sizes[rel] = lines
        limit = max(args.max_lines, LONG_FILES.get(rel, 0))
        if lines > limit:
            problems.append(f"{rel}: {lines} lines outside its tests (at most {limit})")
    if args.sizes:
        for k, v in sorted(sizes.items()):
            print(f"{v:6d}  {k}")
        return
    for p in problems:
        print(p)
    if problems:
        sys.exit(1)
    print(f"layers ok: no import circle, no ROS name in the core, no file over {args.max_lines} lines "
          f"and no function over 150 but the {len(LONG_FILES)} files and {len(LONG_FUNCTIONS)} functions held at their size")


if __name__ == "__main__":
    main()
