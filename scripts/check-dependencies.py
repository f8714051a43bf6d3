#!/usr/bin/env python3
"""Which Quill crate may link which, and which layer of the bridge may import which.

Checks the workspace against the rules in docs/architecture.md ("Module map"):

- crates, over `cargo metadata`: the normal dependencies of each workspace crate, followed
  transitively (what its library and binaries link; dev-dependencies are the tests' own);
- the bridge's layers, over its sources: a module under `robot-bridge/src/geometry/` never
  names `crate::planning` or `crate::io`, one under `planning/` never `crate::io`;
- no import loop between the modules of any crate (each `crate::a::b` path in a file's code
  before its tests is an edge to the file of the longest module prefix it names).

Exit status 1, naming each forbidden edge and the path through which it is linked, when a
rule is broken; 0 otherwise.

    python3 scripts/check-dependencies.py              # check the workspace
    python3 scripts/check-dependencies.py --self-test  # show that a forbidden edge fails
"""
import json
import os
import re
import subprocess
import sys

QUILL = {
    "quill-wire", "quill-lfd", "quill-process", "quill-client", "quill-cli", "quill-server",
    "quill-robot-bridge", "quill-viewer", "quill-testkit", "quill-e2e",
}

# crate -> (what it may link among Quill's crates and rerun, why). Anything not listed for a
# crate is forbidden to it; crates that are not listed have no rule.
MAY_LINK = {
    "quill-wire": (set(), "every payload that crosses a process, below everything"),
    "quill-process": (set(), "process set-up, which every program links"),
    "quill-client": (
        {"quill-wire"},
        "the typed HTTP client speaks the API's payloads and links nothing else of Quill",
    ),
    "quill-lfd": ({"quill-wire"}, "the math: pure, below everything but the payloads"),
    "quill-cli": ({"quill-lfd", "quill-wire", "quill-process"}, "the lean offline `quill`"),
    "quill-robot-bridge": (
        {"quill-wire", "quill-process"},
        "the bridge knows trajectories and joints, nothing of learning or serving",
    ),
    "quill-viewer": (
        {"quill-lfd", "quill-wire", "quill-process", "quill-robot-bridge", "rerun"},
        "the viewer only reads: it never links the server",
    ),
    "quill-testkit": (
        {"quill-wire", "quill-lfd", "quill-client"},
        "the test helpers use only the libraries below the programs: the server and the "
        "bridge, whose own tests take the helpers as a dev-dependency, would link a second "
        "copy of themselves into those tests",
    ),
    "quill-server": (
        {"quill-lfd", "quill-wire", "quill-process", "quill-cli"},
        "the server's binary links neither the bridge nor the viewer nor rerun: the whole "
        "loop is quill-demo's, and recordings are made by running quill-viewer",
    ),
}

# Nothing below may link the test helpers as a normal dependency.
TEST_HELPERS = "quill-testkit"
# `quill-e2e` (tests/) is itself the cross-crate tests and their harness binaries.
MAY_LINK_TEST_HELPERS = {"quill-e2e"}

# The bridge's layers, lowest first: a layer may import those before it, never after.
BRIDGE_LAYERS = ["geometry", "planning", "io"]


def normal_links(metadata):
    """crate name -> {linked crate name -> path of names from the crate to it}."""
    nodes = {n["id"]: n for n in metadata["resolve"]["nodes"]}
    names = {p["id"]: p["name"] for p in metadata["packages"]}
    members = set(metadata["workspace_members"])
    links = {}
    for member in members:
        seen = {member: [names[member]]}
        stack = [member]
        while stack:
            current = stack.pop()
            for dep in nodes[current]["deps"]:
                kinds = [k.get("kind") for k in dep.get("dep_kinds", [])]
                if not any(kind is None for kind in kinds):
                    continue  # dev- and build-dependencies only
                if dep["pkg"] not in seen:
                    seen[dep["pkg"]] = seen[current] + [names[dep["pkg"]]]
                    stack.append(dep["pkg"])
        links[names[member]] = {names[p]: path for p, path in seen.items() if p != member}
    return links


