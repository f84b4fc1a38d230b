"""The Python package's imports flow one way: the library, the registry, protocols and references,
scenes and measurements, calibration, validation cases and experiments, benchmarks, command line.
Read from the source (every import statement, at module level or inside a function), so a cycle
cannot come back through an import hidden in a function; and no fracsph module is imported inside
a function at all, so a module's imports, read at its top, are all it depends on."""
import ast
import pathlib

# The source tree's package, not the installed copy: the rule holds for what is about to be committed.
PACKAGE = pathlib.Path(__file__).resolve().parents[2] / "python" / "fracsph"

# Bottom to top. A module may import modules of lower layers only, and within a package of the
# same layer (measurements.*, bench.*) its siblings, as long as the whole graph stays acyclic.
LAYERS = [
    {"fracsph.errors"},
    {"fracsph._fracsph", "fracsph.config", "fracsph.geometry", "fracsph.parallel", "fracsph.provenance"},
    {"fracsph.simulation"},
    {"fracsph.analysis", "fracsph.flowmodes", "fracsph.materials", "fracsph.pictures"},
    {"fracsph.protocols", "fracsph.references"},
    {"fracsph.scenes", "fracsph.measurements"},
    {"fracsph.calibration"},
    {"fracsph.validation", "fracsph.experiments"},
    {"fracsph.bench"},
    {"fracsph.cli"},
]
# The layer of the validation cases and the experiments: a case or experiment imports, from its
# own layer, only the shared report helper (and a package's __init__ its own members). What one
# case needs of another's scene or measurement lives in the library below it (measurements,
# protocols, references), so no case is a library for another.
CASES = {"fracsph.validation", "fracsph.experiments"}
SHARED_BY_CASES = {"fracsph.validation.report"}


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
                if mine <= top_of_facade:
                    wrong.append(f"{module} -> fracsph (the facade imports layer {top_of_facade})")
                continue
            theirs = _layer(dep)
            same_package = dep.split(".")[:2] == module.split(".")[:2] and len(dep.split(".")) > 2
            if theirs > mine or (theirs == mine and not same_package and dep not in LAYERS[mine]
                                 and dep not in SHARED_BY_CASES):
                wrong.append(f"{module} (layer {mine}) -> {dep} (layer {theirs})")
    assert not wrong, "imports against the layers:\n" + "\n".join(sorted(wrong))


def test_no_validation_case_or_experiment_imports_another():
    graph = import_graph()
    cases = _layer(next(iter(CASES)))
    wrong = []
    for module, deps in graph.items():
        if module == "fracsph" or _layer(module) != cases:
            continue
        for dep in deps:
            if dep == "fracsph" or _layer(dep) != cases or dep in SHARED_BY_CASES:
                continue
            if dep.rsplit(".", 1)[0] == module:     # a package's __init__ and its members (the registry)
                continue
            wrong.append(f"{module} -> {dep}")
    assert not wrong, ("a validation case or experiment imports another (move what they share into "
                       "fracsph.measurements, protocols or references):\n" + "\n".join(sorted(wrong)))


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


def _fracsph_imports_in_functions(source, package="fracsph.example"):
    """(line, statement) of every import of a fracsph module inside a function body of `source`."""
    found = []
    for func in ast.walk(ast.parse(source)):
        if not isinstance(func, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda)):
            continue
        for node in ast.walk(func):
            if isinstance(node, ast.ImportFrom):
                hit = node.level > 0 or (node.module or "").split(".")[0] == "fracsph"
            elif isinstance(node, ast.Import):
                hit = any(a.name.split(".")[0] == "fracsph" for a in node.names)
            else:
                continue
            if hit:
                found.append((node.lineno, ast.unparse(node)))
    return sorted(set(found))


def test_no_fracsph_module_is_imported_inside_a_function():
    """Every fracsph import sits at a module's top (an `if TYPE_CHECKING:` block there too): the
    imports at the top of a module are all of its dependencies. Libraries from outside the
    package (matplotlib, h5py, mpi4py, the standard library) may still be imported where used."""
    wrong = []
    for path in sorted(PACKAGE.rglob("*.py")):
        for line, statement in _fracsph_imports_in_functions(path.read_text()):
            wrong.append(f"{path.relative_to(PACKAGE.parent)}:{line}: {statement}")
    assert not wrong, "fracsph modules imported inside functions:\n" + "\n".join(wrong)


def test_the_function_import_checker_tells_the_package_from_other_libraries():
    source = ("from typing import TYPE_CHECKING\n"
              "if TYPE_CHECKING:\n    from .simulation import Simulation\n"
              "def f():\n    import matplotlib.pyplot as plt\n    from . import analysis\n"
              "    import fracsph.geometry\n"
              "class C:\n    def g(self):\n        from fracsph import config\n")
    assert [line for line, _ in _fracsph_imports_in_functions(source)] == [6, 7, 10]


def _numbers_in_code(value):
    """The modules with a literal `value` in their code (not in docstrings or comments), once per use."""
    found = []
    for path in sorted(PACKAGE.rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Constant) and type(node.value) is float and node.value == value:
                found.append(_module_name(path))
    return sorted(found)


def test_gravity_and_the_default_kernel_support_are_written_once():
    # g lives in fracsph.references (G), the default h/dx in the schema (config.DEFAULT_H_OVER_DX).
    # Three other 3.42s are facts of their own, each a named constant: the reference film the
    # calibration scales from, the dam break's model, and the LAMMPS tank's support.
    assert _numbers_in_code(9.81) == ["fracsph.references"]
    assert _numbers_in_code(3.42) == ["fracsph.bench.tank", "fracsph.calibration", "fracsph.validation.dambreak"]

