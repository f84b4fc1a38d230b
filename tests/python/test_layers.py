"""The Python package's imports flow one way: library, materials, scenes, validation cases, calibration,
benchmarks, command line. Read from the source (every import statement, at module level or inside
a function), so a cycle cannot come back through an import hidden in a function."""
import ast
import pathlib

import fracsph

PACKAGE = pathlib.Path(fracsph.__file__).resolve().parent

# Bottom to top. A module may import modules of lower layers only, and within a package of the
# same layer (validation.*, bench.*) its siblings, as long as the whole graph stays acyclic.
LAYERS = [
    {"fracsph.errors"},
    {"fracsph._fracsph", "fracsph.config", "fracsph.geometry", "fracsph.parallel"},
    {"fracsph.simulation"},
    {"fracsph.analysis", "fracsph.flowmodes", "fracsph.materials", "fracsph.pictures"},
    {"fracsph.scenes"},
    {"fracsph.validation"},
    {"fracsph.experiments"},
    {"fracsph.calibration"},
    {"fracsph.bench"},
    {"fracsph.cli"},
]


def _layer(module):
    for k, names in enumerate(LAYERS):
        if any(module == n or module.startswith(n + ".") for n in names):
            return k
    raise AssertionError(f"{module} is in no layer of test_layers.LAYERS: add it where it belongs")


def _module_name(path):
    parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _exists(module):
    p = PACKAGE.parent / module.replace(".", "/")
    return p.with_suffix(".py").exists() or p.is_dir() or module == "fracsph._fracsph"


def import_graph():
    """{module: set of fracsph modules it imports}; `from fracsph import X` of a re-exported name
    is an edge to the package facade, "fracsph"."""
    graph = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        module = _module_name(path)
        package = module if path.name == "__init__.py" else module.rsplit(".", 1)[0]
        deps = set()
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom):
                if node.level:
                    base = package.split(".")[: len(package.split(".")) - (node.level - 1)]
                    target = ".".join(base + ([node.module] if node.module else []))
                else:
                    target = node.module or ""
                if target.split(".")[0] != "fracsph":
                    continue
                for alias in node.names:
                    candidate = f"{target}.{alias.name}"
                    deps.add(candidate if _exists(candidate) else target)
            elif isinstance(node, ast.Import):
                deps.update(a.name for a in node.names if a.name.split(".")[0] == "fracsph")
        deps.discard(module)
        graph[module] = deps
    return graph


def test_imports_flow_down_the_layers():
    graph = import_graph()
    facade = graph["fracsph"]
    top_of_facade = max(_layer(m) for m in facade)
    wrong = []
    for module, deps in graph.items():
        if module == "fracsph":
            continue
        mine = _layer(module)
        for dep in deps:
            if dep == "fracsph":   # the facade re-exports the library and the registry
                if mine < top_of_facade and module not in ("fracsph.config", "fracsph.analysis"):
                    wrong.append(f"{module} -> fracsph (the facade imports layer {top_of_facade})")
                continue
            theirs = _layer(dep)
            same_package = dep.split(".")[:2] == module.split(".")[:2] and len(dep.split(".")) > 2
            if theirs > mine or (theirs == mine and not same_package and dep not in LAYERS[mine]):
                wrong.append(f"{module} (layer {mine}) -> {dep} (layer {theirs})")
    assert not wrong, "imports against the layers:\n" + "\n".join(sorted(wrong))


def test_import_graph_is_acyclic():
    graph = import_graph()
    state, cycle = {}, []

    def visit(m, path):
        state[m] = "open"
        for d in sorted(graph.get(m, ())):
            if d == "fracsph" or d not in graph:
                continue
            if state.get(d) == "open":
                cycle.append(path + [m, d])
            elif d not in state:
                visit(d, path + [m])
        state[m] = "done"

    for m in sorted(graph):
        if m not in state:
            visit(m, [])
    assert not cycle, "import cycles: " + "; ".join(" -> ".join(c) for c in cycle)


def test_the_checker_sees_an_import_inside_a_function(tmp_path):
    # The rule above is only as good as the parse: an import in a function body is an edge.
    tree = ast.parse("def f():\n    from .calibration import calibrate\n")
    found = [n for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)]
    assert found and found[0].module == "calibration" and found[0].level == 1