def crate_violations(links):
    found = []
    for crate, linked in sorted(links.items()):
        rule = MAY_LINK.get(crate)
        for other, path in sorted(linked.items()):
            if other not in QUILL and other != "rerun":
                continue
            if rule is not None and other not in rule[0]:
                found.append(
                    f"{crate} links {other} (through {' -> '.join(path)}): forbidden, "
                    f"{crate} may link only {sorted(rule[0]) or 'no Quill crate'} ({rule[1]})"
                )
            elif other == TEST_HELPERS and crate not in MAY_LINK_TEST_HELPERS:
                found.append(
                    f"{crate} links {other} (through {' -> '.join(path)}): forbidden, the "
                    "test helpers are a dev-dependency only"
                )
    return found


LAYER_PATH = re.compile(r"\bcrate::(geometry|planning|io)\b")


def bridge_layer_violations(src):
    found = []
    for layer_index, layer in enumerate(BRIDGE_LAYERS):
        higher = set(BRIDGE_LAYERS[layer_index + 1:])
        for root, _, files in os.walk(os.path.join(src, layer)):
            for name in sorted(files):
                if not name.endswith(".rs"):
                    continue
                path = os.path.join(root, name)
                text = open(path, encoding="utf-8").read()
                for number, line in enumerate(text.splitlines(), 1):
                    code = line.split("//")[0]
                    for target in LAYER_PATH.findall(code):
                        if target in higher:
                            found.append(
                                f"{os.path.relpath(path)}:{number} imports crate::{target}: "
                                f"forbidden, the bridge's {layer} layer is below {target}"
                            )
    return found


CRATE_PATH = re.compile(r"\bcrate((?:::[A-Za-z_][A-Za-z0-9_]*)+)")
CRATE_GROUP = re.compile(r"\buse\s+crate::\{([^;]*)\}\s*;", re.S)


def module_loops(src):
    """Loops (as lists of files) among the modules of the crate whose sources are `src`."""
    files = {}
    for root, _, names in os.walk(src):
        for name in names:
            if name.endswith(".rs"):
                parts = os.path.relpath(os.path.join(root, name), src)[:-3].split(os.sep)
                if parts[0] == "bin":
                    continue
                if parts[-1] in ("mod", "lib", "main"):
                    parts = parts[:-1]
                files[tuple(parts)] = os.path.join(root, name)

    def resolve(segments):
        for n in range(len(segments), 0, -1):
            if tuple(segments[:n]) in files:
                return tuple(segments[:n])
        return None

    graph = {}
    for module, path in files.items():
        if module == ():
            continue
        text = open(path, encoding="utf-8").read()
        text = re.sub(r"//[^\n]*", "", text.split("#[cfg(test)]")[0])
        targets = set()
        for group in CRATE_GROUP.findall(text):
            for item in re.split(r",\s*(?![^{]*\})", group):
                segments = [s for s in item.strip().split("::") if s and "{" not in s]
                if segments and segments[0] != "self":
                    targets.add(resolve(segments[:2]))
        for rest in CRATE_PATH.findall(text):
            targets.add(resolve([s for s in rest.split("::") if s]))
        graph[module] = {t for t in targets if t not in (None, (), module)}

    index, low, stack, on_stack, loops = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in graph.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                loops.append(sorted(os.path.relpath(files[m]) for m in component))

    sys.setrecursionlimit(10000)
    for v in list(graph):
        if v not in index:
            visit(v)
    return loops


def loop_violations(metadata):
    found = []
    for package in metadata["packages"]:
        if package["id"] not in metadata["workspace_members"]:
            continue
        src = os.path.join(os.path.dirname(package["manifest_path"]), "src")
        for files in module_loops(src):
            found.append(f"{package['name']}: an import loop of {len(files)} modules: "
                         + ", ".join(files))
    return found


def metadata_of(root):
    out = subprocess.run(
        ["cargo", "metadata", "--format-version", "1", "--locked"],
        cwd=root, check=True, capture_output=True, text=True,
    ).stdout
    return json.loads(out)


def check(root):
    metadata = metadata_of(root)
    problems = crate_violations(normal_links(metadata))
    problems += bridge_layer_violations(os.path.join(root, "robot-bridge", "src"))
    problems += loop_violations(metadata)
    return problems


def self_test():
    """A synthetic workspace with one forbidden edge, and a bridge file with one forbidden
    import: both must be found and named; the same workspace without them must pass."""
    import tempfile

    def node(pid, deps):
        return {"id": pid, "deps": [{"pkg": d, "dep_kinds": [{"kind": k}]} for d, k in deps]}

    def metadata(bridge_deps, testkit_deps=(("wire", None),)):
        ids = ["wire", "lfd", "process", "bridge", "testkit"]
        return {
            "packages": [{"id": i, "name": {"bridge": "quill-robot-bridge", "testkit":
                          "quill-testkit"}.get(i, "quill-" + i)} for i in ids],
            "workspace_members": ids,
            "resolve": {"nodes": [
                node("wire", []), node("lfd", [("wire", None)]), node("process", []),
                node("bridge", bridge_deps), node("testkit", list(testkit_deps)),
            ]},
        }

    allowed = [("wire", None), ("process", None), ("testkit", "dev")]
    clean = crate_violations(normal_links(metadata(allowed)))
    assert clean == [], clean
    broken = crate_violations(normal_links(metadata(allowed + [("lfd", None)])))
    assert len(broken) == 1 and broken[0].startswith(
        "quill-robot-bridge links quill-lfd (through quill-robot-bridge -> quill-lfd)"), broken
    helpers = crate_violations(normal_links(metadata([("wire", None), ("testkit", None)])))
    assert any("quill-robot-bridge links quill-testkit" in p for p in helpers), helpers
    second_copy = crate_violations(normal_links(metadata(allowed, [("bridge", None)])))
    assert any(p.startswith("quill-testkit links quill-robot-bridge (through quill-testkit -> "
                            "quill-robot-bridge)") for p in second_copy), second_copy

    with tempfile.TemporaryDirectory() as src:
        for layer in BRIDGE_LAYERS:
            os.makedirs(os.path.join(src, layer))
        with open(os.path.join(src, "planning", "plan.rs"), "w") as f:
            f.write("use crate::geometry::model::Chain;\n// crate::io in a comment\n")
        assert bridge_layer_violations(src) == []
        with open(os.path.join(src, "geometry", "model.rs"), "w") as f:
            f.write("//! a model\n\nuse crate::io::sim::BAXTER_NEUTRAL;\n")
        layered = bridge_layer_violations(src)
        assert len(layered) == 1 and "model.rs:3 imports crate::io" in layered[0], layered
        assert module_loops(src) == []
        with open(os.path.join(src, "io", "sim.rs"), "w") as f:
            f.write("use crate::{geometry::model, planning::plan};\n")
        with open(os.path.join(src, "planning", "mod.rs"), "w") as f:
            f.write("pub mod plan;\n")
        loops = module_loops(src)
        # model -> sim -> plan -> model: one loop of the three files.
        assert len(loops) == 1 and [os.path.basename(f) for f in loops[0]] == \
            ["model.rs", "sim.rs", "plan.rs"], loops
    print("self-test: a forbidden crate edge, a test helper linked, test helpers linking a "
          "program, a layer import upward and an import loop are each found and named")


def main():
    if sys.argv[1:] == ["--self-test"]:
        self_test()
        return 0
    root = os.path.abspath(os.path.join(os.path.dirname(__file__), ".."))
    problems = check(root)
    for problem in problems:
        print(problem)
    if problems:
        print(f"{len(problems)} forbidden edge(s): see docs/architecture.md, Module map")
        return 1
    print("dependencies: every crate links only what it may, the bridge's layers import "
          "only downward, and no crate's modules import each other in a loop")
    return 0


if __name__ == "__main__":
    sys.exit(main())
